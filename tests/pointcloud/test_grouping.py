"""Grouping primitives against slow loop references that follow the contract word for word."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from service.errors import InvalidInput, NonFiniteValues, TooFewPoints
from service.pointcloud.grouping import (
    CONTRACT_INPUTS,
    GroupingParams,
    ball_query,
    farthest_point_sample,
    group,
    group_batch,
    three_nn,
)

F = np.float32
SMALL = GroupingParams(num_centroids=48)


# --- references: plain loops, float32 scalars, the formula from the module docstring ------------
def ref_d2(p, c) -> float:
    """((px - cx)^2 + (py - cy)^2) + (pz - cz)^2 with every step rounded to float32."""
    dx, dy, dz = F(p[0]) - F(c[0]), F(p[1]) - F(c[1]), F(p[2]) - F(c[2])
    return float((dx * dx + dy * dy) + dz * dz)


def ref_d2_row(points, c) -> list[float]:
    """ref_d2 of every point to c, vectorised elementwise only (same float32 steps)."""
    dx, dy, dz = points[:, 0] - c[0], points[:, 1] - c[1], points[:, 2] - c[2]
    return ((dx * dx + dy * dy) + dz * dz).tolist()


def ref_fps(points, n: int) -> list[int]:
    """Classic FPS: start at 0, keep the min distance per point, take the first maximum."""
    min_d = [float("inf")] * len(points)
    out = [0]
    for _ in range(n - 1):
        d = ref_d2_row(points, points[out[-1]])
        min_d = [min(a, b) for a, b in zip(min_d, d, strict=True)]
        best = 0
        for j, v in enumerate(min_d):
            if v > min_d[best]:
                best = j
        out.append(best)
    return out


def ref_ball_rows(rows: list[list[float]], radius: float, k: int) -> list[list[int]]:
    """First k indices with d2 < r^2 in index order, padded with the first hit, per d2 row."""
    r2 = float(F(radius) * F(radius))
    out = []
    for row in rows:
        hits = [j for j, v in enumerate(row) if v < r2]
        out.append((hits[:k] + [hits[0]] * k)[:k])
    return out


def ref_ball(points, centroids, radius: float, k: int) -> list[list[int]]:
    return ref_ball_rows([ref_d2_row(points, c) for c in centroids], radius, k)


def ref_three_nn(points, centroids, k: int = 3):
    """Sort (d2, index) per point; weights 1 / max(d2, 1e-10) normalised, in float32."""
    idx, weight = [], []
    for p in points:
        best = sorted((ref_d2(p, c), s) for s, c in enumerate(centroids))[:k]
        w = [F(1.0) / max(F(d), F(1e-10)) for d, _ in best]
        total = w[0]
        for v in w[1:]:
            total = total + v
        idx.append([s for _, s in best])
        weight.append([v / total for v in w])
    return np.array(idx, np.int64), np.array(weight, np.float32)


def ref_group(points, params: GroupingParams):
    cidx = ref_fps(points, params.num_centroids)
    cen = points[cidx]
    balls = [ref_ball(points, cen, r, k) for r, k in zip(params.radii, params.samples, strict=True)]
    return cidx, balls, ref_three_nn(points, cen, params.num_interp)


def cloud(seed: int, n: int) -> np.ndarray:
    """A benchmark-like cloud: clumpy, zero mean, in [-1, 1]."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.6, 0.6, size=(8, 3))
    pts = centres[rng.integers(0, 8, n)] + rng.normal(scale=0.15, size=(n, 3))
    return np.clip(pts, -1, 1).astype(np.float32)


def assert_matches_ref(points, params: GroupingParams) -> None:
    g = group(points, params)
    cidx, balls, (nn_idx, nn_w) = ref_group(points, params)
    np.testing.assert_array_equal(g.centroid_idx, cidx)
    for got, want in zip(g.group_idx, balls, strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(g.interp_idx, nn_idx)
    np.testing.assert_allclose(g.interp_weight, nn_w, rtol=0, atol=1e-6)
    np.testing.assert_allclose(g.interp_weight.sum(1), 1, atol=1e-6)


# --- the formula itself ---------------------------------------------------------------------------
def test_vectorised_reference_row_equals_scalar_formula():
    pts = cloud(0, 200)
    for c in pts[:5]:
        assert ref_d2_row(pts, c) == [ref_d2(p, c) for p in pts]


# --- seeded clouds --------------------------------------------------------------------------------
@pytest.mark.parametrize(("seed", "n", "s"), [(1, 300, 32), (2, 450, 48), (3, 600, 64)])
def test_group_matches_reference(seed, n, s):
    assert_matches_ref(cloud(seed, n), GroupingParams(num_centroids=s))


def test_group_matches_reference_when_3nn_falls_back_to_dense():
    # tiny widest ball: most points have < 3 centroids inside it, some have more
    pts = cloud(4, 400)
    assert_matches_ref(pts, GroupingParams(num_centroids=64, radii=(0.05, 0.15), samples=(4, 8)))


def test_primitives_match_reference():
    pts = cloud(5, 500)
    cen = pts[ref_fps(pts, 40)]
    np.testing.assert_array_equal(farthest_point_sample(pts, 40), ref_fps(pts, 40))
    np.testing.assert_array_equal(ball_query(pts, cen, 0.3, 20), ref_ball(pts, cen, 0.3, 20))
    idx, w = three_nn(pts, cen)
    want_idx, want_w = ref_three_nn(pts, cen)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_allclose(w, want_w, rtol=0, atol=1e-6)


def test_full_size_fps_and_ball_query():
    pts = cloud(6, 4096)
    g = group(pts)
    cidx = ref_fps(pts, 256)
    np.testing.assert_array_equal(g.centroid_idx, cidx)
    rows = [ref_d2_row(pts, c) for c in pts[cidx]]  # computed once, shared by the three radii
    for r, k, got in zip((0.1, 0.2, 0.4), (16, 32, 64), g.group_idx, strict=True):
        np.testing.assert_array_equal(got, ref_ball_rows(rows, r, k))
    assert g.interp_idx.min() >= 0 and g.interp_idx.max() < 256
    np.testing.assert_allclose(g.interp_weight.sum(1), 1, atol=1e-6)


def test_full_size_3nn_on_a_sample_of_points():
    pts = cloud(7, 4096)
    g = group(pts)
    some = np.random.default_rng(0).choice(4096, 150, replace=False)
    idx, w = ref_three_nn(pts[some], pts[g.centroid_idx])
    np.testing.assert_array_equal(g.interp_idx[some], idx)
    np.testing.assert_allclose(g.interp_weight[some], w, rtol=0, atol=1e-6)


# --- hand-made cases ------------------------------------------------------------------------------
def test_fps_collinear_ties_go_to_lowest_index():
    pts = np.zeros((9, 3), F)
    pts[:, 0] = np.arange(9) * 0.125  # exact in float32: ties are real ties
    assert farthest_point_sample(pts, 9).tolist() == [0, 8, 4, 2, 6, 1, 3, 5, 7]


def test_fps_duplicates():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0]], F)
    # after the three distinct points every distance is 0: argmax gives index 0 again
    assert farthest_point_sample(pts, 5).tolist() == [0, 1, 4, 0, 0]
    assert farthest_point_sample(np.ones((6, 3), F), 4).tolist() == [0, 0, 0, 0]


def test_ball_excludes_points_exactly_on_the_radius():
    just_in = np.nextafter(F(0.5), F(0))
    pts = np.array(
        [[0, 0, 0], [0.5, 0, 0], [0, -0.5, 0], [0, 0, just_in], [-just_in, 0, 0], [0, 0, 0.5]], F
    )
    assert (F(0.5) * F(0.5)) == ref_d2(pts[1], pts[0])  # d2 == r^2 exactly
    assert ball_query(pts, pts[:1], 0.5, 6).tolist() == [[0, 3, 4, 0, 0, 0]]
    # the same with a radius that is not exact in binary: float32(0.1) on an axis is out
    pts2 = np.array([[0, 0, 0], [0.1, 0, 0], [0, np.nextafter(F(0.1), F(0)), 0]], F)
    assert ball_query(pts2, pts2[:1], 0.1, 3).tolist() == [[0, 2, 0]]


def test_ball_pads_with_first_hit_not_centroid():
    pts = np.array([[5, 5, 5], [0.05, 0, 0], [3, 3, 3], [0, 0, 0], [0, 0.05, 0]], F)
    assert ball_query(pts, pts[[3]], 0.1, 6).tolist() == [[1, 3, 4, 1, 1, 1]]
    assert ball_query(pts, pts[[3]], 0.1, 2).tolist() == [[1, 3]]
    assert ball_query(pts, pts[[0]], 0.1, 3).tolist() == [[0, 0, 0]]


def test_ball_query_empty_ball_is_an_error():
    pts = np.zeros((4, 3), F)
    with pytest.raises(InvalidInput):
        ball_query(pts, np.ones((1, 3), F), 0.1, 2)


def test_three_nn_ties_and_coincident_point():
    cen = np.array([[0, 1, 0], [1, 0, 0], [0, -1, 0], [-1, 0, 0]], F)
    pts = np.array([[0, 0, 0], [0, 1, 0], [0.5, 0.5, 0]], F)
    idx, w = three_nn(pts, cen)
    assert idx.tolist() == [[0, 1, 2], [0, 1, 3], [0, 1, 2]]
    np.testing.assert_allclose(w[0], [1 / 3] * 3, atol=1e-6)
    assert w[1, 0] > 1 - 1e-6  # d2 = 0 -> weight 1 / 1e-10 dominates
    np.testing.assert_allclose(w.sum(1), 1, atol=1e-6)
    want_idx, want_w = ref_three_nn(pts, cen)
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_allclose(w, want_w, rtol=0, atol=1e-6)


def test_group_on_grid_with_many_ties():
    g = np.arange(8, dtype=F) * F(0.125) - F(0.5)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    assert_matches_ref(pts, GroupingParams(num_centroids=40, radii=(0.125, 0.25, 0.5)))


# --- randomised -----------------------------------------------------------------------------------
RADII = [0.1, 0.125, 0.25, 0.3, 0.5]


@st.composite
def small_case(draw):
    s = draw(st.integers(1, 8))
    n = draw(st.integers(max(s, 3), 40))
    # a coarse exact grid makes duplicates, ties and on-radius points
    grid = st.integers(-4, 4).map(lambda i: i * 0.125)
    vals = grid if draw(st.booleans()) else st.floats(-1, 1, width=32)
    pts = np.array(draw(st.lists(st.tuples(vals, vals, vals), min_size=n, max_size=n)), F)
    m = draw(st.integers(1, 3))
    radii = tuple(draw(st.lists(st.sampled_from(RADII), min_size=m, max_size=m)))
    samples = tuple(draw(st.lists(st.integers(1, 8), min_size=m, max_size=m)))
    k = draw(st.integers(1, min(3, s)))
    return pts, GroupingParams(num_centroids=s, radii=radii, samples=samples, num_interp=k)


@settings(max_examples=60, deadline=None)
@given(small_case())
def test_group_matches_reference_on_random_small_clouds(case):
    assert_matches_ref(*case)


# --- batch and contract ---------------------------------------------------------------------------
def test_group_batch_stacks_group_and_follows_contract():
    pts = np.stack([cloud(10, 300), cloud(11, 300)])
    out = group_batch(pts, SMALL)
    assert tuple(out) == CONTRACT_INPUTS
    shapes = {
        "points": ((2, 300, 3), np.float32),
        "centroid_idx": ((2, 48), np.int64),
        "group_idx_r1": ((2, 48, 16), np.int64),
        "group_idx_r2": ((2, 48, 32), np.int64),
        "group_idx_r3": ((2, 48, 64), np.int64),
        "interp_idx": ((2, 300, 3), np.int64),
        "interp_weight": ((2, 300, 3), np.float32),
    }
    for name, (shape, dtype) in shapes.items():
        assert out[name].shape == shape and out[name].dtype == dtype, name
        assert out[name].flags.c_contiguous, name
    for b in range(2):
        g = group(pts[b], SMALL)
        np.testing.assert_array_equal(out["points"][b], pts[b])
        np.testing.assert_array_equal(out["centroid_idx"][b], g.centroid_idx)
        for i in range(3):
            np.testing.assert_array_equal(out[f"group_idx_r{i + 1}"][b], g.group_idx[i])
        np.testing.assert_array_equal(out["interp_idx"][b], g.interp_idx)
        np.testing.assert_array_equal(out["interp_weight"][b], g.interp_weight)
    assert out["centroid_idx"][:, 0].tolist() == [0, 0]


def test_group_is_deterministic_and_does_not_touch_input():
    pts = cloud(12, 300)
    before = pts.copy()
    a, b = group(pts, SMALL), group(pts, SMALL)
    np.testing.assert_array_equal(pts, before)
    for x, y in zip(a.group_idx, b.group_idx, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.interp_weight, b.interp_weight)


# --- validation -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("points", "error"),
    [
        (np.zeros((300, 2), F), InvalidInput),
        (np.zeros((300, 3), np.float64), InvalidInput),
        (np.zeros((0, 3), F), InvalidInput),
        ([[0.0, 0.0, 0.0]] * 300, InvalidInput),
        (np.full((300, 3), np.nan, F), NonFiniteValues),
        (np.full((300, 3), 1e30, F), InvalidInput),
        (np.zeros((47, 3), F), TooFewPoints),
    ],
)
def test_group_rejects_bad_clouds(points, error):
    with pytest.raises(error):
        group(points, SMALL)


def test_group_batch_rejects_bad_shapes():
    for bad in (np.zeros((300, 3), F), np.zeros((0, 300, 3), F), np.zeros((2, 300, 4), F)):
        with pytest.raises(InvalidInput):
            group_batch(bad, SMALL)


def test_primitives_reject_bad_arguments():
    pts = cloud(13, 50)
    with pytest.raises(TooFewPoints):
        farthest_point_sample(pts, 51)
    with pytest.raises(InvalidInput):
        ball_query(pts, pts[:2], -0.1, 4)
    with pytest.raises(InvalidInput):
        ball_query(pts, pts[:2], 0.1, 0)
    with pytest.raises(InvalidInput):
        three_nn(pts, pts[:2], 3)


def test_params_are_checked():
    with pytest.raises(ValueError):
        GroupingParams(radii=(0.1, 0.2), samples=(16,))
    with pytest.raises(ValueError):
        GroupingParams(num_centroids=2, num_interp=3)
    with pytest.raises(ValueError):
        GroupingParams(radii=(0.0,), samples=(4,))
