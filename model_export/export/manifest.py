"""The manifest of an exported model (inputs, outputs, grouping, training, parity)."""

from __future__ import annotations

import json
import logging
import subprocess
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from service.model.manifest import Manifest, TensorSpec, sha256_file
from service.paths import REPO_ROOT
from service.pointcloud.grouping import contract_names

if TYPE_CHECKING:
    from model_export.network import NetworkConfig

log = logging.getLogger(__name__)


def _input_specs(config: NetworkConfig) -> list[TensorSpec]:
    """The contract inputs for config, batch symbolic."""
    N, S = config.num_points, config.num_centroids
    specs = [TensorSpec(name="points", dtype="float32", shape=["batch", N, 3])]
    specs.append(TensorSpec(name="centroid_idx", dtype="int64", shape=["batch", S]))
    names = contract_names(config.grouping_params())[2:-2]
    specs += [
        TensorSpec(name=n, dtype="int64", shape=["batch", S, k])
        for n, k in zip(names, config.samples, strict=True)
    ]
    specs.append(TensorSpec(name="interp_idx", dtype="int64", shape=["batch", N, 3]))
    specs.append(TensorSpec(name="interp_weight", dtype="float32", shape=["batch", N, 3]))
    return specs


def _output_specs(config: NetworkConfig) -> list[TensorSpec]:
    """descriptor (batch, D) and attention (batch, N), float32."""
    return [
        TensorSpec(name="descriptor", dtype="float32", shape=["batch", config.output_dim]),
        TensorSpec(name="attention", dtype="float32", shape=["batch", config.num_points]),
    ]


def _git_sha() -> str:
    """HEAD of the repository this code runs from, or ''."""
    try:
        out = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _plain(v: Any) -> Any:
    """JSON-able copy of checkpoint extras (tensors and arrays become a shape note)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    shape = getattr(v, "shape", None)
    return f"<{type(v).__name__} {list(shape)}>" if shape is not None else repr(v)


def _training_info(extra: dict[str, Any], given: dict[str, Any] | None) -> dict[str, Any]:
    """Training data / command / git sha from the checkpoint's extra, overridden by ``given``."""
    info: dict[str, Any] = {}
    for key in ("training", "train_config", "args", "data", "command", "git_sha", "epoch", "step"):
        if key in extra:
            value = _plain(extra[key])
            if key == "training" and isinstance(value, dict):
                info.update(value)
            else:
                info[key] = value
    info.update(given or {})
    return info


def build_manifest(
    config: NetworkConfig,
    onnx_path: Path,
    *,
    opset: int,
    training: dict[str, Any],
    evaluation: dict[str, Any] | None,
    parity: dict[str, Any],
    variants: dict[str, Any],
    preprocess: dict[str, Any] | None = None,
) -> Manifest:
    """The manifest of an exported model file; ``preprocess`` overrides PreprocessParams'
    defaults (validated by it) in the manifest's block."""
    from service.pointcloud.preprocess import PreprocessParams

    changes = dict(preprocess or {})
    if changes.get("crop_box_m") is not None:
        changes["crop_box_m"] = tuple(float(v) for v in changes["crop_box_m"])
    params = PreprocessParams(num_points=config.num_points, **changes)
    preprocess = json.loads(json.dumps(asdict(params)))
    return Manifest(
        variant=config.variant,
        inputs=_input_specs(config),
        outputs=_output_specs(config),
        descriptor_dim=config.output_dim,
        num_points=config.num_points,
        opset=opset,
        sha256=sha256_file(onnx_path),
        preprocess=preprocess,
        grouping=json.loads(json.dumps(asdict(config.grouping_params()))),
        network=config.to_dict(),
        training=training,
        evaluation=evaluation or {},
        parity=parity,
        variants=variants,
        created=datetime.now(UTC).isoformat(timespec="seconds"),
    )
