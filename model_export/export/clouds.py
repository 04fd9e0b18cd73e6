"""Clouds for parity and BN statistics: synthetic, the shared Oxford submaps."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from model_export.export.common import (
    OXFORD_DIR,
)

if TYPE_CHECKING:
    from model_export.network import PlaceRecognitionNet

log = logging.getLogger(__name__)


def synthetic_clouds(count: int, num_points: int = 4096, seed: int = 0) -> NDArray[np.float32]:
    """(count, num_points, 3) street-like clouds (ground, walls, blobs), benchmark-normalised."""
    rng = np.random.default_rng(seed)
    out = np.empty((count, num_points, 3), np.float32)
    for c in range(count):
        parts = []
        n_ground, n_walls = num_points // 4, num_points // 3
        parts.append(np.c_[rng.uniform(-20, 20, (n_ground, 2)), rng.normal(0, 0.05, n_ground)])
        for _ in range(rng.integers(2, 5)):  # walls: vertical planes at random headings
            t, h = rng.uniform(-15, 15, n_walls // 3), rng.uniform(0, 8, n_walls // 3)
            a, d = rng.uniform(0, np.pi), rng.uniform(-12, 12)
            parts.append(np.c_[t * np.cos(a) - d * np.sin(a), t * np.sin(a) + d * np.cos(a), h])
        rest = num_points - sum(len(p) for p in parts)
        centres = rng.uniform(-15, 15, (12, 3)) * [1, 1, 0.3] + [0, 0, 2]
        which = rng.integers(0, len(centres), max(rest, 0))
        parts.append(centres[which] + rng.normal(0, 1, (len(which), 3)) * rng.uniform(0.2, 1.5))
        p = np.concatenate(parts)[:num_points]
        p = p - p.mean(axis=0)
        p *= -0.5 / np.linalg.norm(p, axis=1).mean()
        out[c] = np.clip(p, -1, 1)
    return out


def oxford_clouds(limit: int, num_points: int = 4096) -> NDArray[np.float32]:
    """Up to ``limit`` shared Oxford submaps, preprocessed; (0, num_points, 3) when absent."""
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    files = sorted(OXFORD_DIR.glob("*/*.bin")) if OXFORD_DIR.is_dir() else []
    params = PreprocessParams(num_points=num_points, min_points=min(1024, num_points))
    clouds = []
    for path in files[:: max(1, len(files) // max(limit, 1))][:limit]:
        xyz = np.fromfile(path, dtype=np.float32).reshape(-1, 3)
        clouds.append(preprocess(xyz, params, seed=0).points)
    if not clouds:
        log.info("no Oxford submaps under %s; parity uses synthetic clouds only", OXFORD_DIR)
        return np.empty((0, num_points, 3), np.float32)
    return np.stack(clouds).astype(np.float32)


def default_parity_clouds(num_points: int = 4096, count: int = 24) -> NDArray[np.float32]:
    """Half real Oxford submaps (when available), the rest synthetic: (count, num_points, 3)."""
    real = oxford_clouds(count // 2, num_points)
    synth = synthetic_clouds(count - len(real), num_points, seed=1)
    return np.concatenate([real, synth])


def give_bn_statistics(
    model: PlaceRecognitionNet, clouds: NDArray[np.float32], batch_size: int = 4
) -> None:
    """Replace every BN's running statistics by their average over train-mode passes on clouds."""
    import torch

    from model_export.network_embed import grouped_inputs

    bns = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [bn.momentum for bn in bns]
    for bn in bns:
        bn.reset_running_stats()
        bn.momentum = None  # cumulative average over the passes
    model.train()
    with torch.no_grad():
        for i in range(0, len(clouds), batch_size):
            chunk = clouds[i : i + batch_size]
            if len(chunk) > 1:  # train-mode BN over a single cloud's global layers is undefined
                model(*grouped_inputs(chunk, model.config))
    for bn, m in zip(bns, saved, strict=True):
        bn.momentum = m
    model.eval()
