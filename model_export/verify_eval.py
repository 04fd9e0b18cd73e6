"""Real-data evaluation of geometric verification, shared by ``pcan evaluate --verify``
and ``bench/verify.py``.

Oxford RobotCar (DH3D, CC BY-NC-SA 4.0): each run in turn is the map and the other the queries; a
query counts when the map holds a submap within 25 m; descriptors through the serving engine and
the service's preprocessing, the top ``top`` re-ranked by ``service.pointcloud.registration``.
KITTI odometry 00 (CC BY-NC-SA 3.0): pairs of the shared frames against ground-truth poses.
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import numpy as np

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D

TRUE_M = 25.0


BANDS = ((0.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 25.0))


def band_of(metres: float) -> str:
    """The offset band (of the nearest true submap) a query falls in; '>25' beyond."""
    for lo, hi in BANDS:
        if metres < hi:
            return f"{lo:g}-{hi:g}"
    return f">{TRUE_M:g}"


def load_oxford(pipeline, root: Path = OXFORD_DH3D) -> dict:
    """Every Oxford submap under root: descriptor, metric cloud (kept points), the preparation
    (what the query quality is measured on), run, position."""
    with open(root / "locations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    descs, clouds, prepared, t_model = [], [], [], []
    for r in rows:
        data = (root / r["file"]).read_bytes()
        emb = pipeline.embed_bytes(data, "xyz32-bin", filename=r["file"])
        descs.append(emb.descriptor)
        clouds.append(emb.metric_points())
        prepared.append(emb.prepared)
        t_model.append(emb.timings_ms["model"])
    return {
        "desc": np.stack(descs),
        "clouds": clouds,
        "prepared": prepared,
        "runs": np.array([r["run"] for r in rows]),
        "files": [r["file"] for r in rows],
        "xy": np.array([(float(r["northing"]), float(r["easting"])) for r in rows]),
        "t_model_ms": np.array(t_model),
    }


def answer(
    query_metric,
    quality,
    distances: np.ndarray,
    positions: list,
    candidate,
    params,
    top: int,
    consistency: bool = True,
) -> dict:
    """One query answered as ``Pipeline.query`` answers it (the same gate, alignment, decision
    and confidence features), from its candidates in descriptor order. ``consistency=False``
    leaves out the check between verified candidates (the verifier before the trust gates)."""
    from service.confidence import feature_row
    from service.pipeline import decide
    from service.pointcloud.quality import gate
    from service.pointcloud.registration import QueryFrame

    n = min(top, len(distances))
    reason = gate(
        quality,
        float(distances[0]) if len(distances) else None,
        params,
    )
    if query_metric is None:
        status, order, answered, results = "unavailable", list(range(n)), [None] * n, [None] * n
    elif reason is not None:
        status, order, answered, results = "unverifiable", list(range(n)), [None] * n, [None] * n
    else:
        frame = QueryFrame(query_metric, params)
        results = [frame.verify(candidate(k)) for k in range(n)]
        extent = quality.extent_m[0] if quality.extent_m else 0.0
        extent = extent if consistency else math.inf  # False: no ambiguous status (as before)
        order, status, answered, _ = decide(results, positions[:n], extent)
    first = answered[0] if answered else None
    return {
        "status": status,
        "order": order,
        "results": results,
        "answered": answered,
        "features": feature_row(list(map(float, distances)), status, first, params.inlier_m),
    }


def answer_embedded(
    emb,
    desc: np.ndarray,
    xy: np.ndarray,
    clouds: list,
    params,
    top: int,
    consistency: bool = True,
) -> tuple[dict, np.ndarray]:
    """An embedded query answered against a map of descriptors ``desc`` (n, D), positions ``xy``
    (n, 2) and metric ``clouds`` -> (``answer``'s dict, the map's indices in descriptor order)."""
    from service.pointcloud.quality import measure

    metric = emb.metric_points()
    dist = np.linalg.norm(desc - emb.descriptor, axis=1)
    order = np.argsort(dist, kind="stable")
    res = answer(
        metric, measure(emb.prepared, metric, params.min_axis_m), dist[order],
        [tuple(xy[k]) for k in order], lambda k: clouds[order[k]], params, top, consistency,
    )  # fmt: skip
    return res, order


def oxford(
    pipeline, params, top: int, root: Path = OXFORD_DH3D, consistency: bool = True,
    data: dict | None = None,
) -> dict:  # fmt: skip
    """Cross-run answers of every Oxford submap against the other run's map (each run in turn),
    with and without verification of the top ``top``: one record per query. ``data``: what
    ``load_oxford`` gave, when the caller has it; it comes back as ``data``."""
    from service.pointcloud.quality import measure
    from service.pointcloud.registration import PreparedCloud

    d = data if data is not None else load_oxford(pipeline, root)
    names = sorted(set(d["runs"]))
    records = []
    t_verify, t_warm = [], []
    prepared: dict[int, PreparedCloud] = {}

    def prepared_of(k: int) -> PreparedCloud:
        if k not in prepared:
            prepared[k] = PreparedCloud(d["clouds"][k], params)
        return prepared[k]

    for db in names:
        d_idx = np.flatnonzero(d["runs"] == db)
        for qr in names:
            if db == qr:
                continue
            for i in np.flatnonzero(d["runs"] == qr):
                geo = np.hypot(*(d["xy"][d_idx] - d["xy"][i]).T)
                dist = np.linalg.norm(d["desc"][d_idx] - d["desc"][i], axis=1)
                order = np.argsort(dist, kind="stable")
                cands = d_idx[order]
                pos = [tuple(d["xy"][k]) for k in cands]
                t0 = time.perf_counter()  # the query's quality is verification time too
                quality = measure(d["prepared"][i], d["clouds"][i], params.min_axis_m)
                res = answer(
                    d["clouds"][i], quality, dist[order], pos,
                    lambda k, c=cands: d["clouds"][c[k]], params, top, consistency,
                )  # fmt: skip
                t_verify.append((time.perf_counter() - t0) * 1000)
                t0 = time.perf_counter()  # warm: candidates prepared, as the service caches them
                quality = measure(d["prepared"][i], d["clouds"][i], params.min_axis_m)
                warm = answer(
                    d["clouds"][i], quality, dist[order], pos,
                    lambda k, c=cands: prepared_of(int(c[k])), params, top, consistency,
                )  # fmt: skip
                t_warm.append((time.perf_counter() - t0) * 1000)
                assert warm["status"] == res["status"] and warm["order"] == res["order"]
                true = geo[order] < TRUE_M
                first = res["order"][0]
                records.append(
                    {
                        "query": d["files"][i],
                        "map_run": db,
                        "nearest_m": float(geo.min()),
                        "band": band_of(float(geo.min())),
                        "descriptor_right": bool(true[0]),
                        "right": bool(true[first]),
                        f"bound@{top}": bool(true[:top].any()),
                        "status": res["status"],
                        "true_candidates": int(true[:top].sum()),
                        "true_verified": int(
                            sum(
                                bool(a is not None and a.verified and true[k])
                                for k, a in enumerate(res["results"])
                            )
                        ),
                        "features": res["features"],
                    }
                )
    return {
        "records": records,
        "data": d,
        "t_verify_ms_p50": float(np.median(t_verify)),
        "t_verify_warm_ms_p50": float(np.median(t_warm)),
        "t_model_ms_p50": float(np.median(d["t_model_ms"])),
    }


def band_table(records: list[dict], top: int) -> list[dict]:
    """Per offset band (and all queries with a true submap within 25 m): descriptor and
    verified recall@1, verified precision, true candidates accepted."""
    out = []
    for name in [band_of(lo) for lo, _ in BANDS] + ["all"]:
        sel = [r for r in records if r["nearest_m"] < TRUE_M and (name in ("all", r["band"]))]
        if not sel:
            continue
        ver = [r for r in sel if r["status"] == "verified"]
        out.append(
            {
                "band": name,
                "queries": len(sel),
                "descriptor_recall@1": sum(r["descriptor_right"] for r in sel) / len(sel),
                "recall@1": sum(r["right"] for r in sel) / len(sel),
                "verified_and_right": sum(r["right"] for r in ver) / len(sel),
                "verified_precision": (sum(r["right"] for r in ver) / len(ver)) if ver else None,
                f"bound@{top}": sum(r[f"bound@{top}"] for r in sel) / len(sel),
                "true_candidates": sum(r["true_candidates"] for r in sel),
                "true_accepted": sum(r["true_verified"] for r in sel),
            }
        )
    return out


def kitti_poses() -> tuple[dict, dict]:
    """Velodyne frames of KITTI 00 (raw xyz) and their poses in the frame-0 camera frame."""
    base = KITTI_ODOMETRY / "sequences" / "00"
    poses = {}
    for line in (base / "poses_subset.txt").read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        v = line.split()
        P = np.eye(4)
        P[:3, :] = np.array(v[2:], float).reshape(3, 4)
        poses[v[0]] = P
    tr = np.eye(4)
    tr[:3, :] = np.array((base / "calib_Tr.txt").read_text().split()[1:], float).reshape(3, 4)
    world = {k: P @ tr for k, P in poses.items()}
    raw = {
        k: np.fromfile(base / "velodyne" / f"{k}.bin", np.float32).reshape(-1, 4)[:, :3]
        for k in poses
    }
    return raw, world


def kitti(pipeline, params) -> list[dict]:
    from service.pointcloud.registration import QueryFrame

    raw, world = kitti_poses()
    metric = {}
    base = KITTI_ODOMETRY / "sequences" / "00" / "velodyne"
    for k in raw:
        emb = pipeline.embed_bytes((base / f"{k}.bin").read_bytes(), "kitti-bin")
        metric[k] = emb.metric_points()
    out = []
    keys = sorted(raw)
    for a in keys:
        for b in keys:
            if a <= b:
                continue
            gt = np.linalg.inv(world[b]) @ world[a]  # query a in the frame of map submap b
            dist = float(np.linalg.norm(gt[:3, 3]))
            res = QueryFrame(metric[a], params).verify(metric[b])
            err = np.linalg.inv(gt) @ res.transform
            out.append(
                {
                    "query": a,
                    "map": b,
                    "distance_m": round(dist, 2),
                    "t_err_m": round(float(np.linalg.norm(err[:3, 3])), 3),
                    "yaw_err_deg": round(abs(math.degrees(math.atan2(err[1, 0], err[0, 0]))), 3),
                    "score": round(res.score, 3),
                    "verified": res.verified,
                }
            )
    return out


def summary(ox: dict, top: int) -> list[str]:
    """The printed report of ``oxford``: the offset-band table and the far-away queries."""
    rec = ox["records"]
    lines = [
        f"Oxford cross-run ({len(rec)} queries, each run in turn the map), top {top} verified.",
        "By the offset of the nearest true submap (queries with one within 25 m):",
        f"  {'band':<7} {'queries':>7} {'descr r@1':>9} {'r@1':>6} {'verified+right':>14} "
        f"{'precision':>9} {'true accepted':>13}",
    ]
    for b in band_table(rec, top):
        prec = "-" if b["verified_precision"] is None else f"{100 * b['verified_precision']:.1f}"
        lines.append(
            f"  {b['band']:<7} {b['queries']:>7} {100 * b['descriptor_recall@1']:>8.1f}% "
            f"{100 * b['recall@1']:>5.1f}% {100 * b['verified_and_right']:>13.1f}% "
            f"{prec:>8}% {b['true_accepted']:>6} of {b['true_candidates']:<5}"
        )
    far = [r for r in rec if r["nearest_m"] >= TRUE_M]
    if far:
        wrong = sum(r["status"] == "verified" for r in far)
        lines.append(
            f"  no true submap within 25 m: {len(far)} queries, {wrong} came back verified"
        )
    verified = [r for r in rec if r["status"] == "verified"]
    if verified:
        right = sum(r["right"] for r in verified)
        lines.append(
            f"  verified answers: {len(verified)}, right {right} "
            f"({100 * right / len(verified):.1f} % precision)"
        )
    statuses = {}
    for r in rec:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    lines.append("  statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))
    lines.append(
        f"  time p50: model {ox['t_model_ms_p50']:.1f} ms, verify top {top} "
        f"{ox['t_verify_ms_p50']:.1f} ms ({ox['t_verify_ms_p50'] / ox['t_model_ms_p50']:.2f}x); "
        f"candidates already prepared (the service's cache) {ox['t_verify_warm_ms_p50']:.1f} ms "
        f"({ox['t_verify_warm_ms_p50'] / ox['t_model_ms_p50']:.2f}x)"
    )
    return lines


def _bin_of(p: np.ndarray, bins: int) -> np.ndarray:
    """(n,) probabilities -> (n,) index of their equal-width bin in [0, 1]."""
    return np.clip(np.digitize(p, np.linspace(0, 1, bins + 1)[1:-1]), 0, bins - 1)


def ece(p: np.ndarray, y: np.ndarray, bins: int = 10) -> float:
    """Expected calibration error over equal-width bins of the predicted probability."""
    p, y = np.asarray(p, float), np.asarray(y, float)
    idx = _bin_of(p, bins)
    return float(sum(abs(p[idx == b].mean() - y[idx == b].mean()) * np.mean(idx == b)
                     for b in range(bins) if (idx == b).any()))  # fmt: skip


def brier(p: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean((np.asarray(p, float) - np.asarray(y, float)) ** 2))


def served_confidence(records: list[dict], model) -> np.ndarray:
    """The confidence the service answers for each record (a ConfidenceModel)."""
    return np.array([model.probability(r["features"], r["status"]) for r in records])


def plot_reliability(curves: list[tuple[str, np.ndarray, np.ndarray]], path: Path, title: str,
                     bins: int = 10) -> Path:  # fmt: skip
    """Reliability diagram: per equal-width bin of predicted probability, the fraction right,
    for each (label, predictions, 0/1 outcomes); below, how many answers fall in each bin (of
    the first curve)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(5.5, 6.5), gridspec_kw={"height_ratios": [3, 1]}, sharex=True
    )
    ax.plot([0, 1], [0, 1], ":", color="grey", label="perfect calibration")
    edges = np.linspace(0, 1, bins + 1)
    for k, (label, p, y) in enumerate(curves):
        p, y = np.asarray(p, float), np.asarray(y, float)
        idx = _bin_of(p, bins)
        xs = [p[idx == b].mean() for b in range(bins) if (idx == b).any()]
        ys = [y[idx == b].mean() for b in range(bins) if (idx == b).any()]
        ax.plot(xs, ys, ["o-", "s--", "d:", "^-."][k % 4], label=f"{label} (ECE {ece(p, y):.3f})")
        if k == 0:
            ax2.bar((edges[:-1] + edges[1:]) / 2, np.bincount(idx, minlength=bins), width=0.09)
    ax.set_ylabel("fraction right (first match within 25 m)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax2.set_xlabel("predicted confidence")
    ax2.set_ylabel("answers")
    ax2.set_yscale("symlog")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def verify_report(settings, top: int, root: Path = OXFORD_DH3D, png: Path | None = None):
    """``oxford`` with the service's settings, model and calibration -> (JSON-able report,
    printed lines); ``png``: where the reliability diagram of the served confidence goes."""
    from service.factory import get_confidence, get_engine, get_preprocess, get_verify
    from service.pipeline import Pipeline

    engine = get_engine(settings)
    confidence = get_confidence(settings, engine.model_path)
    params = get_verify(settings, confidence)
    pipeline = Pipeline(
        engine, None, get_preprocess(settings, engine.manifest), verify_params=params,
        confidence=confidence,
    )  # fmt: skip
    ox = oxford(pipeline, params, top, root)
    lines = summary(ox, top)
    report = {
        "bands": band_table(ox["records"], top),
        "records": ox["records"],
        **{k: v for k, v in ox.items() if k.startswith("t_")},
    }
    if confidence is None:
        lines.append("  confidence: the model has no confidence.json (pcan calibrate)")
        return report, lines
    p = served_confidence(ox["records"], confidence)
    y = np.array([r["right"] for r in ox["records"]], float)
    report["confidence"] = {"ece": ece(p, y), "brier": brier(p, y), "values": p.tolist()}
    lines.append(
        f"  confidence on these answers: ECE {ece(p, y):.3f}, Brier {brier(p, y):.3f} "
        "(in-sample when the calibration was fitted on this set: pcan calibrate prints the "
        "leave-one-run-out figures)"
    )
    if png is not None:
        plot_reliability([("served confidence, Oxford", p, y)], png, "confidence on Oxford")
        lines.append(f"  reliability diagram: {png}")
    return report, lines
