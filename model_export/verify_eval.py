"""Real-data evaluation of geometric verification (issue 14), shared by ``pcan evaluate --verify``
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


def load_oxford(pipeline, root: Path = OXFORD_DH3D) -> dict:  # noqa: ANN001 - a Pipeline
    """Every Oxford submap under root: descriptor, metric cloud (kept points), run, position."""
    with open(root / "locations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    descs, clouds, t_model = [], [], []
    for r in rows:
        data = (root / r["file"]).read_bytes()
        emb = pipeline.embed_bytes(data, "xyz32-bin", filename=r["file"])
        descs.append(emb.descriptor)
        clouds.append(emb.metric_points())
        t_model.append(emb.timings_ms["model"])
    return {
        "desc": np.stack(descs),
        "clouds": clouds,
        "runs": np.array([r["run"] for r in rows]),
        "xy": np.array([(float(r["northing"]), float(r["easting"])) for r in rows]),
        "t_model_ms": np.array(t_model),
    }


def oxford(pipeline, params, top: int, root: Path = OXFORD_DH3D) -> dict:  # noqa: ANN001
    """Cross-run recall@1 with and without verification of the top ``top``, every decision."""
    from service.pointcloud.registration import PreparedCloud, QueryFrame

    d = load_oxford(pipeline, root)
    names = sorted(set(d["runs"]))
    base_hits = ver_hits = bound = n = 0
    decisions = []  # (score, is_true) of every verified candidate
    first = []  # (top score, first is true) per query after re-ranking
    t_verify, t_warm = [], []
    prepared: dict[int, PreparedCloud] = {}

    def prepared_of(k: int) -> PreparedCloud:
        if k not in prepared:
            prepared[k] = PreparedCloud(d["clouds"][k], params)
        return prepared[k]

    for db in names:
        for qr in names:
            if db == qr:
                continue
            d_idx = np.flatnonzero(d["runs"] == db)
            for i in np.flatnonzero(d["runs"] == qr):
                true = np.hypot(*(d["xy"][d_idx] - d["xy"][i]).T) < TRUE_M
                if not true.any():
                    continue
                n += 1
                dist = np.linalg.norm(d["desc"][d_idx] - d["desc"][i], axis=1)
                order = np.argsort(dist, kind="stable")[:top]
                base_hits += bool(true[order[0]])
                bound += bool(true[order].any())
                t0 = time.perf_counter()
                qf = QueryFrame(d["clouds"][i], params)
                res = [qf.verify(d["clouds"][d_idx[j]]) for j in order]
                t_verify.append((time.perf_counter() - t0) * 1000)
                # warm: the candidates already prepared, as the service's cache keeps them
                cands = [prepared_of(int(d_idx[j])) for j in order]
                t0 = time.perf_counter()
                qf = QueryFrame(d["clouds"][i], params)
                warm = [qf.verify(c) for c in cands]
                t_warm.append((time.perf_counter() - t0) * 1000)
                assert [a.score for a in warm] == [a.score for a in res]
                for j, a in zip(order, res, strict=True):
                    decisions.append((a.score, bool(true[j])))
                best = max(range(len(order)), key=lambda k: res[k].score)
                ver_hits += bool(true[order[best]])
                first.append((res[best].score, bool(true[order[best]])))
    return {
        "queries": n,
        "recall@1": base_hits / n,
        f"recall@{top}": bound / n,
        "recall@1_verified": ver_hits / n,
        "decisions": decisions,
        "first": first,
        "t_verify_ms_p50": float(np.median(t_verify)),
        "t_verify_warm_ms_p50": float(np.median(t_warm)),
        "t_model_ms_p50": float(np.median(d["t_model_ms"])),
    }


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


def kitti(pipeline, params) -> list[dict]:  # noqa: ANN001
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


def pr_curve(decisions: list[tuple[float, bool]]) -> list[tuple[float, float, float]]:
    """(threshold, precision, recall of true candidates) for every distinct score."""
    s = np.array([x[0] for x in decisions])
    t = np.array([x[1] for x in decisions])
    out = []
    for th in np.unique(s):
        acc = s >= th
        out.append((float(th), float(t[acc].mean()), float(t[acc].sum() / max(t.sum(), 1))))
    return out


def plot_pr(decisions: list[tuple[float, bool]], path: Path, top: int, min_score: float) -> Path:
    """The precision / recall curve of the verified decision over the score threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = pr_curve(decisions)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot([c[2] for c in curve], [c[1] for c in curve], "-", label="score threshold sweep")
    at = [c for c in curve if c[0] >= min_score]
    if at:
        ax.plot([at[0][2]], [at[0][1]], "o", label=f"default min_score {min_score}")
    ax.set_xlabel("recall of true candidates")
    ax.set_ylabel("precision of verified")
    ax.set_title(f"verified decision, Oxford cross-run top {top}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summary(ox: dict, top: int, min_score: float) -> list[str]:
    """The printed report of ``oxford``."""
    acc = [t for s, t in ox["decisions"] if s >= min_score]
    first_acc = [t for s, t in ox["first"] if s >= min_score]
    n_true = sum(t for _, t in ox["decisions"])
    lines = [
        f"Oxford cross-run, {ox['queries']} queries, top {top} verified:",
        f"  recall@1 descriptor only   {100 * ox['recall@1']:.1f} %",
        f"  recall@1 with verification {100 * ox['recall@1_verified']:.1f} %",
        f"  recall@{top} (the bound)        {100 * ox[f'recall@{top}']:.1f} %",
    ]
    if acc:
        lines.append(
            f"  verified (score >= {min_score}): {len(acc)} candidates, precision "
            f"{100 * sum(acc) / len(acc):.1f} %, {sum(acc)} of {n_true} true candidates accepted"
        )
    if first_acc:
        lines.append(
            f"  first match verified: {len(first_acc)} of {ox['queries']} queries, right "
            f"{100 * sum(first_acc) / len(first_acc):.1f} %"
        )
    lines.append(
        f"  time p50: model {ox['t_model_ms_p50']:.1f} ms, verify top {top} "
        f"{ox['t_verify_ms_p50']:.1f} ms ({ox['t_verify_ms_p50'] / ox['t_model_ms_p50']:.2f}x); "
        f"candidates already prepared (the service's cache) {ox['t_verify_warm_ms_p50']:.1f} ms "
        f"({ox['t_verify_warm_ms_p50'] / ox['t_model_ms_p50']:.2f}x)"
    )
    return lines
