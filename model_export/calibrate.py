"""Fit ``confidence`` (``service/confidence.py``): P(the first match is the right place).

Data: every shared Oxford RobotCar submap (CC BY-NC-SA 4.0) queried against the other run's
map, answered as the service answers (``verify_eval.oxford``), labelled right when the first
match lies within 25 m; plus generated garbage (``model_export.hostile``, seed 1: wrong-format
decodes, shapes, synthetic-town scans) queried against both runs as one map, all labelled wrong.

Leave-one-run-out: the Oxford answers whose query run is R (and half of the garbage) are
predicted by a model fitted on the rest; ECE, the Brier score and the reliability diagram are
of those held-out predictions. The shipped model is then fitted on everything.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from model_export.verify_eval import brier, ece
from service.confidence import GROUPS, ConfidenceModel, Logistic, group_of

L2 = 0.01  # ridge on the standardised weights (mean NLL + L2 * |w|^2)
L2_BIAS = 0.001


def fit_logistic(
    x: np.ndarray, y: np.ndarray, features: tuple[str, ...], l2: float = L2
) -> Logistic:
    """Ridge logistic regression on standardised features (x (n, f), y (n,) in {0, 1})."""
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std[std < 1e-9] = 1.0
    z = (x - mean) / std

    def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
        w, b = theta[:-1], theta[-1]
        s = z @ w + b
        p = 1.0 / (1.0 + np.exp(-s))
        nll = np.mean(np.logaddexp(0.0, s) - y * s)
        # a weak pull of the bias to 0 keeps a group with one outcome only finite
        g = np.append(z.T @ (p - y) / len(y) + 2 * l2 * w, np.mean(p - y) + 2 * L2_BIAS * b)
        return float(nll + l2 * w @ w + L2_BIAS * b * b), g

    res = minimize(loss, np.zeros(z.shape[1] + 1), jac=True, method="L-BFGS-B")
    w = res.x
    return Logistic(
        features, tuple(map(float, mean)), tuple(map(float, std)), tuple(map(float, w[:-1])),
        float(w[-1]),
    )  # fmt: skip


def town_records(
    pipeline, params, top: int, seed: int = 11, n_map: int = 200, n_query: int = 40
) -> list[dict]:
    """Spinning-LiDAR answers of a synthetic town (``pcan synth``'s compact town, a seed no test
    uses): ``n_query`` scans of run 1 against a map of ``n_map`` scans of run 0, labelled right
    when the first match lies within 25 m."""
    from model_export.hostile import _encode, town_scan, town_steps
    from model_export.verify_eval import TRUE_M, answer_embedded

    def scans(run: int, count: int, offset: float) -> list[tuple]:
        out = []
        for k in town_steps(seed, run, count, offset):
            xyz, xy = town_scan(seed, run, int(k))
            out.append((int(k), xy, pipeline.embed_bytes(_encode(xyz, "ply"), "ply")))
        return out

    db = scans(0, n_map, 0.0)
    desc = np.stack([e.descriptor for _, _, e in db])
    pos = np.array([p for _, p, _ in db])
    clouds = [e.metric_points() for _, _, e in db]
    records = []
    for k, xy, emb in scans(1, n_query, 0.37):
        res, o = answer_embedded(emb, desc, pos, clouds, params, top)
        geo = np.hypot(*(pos - xy).T)
        records.append(
            {"query": f"town{seed}-run1/{k}", "status": res["status"], "features": res["features"],
             "right": bool(geo[o[res["order"][0]]] < TRUE_M), "nearest_m": float(geo.min())}
        )  # fmt: skip
    return records


def garbage_records(pipeline, params, top: int, d: dict, seed: int = 1) -> list[dict]:
    """The generated garbage queries answered against both Oxford runs as one map (``d``:
    ``load_oxford``'s data)."""
    from model_export.hostile import corpus
    from model_export.verify_eval import answer_embedded
    from service.errors import PcanError

    out = []
    for h in corpus(seed, town=8, shapes_each=3):
        if h.category == "transformed":
            continue  # a real place, its label not certain: kept out of the fit
        try:
            emb = pipeline.embed_bytes(h.data, h.fmt, filename=None)
        except PcanError:
            continue  # answered 4xx: no confidence to fit
        res, _ = answer_embedded(emb, d["desc"], d["xy"], d["clouds"], params, top)
        out.append(
            {"query": h.name, "category": h.category, "status": res["status"],
             "features": res["features"], "right": False}
        )  # fmt: skip
    return out


def _fit_groups(rows: list[dict], y: np.ndarray) -> dict[str, Logistic]:
    """One logistic per group (``service.confidence.GROUPS``); the descriptor group on every
    row (what verify=off would answer), the others on their own rows."""
    out = {}
    for name, feats in GROUPS.items():
        pick = [
            i for i, r in enumerate(rows) if name == "descriptor" or group_of(r["status"]) == name
        ]
        if not pick:  # a group this data never produced: the overall rate
            pick = list(range(len(rows)))
        x = np.array([[rows[i]["features"][f] for f in feats] for i in pick])
        out[name] = fit_logistic(x, y[pick], feats)
    return out


def cross_validate(real: list[dict], town: list[dict], garbage: list[dict]) -> dict:
    """Leave-one-run-out held-out predictions -> the report: ``served`` (each answer by its
    group's model, as the service answers) and ``descriptor`` (every answer by the descriptor
    model, as verify=off answers). The folds are the query runs of ``real`` (Oxford) and
    ``town``; the garbage is spread over them."""
    rows = real + town + garbage
    runs = sorted({r["query"].split("/")[0] for r in real + town})
    folds = np.array(
        [runs.index(r["query"].split("/")[0]) for r in real + town]
        + [k % len(runs) for k in range(len(garbage))]
    )
    y = np.array([float(r["right"]) for r in rows])
    served = np.zeros(len(rows))
    descriptor = np.zeros(len(rows))
    for k in range(len(runs)):
        train = [rows[i] for i in np.flatnonzero(folds != k)]
        models = _fit_groups(train, y[folds != k])
        for i in np.flatnonzero(folds == k):
            served[i] = models[group_of(rows[i]["status"])].predict(rows[i]["features"])
            descriptor[i] = models["descriptor"].predict(rows[i]["features"])
    n, t = len(real), len(real) + len(town)
    out: dict = {"runs": runs, "labels": y.tolist(), "n_oxford": n, "n_town": len(town),
                 "n_garbage": len(garbage)}  # fmt: skip
    for name, p in (("served", served), ("descriptor", descriptor)):
        out[name] = {
            "held_out": p.tolist(),
            "ece_all": ece(p, y),
            "brier_all": brier(p, y),
            "ece_oxford": ece(p[:n], y[:n]),
            "brier_oxford": brier(p[:n], y[:n]),
            "ece_town": ece(p[n:t], y[n:t]) if town else None,
            "brier_town": brier(p[n:t], y[n:t]) if town else None,
            "garbage_max": float(p[t:].max()) if len(garbage) else None,
        }
    return out


def fit_all(oxford: list[dict], garbage: list[dict], meta: dict) -> ConfidenceModel:
    rows = oxford + garbage
    y = np.array([float(r["right"]) for r in rows])
    return ConfidenceModel(_fit_groups(rows, y), meta)


def plot_reliability(report: dict, path: Path) -> Path:
    """Reliability diagram of the held-out predictions (both models)."""
    from model_export.verify_eval import plot_reliability as plot

    y = np.array(report["labels"])
    n, t = report["n_oxford"], report["n_oxford"] + report["n_town"]
    v = np.array(report["served"]["held_out"])
    dsc = np.array(report["descriptor"]["held_out"])
    curves = [
        ("served, all (Oxford, town, garbage)", v, y),
        ("served, Oxford", v[:n], y[:n]),
        ("served, synthetic town (spinning)", v[n:t], y[n:t]),
        ("verify=off (descriptor model), Oxford", dsc[:n], y[:n]),
    ]
    return plot(curves, path, "confidence, leave-one-run-out held-out predictions")


def calibrate(
    model_path: Path,
    out: Path,
    *,
    top: int = 5,
    threads: int = 1,
    say=print,
) -> dict:
    """Fit and write ``out`` (confidence.json) for the model at ``model_path``; the report.
    ``say``: where the progress lines go."""
    from model_export.verify_eval import oxford
    from service.factory import get_engine, get_preprocess, get_verify
    from service.pipeline import Pipeline
    from service.settings import Settings

    settings = Settings()
    settings.model.path = model_path
    settings.model.threads = settings.verify.threads = threads
    settings.verify.confidence = None
    # fit on the reference engine's distances (ONNX Runtime fp32 on the file, what every served
    # engine is gated against at cosine >= 0.999), not on whichever engine auto keeps here
    settings.model.engine, settings.model.precision = "onnxruntime", "fp32"
    engine = get_engine(settings)
    params = get_verify(settings)  # without a calibration: the default descriptor gate
    pipeline = Pipeline(
        engine, None, get_preprocess(settings, engine.manifest), verify_params=params
    )
    say("1/4 answering the Oxford submaps, each run against the other (69 queries)")
    ox = oxford(pipeline, params, top)
    say("2/4 answering 40 synthetic-town scans against 200 of another traversal")
    town = town_records(pipeline, params, top)
    say("3/4 answering the generated garbage (hostile seed 1)")
    garbage = garbage_records(pipeline, params, top, ox["data"])
    say("4/4 fitting, leave one run out")
    report = cross_validate(ox["records"], town, garbage)
    meta = {
        "model_sha256": engine.sha,
        "fitted_on": f"{len(ox['records'])} Oxford cross-run answers (shared DH3D set, both runs "
        f"in turn the map) + {len(town)} spinning-LiDAR answers of a synthetic town (seed 11, "
        f"run 1 against run 0) + {len(garbage)} generated garbage answers (hostile seed 1)",
        "label": "first match within 25 m of the query",
        "verify_top": top,
        "max_descriptor_distance": params.max_descriptor_distance,
        "l2": L2,
        "leave_one_run_out": {
            k: {m: round(v, 4) for m, v in report[k].items() if m != "held_out" and v is not None}
            for k in ("served", "descriptor")
        },
        "command": f"pcan calibrate --model {model_path} --top {top}",
    }
    model = fit_all(ox["records"] + town, garbage, meta)
    out.write_text(json.dumps(model.as_dict(), indent=1) + "\n")
    report["confidence_sha256"] = hashlib.sha256(out.read_bytes()).hexdigest()
    report["oxford"] = ox
    report["town"] = town
    report["garbage"] = garbage
    return report


def report_lines(report: dict) -> list[str]:
    n, t = report["n_oxford"], report["n_oxford"] + report["n_town"]
    lines = [
        f"held-out (leave-one-run-out over {', '.join(report['runs'])}): {n} Oxford answers, "
        f"{report['n_town']} synthetic-town answers, {report['n_garbage']} garbage answers"
    ]
    for name in ("served", "descriptor"):
        r = report[name]
        town = "" if r["ece_town"] is None else f", town {r['ece_town']:.3f}"
        lines.append(
            f"  {name:<10} ECE {r['ece_all']:.3f} (Oxford {r['ece_oxford']:.3f}{town}), Brier "
            f"{r['brier_all']:.3f} (Oxford {r['brier_oxford']:.3f})"
        )
    held = report["served"]["held_out"][t:]
    worst: dict[str, tuple[float, str]] = {}
    for g, p in zip(report.get("garbage", []), held, strict=False):
        if p > worst.get(g["category"], (-1.0, ""))[0]:
            worst[g["category"]] = (p, g["query"])
    for cat, (p, q) in sorted(worst.items()):
        lines.append(f"  highest held-out confidence, {cat}: {p:.3f} ({q})")
    return lines
