"""The NumPy grouping as it was before the compiled kernels: a second, fast reference.

A verbatim copy of ``service/pointcloud/grouping.py`` at commit f779b5a, kept so the compiled
kernels can be compared bit for bit against the old path on clouds too large for the loop
references in ``test_grouping.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput, NonFiniteValues, TooFewPoints

CONTRACT_INPUTS: tuple[str, ...] = (
    "points",
    "centroid_idx",
    "group_idx_r1",
    "group_idx_r2",
    "group_idx_r3",
    "interp_idx",
    "interp_weight",
)

# Beyond this, float32 squared distances could overflow to inf and tie with each other.
MAX_ABS_COORD = 1e18
_EPS_D2 = np.float32(1e-10)


@dataclass(frozen=True)
class GroupingParams:
    """Grouping hyper-parameters of PCAN's attention branch (released-code defaults)."""

    num_centroids: int = 256
    radii: tuple[float, ...] = (0.1, 0.2, 0.4)
    samples: tuple[int, ...] = (16, 32, 64)
    num_interp: int = 3

    def __post_init__(self) -> None:
        if self.num_centroids < 1:
            raise ValueError(f"num_centroids must be >= 1, got {self.num_centroids}")
        if len(self.radii) != len(self.samples) or not self.radii:
            raise ValueError("radii and samples must be non-empty and of equal length")
        for r, k in zip(self.radii, self.samples, strict=True):
            _check_radius(r)
            if k < 1:
                raise ValueError(f"samples must be >= 1, got {k}")
        if not 1 <= self.num_interp <= self.num_centroids:
            raise ValueError(f"num_interp must be in [1, num_centroids], got {self.num_interp}")


@dataclass(frozen=True)
class Grouping:
    """Grouping of one cloud; all indices are int64."""

    centroid_idx: NDArray[np.int64]  # (S,) into N
    group_idx: tuple[NDArray[np.int64], ...]  # one (S, K_i) into N per radius
    interp_idx: NDArray[np.int64]  # (N, 3) into S
    interp_weight: NDArray[np.float32]  # (N, 3), rows sum to 1


# --- validation -----------------------------------------------------------------------------------
def _check_radius(radius: float) -> np.float32:
    """Return float32 r^2, refusing radii whose square is not a positive finite float32."""
    r = np.float32(radius)
    r2 = r * r
    if not (r > 0 and np.isfinite(r2) and r2 > 0):
        raise ValueError(f"radius must be positive with a finite non-zero square, got {radius}")
    return r2


def _as_xyz(points: object, name: str = "points") -> NDArray[np.float32]:
    """Check a (M, 3) float32 finite array and return it C-contiguous."""
    if not isinstance(points, np.ndarray):
        raise InvalidInput(f"{name} must be a numpy array, got {type(points).__name__}", field=name)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InvalidInput(f"{name} must have shape (M, 3), got {points.shape}", field=name)
    if points.dtype != np.float32:
        raise InvalidInput(f"{name} must be float32, got {points.dtype}", field=name)
    if len(points) == 0:
        raise InvalidInput(f"{name} is empty", field=name)
    if not np.isfinite(points).all():
        raise NonFiniteValues(f"{name} contains NaN or infinite values", field=name)
    if np.abs(points).max() > MAX_ABS_COORD:
        raise InvalidInput(f"{name} has coordinates beyond +-{MAX_ABS_COORD:g}", field=name)
    return np.ascontiguousarray(points)


# --- arithmetic -----------------------------------------------------------------------------------
def _sq_dist(a: NDArray[np.float32], b: NDArray[np.float32]) -> NDArray[np.float32]:
    """Squared distances (A, B) between a (A, 3) and b (B, 3) by the contract formula."""
    at, bt = a.T, np.ascontiguousarray(b.T)  # contiguous rows keep the broadcast inner loop fast
    d2 = np.subtract(bt[0], at[0, :, None])
    np.multiply(d2, d2, out=d2)
    t = np.subtract(bt[1], at[1, :, None])
    np.multiply(t, t, out=t)
    np.add(d2, t, out=d2)
    np.subtract(bt[2], at[2, :, None], out=t)
    np.multiply(t, t, out=t)
    np.add(d2, t, out=d2)
    return d2


def _fps(pt: NDArray[np.float32], n: int, rows: NDArray[np.float32] | None) -> NDArray[np.int64]:
    """FPS over pt (3, N) from index 0; stores d2 (centroid i, every point) in rows[i] if given."""
    out = np.empty(n, np.int64)
    min_d2 = np.full(pt.shape[1], np.inf, np.float32)
    diff = np.empty_like(pt)
    scratch = np.empty(pt.shape[1], np.float32)
    last = 0
    for i in range(n):
        out[i] = last
        if rows is None and i == n - 1:
            break
        row = scratch if rows is None else rows[i]
        np.subtract(pt, pt[:, last, None], out=diff)
        np.multiply(diff, diff, out=diff)
        np.add(diff[0], diff[1], out=row)
        np.add(row, diff[2], out=row)
        if i < n - 1:
            np.minimum(min_d2, row, out=min_d2)
            last = int(min_d2.argmax())  # ties -> lowest index
    return out


@dataclass(frozen=True)
class _Hits:
    """All (centroid, point) pairs inside the widest ball, sorted by centroid then point."""

    s: NDArray[np.signedinteger]  # (H,) centroid; int32 where it fits: halves memory traffic
    n: NDArray[np.signedinteger]  # (H,) point
    d2: NDArray[np.float32]  # (H,)


def _hits(d2: NDArray[np.float32], r2: np.float32) -> _Hits:
    """Pairs of d2 (S, N) with d2 < r2; flat C order is (centroid, point) order for free."""
    flat = np.flatnonzero(d2 < r2)
    itype = np.int32 if d2.size < 2**31 else np.int64
    s, n = np.divmod(flat.astype(itype), itype(d2.shape[1]))
    return _Hits(s, n, d2.reshape(-1)[flat])


def _first_k(hits: _Hits, S: int, r2: np.float32, k: int) -> NDArray[np.int64]:
    """First k hits per centroid with d2 < r2, padded with the first hit -> (S, k)."""
    sel = hits.d2 < r2
    s, n = hits.s[sel], hits.n[sel]
    counts = np.bincount(s, minlength=S)
    if not counts.all():
        raise InvalidInput(f"centroid {int(np.argmin(counts))} has no point in its ball")
    starts = np.cumsum(counts) - counts
    # rank of each hit within its centroid: hits of one centroid are contiguous and in index order
    pos = np.arange(len(s), dtype=s.dtype) - np.repeat(starts.astype(s.dtype), counts)
    keep = pos < k
    idx = np.repeat(n[starts].astype(np.int64)[:, None], k, axis=1)  # padding: the first hit
    idx.reshape(-1)[(s * k + pos)[keep]] = n[keep]
    return idx


def _weights(d2: NDArray[np.float32]) -> NDArray[np.float32]:
    """Inverse squared distance weights (N, k) from d2 (N, k), rows summing to 1."""
    w = np.float32(1.0) / np.maximum(d2, _EPS_D2)
    total = w[:, 0].copy()
    for j in range(1, w.shape[1]):  # fixed left-to-right order, as in the reference
        total += w[:, j]
    w /= total[:, None]
    return w


def _nearest(d2: NDArray[np.float32], k: int) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """k smallest per row of d2 (N, S) -> (idx, d2) (N, k), ties to lower index; overwrites d2."""
    rows = np.arange(d2.shape[0])
    idx = np.empty((d2.shape[0], k), np.int64)
    dist = np.empty((d2.shape[0], k), np.float32)
    for j in range(k):
        a = np.argmin(d2, axis=1)
        idx[:, j] = a
        dist[:, j] = d2[rows, a]
        d2[rows, a] = np.inf  # real d2 stay below inf thanks to MAX_ABS_COORD
    return idx, dist


def _nearest_from_hits(
    hits: _Hits, pts: NDArray[np.float32], cen: NDArray[np.float32], k: int
) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """k nearest centroids (N, k) of every point, searched among the widest-ball hits.

    A point with >= k hits has its k nearest among them (every other centroid is at d2 >= r2);
    the few points with fewer hits fall back to a dense search over all centroids.
    """
    N, S = len(pts), len(cen)
    sbits = max(S - 1, 1).bit_length()
    big = np.iinfo(np.int64).max
    # key = (d2 bits, centroid): non-negative float32 bits order like the floats, and the low bits
    # break ties towards the lower centroid index
    key = (hits.d2.view(np.int32).astype(np.int64) << sbits) | hits.s
    by_point = hits.n.astype(np.uint16) if N <= 1 << 16 else hits.n  # 16 bit: radix sort
    key = np.append(key[np.argsort(by_point, kind="stable")], big)  # sentinel for reduceat
    counts = np.bincount(hits.n, minlength=N)
    starts = np.cumsum(counts) - counts
    idx = np.empty((N, k), np.int64)
    dist = np.empty((N, k), np.float32)
    for j in range(k):
        m = np.minimum.reduceat(key, starts)
        idx[:, j] = m & ((1 << sbits) - 1)
        dist[:, j] = (m >> sbits).astype(np.int32).view(np.float32)
        if j < k - 1:
            body = key[:-1]
            body[body == np.repeat(m, counts)] = big  # keys are unique: drops exactly one
    few = np.flatnonzero(counts < k)
    if len(few):
        idx[few], dist[few] = _nearest(_sq_dist(pts[few], cen), k)
    return idx, dist


# --- primitives -----------------------------------------------------------------------------------
def farthest_point_sample(points: NDArray[np.float32], n: int) -> NDArray[np.int64]:
    """Farthest point sampling of points (N, 3) from index 0 -> (n,) int64 indices."""
    pts = _as_xyz(points)
    if not 1 <= n <= len(pts):
        raise TooFewPoints(f"cannot sample {n} centroids from {len(pts)} points", field="points")
    return _fps(np.ascontiguousarray(pts.T), n, None)


def ball_query(
    points: NDArray[np.float32], centroids: NDArray[np.float32], radius: float, k: int
) -> NDArray[np.int64]:
    """First k point indices with d2 < r^2 per centroid, padded with the first hit -> (S, k)."""
    pts = _as_xyz(points)
    cen = _as_xyz(centroids, "centroids")
    if k < 1:
        raise InvalidInput(f"k must be >= 1, got {k}", field="k")
    try:
        r2 = _check_radius(radius)
    except ValueError as e:
        raise InvalidInput(str(e), field="radius") from None
    return _first_k(_hits(_sq_dist(cen, pts), r2), len(cen), r2, k)


def three_nn(
    points: NDArray[np.float32], centroids: NDArray[np.float32], k: int = 3
) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """k nearest centroids of every point -> idx (N, k) into S, inverse-d2 weights (N, k)."""
    pts = _as_xyz(points)
    cen = _as_xyz(centroids, "centroids")
    if not 1 <= k <= len(cen):
        raise InvalidInput(f"k must be in [1, {len(cen)}], got {k}", field="k")
    # (p - c)^2 == (c - p)^2 bit for bit, so the roles may swap without changing any d2
    idx, d2 = _nearest(_sq_dist(pts, cen), k)
    return idx, _weights(d2)


# --- one cloud, a batch ---------------------------------------------------------------------------
def group(points: NDArray[np.float32], params: GroupingParams = GroupingParams()) -> Grouping:
    """All grouping indices and weights of one cloud (N, 3), N >= num_centroids."""
    pts = _as_xyz(points)
    S = params.num_centroids
    if len(pts) < S:
        raise TooFewPoints(f"need at least {S} points for grouping, got {len(pts)}", field="points")
    # 1. FPS from index 0; its d2 rows are the (S, N) centroid-to-point matrix, kept for free
    d2 = np.empty((S, len(pts)), np.float32)
    centroid_idx = _fps(np.ascontiguousarray(pts.T), S, d2)
    # 2. one hit list of the widest ball serves every radius
    r2s = [_check_radius(r) for r in params.radii]
    hits = _hits(d2, max(r2s))
    group_idx = tuple(_first_k(hits, S, r2, k) for r2, k in zip(r2s, params.samples, strict=True))
    # 3. nearest centroids of every point and their weights
    interp_idx, nn_d2 = _nearest_from_hits(hits, pts, pts[centroid_idx], params.num_interp)
    return Grouping(centroid_idx, group_idx, interp_idx, _weights(nn_d2))


def contract_names(params: GroupingParams = GroupingParams()) -> tuple[str, ...]:
    """Input names for params; CONTRACT_INPUTS for the default three radii."""
    radii = tuple(f"group_idx_r{i + 1}" for i in range(len(params.radii)))
    return ("points", "centroid_idx", *radii, "interp_idx", "interp_weight")


def group_batch(
    points: NDArray[np.float32], params: GroupingParams = GroupingParams()
) -> dict[str, NDArray]:
    """Contract inputs for a batch (B, N, 3): one C-contiguous batched array per input name."""
    if not isinstance(points, np.ndarray) or points.ndim != 3 or points.shape[0] < 1:
        shape = getattr(points, "shape", None)
        raise InvalidInput(f"points must have shape (B, N, 3), B >= 1, got {shape}", field="points")
    gs = [group(p, params) for p in points]  # validates each cloud
    out: dict[str, NDArray] = {
        "points": np.ascontiguousarray(points),
        "centroid_idx": np.stack([g.centroid_idx for g in gs]),
    }
    for i in range(len(params.radii)):
        out[f"group_idx_r{i + 1}"] = np.stack([g.group_idx[i] for g in gs])
    out["interp_idx"] = np.stack([g.interp_idx for g in gs])
    out["interp_weight"] = np.stack([g.interp_weight for g in gs])
    return out
