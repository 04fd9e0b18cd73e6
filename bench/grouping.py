"""Time the compiled grouping at N=4096, S=256 against references (`python -m bench.grouping`).

Thread counts are set through the environment before NumPy is imported, so run this as a module
and pass ``--threads``; the figures are medians over ``--repeats`` runs on one seeded cloud. The
NumPy grouping it replaced (``tests/pointcloud/legacy_grouping.py``) is timed in the same run.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def cpu_model() -> str:
    """CPU model name, as the service's compiled-model cache reads it."""
    from service.model import compiled_cache

    return compiled_cache.cpu_name()


def median_ms(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median (wall, process CPU) time of fn() in ms, after one warm-up call.

    CPU time is the steadier figure on a shared machine, where other jobs inflate wall time.
    """
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return 1e3 * sorted(wall)[repeats // 2], 1e3 * sorted(cpu)[repeats // 2]


def _legacy_grouping():
    """The NumPy grouping that the kernels replaced, from the test tree (None when absent)."""
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tests" / "pointcloud" / "legacy_grouping.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("legacy_grouping", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1, help="OMP/BLAS threads (default 1)")
    parser.add_argument("--repeats", type=int, default=21, help="timed runs per row")
    parser.add_argument("--batch", type=int, default=8, help="batch size for group_batch")
    args = parser.parse_args()
    for var in THREAD_VARS:
        os.environ[var] = str(args.threads)

    # heavy imports only after the thread variables are set
    import numba
    import numpy as np
    from scipy.spatial import cKDTree

    from service.pointcloud import grouping as G

    params = G.GroupingParams()
    S, N = params.num_centroids, 4096
    rng = np.random.default_rng(0)
    centres = rng.uniform(-0.6, 0.6, size=(8, 3))
    pts = centres[rng.integers(0, 8, N)] + rng.normal(scale=0.15, size=(N, 3))
    pts = np.clip(pts, -1, 1).astype(np.float32)

    g = G.group(pts, params)
    cen = pts[g.centroid_idx]
    pt = np.ascontiguousarray(pts.T)
    r2s, ks = G._radii(params.radii, params.samples)
    none_r, none_k = G._NO_RADII, G._NO_SAMPLES
    R = args.repeats
    scales = list(zip(params.radii, params.samples, strict=True))

    def balls() -> list:
        return [G.ball_query(pts, cen, r, k) for r, k in scales]

    ours = {
        "fps (farthest_point_sample)": median_ms(lambda: G.farthest_point_sample(pts, S), R),
        "ball query x3 (ball_query)": median_ms(balls, R),
        "3-NN (three_nn)": median_ms(lambda: G.three_nn(pts, cen), R),
        "total (group)": median_ms(lambda: G.group(pts, params), R),
    }
    batch = np.stack([pts] * args.batch)
    wall, cpu = median_ms(lambda: G.group_batch(batch, params), max(3, R // 4))
    ours[f"total per cloud (group_batch B={args.batch})"] = (wall / args.batch, cpu / args.batch)
    stages = {
        "  kernel: fps alone": median_ms(lambda: G._group_kernel(pt, S, none_r, none_k, 0), R),
        "  kernel: fps + balls": median_ms(lambda: G._group_kernel(pt, S, r2s, ks, 0), R),
        "  kernel: fps + 3-NN": median_ms(lambda: G._group_kernel(pt, S, none_r, none_k, 3), R),
        "  kernel: fps + balls + 3-NN": median_ms(lambda: G._group_kernel(pt, S, r2s, ks, 3), R),
    }

    # references, timed in the same run; "exact" = identical indices on this cloud
    refs: list[tuple[str, str, tuple[float, float], bool]] = []
    tree_pts = cKDTree(pts)

    def kd_balls() -> list:
        out = []
        for r, k in scales:
            lists = tree_pts.query_ball_point(cen, r, return_sorted=True)
            out.append(np.array([(lst[:k] + [lst[0]] * k)[:k] for lst in lists], np.int64))
        return out

    same = all(np.array_equal(a, b) for a, b in zip(kd_balls(), g.group_idx, strict=True))
    refs.append(
        ("ball query x3 (ball_query)", "cKDTree.query_ball_point", median_ms(kd_balls, R), same)
    )

    def kd_nn():
        return cKDTree(cen).query(pts, k=3)

    same = np.array_equal(kd_nn()[1], g.interp_idx)
    refs.append(("3-NN (three_nn)", "cKDTree(centroids).query k=3", median_ms(kd_nn, R), same))

    def naive_balls() -> list:
        dd = ((pts[None] - cen[:, None]) ** 2).sum(-1)
        return [
            np.argsort(~(dd < np.float32(r) ** 2), axis=1, kind="stable")[:, :k] for r, k in scales
        ]

    refs.append(
        (
            "ball query x3 (ball_query)",
            "naive numpy argsort (no padding)",
            median_ms(naive_balls, max(3, R // 4)),
            False,
        )
    )
    legacy = _legacy_grouping()
    if legacy is not None:
        same = all(
            np.array_equal(a, b)
            for a, b in zip(legacy.group(pts, params).group_idx, g.group_idx, strict=True)
        )
        refs.append(
            (
                "total (group)",
                "NumPy grouping (before numba)",
                median_ms(lambda: legacy.group(pts, params), R),
                same,
            )
        )
    try:
        import fpsample

        def fps_lib():
            return fpsample.fps_sampling(pts, S, start_idx=0)

        same = np.array_equal(np.asarray(fps_lib(), np.int64), g.centroid_idx)
        refs.append(
            ("fps (farthest_point_sample)", "fpsample.fps_sampling", median_ms(fps_lib, R), same)
        )
    except ImportError:
        refs.append(
            ("fps (farthest_point_sample)", "fpsample (not installed)", (float("nan"),) * 2, False)
        )

    print(
        f"CPU: {cpu_model()}, {os.cpu_count()} logical cores; "
        f"threads={args.threads} ({', '.join(THREAD_VARS)})"
    )
    print(
        f"numpy {np.__version__}, numba {numba.__version__}; N={N}, S={S}, "
        f"radii={params.radii}, K={params.samples}; median of {R} runs"
    )
    print()
    print(f"{'stage':44s} {'wall ms':>8s} {'cpu ms':>8s}")
    for name, (wall, cpu) in {**ours, **stages}.items():
        print(f"{name:44s} {wall:8.2f} {cpu:8.2f}")
    print()
    print(f"{'reference':34s} {'vs':28s} {'wall ms':>8s} {'cpu ms':>8s} {'ratio':>6s} exact")
    for ours_name, name, (wall, cpu), same in refs:
        ratio = cpu / ours[ours_name][1]
        exact = "yes" if same else "no"
        print(f"{name:34s} {ours_name:28s} {wall:8.2f} {cpu:8.2f} {ratio:6.2f} {exact}")
    print("ratio = reference cpu ms / ours cpu ms (> 1: ours faster); exact = same indices here")


if __name__ == "__main__":
    main()
