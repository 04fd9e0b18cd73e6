"""The compiled grouping against the NumPy grouping it replaced (``legacy_grouping``), bit for bit.

``test_grouping.py`` holds the loop references of the contract; these tests add random and real
clouds too large for those loops, ties by construction, and concurrent calls (the kernels run
without the GIL).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import legacy_grouping as old
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from service.errors import InvalidInput
from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud import grouping as new
from service.pointcloud.preprocess import preprocess

F = np.float32


def assert_same(a: new.Grouping, b: old.Grouping) -> None:
    """Every index equal and every weight equal to the last bit."""
    np.testing.assert_array_equal(a.centroid_idx, b.centroid_idx)
    assert len(a.group_idx) == len(b.group_idx)
    for x, y in zip(a.group_idx, b.group_idx, strict=True):
        assert x.dtype == y.dtype == np.int64 and x.flags.c_contiguous
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.interp_idx, b.interp_idx)
    assert a.interp_idx.dtype == np.int64 and a.interp_weight.dtype == np.float32
    np.testing.assert_array_equal(a.interp_weight.view(np.int32), b.interp_weight.view(np.int32))


def params_pair(**kw) -> tuple[new.GroupingParams, old.GroupingParams]:
    return new.GroupingParams(**kw), old.GroupingParams(**kw)


def clumpy(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.6, 0.6, size=(8, 3))
    pts = centres[rng.integers(0, 8, n)] + rng.normal(scale=0.15, size=(n, 3))
    return np.clip(pts, -1, 1).astype(F)


# --- random clouds with ties ----------------------------------------------------------------------
@st.composite
def cloud_case(draw):
    """A cloud of up to 700 points: exact grid values (ties, duplicates, points on a radius),
    arbitrary float32 values, or a few distinct points repeated; and grouping parameters."""
    kind = draw(st.sampled_from(["grid", "float", "repeats"]))
    n = draw(st.integers(4, 700))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if kind == "grid":
        step = draw(st.sampled_from([0.0625, 0.125, 0.25]))
        pts = rng.integers(-4, 5, size=(n, 3)) * step
    elif kind == "float":
        pts = rng.uniform(-1, 1, size=(n, 3))
    else:
        base = rng.uniform(-1, 1, size=(draw(st.integers(1, 6)), 3))
        pts = base[rng.integers(0, len(base), n)]
    pts = pts.astype(F)
    s = draw(st.integers(1, min(n, 64)))
    m = draw(st.integers(1, 4))
    radii = tuple(
        draw(
            st.lists(st.sampled_from([0.0625, 0.1, 0.125, 0.25, 0.4, 0.5]), min_size=m, max_size=m)
        )
    )
    samples = tuple(draw(st.lists(st.integers(1, 40), min_size=m, max_size=m)))
    k = draw(st.integers(1, min(4, s)))
    return pts, dict(num_centroids=s, radii=radii, samples=samples, num_interp=k)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(cloud_case())
def test_group_equals_numpy_grouping_on_random_clouds(case):
    pts, kw = case
    p_new, p_old = params_pair(**kw)
    assert_same(new.group(pts, p_new), old.group(pts, p_old))


@settings(max_examples=100, deadline=None, derandomize=True)
@given(cloud_case(), st.integers(1, 50), st.booleans())
def test_primitives_equal_numpy_on_random_clouds(case, n_cen, off_cloud):
    pts, kw = case
    rng = np.random.default_rng(n_cen)
    if off_cloud:  # centroids anywhere: some balls are empty, which both must refuse
        cen = rng.uniform(-1, 1, size=(n_cen, 3)).astype(F)
    else:
        cen = pts[rng.integers(0, len(pts), n_cen)]
    n = min(kw["num_centroids"], len(pts))
    np.testing.assert_array_equal(
        new.farthest_point_sample(pts, n), old.farthest_point_sample(pts, n)
    )
    for r, k in zip(kw["radii"], kw["samples"], strict=True):
        try:
            want = old.ball_query(pts, cen, r, k)
        except InvalidInput:
            with pytest.raises(InvalidInput, match="has no point in its ball"):
                new.ball_query(pts, cen, r, k)
        else:
            np.testing.assert_array_equal(new.ball_query(pts, cen, r, k), want)
    k = min(kw["num_interp"], len(cen))
    idx, w = new.three_nn(pts, cen, k)
    want_idx, want_w = old.three_nn(pts, cen, k)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_array_equal(w.view(np.int32), want_w.view(np.int32))


# --- full-size clouds -----------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_full_size_group_equals_numpy(seed):
    pts = clumpy(100 + seed, 4096)
    assert_same(new.group(pts), old.group(pts))


def test_full_size_grid_with_many_ties_equals_numpy():
    g = np.arange(16, dtype=F) * F(0.125) - F(1.0)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)  # 4096 grid points
    pts = pts[np.random.default_rng(0).permutation(len(pts))]
    assert_same(new.group(pts), old.group(pts))


def test_duplicated_cloud_equals_numpy():
    pts = np.repeat(clumpy(7, 512), 8, axis=0)  # every point 8 times: FPS covers, then repeats 0
    assert_same(new.group(pts), old.group(pts))


def _real_clouds() -> list[np.ndarray]:
    """Prepared submaps of the shared real scans (KITTI, Oxford) that are present."""
    out = []
    kitti = sorted((KITTI_ODOMETRY / "sequences" / "00" / "velodyne").glob("*.bin"))[:3]
    for path in kitti:
        raw = np.fromfile(path, dtype=F).reshape(-1, 4)[:, :3]
        out.append(preprocess(raw).points)
    for path in sorted(OXFORD_DH3D.glob("*/*.bin"))[:3]:
        out.append(preprocess(np.fromfile(path, dtype=F).reshape(-1, 3)).points)  # xyz32-bin
    return out


def test_real_prepared_submaps_equal_numpy():
    clouds = _real_clouds()
    if not clouds:
        pytest.skip("no shared KITTI / Oxford scans")
    for pts in clouds:
        assert_same(new.group(pts), old.group(pts))


def test_concurrent_calls_give_the_same_answer():
    clouds = [clumpy(200 + i, 4096) for i in range(4)]
    want = [old.group(c) for c in clouds]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(new.group, clouds * 3))
    for i, g in enumerate(got):
        assert_same(g, want[i % 4])
