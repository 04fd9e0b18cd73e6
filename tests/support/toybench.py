"""A tiny benchmark in the PointNetVLAD layout, for tests: builds in well under a second.

A straight street (walls, poles, trees, clutter) is sampled along a line by a few runs; each run
adds its own parked vehicles, sensor noise and GPS noise. Submaps are cut from the street around
each pose, normalised as the benchmark does (PCAN.md "Input"), and written with their labels.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from model_export.layout import (
    CLASS_NAMES,
    CSV_HEADER,
    DATASET_JSON,
    EVAL_CSV,
    EVAL_FOLDER,
    LABELS_SUFFIX,
    TRAIN_CSV,
    TRAIN_FOLDER,
    DatasetInfo,
)

N_POINTS = 4096
EVAL_SPACING_M = 20.0
TRAIN_SPACING_M = 10.0
SUBMAP_HALF_M = 25.0  # a submap keeps world points within this box around the pose
_CLS = {name: i for i, name in enumerate(CLASS_NAMES)}


def _wall_points(rng: np.random.Generator, x0: float, x1: float, side: float) -> list:
    """Facade segments along one side of the street: (points (M, 3), class)."""
    out = []
    x = x0
    while x < x1:
        length, gap = rng.uniform(6, 25), rng.uniform(2, 10)
        height, offset = rng.uniform(4, 14), side * rng.uniform(10, 16)
        m = int(length * height * 1.5)
        pts = np.column_stack(
            [
                rng.uniform(x, x + length, m),
                offset + rng.normal(0, 0.05, m),
                rng.uniform(0, height, m),
            ]
        )
        out.append((pts, _CLS["building"]))
        x += length + gap
    return out


def _blob_points(
    rng: np.random.Generator, centre: NDArray[np.float64], scale: NDArray[np.float64], m: int
) -> NDArray[np.float64]:
    """(m, 3) Gaussian blob."""
    return centre + rng.normal(0, 1, (m, 3)) * scale


def _street(rng: np.random.Generator, x0: float, x1: float) -> list:
    """The static world: list of (points (M, 3), class id)."""
    parts = _wall_points(rng, x0, x1, +1.0) + _wall_points(rng, x0, x1, -1.0)
    for side in (+1.0, -1.0):
        x = x0
        while x < x1:  # poles and signs
            x += rng.uniform(6, 20)
            h, m = rng.uniform(3, 8), 60
            base = np.array([x, side * rng.uniform(6, 9), 0.0])
            pts = base + np.column_stack(
                [rng.normal(0, 0.08, m), rng.normal(0, 0.08, m), rng.uniform(0, h, m)]
            )
            parts.append((pts, _CLS["pole_sign"]))
        x = x0
        while x < x1:  # trees
            x += rng.uniform(8, 30)
            r = rng.uniform(1.0, 3.0)
            c = np.array([x, side * rng.uniform(7, 11), rng.uniform(3, 6)])
            parts.append((_blob_points(rng, c, np.array([r, r, r * 0.8]), 250), _CLS["vegetation"]))
    for _ in range(int((x1 - x0) / 15)):  # clutter
        c = np.array([rng.uniform(x0, x1), rng.uniform(-12, 12), rng.uniform(0.3, 1.5)])
        parts.append((_blob_points(rng, c, np.array([0.4, 0.4, 0.3]), 40), _CLS["other"]))
    return parts


def _vehicles(rng: np.random.Generator, x0: float, x1: float) -> list:
    """One run's parked cars and pedestrians: list of (points (M, 3), class id)."""
    parts = []
    for _ in range(int((x1 - x0) / 25)):
        c = np.array([rng.uniform(x0, x1), rng.choice([-1, 1]) * rng.uniform(3, 5), 0.8])
        parts.append((_blob_points(rng, c, np.array([1.3, 0.5, 0.4]), 150), _CLS["vehicle"]))
    for _ in range(int((x1 - x0) / 40)):
        c = np.array([rng.uniform(x0, x1), rng.uniform(-6, 6), 0.9])
        parts.append((_blob_points(rng, c, np.array([0.2, 0.2, 0.5]), 40), _CLS["pedestrian"]))
    return parts


def _stack(parts: list) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Concatenate parts sorted by x (for fast windowing): (M, 3), (M,)."""
    pts = np.concatenate([p for p, _ in parts])
    labels = np.concatenate([np.full(len(p), c, dtype=np.uint8) for p, c in parts])
    order = np.argsort(pts[:, 0], kind="stable")
    return pts[order], labels[order]


def normalise_submap(
    rng: np.random.Generator, xyz: NDArray[np.float64], labels: NDArray[np.uint8]
) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Benchmark normalisation of (N, 3): centre, mean radius 0.5, negate, crop, refill."""
    xyz = xyz - xyz.mean(axis=0)
    xyz = -xyz * (0.5 / np.linalg.norm(xyz, axis=1).mean())
    keep = np.flatnonzero((np.abs(xyz) <= 1.0).all(axis=1))
    idx = np.concatenate([keep, rng.choice(keep, len(xyz) - len(keep))])
    return xyz[idx], labels[idx]


def _cut(
    rng: np.random.Generator,
    world: tuple[NDArray[np.float64], NDArray[np.uint8]],
    pose: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """A normalised (4096, 3) submap around pose (x, y) and its labels."""
    pts, labels = world
    lo, hi = np.searchsorted(pts[:, 0], [pose[0] - SUBMAP_HALF_M, pose[0] + SUBMAP_HALF_M])
    cand = lo + np.flatnonzero(np.abs(pts[lo:hi, 1] - pose[1]) < SUBMAP_HALF_M)
    pick = rng.choice(cand, N_POINTS, replace=len(cand) < N_POINTS)
    xyz = pts[pick] - np.array([pose[0], pose[1], 0.0])
    xyz = xyz + rng.normal(0, 0.03, xyz.shape)  # sensor noise
    return normalise_submap(rng, xyz, labels[pick])


def _write_split(
    rng: np.random.Generator,
    run_dir: Path,
    folder: str,
    csv_name: str,
    world: tuple[NDArray[np.float64], NDArray[np.uint8]],
    poses: NDArray[np.float64],
    t0: int,
    with_labels: bool,
) -> None:
    """Write one run's submaps of one split and their location CSV."""
    out = run_dir / folder
    out.mkdir(parents=True, exist_ok=True)
    gps = poses + rng.normal(0, 0.5, poses.shape)  # recorded positions carry GPS noise
    with (run_dir / csv_name).open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_HEADER)
        for i, (pose, rec) in enumerate(zip(poses, gps, strict=True)):
            ts = str(t0 + i * 1_000_000)
            xyz, labels = _cut(rng, world, pose)
            xyz.astype("<f8").tofile(out / f"{ts}.bin")
            if with_labels:
                np.save(out / f"{ts}{LABELS_SUFFIX}", labels)
            writer.writerow([ts, f"{rec[0]:.6f}", f"{rec[1]:.6f}"])


def make_toy_benchmark(
    root: Path | str,
    dataset: str = "toy",
    runs: int = 3,
    n: int = 12,
    seed: int = 0,
    *,
    with_train: bool = True,
    with_labels: bool = True,
) -> Path:
    """Write a tiny valid benchmark under ``root/dataset``; returns ``root``.

    Each run has ``n`` eval submaps 20 m apart along the northing axis and ~2n training submaps
    10 m apart; one square test region holds about a third of the eval submaps of every run.
    """
    if runs < 2 or n < 3:
        raise ValueError("a toy benchmark needs at least 2 runs and 3 submaps per run")
    root = Path(root)
    ds = root / dataset
    ds.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)

    # 1. The street, covering every pose plus a submap's reach.
    length = (n - 1) * EVAL_SPACING_M
    x0, x1 = -SUBMAP_HALF_M - 5.0, length + SUBMAP_HALF_M + 5.0
    street = _street(rng, x0, x1)

    # 2. One test region; its edges fall midway between eval poses (10 m margin).
    centre = EVAL_SPACING_M * ((n - 1) // 2) + EVAL_SPACING_M / 2
    half_width = EVAL_SPACING_M * max(1, n // 6)
    run_names = [f"run_{r:02d}" for r in range(runs)]

    # 3. Each run: its own vehicles, a small lateral/longitudinal offset, then both splits.
    for r, run in enumerate(run_names):
        world = _stack(street + _vehicles(rng, x0, x1))
        shift = np.array([rng.uniform(-2, 2), rng.uniform(-1, 1)])
        eval_poses = np.column_stack([np.arange(n) * EVAL_SPACING_M, np.zeros(n)]) + shift
        t0 = 1_400_000_000_000_000 + r * 10_000_000_000
        _write_split(rng, ds / run, EVAL_FOLDER, EVAL_CSV, world, eval_poses, t0, with_labels)
        if with_train:
            m = int(length // TRAIN_SPACING_M) + 1
            poses = np.column_stack([np.arange(m) * TRAIN_SPACING_M, np.zeros(m)]) + shift
            t1 = t0 + 5_000_000_000
            _write_split(rng, ds / run, TRAIN_FOLDER, TRAIN_CSV, world, poses, t1, with_labels)

    DatasetInfo(
        name=dataset,
        runs=run_names,
        test_regions=[(centre, 0.0)],
        test_half_width_m=half_width,
        generator={"kind": "toybench", "seed": seed, "runs": runs, "n": n},
    ).save(ds / DATASET_JSON)
    return root
