"""Stored bytes per submap, old (float32) vs new (``service/index/catalog/clouds.py``), and what
the new format changes in the answers (issue 33 part 6):

- bytes per submap on the real Oxford submaps and the KITTI scans: prepared cloud, metric cloud,
  descriptor, their sum, and the SQLite catalog file per submap (after VACUUM) with every Oxford
  submap stored in each format;
- descriptors: the prepared clouds read back from the catalog (``clouds_for``, what ``pcan
  reindex`` and the rollout re-embed) re-embedded, against the original float32 clouds
  re-embedded by the same engine: min / median cosine, and top-1 of every Oxford query against
  the other run (both runs in turn);
- verification: every Oxford query (its own metric cloud, as an upload brings it) against its
  top 5 candidates' metric clouds, original vs read back from the catalog: differing verified
  decisions, differing answers (``decide``: status and order), the largest pose difference; and
  the KITTI pairs against ground truth.

    .venv/bin/python -m bench.storage [--json out.json]

The engine is pinned to ONNX Runtime fp32 (both sides use the same one; the comparison is of the
stored clouds, not of engines).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sqlite3
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.grouping import cpu_model

TOP = 5


def _pose_diff(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(translation difference m, rotation difference deg) of two 4x4 transforms."""
    d = np.linalg.inv(a) @ b
    cos = max(-1.0, min(1.0, (np.trace(d[:3, :3]) - 1) / 2))
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), math.degrees(math.acos(cos))


NOISE_TRIALS = 8


def _noise_flips(frame, cloud: np.ndarray, ref, params) -> int:
    """How many of NOISE_TRIALS copies of ``cloud`` with +-0.1 mm uniform noise verify
    differently from ``ref`` (how close the decision is to the verifier's own noise)."""
    from service.pointcloud.registration import PreparedCloud

    out = 0
    for seed in range(NOISE_TRIALS):
        noise = np.random.default_rng(seed).uniform(-1e-4, 1e-4, cloud.shape)
        noisy = (cloud.astype(np.float64) + noise).astype(np.float32)
        out += frame.verify(PreparedCloud(noisy, params)).verified != ref.verified
    return out


def _top1(desc: np.ndarray, runs: np.ndarray) -> np.ndarray:
    """Index of the nearest submap of the other run, for every submap."""
    out = np.empty(len(desc), np.int64)
    for r in sorted(set(runs)):
        q, m = np.flatnonzero(runs == r), np.flatnonzero(runs != r)
        dist = np.linalg.norm(desc[q][:, None] - desc[m][None], axis=2)
        out[q] = m[np.argmin(dist, axis=1)]
    return out


def _catalog(path: Path, d: dict, dim: int, legacy: bool) -> dict[str, int]:
    """Every Oxford submap stored in a SQLite catalog at ``path`` (in the format, or rewritten as
    the float32 rows of before); its int ids by file."""
    from service.index.catalog import Catalog

    ids = {}
    with Catalog(path, descriptor_dim=dim) as cat:
        for k, f in enumerate(d["files"]):
            cat.put(
                id=f"s{k:03d}", descriptor=d["desc"][k], model_sha="bench",
                cloud=d["prepared"][k].points, metric_cloud=d["clouds"][k],
            )  # fmt: skip
            ids[f] = cat.get(f"s{k:03d}").int_id
    if legacy:
        conn = sqlite3.connect(path)
        with conn:
            for k, f in enumerate(d["files"]):
                conn.execute(
                    "UPDATE clouds SET cloud = ?, metric = ? WHERE int_id = ?",
                    (d["prepared"][k].points.tobytes(), d["clouds"][k].tobytes(), ids[f]),
                )
        conn.close()
    conn = sqlite3.connect(path)
    conn.execute("VACUUM")
    conn.close()
    return ids


def _blob_sizes(path: Path) -> np.ndarray:
    conn = sqlite3.connect(path)
    rows = conn.execute(
        "SELECT length(c.cloud), length(c.metric), length(s.descriptor) FROM clouds c"
        " JOIN submaps s ON s.int_id = c.int_id ORDER BY c.int_id"
    ).fetchall()
    conn.close()
    return np.array(rows, np.int64)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", type=Path, default=None)
    p.add_argument(
        "--metric-step-mm", type=float, default=None,
        help="verify against metric clouds encoded on this grid instead of the catalog's "
        "(the format records its step; the catalog writes clouds.METRIC_STEP_M)",
    )  # fmt: skip
    args = p.parse_args(argv)
    from model_export.verify_eval import kitti_poses, load_oxford
    from service.factory import get_engine, get_preprocess, get_verify
    from service.index.catalog import Catalog
    from service.index.catalog.clouds import (
        METRIC_STEP_M,
        PREPARED_STEP,
        decode_cloud,
        decode_metric,
        encode_cloud,
        encode_metric,
    )
    from service.paths import KITTI_ODOMETRY
    from service.pipeline import Pipeline, decide
    from service.pointcloud.quality import gate, measure
    from service.pointcloud.registration import PreparedCloud, QueryFrame
    from service.settings import Settings

    settings = Settings()
    settings.model.engine = "onnxruntime"
    settings.model.precision = "fp32"
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical cores")
    print(f"format: prepared grid {PREPARED_STEP:.3g} (2^-12) normalised, metric grid "
          f"{METRIC_STEP_M * 1000:g} mm, LZMA2")  # fmt: skip
    engine = get_engine(settings)
    params = get_verify(settings)
    pipeline = Pipeline(engine, None, get_preprocess(settings, engine.manifest))
    d = load_oxford(pipeline)
    n, dim = len(d["files"]), d["desc"].shape[1]
    report: dict = {"cpu": cpu_model(), "submaps": n}

    # --- 1. bytes ----------------------------------------------------------------------------
    t_enc, t_dec = [], []
    for k in range(n):
        c, m = d["prepared"][k].points, d["clouds"][k]
        t0 = time.perf_counter()
        bc, bm = encode_cloud(c), encode_metric(m, c)
        t1 = time.perf_counter()
        decode_cloud(bc, len(c)), decode_metric(bm, len(c), bc)
        t_dec.append(time.perf_counter() - t1)
        t_enc.append(t1 - t0)
    raw, world = kitti_poses()
    kitti = {}
    base = KITTI_ODOMETRY / "sequences" / "00" / "velodyne"
    for key in sorted(raw):
        emb = pipeline.embed_bytes((base / f"{key}.bin").read_bytes(), "kitti-bin")
        kitti[key] = (emb.prepared.points, emb.metric_points())
    k_sizes = np.array([(len(encode_cloud(c)), len(encode_metric(m, c)), dim * 4)
                        for c, m in kitti.values()])  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        old_path, new_path, empty = (
            Path(tmp, "old.sqlite3"),
            Path(tmp, "new.sqlite3"),
            Path(tmp, "empty.sqlite3"),
        )
        _catalog(old_path, d, dim, legacy=True)
        ids = _catalog(new_path, d, dim, legacy=False)
        Catalog(empty, descriptor_dim=dim).close()
        conn = sqlite3.connect(empty)
        conn.execute("VACUUM")
        conn.close()
        old, new = _blob_sizes(old_path), _blob_sizes(new_path)
        base_b = empty.stat().st_size
        file_old = (old_path.stat().st_size - base_b) / n
        file_new = (new_path.stat().st_size - base_b) / n
        print(f"\nbytes per submap ({n} Oxford submaps; KITTI: {len(k_sizes)} scans)")
        print("| | prepared | metric | descriptor | total | catalog file per submap |")
        print("|---|---|---|---|---|---|")
        rows = (("float32 (before)", old, file_old), ("format v1 (mean)", new, file_new))
        for name, s, f in rows:
            print(f"| Oxford, {name} | {s[:, 0].mean():.0f} | {s[:, 1].mean():.0f} | "
                  f"{s[:, 2].mean():.0f} | {s.sum(1).mean():.0f} | {f:.0f} |")  # fmt: skip
        print(f"| Oxford, format v1 (max) | {new[:, 0].max()} | {new[:, 1].max()} | "
              f"{new[:, 2].max()} | {new.sum(1).max()} | |")  # fmt: skip
        ks = k_sizes
        print(f"| KITTI, format v1 (mean) | {ks[:, 0].mean():.0f} | "
              f"{ks[:, 1].mean():.0f} | {dim * 4} | {ks.sum(1).mean():.0f} | |")  # fmt: skip
        print(f"| KITTI, format v1 (max) | {k_sizes[:, 0].max()} | {k_sizes[:, 1].max()} | "
              f"{dim * 4} | {k_sizes.sum(1).max()} | |")  # fmt: skip
        print(f"encode {np.median(t_enc) * 1e3:.1f} ms, decode {np.median(t_dec) * 1e3:.1f} ms "
              "per submap (both clouds, median)")  # fmt: skip
        report["bytes"] = {
            "old_mean": old.sum(1).mean(), "new_mean": new.sum(1).mean(),
            "new_max": int(new.sum(1).max()), "file_old": file_old, "file_new": file_new,
            "kitti_max": int(k_sizes.sum(1).max()),
        }  # fmt: skip
        with Catalog(new_path, descriptor_dim=dim) as cat:
            order = [ids[f] for f in d["files"]]
            stored = cat.clouds_for(order)
            stored_metric = cat.metric_clouds_for(order)
    dec_clouds = [stored[i] for i in order]
    prep_pts0 = [x.points for x in d["prepared"]]
    dec_metric = [stored_metric[i] for i in order]
    if args.metric_step_mm is not None:
        step = args.metric_step_mm / 1000
        pairs_mc = list(zip(d["clouds"], prep_pts0, strict=True))
        blobs = [encode_metric(m, c, step=step) for m, c in pairs_mc]
        dec_metric = [
            decode_metric(b, len(m), encode_cloud(c))
            for b, (m, c) in zip(blobs, pairs_mc, strict=True)
        ]
        sizes = np.array([len(b) for b in blobs])
        tot = new[:, 0] + sizes + dim * 4
        print(f"metric clouds on a {args.metric_step_mm:g} mm grid instead: {sizes.mean():.0f} "
              f"bytes mean, {sizes.max()} max (total per submap {tot.mean():.0f} mean, "
              f"{tot.max()} max)")  # fmt: skip
    prep_pts = [x.points for x in d["prepared"]]
    err_c = max(float(np.abs(a - b).max()) for a, b in zip(dec_clouds, prep_pts, strict=True))
    err_m = max(float(np.abs(a - b).max()) for a, b in zip(dec_metric, d["clouds"], strict=True))
    print(f"largest coordinate error read back: prepared {err_c:.3g} (grid/2 "
          f"{PREPARED_STEP / 2:.3g}), metric {err_m * 1000:.3f} mm")  # fmt: skip

    # --- 2. descriptors after a reindex --------------------------------------------------------
    ref = engine.embed(np.stack([p.points for p in d["prepared"]])).descriptors
    got = engine.embed(np.stack(dec_clouds)).descriptors
    cos = np.sum(ref * got, 1) / np.linalg.norm(ref, axis=1) / np.linalg.norm(got, axis=1)
    t_ref, t_got = _top1(ref, d["runs"]), _top1(got, d["runs"])
    xy = d["xy"]
    right = lambda t: int(sum(np.hypot(*(xy[t[i]] - xy[i])) < 25 for i in range(n)))  # noqa: E731
    print(f"\nreindex: descriptors of the read-back clouds vs the originals' (same engine): "
          f"cosine min {cos.min():.6f}, median {np.median(cos):.7f}; top-1 differs for "
          f"{int((t_ref != t_got).sum())} of {n} queries; top-1 within 25 m: "
          f"{right(t_ref)} original, {right(t_got)} read back")  # fmt: skip
    report["reindex"] = {"cos_min": float(cos.min()), "top1_diff": int((t_ref != t_got).sum())}

    # --- 3. verification ---------------------------------------------------------------------
    pairs = diff_verified = diff_answer = 0
    flips: list = []
    poses: list[tuple[float, float]] = []
    worst = None
    max_t = max_r = 0.0
    for i in range(n):
        m_idx = np.flatnonzero(d["runs"] != d["runs"][i])
        dist = np.linalg.norm(d["desc"][m_idx] - d["desc"][i], axis=1)
        order_k = np.argsort(dist, kind="stable")
        cands = m_idx[order_k][:TOP]
        quality = measure(d["prepared"][i], d["clouds"][i], params.min_axis_m)
        if gate(quality, float(dist[order_k[0]]), params) is not None:
            continue  # refused before any alignment, whatever is stored
        frame = QueryFrame(d["clouds"][i], params)
        res_o = [frame.verify(PreparedCloud(d["clouds"][k], params)) for k in cands]
        res_n = [frame.verify(PreparedCloud(dec_metric[k], params)) for k in cands]
        pos = [tuple(xy[k]) for k in cands]
        extent = quality.extent_m[0] if quality.extent_m else 0.0
        ans_o, ans_n = decide(res_o, pos, extent), decide(res_n, pos, extent)
        diff_answer += (ans_o[0], ans_o[1]) != (ans_n[0], ans_n[1])
        for k, a, b in zip(cands, res_o, res_n, strict=True):
            pairs += 1
            if a.verified != b.verified:
                diff_verified += 1
                flips.append((i, int(k), a, b, _noise_flips(frame, d["clouds"][k], a, params)))
            elif a.verified:
                dt, dr = _pose_diff(a.transform, b.transform)
                poses.append((dt, dr))
                if dt > max_t:
                    worst = (i, int(k), a)
                max_t, max_r = max(max_t, dt), max(max_r, dr)
    print(f"\nverification, Oxford (each query against its top {TOP}, candidates' metric clouds "
          f"original vs read back): {pairs} pairs, {diff_verified} differing verified "
          f"decisions, {diff_answer} differing answers (status, order); largest pose difference "
          f"of a pair verified both ways {max_t * 1000:.1f} mm, {max_r:.3f} deg")  # fmt: skip
    if poses:
        pa = np.array(poses)
        print(f"  pose difference over the {len(pa)} pairs verified both ways: median "
              f"{np.median(pa[:, 0]) * 1000:.2f} mm / {np.median(pa[:, 1]):.4f} deg, p95 "
              f"{np.percentile(pa[:, 0], 95) * 1000:.1f} mm / {np.percentile(pa[:, 1], 95):.3f} "
              f"deg; pairs over 10 mm: {int((pa[:, 0] > 0.01).sum())}")  # fmt: skip
    if worst is not None:
        i, k, a = worst
        frame = QueryFrame(d["clouds"][i], params)
        spread = 0.0
        for seed in range(NOISE_TRIALS):
            noise = np.random.default_rng(seed).uniform(-1e-4, 1e-4, d["clouds"][k].shape)
            noisy = (d["clouds"][k].astype(np.float64) + noise).astype(np.float32)
            r = frame.verify(PreparedCloud(noisy, params))
            spread = max(spread, _pose_diff(a.transform, r.transform)[0])
        print(f"  the largest ({d['files'][i]} -> {d['files'][k]}): the original cloud with "
              f"+-0.1 mm noise moves that pose by up to {spread * 1000:.1f} mm in "
              f"{NOISE_TRIALS} trials")  # fmt: skip
    for i, k, a, b, noisy in flips:
        print(f"  differs: {d['files'][i]} -> {d['files'][k]} "
              f"({np.hypot(*(xy[i] - xy[k])):.1f} m apart): score {a.score:.3f} tight "
              f"{a.tight_score:.3f} verified {a.verified}; read back {b.score:.3f} / "
              f"{b.tight_score:.3f} {b.verified} (min_score {params.min_score}); the original "
              f"cloud with +-0.1 mm uniform noise changes the decision in {noisy} of "
              f"{NOISE_TRIALS} trials")  # fmt: skip
    report["verify"] = {
        "pairs": pairs, "diff_verified": diff_verified, "diff_answer": diff_answer,
        "max_t_m": max_t, "max_r_deg": max_r,
    }  # fmt: skip
    keys = sorted(kitti)
    k_diff, k_err = 0, []
    for a in keys:
        for b in keys:
            if a <= b:
                continue
            gt = np.linalg.inv(world[b]) @ world[a]
            m_b = kitti[b][1]
            m_dec = decode_metric(encode_metric(m_b, kitti[b][0]), len(m_b),
                                  encode_cloud(kitti[b][0]))  # fmt: skip
            r_o = QueryFrame(kitti[a][1], params).verify(m_b)
            r_n = QueryFrame(kitti[a][1], params).verify(m_dec)
            k_diff += r_o.verified != r_n.verified
            e_o = np.linalg.inv(gt) @ r_o.transform
            e_n = np.linalg.inv(gt) @ r_n.transform
            k_err.append((float(np.linalg.norm(e_o[:3, 3])), float(np.linalg.norm(e_n[:3, 3]))))
    k_err_a = np.array(k_err)
    print(f"verification, KITTI 00 ({len(k_err)} pairs against ground truth): {k_diff} differing "
          f"verified decisions; translation error median {np.median(k_err_a[:, 0]) * 1000:.1f} "
          f"mm original, {np.median(k_err_a[:, 1]) * 1000:.1f} mm read back; largest change "
          f"{np.abs(k_err_a[:, 0] - k_err_a[:, 1]).max() * 1000:.1f} mm")  # fmt: skip
    report["kitti"] = {"diff_verified": k_diff, "t_err": k_err}
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()
