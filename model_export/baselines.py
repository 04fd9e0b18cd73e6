"""Handcrafted, rotation-invariant submap descriptors: how hard is a benchmark without learning?

Each takes a normalised benchmark submap (N, 3) (PCAN.md "Input": centred, mean radius 0.5,
coordinates negated, inside [-1, 1]^3) and returns an L2-normalised float32 vector compared by
Euclidean distance, so it runs through the same ``evaluate()`` path as the networks.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from model_export.benchmark import Submap, read_submap
from model_export.evaluate import DescriptorFn
from service.errors import InvalidInput

# The benchmark negates every coordinate, so "up" in a normalised submap is -z.
UP_SIGN = -1.0
MAX_RANGE = 1.2  # normalised units; points farther out land in the last ring / range bin

RANGE_BINS, HEIGHT_BINS = 16, 16
RINGS, SECTORS = 20, 60
FFT_HARMONICS = 8


def _check_cloud(xyz: NDArray) -> NDArray[np.float64]:
    """Validate an (N, 3) finite cloud; returns it as float64."""
    xyz = np.asarray(xyz)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or len(xyz) == 0:
        raise InvalidInput(f"a submap is an (N, 3) array with N >= 1, not {xyz.shape}")
    if not np.isfinite(xyz).all():
        raise InvalidInput("submap contains NaN or infinite values")
    return np.asarray(xyz, dtype=np.float64)


def _l2(v: NDArray[np.float64]) -> NDArray[np.float32]:
    """L2-normalise (a zero vector stays zero)."""
    norm = np.linalg.norm(v)
    return (v / norm if norm > 0 else v).astype(np.float32)


def _polar(xyz: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """(N,) range in the ground plane, azimuth in [0, 2pi), height (up) of each point."""
    rng = np.hypot(xyz[:, 0], xyz[:, 1])
    azimuth = np.mod(np.arctan2(xyz[:, 1], xyz[:, 0]), 2 * np.pi)
    return rng, azimuth, UP_SIGN * xyz[:, 2]


def range_height_histogram(xyz: NDArray[np.floating]) -> NDArray[np.float32]:
    """(RANGE_BINS * HEIGHT_BINS,) 2D histogram of ground-plane range vs height, L2-normalised."""
    xyz = _check_cloud(xyz)
    r, _, h = _polar(xyz)
    ri = np.minimum((r / MAX_RANGE * RANGE_BINS).astype(np.int64), RANGE_BINS - 1)
    hi = np.clip(((h + 1.0) / 2.0 * HEIGHT_BINS).astype(np.int64), 0, HEIGHT_BINS - 1)
    hist = np.bincount(ri * HEIGHT_BINS + hi, minlength=RANGE_BINS * HEIGHT_BINS)
    return _l2(hist / len(xyz))


def scan_context(xyz: NDArray[np.floating]) -> NDArray[np.float64]:
    """(RINGS, SECTORS) Scan Context matrix: max height + 1 per polar bin, 0 where empty."""
    xyz = _check_cloud(xyz)
    r, az, h = _polar(xyz)
    ring = np.minimum((r / MAX_RANGE * RINGS).astype(np.int64), RINGS - 1)
    sector = np.minimum((az / (2 * np.pi) * SECTORS).astype(np.int64), SECTORS - 1)
    sc = np.zeros(RINGS * SECTORS)
    # Heights are shifted to be > 0 so an empty bin (0) is below every occupied one.
    np.maximum.at(sc, ring * SECTORS + sector, np.clip(h + 1.0, 1e-6, None))
    return sc.reshape(RINGS, SECTORS)


def ring_key(xyz: NDArray[np.floating]) -> NDArray[np.float32]:
    """(2 * RINGS,) Scan Context ring key: per ring mean max-height and occupancy, L2-normed."""
    sc = scan_context(xyz)
    return _l2(np.concatenate([sc.mean(axis=1), (sc > 0).mean(axis=1)]))


def ring_fft(xyz: NDArray[np.floating]) -> NDArray[np.float32]:
    """(RINGS * FFT_HARMONICS,) |DFT| over sectors of each Scan Context ring, L2-normalised.

    A rotation about the up axis shifts sectors circularly, which leaves DFT magnitudes unchanged,
    so this keeps more of the ring structure than the ring key and stays rotation-invariant.
    """
    sc = scan_context(xyz)
    mag = np.abs(np.fft.rfft(sc, axis=1))[:, :FFT_HARMONICS] / SECTORS
    return _l2(mag.reshape(-1))


HANDCRAFTED: dict[str, Callable[[NDArray[np.floating]], NDArray[np.float32]]] = {
    "range-height": range_height_histogram,
    "ring-key": ring_key,
    "ring-fft": ring_fft,
}


def handcrafted_embed(name: str) -> DescriptorFn:
    """A DescriptorFn that reads each submap and applies the named handcrafted descriptor."""
    if name not in HANDCRAFTED:
        raise InvalidInput(
            f"unknown handcrafted descriptor {name!r}; choose from {sorted(HANDCRAFTED)}",
            field="descriptor",
        )
    fn = HANDCRAFTED[name]

    def embed(submaps: list[Submap]) -> NDArray[np.float32]:
        return np.stack([fn(read_submap(s.path)) for s in submaps]).astype(np.float32)

    return embed
