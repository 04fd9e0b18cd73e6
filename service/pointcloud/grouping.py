"""PCAN grouping, compiled: farthest point sampling, ball query and 3-NN interpolation weights.

The grouping depends only on xyz, so it is computed here and fed to the network as ONNX inputs
(see ARCHITECTURE.md). Every index must be reproducible bit for bit, so the arithmetic is fixed:

- squared distance, in float32, ``d2 = (dx*dx + dy*dy) + dz*dz`` with ``dx = px - cx`` etc.,
  each operation rounded to float32 in that order (no expansion ``|p|^2 - 2 p.c + |c|^2``, whose
  cancellation would move points across a radius and make ``d2(p, p) != 0``);
- a point is in the ball of radius ``r`` iff ``d2 < r2`` with ``r2 = float32(r) * float32(r)``
  rounded to float32 (strictly less: a point exactly on the sphere is out);
- ties: FPS takes the lowest index among equal maxima (so once every point is covered, e.g. in
  a cloud of duplicates, it repeats index 0), 3-NN orders by ascending ``d2`` and then
  by lower centroid index;
- interpolation weights ``w = 1 / max(d2, 1e-10)`` and ``w / ((w0 + w1) + w2)``, all in float32.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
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


# --- compiled kernels -----------------------------------------------------------------------------
# numba compiles these on first use (the engine's warm-up) and caches the machine code beside the
# module. No fastmath: every float32 operation is rounded as written, without FMA contraction or
# reordering, so the kernels compute the contract's d2 bit for bit. nogil: request threads group
# in parallel. Clouds come in as (3, N) rows, so the inner loops read contiguous memory, and one
# centroid's d2 row at a time feeds FPS, every ball and the 3-NN while it is in the L1 cache.
_JIT = {"cache": True, "nogil": True}
_INF_BITS = 0x7F800000  # +inf as int32: above every finite non-negative float32's bits


@numba.njit(**_JIT)
def _d2_row(pt, c, row) -> None:
    """row (N,) = d2 from the point c (3,) to every point of pt (3, N): p - c per axis."""
    x, y, z = pt[0], pt[1], pt[2]
    cx, cy, cz = c[0], c[1], c[2]
    for j in range(len(row)):
        dx = x[j] - cx
        dy = y[j] - cy
        dz = z[j] - cz
        row[j] = (dx * dx + dy * dy) + dz * dz


@numba.njit(**_JIT)
def _fps_step(row, min_bits) -> int:
    """Fold a d2 row into the running minimum; -> the lowest index of its maximum.

    Non-negative float32 values order like their int32 bits, so the minimum and the maximum run
    on integers, which vectorise (float min/max reductions would need fastmath).
    """
    bits = row.view(np.int32)
    best = np.int32(0)
    for j in range(len(row)):
        m = min(min_bits[j], bits[j])
        min_bits[j] = m
        best = max(best, m)
    for j in range(len(row)):
        if min_bits[j] == best:
            return j
    return 0


@numba.njit(**_JIT)
def _ball_row(row, r2s, ks, offs, out, cnt) -> bool:
    """out[offs[i]:offs[i + 1]] = first ks[i] indices with row < r2s[i], padded; False if empty.

    All radii in one scan in index order (cnt (R,): hits so far); a point is looked at radius by
    radius only when it is inside the widest ball still open, and the scan stops once every
    ball is full.
    """
    R = len(r2s)
    widest = np.float32(-1.0)
    for i in range(R):
        cnt[i] = 0
        widest = max(widest, r2s[i])
    n_open = R
    for j in range(len(row)):
        d = row[j]
        if d < widest:
            for i in range(R):
                c = cnt[i]
                if c < ks[i] and d < r2s[i]:
                    out[offs[i] + c] = j
                    cnt[i] = c + 1
                    if c + 1 == ks[i]:  # ball i is full: narrow the filter
                        n_open -= 1
                        widest = np.float32(-1.0)
                        for m in range(R):
                            if cnt[m] < ks[m]:
                                widest = max(widest, r2s[m])
            if n_open == 0:
                break
    for i in range(R):
        if cnt[i] == 0:
            return False
        for m in range(cnt[i], ks[i]):
            out[offs[i] + m] = out[offs[i]]
    return True


@numba.njit(**_JIT)
def _knn_update(row, s, td, ti) -> None:
    """Insert row s (N,) into the ascending k smallest per column, td / ti (k, N).

    A value goes in only before strictly larger ones, so among equal distances the row seen first
    (the lower index) stays first. k = 3 (PCAN's) runs branch-free over three separate slot
    arrays, which vectorises; other k insert point by point.
    """
    k = td.shape[0]
    si = np.int32(s)
    if k == 3:
        _knn3_update(row, si, td[0], td[1], td[2], ti[0], ti[1], ti[2])
        return
    last = td[k - 1]
    for j in range(len(row)):
        d = row[j]
        if d < last[j]:
            m = k - 1
            while m > 0 and d < td[m - 1, j]:
                td[m, j] = td[m - 1, j]
                ti[m, j] = ti[m - 1, j]
                m -= 1
            td[m, j] = d
            ti[m, j] = si


@numba.njit(**_JIT)
def _knn3_update(row, si, t0, t1, t2, i0, i1, i2) -> None:
    """_knn_update for k = 3, the slots as separate (N,) arrays."""
    for j in range(len(row)):
        d = row[j]
        a0, a1, a2 = t0[j], t1[j], t2[j]
        b0, b1, b2 = i0[j], i1[j], i2[j]
        c0, c1, c2 = d < a0, d < a1, d < a2
        t2[j] = a1 if c1 else (d if c2 else a2)
        i2[j] = b1 if c1 else (si if c2 else b2)
        t1[j] = a0 if c0 else (d if c1 else a1)
        i1[j] = b0 if c0 else (si if c1 else b1)
        t0[j] = d if c0 else a0
        i0[j] = si if c0 else b0


@numba.njit(**_JIT)
def _group_kernel(pt, S, r2s, ks, k):
    """FPS of S centroids from index 0 over pt (3, N), their balls and every point's k-NN.

    -> (centroid idx (S,), balls (S, sum(ks)) with radius i in columns sum(ks[:i]) ...,
    k-NN idx (k, N) int32, k-NN d2 (k, N)); S = 0 and k = 0 / empty r2s skip the parts.
    """
    N = pt.shape[1]
    offs = np.zeros(len(ks) + 1, np.int64)
    for i in range(len(ks)):
        offs[i + 1] = offs[i] + ks[i]
    cidx = np.empty(S, np.int64)
    balls = np.empty((S, offs[-1]), np.int64)
    td = np.full((k, N), np.inf, np.float32)
    ti = np.zeros((k, N), np.int32)
    min_bits = np.full(N, _INF_BITS, np.int32)
    row = np.empty(N, np.float32)
    cnt = np.empty(len(ks), np.int64)
    c = np.empty(3, np.float32)
    last = 0
    for i in range(S):
        cidx[i] = last
        c[0], c[1], c[2] = pt[0, last], pt[1, last], pt[2, last]
        if i == S - 1 and len(r2s) == 0 and k == 0:
            break
        _d2_row(pt, c, row)
        if len(r2s):
            _ball_row(row, r2s, ks, offs, balls[i], cnt)  # a centroid's own point is a hit
        if k:
            _knn_update(row, i, td, ti)
        if i < S - 1:
            last = _fps_step(row, min_bits)
    return cidx, balls, ti, td


@numba.njit(**_JIT)
def _balls_kernel(pt, ct, r2s, ks):
    """Balls of the centroids ct (3, S) over pt (3, N) -> ((S, sum(ks)), first empty row or -1)."""
    offs = np.zeros(len(ks) + 1, np.int64)
    for i in range(len(ks)):
        offs[i + 1] = offs[i] + ks[i]
    S = ct.shape[1]
    balls = np.empty((S, offs[-1]), np.int64)
    row = np.empty(pt.shape[1], np.float32)
    cnt = np.empty(len(ks), np.int64)
    for s in range(S):
        _d2_row(pt, ct[:, s].copy(), row)
        if not _ball_row(row, r2s, ks, offs, balls[s], cnt):
            return balls, s
    return balls, -1


@numba.njit(**_JIT)
def _knn_kernel(pt, ct, k):
    """k nearest of the centroids ct (3, S) for every point of pt (3, N) -> (k, N) idx, d2."""
    N = pt.shape[1]
    td = np.full((k, N), np.inf, np.float32)
    ti = np.zeros((k, N), np.int32)
    row = np.empty(N, np.float32)
    for s in range(ct.shape[1]):
        _d2_row(pt, ct[:, s].copy(), row)
        _knn_update(row, s, td, ti)
    return ti, td


@numba.njit(**_JIT)
def _interp(ti, td):
    """k-NN (k, N) from the kernels -> idx (N, k) int64, inverse-d2 weights (N, k) float32.

    w = 1 / max(d2, 1e-10), each row divided by its sum taken left to right, all in float32.
    """
    k, N = td.shape
    idx = np.empty((N, k), np.int64)
    w = np.empty((N, k), np.float32)
    for j in range(N):
        total = np.float32(0.0)
        for m in range(k):
            idx[j, m] = ti[m, j]
            w[j, m] = np.float32(1.0) / max(td[m, j], _EPS_D2)
            total = w[j, m] if m == 0 else total + w[j, m]
        for m in range(k):
            w[j, m] = w[j, m] / total
    return idx, w


def _radii(
    radii: tuple[float, ...], samples: tuple[int, ...]
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Contract r^2 (R,) float32 and K (R,) int64 arrays for the kernels."""
    return np.array([_check_radius(r) for r in radii], np.float32), np.array(samples, np.int64)


def _split(balls: NDArray[np.int64], samples: tuple[int, ...]) -> tuple[NDArray[np.int64], ...]:
    """(S, sum K) -> one C-contiguous (S, K_i) per radius."""
    cuts = np.cumsum(samples)[:-1]
    return tuple(np.ascontiguousarray(b) for b in np.split(balls, cuts, axis=1))


_NO_RADII = np.empty(0, np.float32)
_NO_SAMPLES = np.empty(0, np.int64)


# --- primitives -----------------------------------------------------------------------------------
def farthest_point_sample(points: NDArray[np.float32], n: int) -> NDArray[np.int64]:
    """Farthest point sampling of points (N, 3) from index 0 -> (n,) int64 indices."""
    pts = _as_xyz(points)
    if not 1 <= n <= len(pts):
        raise TooFewPoints(f"cannot sample {n} centroids from {len(pts)} points", field="points")
    return _group_kernel(np.ascontiguousarray(pts.T), n, _NO_RADII, _NO_SAMPLES, 0)[0]


def ball_query(
    points: NDArray[np.float32], centroids: NDArray[np.float32], radius: float, k: int
) -> NDArray[np.int64]:
    """First k point indices with d2 < r^2 per centroid, padded with the first hit -> (S, k)."""
    pts = _as_xyz(points)
    cen = _as_xyz(centroids, "centroids")
    if k < 1:
        raise InvalidInput(f"k must be >= 1, got {k}", field="k")
    try:
        r2s, ks = _radii((radius,), (k,))
    except ValueError as e:
        raise InvalidInput(str(e), field="radius") from None
    balls, bad = _balls_kernel(np.ascontiguousarray(pts.T), np.ascontiguousarray(cen.T), r2s, ks)
    if bad >= 0:
        raise InvalidInput(f"centroid {bad} has no point in its ball")
    return balls


def three_nn(
    points: NDArray[np.float32], centroids: NDArray[np.float32], k: int = 3
) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """k nearest centroids of every point -> idx (N, k) into S, inverse-d2 weights (N, k)."""
    pts = _as_xyz(points)
    cen = _as_xyz(centroids, "centroids")
    if not 1 <= k <= len(cen):
        raise InvalidInput(f"k must be in [1, {len(cen)}], got {k}", field="k")
    # (p - c)^2 == (c - p)^2 bit for bit, so the roles may swap without changing any d2
    return _interp(*_knn_kernel(np.ascontiguousarray(pts.T), np.ascontiguousarray(cen.T), k))


# --- one cloud, a batch ---------------------------------------------------------------------------
def group(points: NDArray[np.float32], params: GroupingParams = GroupingParams()) -> Grouping:
    """All grouping indices and weights of one cloud (N, 3), N >= num_centroids."""
    pts = _as_xyz(points)
    S = params.num_centroids
    if len(pts) < S:
        raise TooFewPoints(f"need at least {S} points for grouping, got {len(pts)}", field="points")
    r2s, ks = _radii(params.radii, params.samples)
    # one pass over the centroids in FPS order: each d2 row serves FPS, the balls and the 3-NN
    cidx, balls, ti, td = _group_kernel(np.ascontiguousarray(pts.T), S, r2s, ks, params.num_interp)
    interp_idx, interp_weight = _interp(ti, td)
    return Grouping(cidx, _split(balls, params.samples), interp_idx, interp_weight)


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
