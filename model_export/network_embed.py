"""Checkpoints of the PyTorch network and descriptor functions over clouds and benchmark submaps.

A checkpoint is a ``torch.save``'d dict ``{"config": NetworkConfig.to_dict(), "model":
state_dict, **extra}``; ``extra`` holds plain data only (numbers, strings, lists, dicts, tensors)
because it is loaded with ``weights_only=True``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from model_export.network import NetworkConfig, PlaceRecognitionNet, build_network

RESERVED_KEYS = ("config", "model")


def save_checkpoint(
    path: Path | str, model: PlaceRecognitionNet, config: NetworkConfig, /, **extra: Any
) -> None:
    """Write {"config", "model", **extra} to path atomically (temp file + fsync + rename)."""
    clash = sorted(set(extra) & set(RESERVED_KEYS))
    if clash:
        raise ValueError(f"extra keys {clash} are reserved")
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    payload = {"config": config.to_dict(), "model": model.state_dict(), **extra}
    with open(tmp, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(
    path: Path | str, *, map_location: str | torch.device = "cpu"
) -> tuple[PlaceRecognitionNet, NetworkConfig, dict[str, Any]]:
    """Read a checkpoint -> (model in eval mode, config, extra)."""
    payload = torch.load(Path(path), map_location=map_location, weights_only=True)
    if not isinstance(payload, dict) or not all(k in payload for k in RESERVED_KEYS):
        raise ValueError(f"{path}: not a network checkpoint (needs keys {RESERVED_KEYS})")
    config = NetworkConfig.from_dict(payload["config"])
    model = build_network(config)
    model.load_state_dict(payload["model"])
    model.eval()
    extra = {k: v for k, v in payload.items() if k not in RESERVED_KEYS}
    return model, config, extra


def grouped_inputs(clouds: NDArray[np.float32], config: NetworkConfig) -> tuple[torch.Tensor, ...]:
    """Clouds (B, N, 3) float32 -> the contract inputs as tensors, in forward's order."""
    from service.pointcloud.grouping import contract_names, group_batch

    params = config.grouping_params()
    grouped = group_batch(np.ascontiguousarray(clouds, dtype=np.float32), params)
    return tuple(torch.from_numpy(grouped[name]) for name in contract_names(params))


def embed_clouds(
    model: PlaceRecognitionNet, clouds: NDArray[np.float32]
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Clouds (B, N, 3) -> descriptors (B, 256), attention (B, N); BN in eval mode."""
    clouds = np.asarray(clouds)
    if clouds.ndim != 3 or clouds.shape[-1] != 3:
        raise ValueError(f"clouds must have shape (B, N, 3), got {clouds.shape}")
    inputs = grouped_inputs(clouds, model.config)
    device = next(model.parameters()).device
    was_training = model.training
    model.eval()
    try:
        with torch.inference_mode():
            desc, att = model(*(t.to(device) for t in inputs))
    finally:
        model.train(was_training)
    return desc.cpu().numpy(), att.cpu().numpy()


def read_cloud(submap: Any) -> NDArray[np.float32]:
    """A submap (an object with .path, or a path) -> float32 (N, 3)."""
    path = getattr(submap, "path", submap)
    try:
        from model_export.benchmark import read_submap
    except ImportError:  # reader not available: raw PointNetVLAD float64 x, y, z
        return np.fromfile(path, dtype="<f8").reshape(-1, 3).astype(np.float32)
    return read_submap(path)


def model_embed(model: PlaceRecognitionNet) -> Callable[[Sequence[Any]], NDArray[np.float32]]:
    """A descriptor function over benchmark submaps from a torch network (one batch, eval mode
    as ``embed_clouds`` runs it; -> (n, 256) float32)."""

    def embed(submaps: Sequence[Any]) -> NDArray[np.float32]:
        clouds = np.stack([read_cloud(s) for s in submaps]).astype(np.float32)
        return embed_clouds(model, clouds)[0]

    return embed


def checkpoint_embed(
    path: Path | str, *, batch_size: int = 8, threads: int | None = None
) -> Callable[[Sequence[Any]], NDArray[np.float32]]:
    """A descriptor function over benchmark submaps from a checkpoint (-> (n, 256) float32)."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    if threads is not None:
        torch.set_num_threads(threads)  # process-wide, as torch offers no per-model setting
    model, config, _ = load_checkpoint(path)

    def embed(submaps: Sequence[Any]) -> NDArray[np.float32]:
        out = [np.empty((0, config.output_dim), np.float32)]
        for i in range(0, len(submaps), batch_size):
            clouds = np.stack([read_cloud(s) for s in submaps[i : i + batch_size]])
            out.append(embed_clouds(model, clouds)[0])
        return np.concatenate(out).astype(np.float32, copy=False)

    embed.model = model  # type: ignore[attr-defined]
    embed.config = config  # type: ignore[attr-defined]
    return embed
