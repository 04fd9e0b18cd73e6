"""The compiled preprocessing steps against the NumPy code they replaced (``legacy_preprocess``).

Every output must be equal to the last bit: the prepared points, the kept and input indices, the
statistics, on the shared real scans (KITTI, Oxford) and on random clouds built for ties (grid
coordinates, duplicates) and for the sparse fallback (grids beyond the dense limit).
"""

from __future__ import annotations

import legacy_preprocess as old
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_preprocess import street_scene

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud import preprocess as new

KITTI_SCANS = sorted((KITTI_ODOMETRY / "sequences" / "00" / "velodyne").glob("*.bin"))
OXFORD_SCANS = sorted(OXFORD_DH3D.glob("2015-*/*.bin"))


def bits(a: np.ndarray) -> np.ndarray:
    """The raw bytes of an array, so -0.0 / 0.0 and NaN payloads count as different."""
    return np.ascontiguousarray(a).view(np.uint8)


def assert_same(a, b) -> None:
    """Two Prepared results equal to the last bit."""
    for name in ("points", "kept_index", "input_to_kept", "centroid"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(bits(x), bits(y), err_msg=name)
    assert a.scale == b.scale and a.was_prepared == b.was_prepared
    assert a.stats == b.stats


def params_pair(**kw):
    return new.PreprocessParams(**kw), old.PreprocessParams(**kw)


# --- real scans -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("ground", "every", "seeds"),
    [("ransac", 1, (0, 1)), ("ransac_tiles", 3, (0,)), ("none", 3, (0,))],  # tiles: slow
)
def test_kitti_scans_equal_the_old_path(ground, every, seeds):
    if not KITTI_SCANS:
        pytest.skip(f"no KITTI scans under {KITTI_ODOMETRY}")
    p_new, p_old = params_pair(ground=ground)
    for path in KITTI_SCANS[::every]:
        raw = np.fromfile(path, dtype=np.float32).reshape(-1, 4)
        for seed in seeds:
            assert_same(
                new.preprocess(raw, p_new, seed=seed), old.preprocess(raw, p_old, seed=seed)
            )


def test_kitti_scan_with_other_parameters_equals_the_old_path():
    if not KITTI_SCANS:
        pytest.skip(f"no KITTI scans under {KITTI_ODOMETRY}")
    raw = np.fromfile(KITTI_SCANS[0], dtype=np.float32).reshape(-1, 4)
    kw = dict(crop_box_m=None, crop_radius_m=40.0, ground_threshold_m=0.3, leaf_step_m=0.01)
    p_new, p_old = params_pair(**kw)
    assert_same(new.preprocess(raw, p_new), old.preprocess(raw, p_old))
    p_new, p_old = params_pair(
        ground_max_tilt_deg=None, ground_below_penalty=0.0, ground_seed_cell_m=None
    )
    assert_same(new.preprocess(raw, p_new), old.preprocess(raw, p_old))


def test_oxford_submaps_equal_the_old_path():
    if not OXFORD_SCANS:
        pytest.skip(f"no Oxford submaps under {OXFORD_DH3D}")
    for path in OXFORD_SCANS[::6]:
        raw = np.fromfile(path, dtype=np.float32).reshape(-1, 3)
        assert_same(new.preprocess(raw), old.preprocess(raw))


@pytest.mark.parametrize("seed", range(3))
def test_street_scenes_equal_the_old_path(seed):
    xyz, _ = street_scene(seed)
    assert_same(new.preprocess(xyz, seed=seed), old.preprocess(xyz, seed=seed))
    p_new, p_old = params_pair(ground="ransac_tiles")
    assert_same(new.preprocess(xyz, p_new), old.preprocess(xyz, p_old))


# --- the steps on random clouds -------------------------------------------------------------------
@st.composite
def cloud(draw):
    """Up to 3000 points: on a coarse exact grid (ties everywhere), repeated, or continuous;
    sometimes spread over kilometres so that fine grids exceed the dense limit."""
    kind = draw(st.sampled_from(["grid", "repeats", "float", "wide"]))
    n = draw(st.integers(3, 3000))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "grid":
        xyz = rng.integers(-20, 21, size=(n, 3)) * draw(st.sampled_from([0.125, 0.25, 0.5]))
    elif kind == "repeats":
        base = rng.uniform(-10, 10, size=(draw(st.integers(1, 20)), 3))
        xyz = base[rng.integers(0, len(base), n)]
    elif kind == "float":
        xyz = rng.uniform(-25, 25, size=(n, 3)) * [1, 1, 0.3]
    else:
        xyz = rng.uniform(-3e3, 3e3, size=(n, 3))
    return np.asarray(xyz, dtype=np.float64)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(cloud(), st.sampled_from([0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 3.3]))
def test_voxel_steps_equal_the_old_path(xyz, leaf):
    assert new.count_voxels(xyz, leaf) == old.count_voxels(xyz, leaf)
    ids_new, v_new = new._voxel_ids(xyz, leaf)
    ids_old, v_old = old._voxel_ids(xyz, leaf)
    assert v_new == v_old
    np.testing.assert_array_equal(ids_new, ids_old)
    means_new, rep_new = new.voxel_downsample(xyz, leaf)
    means_old, rep_old = old.voxel_downsample(xyz, leaf)
    np.testing.assert_array_equal(bits(means_new), bits(means_old))
    np.testing.assert_array_equal(rep_new, rep_old)
    target = max(1, len(xyz) // 3)
    assert new.search_leaf_size(xyz, target, 1.0, 0.025) == old.search_leaf_size(
        xyz, target, 1.0, 0.025
    )


@settings(max_examples=80, deadline=None, derandomize=True)
@given(cloud(), st.sampled_from([0.25, 1.0, 2.0, 7.5]))
def test_lowest_per_cell_equals_the_old_path(xyz, cell):
    np.testing.assert_array_equal(new._lowest_per_cell(xyz, cell), old._lowest_per_cell(xyz, cell))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(cloud(), st.integers(1, 300), st.sampled_from([0.125, 0.3, 0.5]), st.integers(0, 2**32 - 1))
def test_plane_score_and_ground_fit_equal_the_old_path(xyz, hyps, threshold, seed):
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=(hyps, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    d = rng.choice([-0.5, 0.0, 0.25, 1.0], size=hyps)  # exact offsets: points on the band edges
    got = new._plane_score(xyz, normal, d, threshold, 1.0)
    np.testing.assert_array_equal(bits(got), bits(old._plane_score(xyz, normal, d, threshold, 1.0)))
    plane_new, in_new = new.fit_ground_plane(xyz, threshold, 50, np.random.default_rng(seed))
    plane_old, in_old = old.fit_ground_plane(xyz, threshold, 50, np.random.default_rng(seed))
    assert (plane_new is None) == (plane_old is None)
    if plane_new is not None:
        np.testing.assert_array_equal(bits(plane_new), bits(plane_old))
    np.testing.assert_array_equal(in_new, in_old)


def test_dense_and_sparse_grids_agree():
    """The same cloud counted on a dense grid and, with the limit lowered, by the sort."""
    xyz = street_scene(5)[0].astype(np.float64)
    dense = (
        new.count_voxels(xyz, 0.3),
        new.voxel_downsample(xyz, 0.3),
        new._lowest_per_cell(xyz, 2.0),
    )
    limit = new._DENSE_CELLS
    try:
        new._DENSE_CELLS = 0
        sparse = (
            new.count_voxels(xyz, 0.3),
            new.voxel_downsample(xyz, 0.3),
            new._lowest_per_cell(xyz, 2.0),
        )
    finally:
        new._DENSE_CELLS = limit
    assert dense[0] == sparse[0]
    for a, b in zip(dense[1], sparse[1], strict=True):
        np.testing.assert_array_equal(bits(a), bits(b))
    np.testing.assert_array_equal(dense[2], sparse[2])


def test_input_to_kept_is_computed_on_first_use_and_kept():
    xyz, _ = street_scene(7)
    r = new.preprocess(xyz)
    assert "input_to_kept" not in r.__dict__  # not computed yet
    first = r.input_to_kept
    assert r.input_to_kept is first
    np.testing.assert_array_equal(first, old.preprocess(xyz).input_to_kept)


# --- BLAS threads ---------------------------------------------------------------------------------
def test_one_blas_thread_gives_the_same_bytes_as_the_default():
    """The service runs OpenBLAS on one thread (PCAN_API__BLAS_THREADS): same bytes as the
    NumPy path on two threads, on every shared KITTI scan and two Oxford submaps."""
    from threadpoolctl import ThreadpoolController

    if not KITTI_SCANS:
        pytest.skip(f"no KITTI scans under {KITTI_ODOMETRY}")
    blas = ThreadpoolController().select(user_api="blas")
    raws = [np.fromfile(p, dtype=np.float32).reshape(-1, 4) for p in KITTI_SCANS]
    raws += [np.fromfile(p, dtype=np.float32).reshape(-1, 3) for p in OXFORD_SCANS[:2]]
    for ground in ("ransac", "ransac_tiles"):
        p_new, p_old = params_pair(ground=ground)
        with blas.limit(limits=2):  # earlier tests may have left the service's 1
            if min(c.num_threads for c in blas.lib_controllers) < 2:
                return _in_a_fresh_interpreter()  # this process's OpenBLAS stays at 1
            two = [old.preprocess(raw, p_old, seed=1) for raw in raws]
        with blas.limit(limits=1):
            assert max(c.num_threads for c in blas.lib_controllers) == 1
            one = [new.preprocess(raw, p_new, seed=1) for raw in raws]
        for a, b in zip(one, two, strict=True):
            assert_same(a, b)


def _in_a_fresh_interpreter() -> None:
    """The test again in a new interpreter whose OpenBLAS starts with two threads (one in a
    pytest-xdist worker may be held at one by what ran before it)."""
    import os
    import subprocess
    import sys

    if (os.cpu_count() or 1) < 2:
        pytest.skip("one CPU: OpenBLAS has no second thread to compare")
    if os.environ.get("PCAN_TEST_BLAS_CHILD"):
        pytest.fail("OpenBLAS does not run 2 threads even in a fresh interpreter")
    node = f"{__file__}::test_one_blas_thread_gives_the_same_bytes_as_the_default"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2", "PCAN_TEST_BLAS_CHILD": "1"}
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", node],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert out.returncode == 0 and "1 passed" in out.stdout, out.stdout[-3000:] + out.stderr[-2000:]
