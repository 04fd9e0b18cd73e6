"""A tiny BN-calibrated random PCAN for tests, exported once per process."""

from __future__ import annotations

import logging
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from model_export.export.clouds import give_bn_statistics, synthetic_clouds
from model_export.export.common import (
    MODEL_NAME,
)

if TYPE_CHECKING:
    from model_export.network import NetworkConfig, PlaceRecognitionNet

log = logging.getLogger(__name__)


TINY_CONFIG_OVERRIDES: dict[str, Any] = {
    "feature_dim": 48,
    "clusters": 8,  # FC 384 x 256: not the shape of any other weight
    "msg_mlps": ((8, 8, 16), (8, 16, 16), (8, 16, 16)),
    "global_mlp": (32, 64),
    "fp1_mlp": (32, 16),
    "fp2_mlp": (16, 16),
}


def tiny_config(num_points: int = 4096, num_centroids: int = 256) -> NetworkConfig:
    """A small PCAN (narrow layers, contract N, S, K and 256-d descriptor) for tests."""
    from model_export.network import NetworkConfig

    return NetworkConfig().replace(
        num_points=num_points, num_centroids=num_centroids, **TINY_CONFIG_OVERRIDES
    )


def tiny_model(
    num_points: int = 4096, num_centroids: int = 256, seed: int = 0
) -> PlaceRecognitionNet:
    """A randomly initialised tiny PCAN whose BNs hold statistics of synthetic clouds."""
    import torch

    from model_export.network import build_network

    torch.manual_seed(seed)
    model = build_network(tiny_config(num_points, num_centroids))
    give_bn_statistics(model, synthetic_clouds(8, num_points, seed=seed + 100))
    return model


_TINY_CACHE: dict[tuple[int, int, int], Path] = {}


def export_tiny_model(
    tmp_dir: Path | str, *, num_points: int = 4096, num_centroids: int = 256, seed: int = 0
) -> Path:
    """Export a tiny BN-calibrated random PCAN into tmp_dir (+ manifest.json) -> model path.

    The export runs once per process and parameters; later calls copy its two files.
    """
    key = (num_points, num_centroids, seed)
    cached = _TINY_CACHE.get(key)
    if cached is None or not cached.is_file():
        from model_export.export import export_onnx  # the package's steps (it imports this module)

        model = tiny_model(num_points, num_centroids, seed)
        cache_dir = Path(tempfile.mkdtemp(prefix="pcan-tiny-model-"))
        cached = export_onnx(
            model,
            cache_dir,
            parity_clouds=synthetic_clouds(8, num_points, seed=seed + 200),
            training_info={"data": "none (random weights, BN statistics of synthetic clouds)"},
        )
        _TINY_CACHE[key] = cached
    out = Path(tmp_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in (MODEL_NAME, "manifest.json"):
        shutil.copyfile(cached.parent / name, out / name)
    return out / MODEL_NAME
