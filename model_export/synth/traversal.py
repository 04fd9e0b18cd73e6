"""One traversal (run) of the town's route: direction, lane, GPS error and submap centres."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from model_export.synth.world import Town


@dataclass
class Traversal:
    """The driven path of one run, sampled every ~0.5 m along its own arc length."""

    run: int
    reversed: bool
    lane_offset_m: float
    xy: NDArray[np.float64]  # (K, 2) true positions, local frame
    yaw: NDArray[np.float64]  # (K,) heading
    s: NDArray[np.float64]  # (K,) arc length from the run's start
    gps_bias_m: NDArray[np.float64]  # (2,) slowly varying GPS error of this run (constant here)

    @property
    def length(self) -> float:
        """Driven length in metres."""
        return float(self.s[-1])

    def at(self, s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arc lengths (N,) -> (true positions (N, 2), headings (N,))."""
        s = np.asarray(s, np.float64)
        xy = np.stack([np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])], 1)
        c = np.interp(s, self.s, np.cos(self.yaw))
        sn = np.interp(s, self.s, np.sin(self.yaw))
        return xy, np.arctan2(sn, c)


def _resample(xy: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Polyline (K, 2) -> (M, 2) at ``step`` spacing."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    t = np.arange(0.0, s[-1], step)
    return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], 1)


def make_traversal(town: Town, seed: int, run: int) -> Traversal:
    """Run ``run``'s path: runs 1, 5, 9, ... drive the route backwards; each has its own lane."""
    rng = np.random.default_rng([seed, 4, run])
    backwards = run % 4 == 1
    ref = _resample(town.route[::-1] if backwards else town.route, 0.5)
    d = np.gradient(ref, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    right = np.stack([np.sin(yaw), -np.cos(yaw)], 1)
    s_ref = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))]
    # keep right, with a per-run lane position and a slow weave
    lane = rng.uniform(1.2, 2.4)
    weave = 0.3 * np.sin(2 * np.pi * s_ref / rng.uniform(150, 300) + rng.uniform(0, 2 * np.pi))
    xy = ref + right * (lane + weave)[:, None]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    return Traversal(
        run=run,
        reversed=bool(backwards),
        lane_offset_m=float(lane),
        xy=xy,
        yaw=yaw,
        s=s,
        gps_bias_m=rng.normal(0.0, 1.0, 2),
    )


def submap_centres(trav: Traversal, spacing_m: float, window_m: float, phase: float) -> NDArray:
    """Arc lengths (N,) of submap centres every ``spacing_m``, each with a full window around it."""
    start = window_m / 2 + phase
    return np.arange(start, trav.length - window_m / 2 + 1e-9, spacing_m)
