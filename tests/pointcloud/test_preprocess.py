"""Tests of service.pointcloud.preprocess: synthetic clouds with known answers, then real scans."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from service.errors import EmptyCloud, InvalidInput, NonFiniteValues, TooFewPoints
from service.paths import SHARED_DATA
from service.pointcloud.preprocess import (
    Prepared,
    PreprocessParams,
    count_voxels,
    denormalise,
    fit_ground_plane,
    fit_ground_tiles,
    is_prepared,
    normalise,
    preprocess,
    remove_ground,
    search_leaf_size,
    voxel_downsample,
)

DATA = SHARED_DATA
OXFORD = DATA / "oxford_robotcar_dh3d"
KITTI = DATA / "kitti_odometry" / "sequences" / "00" / "velodyne" / "000000.bin"


def street_scene(
    seed: int = 0, n_ground: int = 12000, n_objects: int = 9000
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Synthetic scan: noisy road at z = -1.7, walls and boxes -> (xyz (M, 3), is_ground (M,))."""
    rng = np.random.default_rng(seed)
    ground = np.column_stack(
        [
            rng.uniform(-30, 30, n_ground),
            rng.uniform(-30, 30, n_ground),
            -1.7 + rng.normal(0, 0.03, n_ground),
        ]
    )
    parts = []
    k = n_objects // 3
    # two facades along the street and scattered boxes (cars, kiosks), all well above the road
    parts.append(
        np.column_stack([rng.uniform(-30, 30, k), np.full(k, 12.0), rng.uniform(-0.5, 9, k)])
    )
    parts.append(
        np.column_stack([rng.uniform(-30, 30, k), np.full(k, -12.0), rng.uniform(-0.5, 9, k)])
    )
    centres = rng.uniform(-20, 20, size=(30, 2))
    c = centres[rng.integers(0, 30, n_objects - 2 * k)]
    parts.append(
        np.column_stack(
            [
                c[:, 0] + rng.uniform(-1, 1, len(c)),
                c[:, 1] + rng.uniform(-1, 1, len(c)),
                rng.uniform(-0.9, 1.5, len(c)),
            ]
        )
    )
    xyz = np.concatenate([ground, *parts]).astype(np.float32)
    is_ground = np.zeros(len(xyz), dtype=bool)
    is_ground[:n_ground] = True
    perm = rng.permutation(len(xyz))  # scanners do not list the ground first
    return xyz[perm], is_ground[perm]


def check_prepared(r: Prepared, n_input: int, num_points: int = 4096) -> None:
    """Invariants every pipeline output must satisfy."""
    assert r.points.shape == (num_points, 3) and r.points.dtype == np.float32
    assert r.points.flags.c_contiguous
    assert np.abs(r.points).max() <= 1.0
    assert r.kept_index.shape == (num_points,) and r.kept_index.dtype == np.int64
    assert r.kept_index.min() >= 0 and r.kept_index.max() < n_input
    assert r.input_to_kept.shape == (n_input,) and r.input_to_kept.dtype == np.int64
    assert r.input_to_kept.min() >= 0 and r.input_to_kept.max() < num_points


# --- the full pipeline on synthetic data ----------------------------------------------------------
@pytest.fixture(scope="module")
def scene() -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    return street_scene()


@pytest.fixture(scope="module")
def scene_result(scene) -> Prepared:
    return preprocess(scene[0], seed=3)


def test_output_shape_range_and_normalisation(scene, scene_result):
    xyz, _ = scene
    r = scene_result
    check_prepared(r, len(xyz))
    assert not r.was_prepared
    s = r.stats
    assert s["mean_radius_before_clip"] == pytest.approx(0.5, abs=1e-9)
    # clipping replaces few points, so the mean radius stays close to 0.5
    assert np.linalg.norm(r.points, axis=1).mean() == pytest.approx(0.5, abs=0.05)
    assert s["n_input"] == len(xyz)
    assert s["n_after_crop"] < len(xyz)  # the road reaches 30 m, the default box 25 m
    assert 0.0 < s["leaf_size_m"] <= 1.0
    assert s["n_voxels"] >= 4096


def test_ground_removed_from_scene(scene, scene_result):
    xyz, is_ground = scene
    kept = xyz[scene_result.kept_index]
    assert (kept[:, 2] < -1.2).mean() < 0.01  # no road left: objects start at -0.9 m
    assert scene_result.stats["ground_plane_c"] > 0.999


def test_sign_flip(scene):
    xyz, _ = scene
    a = preprocess(xyz, PreprocessParams(flip_sign=True), seed=1)
    b = preprocess(xyz, PreprocessParams(flip_sign=False), seed=1)
    np.testing.assert_array_equal(a.points, -b.points)
    np.testing.assert_array_equal(a.kept_index, b.kept_index)
    # the flip is a negation of (xyz - centroid): kept points map back to the same metres
    np.testing.assert_allclose(a.to_input_frame(a.points), b.to_input_frame(b.points), atol=1e-4)


def test_deterministic_for_a_seed(scene):
    xyz, _ = scene
    a = preprocess(xyz, seed=7)
    b = preprocess(xyz, seed=7)
    c = preprocess(xyz, seed=8)
    for field in ("points", "kept_index", "input_to_kept"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert a.stats == b.stats
    assert not np.array_equal(a.points, c.points)  # random drop of extra voxels differs


def test_kept_points_match_their_input_points(scene, scene_result):
    xyz, _ = scene
    r = scene_result
    metres = r.to_input_frame(r.points)
    # a voxel mean and its representative input point share a voxel
    gap = np.linalg.norm(metres - xyz[r.kept_index].astype(np.float64), axis=1)
    assert gap.max() <= r.stats["leaf_size_m"] * np.sqrt(3) + 1e-4
    # a kept input point's nearest kept point is at most that far away as well
    own = np.linalg.norm(metres[r.input_to_kept[r.kept_index]] - xyz[r.kept_index], axis=1)
    assert own.max() <= gap.max() + 1e-4


def test_input_to_kept_matches_brute_force():
    xyz, _ = street_scene(seed=5, n_ground=1500, n_objects=1500)
    params = PreprocessParams(num_points=256, min_points=100)
    r = preprocess(xyz, params, seed=0)
    check_prepared(r, len(xyz), 256)
    kept = r.to_input_frame(r.points)
    d = np.linalg.norm(xyz[:, None, :].astype(np.float64) - kept[None, :, :], axis=2)  # (M, 256)
    best = d.min(axis=1)
    got = d[np.arange(len(xyz)), r.input_to_kept]
    np.testing.assert_allclose(got, best, atol=1e-5)
    # with repeated kept points (random fill) the first occurrence is the one returned
    first = np.array([np.flatnonzero(np.isclose(row, row.min(), atol=1e-5))[0] for row in d])
    assert (r.input_to_kept == first).mean() > 0.999


def test_fewer_points_than_target_are_filled_by_repeats():
    xyz, _ = street_scene(seed=2, n_ground=1000, n_objects=2500)
    r = preprocess(xyz, seed=0)
    check_prepared(r, len(xyz))
    s = r.stats
    assert s["leaf_size_m"] == 0.0 and s["n_voxels"] == s["n_after_ground"] < 4096
    assert s["n_filled"] == 4096 - s["n_voxels"]
    assert len(np.unique(r.kept_index)) == s["n_voxels"]
    with pytest.raises(TooFewPoints):  # the benchmark rejects such a submap
        preprocess(xyz, PreprocessParams.benchmark_strict(), seed=0)


def test_extra_columns_are_ignored(scene):
    xyz, _ = scene
    with_intensity = np.column_stack([xyz, np.random.default_rng(0).random(len(xyz))])
    a = preprocess(with_intensity.astype(np.float32), seed=3)
    b = preprocess(xyz, seed=3)
    np.testing.assert_array_equal(a.points, b.points)


def test_crop_radius_and_box(scene):
    xyz, _ = scene
    p = PreprocessParams(crop_radius_m=15.0, crop_box_m=(-25, 25, -25, 25, -5, 5))
    r = preprocess(xyz, p, seed=0)
    kept = xyz[r.kept_index]
    assert np.hypot(kept[:, 0], kept[:, 1]).max() <= 15.0
    assert kept[:, 2].max() <= 5.0
    inside = (np.hypot(xyz[:, 0], xyz[:, 1]) <= 15) & (xyz[:, 2] >= -5) & (xyz[:, 2] <= 5)
    assert r.stats["n_after_crop"] == int(inside.sum())


def test_ground_none_keeps_the_road(scene):
    xyz, _ = scene
    r = preprocess(xyz, PreprocessParams(ground="none"), seed=0)
    assert r.stats["n_ground_removed"] == 0
    assert (xyz[r.kept_index][:, 2] < -1.2).mean() > 0.2


# --- prepared submaps ---------------------------------------------------------------------------
def prepared_cloud(dtype=np.float64) -> NDArray:
    """A benchmark-style submap: 4096 points inside [-1, 1]^3."""
    return np.random.default_rng(1).uniform(-1, 1, size=(4096, 3)).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("prepared", [None, True])
def test_prepared_input_passes_through(dtype, prepared):
    xyz = prepared_cloud(dtype)
    assert is_prepared(xyz)
    r = preprocess(xyz, prepared=prepared)
    assert r.was_prepared
    np.testing.assert_array_equal(r.points, xyz.astype(np.float32))
    np.testing.assert_array_equal(r.kept_index, np.arange(4096))
    np.testing.assert_array_equal(r.input_to_kept, np.arange(4096))
    np.testing.assert_array_equal(r.to_input_frame(r.points), r.points)


def test_prepared_false_forces_the_pipeline():
    r = preprocess(prepared_cloud(), PreprocessParams(ground="none"), prepared=False)
    assert not r.was_prepared
    check_prepared(r, 4096)


@pytest.mark.parametrize(
    "bad",
    [
        prepared_cloud()[:4095],  # one point short
        prepared_cloud() * 1.5,  # outside [-1, 1]
        np.where(np.arange(4096)[:, None] == 0, np.nan, prepared_cloud()),
    ],
    ids=["4095-points", "outside-unit-cube", "nan"],
)
def test_prepared_true_rejects_a_raw_cloud(bad):
    assert not is_prepared(bad)
    with pytest.raises(InvalidInput) as e:
        preprocess(bad, prepared=True)
    assert e.value.field == "prepared"


def test_is_prepared_respects_num_points():
    assert is_prepared(prepared_cloud()[:1024], num_points=1024)
    assert not is_prepared(prepared_cloud(), num_points=1024)
    assert not is_prepared(np.zeros((4096, 2)))


# --- validation errors ----------------------------------------------------------------------------
def test_too_few_points_after_crop():
    xyz = np.random.default_rng(0).uniform(-20, 20, size=(500, 3)).astype(np.float32)
    with pytest.raises(TooFewPoints) as e:
        preprocess(xyz)
    assert "inside the crop" in e.value.detail and "500" in e.value.detail


def test_too_few_points_after_ground_removal():
    xyz, _ = street_scene(seed=4, n_ground=6000, n_objects=600)
    with pytest.raises(TooFewPoints) as e:
        preprocess(xyz)
    msg = e.value.detail
    assert "non-ground" in msg and "after crop" in msg and "ground removed" in msg


def test_three_points_are_never_padded():
    with pytest.raises(TooFewPoints):
        preprocess(np.eye(3, dtype=np.float32), PreprocessParams(ground="none"))


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_values(scene, value):
    xyz = scene[0].copy()
    xyz[17, 1] = value
    with pytest.raises(NonFiniteValues):
        preprocess(xyz)


def test_empty_cloud():
    with pytest.raises(EmptyCloud):
        preprocess(np.zeros((0, 3), dtype=np.float32))


@pytest.mark.parametrize(
    "bad",
    [np.zeros((10, 2), np.float32), np.zeros(30, np.float32), np.zeros((10, 3), np.int32)],
    ids=["two-columns", "flat", "integers"],
)
def test_invalid_shapes_and_dtypes(bad):
    with pytest.raises(InvalidInput):
        preprocess(bad)


def test_degenerate_cloud():
    with pytest.raises(InvalidInput):
        preprocess(np.zeros((5000, 3), np.float32), PreprocessParams(ground="none"))


# --- the steps alone ------------------------------------------------------------------------------
def test_remove_ground_on_plane_and_objects():
    rng = np.random.default_rng(0)
    xyz, is_ground = street_scene(seed=1)
    non_ground = remove_ground(xyz, 0.5, 300, rng)
    assert non_ground.dtype == np.bool_ and non_ground.shape == (len(xyz),)
    assert not non_ground[is_ground].any()  # every road point is gone
    above = xyz[:, 2] > -1.7 + 0.5 + 0.05
    assert non_ground[~is_ground & above].all()  # every object point clear of the band stays


def test_plain_ransac_picks_a_dense_slab_the_default_does_not():
    """A dense horizontal slab above the road beats it on inlier count alone."""
    rng = np.random.default_rng(0)
    road = np.column_stack([rng.uniform(-20, 20, (3000, 2)), rng.normal(-1.7, 0.03, 3000)])
    slab = np.column_stack([rng.uniform(-20, 20, (5000, 2)), rng.uniform(2.5, 3.3, 5000)])
    xyz = np.concatenate([road, slab])
    plain, _ = fit_ground_plane(
        xyz, 0.5, 300, np.random.default_rng(1), below_penalty=0.0, seed_cell_m=None
    )
    ours, inl = fit_ground_plane(xyz, 0.5, 300, np.random.default_rng(1))
    assert -plain[3] > 2.0  # plain RANSAC: the slab at ~+2.9 m
    assert -ours[3] == pytest.approx(-1.7, abs=0.1)
    assert inl[:3000].all() and not inl[3000:].any()


def test_voxel_downsample_matches_a_loop():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(0, 3, size=(400, 3))
    means, rep = voxel_downsample(xyz, 1.0)
    cells: dict[tuple[int, ...], list[int]] = {}
    for i, v in enumerate(np.floor(xyz).astype(int)):
        cells.setdefault(tuple(v), []).append(i)
    assert len(means) == len(cells) == len(rep)
    for m, r in zip(means, rep, strict=True):
        members = cells[tuple(np.floor(xyz[r]).astype(int))]
        np.testing.assert_allclose(m, xyz[members].mean(axis=0))
        d = np.linalg.norm(xyz[members] - m, axis=1)
        assert r == members[int(np.argmin(d))]


def test_leaf_search_equals_a_linear_scan():
    xyz, _ = street_scene(seed=3, n_ground=0, n_objects=20000)
    xyz = xyz.astype(np.float64)
    leaf, n = search_leaf_size(xyz, 4096, 1.0, 0.025)
    # the benchmark's walk: from 1 m in 0.025 m steps to the crossing of 4096
    k = 0
    while count_voxels(xyz, 1.0 + k * 0.025) < 4096:
        k -= 1
    assert leaf == pytest.approx(1.0 + k * 0.025)
    assert n == count_voxels(xyz, leaf) >= 4096
    assert count_voxels(xyz, leaf + 0.025) < 4096


def test_normalise_and_denormalise_round_trip():
    xyz = np.random.default_rng(0).normal(5, 3, size=(1000, 3))
    normed, centroid, scale = normalise(xyz, 0.5, flip_sign=True)
    assert np.linalg.norm(normed, axis=1).mean() == pytest.approx(0.5)
    np.testing.assert_allclose(normed.mean(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(centroid, xyz.mean(axis=0))
    plain, _, _ = normalise(xyz, 0.5, flip_sign=False)
    np.testing.assert_allclose(normed, -plain)
    np.testing.assert_allclose(denormalise(normed, centroid, scale, True), xyz)


def test_params_reject_nonsense():
    with pytest.raises(ValueError):
        PreprocessParams(ground="magic")
    with pytest.raises(ValueError):
        PreprocessParams(crop_box_m=(1, 0, 0, 1, 0, 1))
    with pytest.raises(ValueError):
        PreprocessParams(leaf_step_m=0.0)


# --- real scans ----------------------------------------------------------------------------------
def oxford_files(n: int) -> list[Path]:
    """Up to n DH3D Oxford submaps spread over both runs, or skip when the data is absent."""
    files = sorted(OXFORD.glob("20*/*.bin"))
    if not files:
        pytest.skip(f"DH3D Oxford submaps not found under {OXFORD}")
    return files[:: max(1, len(files) // n)][:n]


def test_real_oxford_submaps():
    fractions = []
    for f in oxford_files(5):
        xyz = np.fromfile(f, dtype=np.float32).reshape(-1, 3)
        t = time.perf_counter()
        r = preprocess(xyz, seed=0)
        dt = time.perf_counter() - t
        check_prepared(r, len(xyz))
        s = r.stats
        assert s["n_after_crop"] == len(xyz)  # the default crop keeps the 20 m submap whole
        assert 0.03 < s["ground_fraction"] < 0.4
        assert s["ground_plane_c"] > np.cos(np.deg2rad(10))
        # the road is the lowest surface: almost nothing lies below the removed band
        below = (xyz @ [s["ground_plane_a"], s["ground_plane_b"], s["ground_plane_c"]]) + s[
            "ground_plane_d"
        ] < -0.5
        assert below.mean() < 0.1
        fractions.append(s["ground_fraction"])
        print(
            f"{f.parent.name}/{f.name}: {len(xyz)} pts, ground {s['ground_fraction']:.3f}, "
            f"leaf {s['leaf_size_m']:.3f} m, {dt * 1e3:.0f} ms"
        )
    print(f"oxford ground fraction mean {np.mean(fractions):.3f}")


def test_real_kitti_scan():
    if not KITTI.exists():
        pytest.skip(f"KITTI scan not found at {KITTI}")
    raw = np.fromfile(KITTI, dtype=np.float32).reshape(-1, 4)
    t = time.perf_counter()
    r = preprocess(raw, seed=0)
    dt = time.perf_counter() - t
    check_prepared(r, len(raw))
    s = r.stats
    kept = raw[r.kept_index, :3]
    assert np.abs(kept[:, :2]).max() <= 25.0 and s["n_after_crop"] < len(raw)
    # sensor 1.73 m above the road: the plane passes roughly there and takes most of the scan
    assert -s["ground_plane_d"] == pytest.approx(-1.73, abs=0.4)
    assert 0.4 < s["ground_fraction"] < 0.85
    assert (kept[:, 2] < -1.9).mean() < 0.02
    print(
        f"kitti: {len(raw)} pts, crop {s['n_after_crop']}, ground {s['ground_fraction']:.3f}, "
        f"leaf {s['leaf_size_m']:.3f} m, {dt * 1e3:.0f} ms"
    )


def test_real_oxford_prepared_round_trip():
    """A preprocessed submap fed back in is recognised and passed through untouched."""
    xyz = np.fromfile(oxford_files(1)[0], dtype=np.float32).reshape(-1, 3)
    first = preprocess(xyz, seed=0)
    again = preprocess(first.points)
    assert again.was_prepared
    np.testing.assert_array_equal(again.points, first.points)


def test_ransac_tiles_follows_a_bending_road():
    """Flat road that ramps up 2.5 m beyond x = 0: one plane misses a part, tiles get it."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(-25, 25, size=(16000, 2))
    z = -1.7 + 0.1 * np.clip(xy[:, 0], 0, None) + rng.normal(0, 0.03, 16000)
    objects, _ = street_scene(seed=6, n_ground=0, n_objects=9000)
    xyz = np.concatenate([np.column_stack([xy, z]), objects])
    params = PreprocessParams(ground="ransac_tiles")
    _, one = fit_ground_plane(xyz, 0.5, 500, np.random.default_rng(0))
    _, tiles, n_local = fit_ground_tiles(xyz, params, np.random.default_rng(0))
    assert n_local > 10
    assert (~one[:16000]).mean() > 0.1  # a single plane leaves a good part of the road
    assert (~tiles[:16000]).mean() < 0.05  # what is left sits at the kink
    above = objects[:, 2] - (-1.7 + 0.1 * np.clip(objects[:, 0], 0, None)) > 0.6
    assert tiles[16000:][above].mean() < 0.01  # objects clear of the road band stay
    r = preprocess(xyz.astype(np.float32), params, seed=0)
    check_prepared(r, len(xyz))
