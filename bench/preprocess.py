"""Preprocessing of a raw scan, step by step, compiled vs NumPy (`python -m bench.preprocess`).

Times ``preprocess`` on the shared KITTI scan (125k points) and each of its steps, for the
service's compiled steps and for the NumPy code they replaced (``tests/pointcloud/
legacy_preprocess.py``), in one process, and checks that both give the same bytes. Medians of
``--repeats`` runs, wall and process CPU time (the steadier figure on a shared machine). The
compiled path computes ``input_to_kept`` (every input point's nearest kept point) only when it is
asked for; the NumPy path always did.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np

from bench.grouping import cpu_model, median_ms
from service.paths import KITTI_ODOMETRY
from service.pointcloud import preprocess as compiled

KITTI = KITTI_ODOMETRY / "sequences/00/velodyne/000000.bin"


def _legacy():
    """The NumPy preprocessing from the test tree (None when absent)."""
    path = Path(__file__).resolve().parents[1] / "tests" / "pointcloud" / "legacy_preprocess.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("legacy_preprocess", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def steps(m, raw: np.ndarray, repeats: int) -> dict[str, tuple[float, float]]:
    """(wall, cpu) ms of each step of module m's preprocess on raw (M, 3)."""
    params = m.PreprocessParams()
    p = m._as_xyz(raw)
    q0 = p[np.flatnonzero(m.crop(p, params.crop_radius_m, params.crop_box_m))]

    def ground():
        return m.fit_ground_plane(q0, 0.5, params.ransac_iterations, np.random.default_rng(0))

    q = q0[~ground()[1]]
    leaf = m.search_leaf_size(q, params.num_points, params.leaf_start_m, params.leaf_step_m)[0]
    vox, _ = m.voxel_downsample(q, leaf)
    src = m._fill(len(vox), params.num_points, np.random.default_rng(0))
    return {
        "preprocess": median_ms(lambda: m.preprocess(raw, params), repeats),
        "preprocess + input_to_kept (attention=input)": median_ms(
            lambda: m.preprocess(raw, params).input_to_kept, repeats
        ),
        "  validate + crop": median_ms(
            lambda: m.crop(m._as_xyz(raw), params.crop_radius_m, params.crop_box_m), repeats
        ),
        "  ground: lowest point per 2 m cell": median_ms(
            lambda: m._lowest_per_cell(q0, 2.0), repeats
        ),
        "  ground: LO-RANSAC plane (all of it)": median_ms(ground, repeats),
        "  voxel leaf search": median_ms(
            lambda: m.search_leaf_size(q, params.num_points, 1.0, 0.025), repeats
        ),
        "  voxel downsample": median_ms(lambda: m.voxel_downsample(q, leaf), repeats),
        "  input -> nearest kept (cKDTree)": median_ms(
            lambda: m._nearest_kept(p, vox[src], src), repeats
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=11)
    ap.add_argument("--scan", type=Path, default=KITTI)
    args = ap.parse_args()
    if not args.scan.is_file():
        raise SystemExit(f"no scan at {args.scan}")
    raw = np.fromfile(args.scan, dtype=np.float32).reshape(-1, 4)[:, :3]
    legacy = _legacy()
    same = None
    if legacy is not None:
        a, b = compiled.preprocess(raw), legacy.preprocess(raw)
        same = (
            all(
                np.array_equal(
                    np.asarray(getattr(a, f)).view(np.uint8),
                    np.asarray(getattr(b, f)).view(np.uint8),
                )
                for f in ("points", "kept_index", "input_to_kept")
            )
            and a.stats == b.stats
        )
    blas = os.environ.get("OPENBLAS_NUM_THREADS", "unset")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical cores; OPENBLAS_NUM_THREADS={blas}")
    print(f"scan {args.scan.name}: {len(raw)} points; median of {args.repeats} runs")
    print(f"same bytes as the NumPy path: {same}\n")
    new = steps(compiled, raw, args.repeats)
    old = steps(legacy, raw, args.repeats) if legacy is not None else {}
    print("| step | NumPy wall / CPU ms | compiled wall / CPU ms | CPU ratio |")
    print("|---|---:|---:|---:|")
    for name, (w, c) in new.items():
        ow, oc = old.get(name, (float("nan"), float("nan")))
        print(f"| {name} | {ow:.1f} / {oc:.1f} | {w:.1f} / {c:.1f} | {oc / c:.2f} |")


if __name__ == "__main__":
    main()
