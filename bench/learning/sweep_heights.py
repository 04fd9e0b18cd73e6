"""Where the kept points of a single spinning sweep go after preparation.

Single sweeps of run 0 of a seed-23 town (``--every`` scans apart), in the town generator's
frame (the vehicle's ground point as origin), prepared as a ``--single-scan`` town prepares them
(``model_export.synth.generate._prepare``: 0.1 m thinning, 25 m crop circle, RANSAC ground,
voxel leaf search, 4,096 points). For each stage (raw within the crop, after ground removal,
the 4,096 kept points) the height above ground (metres), the range from the sensor, the share
near the ground, and the prepared cloud's spread in normalised units.

    python -m bench.learning.sweep_heights --sensor spinning64 --sweeps 40
    python -m bench.learning.sweep_heights --sensor spinning --sweeps 40
    python -m bench.learning.sweep_heights --sensor spinning64 --sweeps 40 --crop-radius 12.5
    python -m bench.learning.sweep_heights --sensor spinning64 --sweeps 40 --height-std-min 0.06
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _summary(z: np.ndarray, r: np.ndarray) -> dict[str, float]:
    """Heights (m above the ground point) and xy ranges (m) of one stage's points."""
    q = np.percentile
    return {
        "n": len(z),
        "z_p05": float(q(z, 5)),
        "z_p50": float(q(z, 50)),
        "z_p95": float(q(z, 95)),
        "share_z_below_1m": float((z < 1.0).mean()),
        "share_z_above_3m": float((z > 3.0).mean()),
        "r_p50": float(q(r, 50)),
        "share_r_below_10m": float((r < 10.0).mean()),
    }


def measure(
    sensor_name: str, count: int, every: int, seed: int, size: str, crop_m: float = 25.0, **opts
) -> dict:
    """Median over ``count`` sweeps of each stage's summary, and the prepared cloud's spread."""
    from bench.learning.preprocess_gap import sweeps
    from model_export.synth.generate import _thin
    from service.errors import TooFewPoints
    from service.pointcloud.preprocess import PreprocessParams, crop, preprocess

    params = PreprocessParams(crop_radius_m=crop_m, min_points=1024, ransac_iterations=150, **opts)
    rows: dict[str, list[dict]] = {"raw_in_crop": [], "after_ground": [], "kept_4096": []}
    spread: list[dict[str, float]] = []
    rejected = 0
    for i, (_, local) in enumerate(sweeps(seed, size, sensor_name, count, every)):
        p = local[_thin(local, 0.1)].astype(np.float64)
        c = p[crop(p, params.crop_radius_m, params.crop_box_m)]
        try:
            prep = preprocess(p, params, seed=i, prepared=False)
        except TooFewPoints:  # as a town drops it
            rejected += 1
            continue
        # non-ground: points farther than the threshold from the fitted plane
        a, b, cc, d = (prep.stats.get(f"ground_plane_{k}", np.nan) for k in "abcd")
        off = np.abs(c @ np.array([a, b, cc]) + d)
        ng = c[off > params.ground_threshold_m] if np.isfinite(a) else c
        kept = p[prep.kept_index]
        for name, s in (("raw_in_crop", c), ("after_ground", ng), ("kept_4096", kept)):
            rows[name].append(_summary(s[:, 2], np.linalg.norm(s[:, :2], axis=1)))
        pts = prep.points.astype(np.float64)
        spread.append({
            "x_span_p1_p99": float(np.ptp(np.percentile(pts[:, 0], [1, 99]))),
            "y_span_p1_p99": float(np.ptp(np.percentile(pts[:, 1], [1, 99]))),
            "z_span_p1_p99": float(np.ptp(np.percentile(pts[:, 2], [1, 99]))),
            "z_std": float(pts[:, 2].std()),
            "scale_m": float(prep.stats["scale"]),
            "leaf_m": float(prep.stats["leaf_size_m"]),
            "n_voxels": int(prep.stats["n_voxels"]),
            "ground_fraction": float(prep.stats["ground_fraction"]),
            "z_gain": float(prep.z_gain),
        })  # fmt: skip
    med = {k: {f: float(np.median([r[f] for r in v])) for f in v[0]} for k, v in rows.items()}
    med["prepared"] = {f: float(np.median([s[f] for s in spread])) for f in spread[0]}
    med["prepared"]["rejected_sweeps"] = rejected
    return med


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sensor", default="spinning64")
    ap.add_argument("--sweeps", type=int, default=40)
    ap.add_argument("--every", type=int, default=7)
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--size", default="compact")
    ap.add_argument("--crop-radius", type=float, default=25.0, help="the towns' crop circle (m)")
    ap.add_argument("--height-std-min", type=float, default=None, help="PreprocessParams option")
    args = ap.parse_args(argv)
    opts = {} if args.height_std_min is None else {"height_std_min": args.height_std_min}
    res = measure(
        args.sensor, args.sweeps, args.every, args.seed, args.size, args.crop_radius, **opts
    )
    res["command"] = "python -m bench.learning.sweep_heights " + " ".join(sys.argv[1:])
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
