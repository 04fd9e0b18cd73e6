"""Raw LiDAR scan (metres) -> benchmark-style PCAN submap: 4096 points, normalised into [-1, 1]^3.

Steps, as the PointNetVLAD/PCAN benchmark built its submaps (see design/PCAN.md, "Input"):
crop around the origin, remove the ground plane (RANSAC, 0.5 m inlier distance), voxel-grid
average downsampling with a searched leaf size, random fill to exactly ``num_points``, then
normalise (centroid to 0, mean distance to the centroid 0.5, all coordinates negated), drop what
falls outside [-1, 1]^3 and refill from the kept points. An already prepared submap passes through.
Off by default, ``height_std_min`` then stretches the height of a flat cloud (``stretch_height``).

Where we differ from plain RANSAC, on evidence from the DH3D Oxford submaps (ground 10-30% of the
points): hypotheses must be near horizontal, half are drawn from the lowest point of each xy cell,
points below a candidate count against it, and the best few are refined (LO-RANSAC). Plain
max-inlier RANSAC picked a facade or a slab at +2..+5 m on most of those submaps. The leaf size
is bisected over the benchmark's 0.025 m grid instead of walked.

Every kept point remembers the input point it stands for (``kept_index``) and every input point
its nearest kept point (``input_to_kept``), so attention can be mapped back onto the input.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from service.errors import EmptyCloud, InvalidInput, NonFiniteValues, TooFewPoints

logger = logging.getLogger(__name__)

GROUND_METHODS = ("ransac", "ransac_tiles", "none")
# Leaf sizes are searched on the grid leaf_start + k * leaf_step; this bounds the upward search.
_MAX_LEAF_M = 1.0e4
# Grids of at most this many cells are counted with a dense array of flags (16 MiB) in one pass;
# larger ones (tiny leaves, kilometre-wide clouds) go through the sort as before.
_DENSE_CELLS = 1 << 24
_JIT = {"cache": True, "nogil": True}


@dataclass(frozen=True)
class PreprocessParams:
    """Preprocessing parameters; the defaults fit a 20-25 m submap around the sensor / origin.

    The crop is ``crop_radius_m`` (xy, off by default) and ``crop_box_m`` (on by default: x, y
    +-25 m, z -5..20 m); both apply when both are set. An exported model records these values in
    its manifest's ``preprocess`` block, which the service applies (``service/factory.py``).
    """

    num_points: int = 4096
    # xy radius around the origin (None = off); applied together with the box when both are set
    crop_radius_m: float | None = None
    # xmin, xmax, ymin, ymax, zmin, zmax in metres; keeps DH3D Oxford submaps whole (z -4.3..14.2)
    crop_box_m: tuple[float, float, float, float, float, float] | None = (
        -25.0,
        25.0,
        -25.0,
        25.0,
        -5.0,
        20.0,
    )
    # "ransac": one plane, as the benchmark; "ransac_tiles": one plane per xy tile (curved roads)
    ground: str = "ransac"
    ground_threshold_m: float = 0.5
    ransac_iterations: int = 500
    # RANSAC variant (see fit_ground_plane); None / 0 / None gives plain max-inlier RANSAC:
    ground_max_tilt_deg: float | None = 10.0  # accept only planes within this angle of horizontal
    ground_below_penalty: float = 1.0  # score = inliers - penalty * points below the plane
    ground_seed_cell_m: float | None = 2.0  # half the hypotheses from the lowest point per xy cell
    ransac_score_points: int = 5000  # hypotheses scored on this many random points
    ground_tile_m: float = 10.0  # "ransac_tiles": tile side
    ground_tile_max_offset_m: float = 2.0  # a tile plane this far from the global one is refused
    leaf_start_m: float = 1.0
    leaf_step_m: float = 0.025
    min_points: int = 1024
    mean_radius: float = 0.5
    flip_sign: bool = True
    # None (the benchmark's isotropic normalisation) or a floor on the prepared cloud's height
    # spread: when the std of the normalised z is below it, z is stretched up to it (capped so
    # every point stays inside [-1, 1]); for sweeps whose field of view is flat (an HDL-64's
    # +2 degrees up); off by default, and a prepared submap passes through untouched
    height_std_min: float | None = None
    kdtree_workers: int = 1  # threads for the input -> nearest kept point query (-1 = all cores)

    def __post_init__(self) -> None:
        """Reject configurations that cannot work (a programming error, not bad input)."""
        if self.num_points < 1:
            raise ValueError(f"num_points must be >= 1, got {self.num_points}")
        if self.min_points < 1:
            raise ValueError(f"min_points must be >= 1, got {self.min_points}")
        if self.ground not in GROUND_METHODS:
            raise ValueError(f"ground must be one of {GROUND_METHODS}, got {self.ground!r}")
        if self.ground_threshold_m <= 0 or self.ransac_iterations < 1:
            raise ValueError("ground_threshold_m must be > 0 and ransac_iterations >= 1")
        if self.leaf_step_m <= 0 or self.leaf_start_m < self.leaf_step_m:
            raise ValueError("need leaf_step_m > 0 and leaf_start_m >= leaf_step_m")
        if self.mean_radius <= 0 or self.mean_radius >= 1:
            raise ValueError(f"mean_radius must be in (0, 1), got {self.mean_radius}")
        if self.height_std_min is not None and not 0 < self.height_std_min < 1:
            raise ValueError(f"height_std_min must be in (0, 1), got {self.height_std_min}")
        if self.crop_radius_m is not None and self.crop_radius_m <= 0:
            raise ValueError(f"crop_radius_m must be > 0, got {self.crop_radius_m}")
        if self.crop_box_m is not None:
            b = self.crop_box_m
            if len(b) != 6 or b[0] >= b[1] or b[2] >= b[3] or b[4] >= b[5]:
                raise ValueError(f"crop_box_m must be (xmin, xmax, ymin, ymax, zmin, zmax): {b}")

    @classmethod
    def benchmark_strict(cls) -> PreprocessParams:
        """Parameters with the benchmark's rejection rule: at least 4096 non-ground points."""
        return cls(min_points=4096)


@dataclass(frozen=True)
class Prepared:
    """A prepared submap and the bookkeeping that maps it back onto the input cloud.

    ``input_to_kept`` (a nearest-neighbour query of every input point, most of the time of a raw
    scan's preprocessing) is computed on first access: only answers with per-input attention
    need it.
    """

    points: NDArray[np.float32]  # (num_points, 3), normalised, inside [-1,1]^3
    kept_index: NDArray[np.int64]  # (num_points,) index into the input cloud of each kept point
    # (M,) nearest kept point (0..num_points-1) of every input point, or a function computing it
    input_to_kept_source: NDArray[np.int64] | Callable[[], NDArray[np.int64]]
    was_prepared: bool  # True when passed through untouched
    stats: dict[str, float | int]
    # normalisation used: input = sign * points * scale + centroid (identity on pass-through)
    centroid: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0
    flip_sign: bool = False
    z_gain: float = 1.0  # the height stretch applied after normalising (height_std_min)

    @cached_property
    def input_to_kept(self) -> NDArray[np.int64]:
        """(M,) nearest kept point (0..num_points-1) of every input point."""
        src = self.input_to_kept_source
        return src() if callable(src) else src

    def to_input_frame(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """(K, 3) normalised points -> (K, 3) points in the input frame (metres)."""
        return denormalise(points, self.centroid, self.scale, self.flip_sign, self.z_gain)


# --- validation -----------------------------------------------------------------------------------
def _as_xyz(xyz: NDArray) -> NDArray[np.float64]:
    """Validate an (M, >=3) float cloud and return its xyz columns as (M, 3) float64."""
    a = np.asarray(xyz)
    if a.ndim != 2 or a.shape[1] < 3:
        raise InvalidInput(f"point cloud must have shape (M, 3) or (M, >=3), got {a.shape}")
    if a.shape[0] == 0:
        raise EmptyCloud("point cloud has no points")
    if not np.issubdtype(a.dtype, np.floating):
        raise InvalidInput(f"point coordinates must be floating point, got dtype {a.dtype}")
    out = np.ascontiguousarray(a[:, :3], dtype=np.float64)
    finite = np.isfinite(out).all(axis=1)
    if not finite.all():
        bad = int((~finite).sum())
        raise NonFiniteValues(f"{bad} of {len(out)} points have NaN or infinite coordinates")
    return out


def is_prepared(xyz: NDArray, num_points: int = 4096) -> bool:
    """True when ``xyz`` (M, >=3) is a prepared submap: num_points finite points in [-1, 1]^3."""
    a = np.asarray(xyz)
    if a.ndim != 2 or a.shape[0] != num_points or a.shape[1] < 3:
        return False
    if not np.issubdtype(a.dtype, np.floating):
        return False
    p = a[:, :3]
    return bool(np.isfinite(p).all() and (np.abs(p) <= 1.0).all())


# --- compiled kernels -----------------------------------------------------------------------------
# One pass over the points each, in index order, with the float64 operations of the NumPy code they
# replace (no fastmath): the same cells, voxels, counts and ties, bit for bit.
@numba.njit(**_JIT)
def _cells(xyz, cell, ndim):
    """floor(xyz[:, :ndim] / cell) - its minimum -> ((M, ndim) int64, dims (ndim,), cell count).

    The count is a float (it can exceed int64 for absurd extents).
    """
    m = xyz.shape[0]
    ijk = np.empty((m, ndim), np.int64)
    lo = np.empty(ndim, np.int64)
    hi = np.empty(ndim, np.int64)
    for a in range(ndim):
        lo[a] = np.iinfo(np.int64).max
        hi[a] = np.iinfo(np.int64).min
    for i in range(m):
        for a in range(ndim):
            v = np.int64(np.floor(xyz[i, a] / cell))
            ijk[i, a] = v
            lo[a] = min(lo[a], v)
            hi[a] = max(hi[a], v)
    dims = np.empty(ndim, np.int64)
    n_cells = 1.0
    for a in range(ndim):
        dims[a] = hi[a] - lo[a] + 1
        n_cells *= float(dims[a])
        for i in range(m):
            ijk[i, a] -= lo[a]
    return ijk, dims, n_cells


@numba.njit(**_JIT)
def _voxel_keys(ijk, dims):
    """(M, 3) cell indices -> (M,) keys ordered by (i, j, k), as the NumPy code computed them."""
    keys = np.empty(ijk.shape[0], np.int64)
    for i in range(ijk.shape[0]):
        keys[i] = (ijk[i, 0] * dims[1] + ijk[i, 1]) * dims[2] + ijk[i, 2]
    return keys


@numba.njit(**_JIT)
def _count_dense(keys, n_cells) -> int:
    """Distinct keys in [0, n_cells), by flags."""
    seen = np.zeros(n_cells, np.uint8)
    n = 0
    for k in keys:
        if seen[k] == 0:
            seen[k] = 1
            n += 1
    return n


@numba.njit(**_JIT)
def _rank_dense(keys, n_cells):
    """keys -> (rank of each key among the distinct keys, ascending (M,), distinct count)."""
    rank = np.full(n_cells, -1, np.int64)
    for k in keys:
        rank[k] = 0
    n = 0
    for c in range(n_cells):
        if rank[c] == 0:
            rank[c] = n
            n += 1
    ids = np.empty(len(keys), np.int64)
    for i in range(len(keys)):
        ids[i] = rank[keys[i]]
    return ids, n


@numba.njit(**_JIT)
def _voxel_means_and_reps(p, ids, v):
    """Voxel means (V, 3) (sums in index order, as bincount) and each voxel's point nearest to
    its mean (V,), the lowest index among equal squared distances."""
    sums = np.zeros((v, 3), np.float64)
    counts = np.zeros(v, np.float64)
    for i in range(len(ids)):
        c = ids[i]
        counts[c] += 1.0
        for a in range(3):
            sums[c, a] += p[i, a]
    for c in range(v):
        for a in range(3):
            sums[c, a] /= counts[c]
    rep = np.full(v, -1, np.int64)
    best = np.empty(v, np.float64)
    for i in range(len(ids)):
        c = ids[i]
        dx = p[i, 0] - sums[c, 0]
        dy = p[i, 1] - sums[c, 1]
        dz = p[i, 2] - sums[c, 2]
        d2 = (dx * dx + dy * dy) + dz * dz
        if rep[c] < 0 or d2 < best[c]:
            rep[c] = i
            best[c] = d2
    return sums, rep


@numba.njit(**_JIT)
def _lowest_dense(key, z, n_cells):
    """Per occupied cell (ascending key) the point of smallest z, the lowest index on ties."""
    best = np.full(n_cells, -1, np.int64)
    for i in range(len(key)):
        c = key[i]
        if best[c] < 0 or z[i] < z[best[c]]:
            best[c] = i
    n = 0
    for c in range(n_cells):
        if best[c] >= 0:
            n += 1
    out = np.empty(n, np.int64)
    n = 0
    for c in range(n_cells):
        if best[c] >= 0:
            out[n] = best[c]
            n += 1
    return out


@numba.njit(**_JIT)
def _band_counts(mm, d, thr, neg_thr, inl, below) -> None:
    """Column counts of x = mm (P, H) + d (H,) in float32: inl += |x| <= thr, below += x < -thr."""
    for i in range(mm.shape[0]):
        row = mm[i]
        for j in range(mm.shape[1]):
            x = row[j] + d[j]
            inl[j] += abs(x) <= thr
            below[j] += x < neg_thr


# --- steps ----------------------------------------------------------------------------------------
def crop(
    xyz: NDArray[np.float64],
    radius_m: float | None,
    box_m: tuple[float, float, float, float, float, float] | None,
) -> NDArray[np.bool_]:
    """(M, 3) -> (M,) mask of points inside the xy radius and the box (each optional)."""
    keep = np.ones(len(xyz), dtype=bool)
    if radius_m is not None:
        keep &= xyz[:, 0] ** 2 + xyz[:, 1] ** 2 <= radius_m**2
    if box_m is not None:
        x0, x1, y0, y1, z0, z1 = box_m
        keep &= (xyz[:, 0] >= x0) & (xyz[:, 0] <= x1)
        keep &= (xyz[:, 1] >= y0) & (xyz[:, 1] <= y1)
        keep &= (xyz[:, 2] >= z0) & (xyz[:, 2] <= z1)
    return keep


def _plane_score(
    xyz: NDArray[np.float64],
    normal: NDArray[np.float64],
    d: NDArray[np.float64],
    threshold_m: float,
    below_penalty: float,
) -> NDArray[np.float64]:
    """(P, 3) points, (H, 3) unit normals, (H,) offsets -> (H,) inliers - penalty * points below."""
    # float32 is plenty for counting points in a 0.5 m band and halves the memory traffic
    x32, n32, d32 = (np.asarray(a, dtype=np.float32) for a in (xyz, normal, d))
    # the band test in float32 against float32(threshold), as NumPy compares a float32 array
    thr = np.float32(threshold_m)
    inl = np.zeros(len(normal), np.int64)
    below = np.zeros(len(normal), np.int64)
    chunk = max(1, 2_000_000 // max(1, len(xyz)))  # bound the (points x hypotheses) block
    for s in range(0, len(normal), chunk):
        mm = x32 @ n32[s : s + chunk].T
        _band_counts(mm, d32[s : s + chunk], thr, -thr, inl[s : s + chunk], below[s : s + chunk])
    return inl - below_penalty * below


def _lowest_per_cell(xyz: NDArray[np.float64], cell_m: float) -> NDArray[np.int64]:
    """(M, 3) -> indices of the lowest point in each occupied xy cell of side ``cell_m``."""
    ij, dims, n_cells = _cells(xyz, float(cell_m), 2)
    key = ij[:, 0] * dims[1] + ij[:, 1]
    z = xyz[:, 2] - xyz[:, 2].min()
    if n_cells <= _DENSE_CELLS:
        # the sort key below orders by cell, then by its float z + cell offset, which orders
        # like z itself within a cell (rounding can only make neighbours equal)
        return _lowest_dense(key, key * (z.max() + 1.0) + z, int(n_cells))
    order = np.argsort(key * (z.max() + 1.0) + z, kind="stable")  # by cell, then height
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return order[first].astype(np.int64)


def fit_ground_plane(
    xyz: NDArray[np.floating],
    threshold_m: float,
    iterations: int,
    rng: np.random.Generator,
    *,
    max_tilt_deg: float | None = 10.0,
    below_penalty: float = 1.0,
    seed_cell_m: float | None = 2.0,
    score_points: int = 5000,
    lo_candidates: int = 5,
    lo_iterations: int = 3,
) -> tuple[NDArray[np.float64] | None, NDArray[np.bool_]]:
    """RANSAC ground plane of (M, 3) -> (plane [a, b, c, d] (4,) or None, inlier mask (M,)).

    The plane has a unit normal with c >= 0 (points up) and inliers are within ``threshold_m``.
    With ``max_tilt_deg=None, below_penalty=0, seed_cell_m=None`` this is plain max-inlier RANSAC.
    """
    p = np.asarray(xyz, dtype=np.float64)
    m = len(p)
    if m < 3:
        return None, np.zeros(m, dtype=bool)
    # Hypotheses are scored on a random subset (support ratios need only a few thousand points);
    # the few best are refined and compared on a 4x larger one; inliers are taken on all points.
    sub = p if m <= score_points else p[rng.choice(m, score_points, replace=False)]

    # All hypotheses at once: 3 random points each, normal by cross product. Half of them draw
    # from the lowest point of each xy cell: in a street scene those are mostly ground, while a
    # uniform triple is all-ground with probability (ground fraction)^3, under 1% on the DH3D
    # Oxford submaps where the ground is 10-30% of the points.
    pool = _lowest_per_cell(p, seed_cell_m) if seed_cell_m else np.arange(m)
    n_low = iterations // 2 if len(pool) >= 3 else 0
    tri = np.concatenate(
        [
            p[pool[rng.integers(0, len(pool), size=(n_low, 3))]],
            p[rng.integers(0, m, size=(iterations - n_low, 3))],
        ]
    )
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normal, axis=1)
    ok = norm > 1e-9  # drop degenerate (collinear / repeated) samples
    normal[ok] /= norm[ok, None]
    normal[normal[:, 2] < 0] *= -1.0
    # Ground is near horizontal; unconstrained, a building facade wins on some Oxford submaps.
    cos_tilt = -1.0 if max_tilt_deg is None else float(np.cos(np.deg2rad(max_tilt_deg)))
    ok &= normal[:, 2] >= cos_tilt
    normal, d = normal[ok], -np.einsum("ij,ij->i", normal[ok], tri[ok, 0])
    if len(normal) == 0:
        return None, np.zeros(m, dtype=bool)
    # A LiDAR sees nothing below the ground, so points below a candidate count against it: on
    # some accumulated submaps a slab of walls / vegetation at +3 m outnumbers the road surface.
    score = _plane_score(sub, normal, d, threshold_m, below_penalty)

    # Local optimisation (LO-RANSAC): least-squares refits of the best few hypotheses on their
    # inliers, kept while the score (on a larger subset) improves; accumulated ground is gently
    # curved and 3-point hypotheses are noisy.
    lo = p if m <= 4 * score_points else p[rng.choice(m, 4 * score_points, replace=False)]
    refined: list[tuple[float, NDArray[np.float64]]] = []
    for h in np.argsort(-score, kind="stable")[:lo_candidates]:
        plane = np.append(normal[h], d[h])
        s_plane = _plane_score(lo, plane[None, :3], plane[3:], threshold_m, below_penalty)[0]
        for _ in range(lo_iterations):
            inl = np.abs(lo @ plane[:3] + plane[3]) <= threshold_m
            if inl.sum() < 3:
                break
            c = lo[inl].mean(axis=0)
            n = np.linalg.svd(lo[inl] - c, full_matrices=False)[2][-1]
            n = -n if n[2] < 0 else n
            refit = np.append(n, -n @ c)
            s_refit = _plane_score(lo, refit[None, :3], refit[3:], threshold_m, below_penalty)[0]
            if n[2] < cos_tilt or s_refit <= s_plane:
                break
            plane, s_plane = refit, s_refit
        refined.append((float(s_plane), plane))
    best_plane = max(refined, key=lambda t: t[0])[1]  # first of equals: stable for a seed
    return best_plane, np.abs(p @ best_plane[:3] + best_plane[3]) <= threshold_m


def remove_ground(
    xyz: NDArray[np.floating],
    threshold_m: float,
    iterations: int,
    rng: np.random.Generator,
    *,
    max_tilt_deg: float | None = 10.0,
    below_penalty: float = 1.0,
    seed_cell_m: float | None = 2.0,
    score_points: int = 5000,
) -> NDArray[np.bool_]:
    """(M, 3) -> (M,) mask of NON-ground points (outside the ground plane's inlier band)."""
    _, inliers = fit_ground_plane(
        xyz,
        threshold_m,
        iterations,
        rng,
        max_tilt_deg=max_tilt_deg,
        below_penalty=below_penalty,
        seed_cell_m=seed_cell_m,
        score_points=score_points,
    )
    return ~inliers


def fit_ground_tiles(
    xyz: NDArray[np.floating],
    params: PreprocessParams,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64] | None, NDArray[np.bool_], int]:
    """(M, 3) -> (global plane (4,) or None, ground mask (M,), tiles with their own plane).

    A single plane misses parts of a crowned or bending road (KITTI); here every xy tile gets its
    own plane, kept only when it lies within ``ground_tile_max_offset_m`` of the global plane at
    the tile centre, so a tile without visible road falls back to the global plane.
    """
    p = np.asarray(xyz, dtype=np.float64)

    def fit(q: NDArray[np.float64]) -> tuple[NDArray[np.float64] | None, NDArray[np.bool_]]:
        return fit_ground_plane(
            q,
            params.ground_threshold_m,
            params.ransac_iterations,
            rng,
            max_tilt_deg=params.ground_max_tilt_deg,
            below_penalty=params.ground_below_penalty,
            seed_cell_m=params.ground_seed_cell_m,
            score_points=params.ransac_score_points,
        )

    plane, ground = fit(p)
    if plane is None:
        return None, ground, 0
    tile = np.floor(p[:, :2] / params.ground_tile_m).astype(np.int64)
    _, tile_id = np.unique(tile, axis=0, return_inverse=True)
    tile_id = tile_id.reshape(-1)
    n_local = 0
    for t in range(int(tile_id.max()) + 1):
        idx = np.flatnonzero(tile_id == t)
        if len(idx) < 200:  # too few points for a trustworthy plane of its own
            continue
        local, local_in = fit(p[idx])
        if local is None:
            continue
        cx, cy = p[idx, :2].mean(axis=0)
        z_local = -(local[0] * cx + local[1] * cy + local[3]) / local[2]
        z_global = -(plane[0] * cx + plane[1] * cy + plane[3]) / plane[2]
        if abs(z_local - z_global) <= params.ground_tile_max_offset_m:
            ground[idx] = local_in
            n_local += 1
    return plane, ground, n_local


def _voxel_ids(xyz: NDArray[np.float64], leaf_m: float) -> tuple[NDArray[np.int64], int]:
    """(M, 3) -> (voxel id per point (M,), voxel count); ids ordered by (i, j, k) voxel index."""
    ijk, dims, n_cells = _cells(xyz, float(leaf_m), 3)  # grid anchored at 0, like PCL's
    keys = _voxel_keys(ijk, dims)
    if n_cells <= _DENSE_CELLS:
        return _rank_dense(keys, int(n_cells))
    uniq, inverse = np.unique(keys, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64), len(uniq)


def count_voxels(xyz: NDArray[np.float64], leaf_m: float) -> int:
    """Number of occupied voxels of (M, 3) at leaf size ``leaf_m``."""
    ijk, dims, n_cells = _cells(xyz, float(leaf_m), 3)
    keys = _voxel_keys(ijk, dims)
    if n_cells <= _DENSE_CELLS:
        return int(_count_dense(keys, int(n_cells)))
    keys.sort()
    return int(1 + np.count_nonzero(keys[1:] != keys[:-1]))


def voxel_downsample(
    xyz: NDArray[np.floating], leaf_m: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """(M, 3) -> (voxel mean points (V, 3), representative input index (V,)).

    The representative of a voxel is the input point nearest to the voxel's mean (lowest index on
    ties), so attention on a voxel maps onto a real input point.
    """
    p = np.ascontiguousarray(xyz, dtype=np.float64)
    ids, v = _voxel_ids(p, leaf_m)
    return _voxel_means_and_reps(p, ids, v)


def search_leaf_size(
    xyz: NDArray[np.float64], target: int, leaf_start_m: float = 1.0, leaf_step_m: float = 0.025
) -> tuple[float, int]:
    """Largest leaf on the grid leaf_start + k * step giving >= target voxels -> (leaf, n_voxels).

    The benchmark walked this grid in 0.025 m steps from ~1 m until the count crossed the target;
    bisection over the same grid finds the same crossing when the count falls monotonically with
    the leaf size (it nearly does), in ~log2 steps instead of tens. When even the smallest grid
    leaf gives fewer than ``target`` voxels, that leaf and its count are returned.
    """

    def leaf(k: int) -> float:
        return leaf_start_m + k * leaf_step_m

    k_min = -int(np.floor((leaf_start_m - leaf_step_m) / leaf_step_m + 1e-9))  # leaf >= step
    cache: dict[int, int] = {}

    def count(k: int) -> int:
        if k not in cache:
            cache[k] = count_voxels(xyz, leaf(k))
        return cache[k]

    # Bracket the crossing: lo has >= target voxels, hi has fewer.
    if count(0) >= target:
        lo, step = 0, 1
        while True:
            hi = lo + step
            if count(hi) < target or leaf(hi) > _MAX_LEAF_M:
                break
            lo, step = hi, step * 2
    else:
        hi, step = 0, 1
        while True:
            lo = max(hi - step, k_min)
            if count(lo) >= target:
                break
            if lo == k_min:
                return leaf(k_min), count(k_min)
            hi, step = lo, step * 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if count(mid) >= target:
            lo = mid
        else:
            hi = mid
    return leaf(lo), count(lo)


def normalise(
    xyz: NDArray[np.floating], mean_radius: float = 0.5, flip_sign: bool = True
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """(N, 3) -> (normalised (N, 3), centroid (3,), scale): mean distance to centroid = mean_radius.

    normalised = sign * (xyz - centroid) / scale with sign = -1 when ``flip_sign`` (the released
    benchmark code negates all coordinates).
    """
    p = np.asarray(xyz, dtype=np.float64)
    centroid = p.mean(axis=0)
    centred = p - centroid
    mean_dist = float(np.linalg.norm(centred, axis=1).mean())
    if mean_dist <= 0.0:
        raise InvalidInput("point cloud is degenerate: all kept points coincide")
    scale = mean_dist / mean_radius
    sign = -1.0 if flip_sign else 1.0
    return sign * centred / scale, centroid, scale


def denormalise(
    points: NDArray[np.floating],
    centroid: NDArray[np.floating],
    scale: float,
    flip_sign: bool = True,
    z_gain: float = 1.0,
) -> NDArray[np.float64]:
    """Inverse of ``normalise`` (and of ``stretch_height``'s ``z_gain``): (N, 3) normalised
    points -> (N, 3) in the input frame (metres)."""
    sign = -1.0 if flip_sign else 1.0
    p = np.array(points, dtype=np.float64)
    p[:, 2] /= z_gain
    return sign * p * scale + np.asarray(centroid, np.float64)


def stretch_height(
    points: NDArray[np.floating], std_min: float
) -> tuple[NDArray[np.float64], float]:
    """(N, 3) normalised points -> (points with z stretched, gain >= 1).

    When the std of z is below ``std_min``, z is multiplied by std_min / std, at most by what
    keeps max |z| <= 1; otherwise (or for a cloud of one height) nothing changes. A function of
    the prepared points alone, so a stored prepared submap can be given it afterwards.
    """
    p = np.array(points, dtype=np.float64)
    std = float(p[:, 2].std())
    top = float(np.abs(p[:, 2]).max())
    if std <= 0.0 or std >= std_min:
        return p, 1.0
    gain = min(std_min / std, 1.0 / top)
    p[:, 2] = np.clip(p[:, 2] * gain, -1.0, 1.0)  # the clip only absorbs rounding at the cap
    return p, gain


def _fill(n_have: int, target: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices (target,) into n_have items: a sorted random subset, or all plus random repeats."""
    if n_have >= target:
        return np.sort(rng.choice(n_have, target, replace=False)).astype(np.int64)
    extra = rng.integers(0, n_have, size=target - n_have)
    return np.concatenate([np.arange(n_have), extra]).astype(np.int64)


def _nearest_kept(
    xyz: NDArray[np.float64], kept: NDArray[np.float64], src: NDArray[np.int64], workers: int = 1
) -> NDArray[np.int64]:
    """(M, 3) input, (N, 3) kept points with source ids (N,) -> (M,) index of nearest kept point.

    Repeated kept points (random fill) all share one source; the first occurrence is returned.
    """
    _, first = np.unique(src, return_index=True)
    tree = cKDTree(kept[first])
    _, nn = tree.query(xyz, k=1, workers=workers)
    return first[nn].astype(np.int64)


# --- orchestration --------------------------------------------------------------------------------
def _pass_through(xyz: NDArray, num_points: int) -> Prepared:
    """Prepared submap (num_points, >=3) -> Prepared with identity bookkeeping."""
    points = np.ascontiguousarray(np.asarray(xyz)[:, :3], dtype=np.float32)
    idx = np.arange(num_points, dtype=np.int64)
    stats: dict[str, float | int] = {
        "n_input": num_points,
        "n_after_crop": num_points,
        "n_ground_removed": 0,
        "ground_fraction": 0.0,
        "n_after_ground": num_points,
        "leaf_size_m": 0.0,
        "n_voxels": num_points,
        "n_filled": 0,
        "n_clipped": 0,
        "centroid_x": 0.0,
        "centroid_y": 0.0,
        "centroid_z": 0.0,
        "scale": 1.0,
        "n_output": num_points,
    }
    return Prepared(points, idx, idx.copy(), True, stats)


def _require_prepared(xyz: NDArray, n_target: int) -> None:
    """``prepared=True``: refuse anything but n_target finite points inside [-1, 1]^3."""
    if not is_prepared(xyz, n_target):
        shape = getattr(xyz, "shape", None)
        raise InvalidInput(
            f"prepared=True needs exactly {n_target} finite points inside [-1, 1]^3; "
            f"got shape {shape}",
            field="prepared",
        )


def _crop_step(
    p: NDArray[np.float64], params: PreprocessParams, stats: dict[str, float | int]
) -> NDArray[np.int64]:
    """Step 1: (M, 3) float64 input -> (C,) int64 indices of the points inside the crop."""
    crop_idx = np.flatnonzero(crop(p, params.crop_radius_m, params.crop_box_m))
    stats["n_after_crop"] = len(crop_idx)
    if len(crop_idx) < params.min_points:
        raise TooFewPoints(
            f"{len(crop_idx)} of {len(p)} points inside the crop; need at least "
            f"{params.min_points}{_far_hint(p, params)}",
        )
    return crop_idx


def _far_hint(p: NDArray[np.float64], params: PreprocessParams) -> str:
    """Why a crop may be empty: the cloud lies far from its origin (map or UTM coordinates)."""
    if not len(p):
        return ""
    box = params.crop_box_m
    radius = params.crop_radius_m or (max(abs(v) for v in box[:4]) if box else 0.0)
    median = float(np.median(np.linalg.norm(p[:, :2], axis=1)))
    if not radius or median <= 3 * radius:
        return ""
    return (
        f" (the points lie a median {median:,.0f} m from (0, 0): the crop is centred on the "
        "sensor, so send the cloud in the sensor's frame; a cloud in map or UTM coordinates "
        "must have the sensor's position subtracted)"
    )


def _ground_fit(
    p: NDArray[np.float64],
    crop_idx: NDArray[np.int64],
    params: PreprocessParams,
    rng: np.random.Generator,
    stats: dict[str, float | int],
) -> tuple[NDArray[np.float64] | None, NDArray[np.bool_] | None]:
    """The cropped points' ground: (plane (4,) or None, (C,) bool ground mask or None).

    The mask is None only for ``ground="none"``; a failed fit gives plane None and its mask.
    """
    if params.ground == "ransac":
        return fit_ground_plane(
            p[crop_idx],
            params.ground_threshold_m,
            params.ransac_iterations,
            rng,
            max_tilt_deg=params.ground_max_tilt_deg,
            below_penalty=params.ground_below_penalty,
            seed_cell_m=params.ground_seed_cell_m,
            score_points=params.ransac_score_points,
        )
    if params.ground == "ransac_tiles":
        plane, ground, n_local = fit_ground_tiles(p[crop_idx], params, rng)
        stats["n_ground_tiles"] = n_local
        return plane, ground
    return None, None


def _ground_step(
    p: NDArray[np.float64],
    crop_idx: NDArray[np.int64],
    params: PreprocessParams,
    rng: np.random.Generator,
    stats: dict[str, float | int],
) -> NDArray[np.int64]:
    """Step 2: (C,) cropped indices -> (K,) int64 indices of the non-ground points."""
    plane, ground = _ground_fit(p, crop_idx, params, rng, stats)
    keep_idx = crop_idx if ground is None else crop_idx[~ground]
    n_ground = len(crop_idx) - len(keep_idx)
    stats["n_ground_removed"] = n_ground
    stats["ground_fraction"] = n_ground / len(crop_idx)
    stats["n_after_ground"] = len(keep_idx)
    if plane is not None:
        stats.update({f"ground_plane_{k}": float(v) for k, v in zip("abcd", plane, strict=True)})
    elif params.ground != "none":
        logger.warning("no near-horizontal ground plane found; ground not removed")
    if len(keep_idx) < params.min_points:
        raise TooFewPoints(
            f"{len(keep_idx)} non-ground points left, need at least {params.min_points} "
            f"(input {len(p)}, after crop {len(crop_idx)}, ground removed {n_ground})"
        )
    return keep_idx


def _downsample_step(
    p: NDArray[np.float64],
    keep_idx: NDArray[np.int64],
    params: PreprocessParams,
    stats: dict[str, float | int],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Step 3: voxel-average the (K,) kept points, leaf searched to just over num_points.

    -> (voxel means (V, 3) float64, input index (V,) int64 of each voxel's representative).
    """
    q = p[keep_idx]
    if len(q) > params.num_points:
        leaf, _ = search_leaf_size(q, params.num_points, params.leaf_start_m, params.leaf_step_m)
        vox, rep = voxel_downsample(q, leaf)
        rep = keep_idx[rep]
    else:
        leaf, vox, rep = 0.0, q, keep_idx  # already sparse enough: every point is its own voxel
    stats["leaf_size_m"] = leaf
    stats["n_voxels"] = len(vox)
    _refuse_degenerate(q, vox, leaf)
    return vox, rep


def _refuse_degenerate(q: NDArray[np.float64], vox: NDArray[np.float64], leaf: float) -> None:
    """Refuse (K, 3) kept points whose (V, 3) voxels all merged into one point."""
    if len(vox) and float(np.ptp(vox, axis=0).max()) <= 0.0:
        spread = float(np.ptp(q, axis=0).max())
        if spread <= 0.0:
            raise InvalidInput(
                f"point cloud is degenerate: all {len(q)} kept input points coincide"
            )
        raise InvalidInput(
            f"point cloud is degenerate: its {len(q)} kept input points span {spread:.3g} m, "
            f"less than one voxel ({leaf:.3g} m), and merge into one point; a scan needs "
            "structure at the metre scale (are the coordinates in metres?)"
        )


def _normalise_step(
    vox: NDArray[np.float64],
    src: NDArray[np.int64],
    params: PreprocessParams,
    rng: np.random.Generator,
    stats: dict[str, float | int],
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], float]:
    """Step 5: normalise vox[src] (num_points, 3), drop points outside [-1, 1]^3, refill.

    -> (normalised (num_points, 3) float64, voxel index (num_points,) int64 of each, centroid
    (3,), scale).
    """
    n_target = params.num_points
    normed, centroid, scale = normalise(vox[src], params.mean_radius, params.flip_sign)
    stats["mean_radius_before_clip"] = float(np.linalg.norm(normed, axis=1).mean())
    inside = np.flatnonzero((np.abs(normed) <= 1.0).all(axis=1))
    stats["n_clipped"] = n_target - len(inside)
    if len(inside) < n_target:
        pick = inside[_fill(len(inside), n_target, rng)]
        normed, src = normed[pick], src[pick]
    return normed, src, centroid, scale


def preprocess(
    xyz: NDArray,
    params: PreprocessParams = PreprocessParams(),
    *,
    seed: int = 0,
    prepared: bool | None = None,
) -> Prepared:
    """(M, >=3) raw scan in metres, or a prepared submap -> Prepared (num_points, 3) submap."""
    n_target = params.num_points
    if prepared is True:
        _require_prepared(xyz, n_target)
        return _pass_through(xyz, n_target)
    p = _as_xyz(xyz)
    if prepared is None and is_prepared(p, n_target):
        return _pass_through(xyz, n_target)

    rng = np.random.default_rng(seed)
    stats: dict[str, float | int] = {"n_input": len(p)}
    crop_idx = _crop_step(p, params, stats)
    keep_idx = _ground_step(p, crop_idx, params, rng, stats)
    vox, rep = _downsample_step(p, keep_idx, params, stats)
    # 4. exactly num_points: drop random voxels when over, repeat random ones when under
    src = _fill(len(vox), n_target, rng)
    stats["n_filled"] = max(0, n_target - len(vox))
    normed, src, centroid, scale = _normalise_step(vox, src, params, rng, stats)
    z_gain = 1.0
    if params.height_std_min is not None:  # 5b. a floor on the height spread (off by default)
        normed, z_gain = stretch_height(normed, params.height_std_min)
        stats["z_gain"] = z_gain

    # 6. bookkeeping: kept point -> input index; every input point -> nearest kept point, when
    # first asked for (Prepared.input_to_kept)
    kept_metric = vox[src]
    workers = params.kdtree_workers
    stats.update(
        centroid_x=float(centroid[0]),
        centroid_y=float(centroid[1]),
        centroid_z=float(centroid[2]),
        scale=scale,
        n_output=n_target,
    )
    logger.debug("preprocess stats: %s", stats)
    return Prepared(
        points=np.ascontiguousarray(normed, dtype=np.float32),
        kept_index=rep[src].astype(np.int64),
        input_to_kept_source=lambda: _nearest_kept(p, kept_metric, src, workers),
        was_prepared=False,
        stats=stats,
        centroid=centroid,
        scale=scale,
        flip_sign=params.flip_sign,
        z_gain=z_gain,
    )
