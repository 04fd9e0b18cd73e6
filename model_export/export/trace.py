"""PyTorch -> ONNX: trace with the contract inputs and a dynamic batch; check the io."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from model_export.export.clouds import synthetic_clouds
from model_export.export.common import (
    DEFAULT_OPSET,
    EXPORTERS,
    OUTPUT_NAMES,
)
from model_export.export.manifest import _input_specs
from service.pointcloud.grouping import contract_names

if TYPE_CHECKING:
    import onnx
    import torch

    from model_export.network import NetworkConfig, PlaceRecognitionNet

log = logging.getLogger(__name__)


def _example_inputs(config: NetworkConfig) -> tuple[torch.Tensor, ...]:
    """Contract inputs of two synthetic clouds, in forward's positional order."""
    from model_export.network_embed import grouped_inputs

    return grouped_inputs(synthetic_clouds(2, config.num_points, seed=7), config)


def trace_to_onnx(
    model: PlaceRecognitionNet,
    path: Path,
    *,
    opset: int = DEFAULT_OPSET,
    exporter: str = "torchscript",
) -> None:
    """Export model (eval mode) to path with a dynamic batch axis; names are checked afterwards."""
    import torch

    if exporter not in EXPORTERS:
        raise ValueError(f"exporter must be one of {EXPORTERS}, got {exporter!r}")
    names = list(contract_names(model.config.grouping_params()))
    args = _example_inputs(model.config)
    model.eval()
    if exporter == "dynamo":
        batch = torch.export.Dim("batch", min=1, max=4096)
        torch.onnx.export(
            model,
            args,  # a tuple in forward's order: kwargs= can bind same-dtype inputs by dict order
            str(path),
            dynamo=True,
            input_names=names,
            output_names=list(OUTPUT_NAMES),
            dynamic_shapes=tuple({0: batch} for _ in names),
            opset_version=opset,
            external_data=False,
        )
    else:  # TorchScript: ~10x faster to export, binds by position, same graph after ORT's passes
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(
                model,
                args,
                str(path),
                dynamo=False,
                input_names=names,
                output_names=list(OUTPUT_NAMES),
                dynamic_axes={n: {0: "batch"} for n in [*names, *OUTPUT_NAMES]},
                opset_version=opset,
            )


def _set_output_shapes(model: onnx.ModelProto, config: NetworkConfig) -> None:
    """Contract output dims: descriptor [batch, D], attention [batch, N]."""
    dims = {"descriptor": config.output_dim, "attention": config.num_points}
    for out in model.graph.output:
        shape = out.type.tensor_type.shape
        del shape.dim[:]
        shape.dim.add().dim_param = "batch"
        shape.dim.add().dim_value = dims[out.name]


def _check_io(model: onnx.ModelProto, config: NetworkConfig) -> None:
    """The exported inputs/outputs must be the contract's, in order, with the contract's dtypes."""
    import onnx

    names = list(contract_names(config.grouping_params()))
    got_in = [i.name for i in model.graph.input]
    got_out = [o.name for o in model.graph.output]
    if got_in != names or got_out != list(OUTPUT_NAMES):
        raise RuntimeError(f"exported io {got_in} -> {got_out}, expected {names} -> {OUTPUT_NAMES}")
    for spec in _input_specs(config):
        node = next(i for i in model.graph.input if i.name == spec.name)
        dtype = onnx.helper.tensor_dtype_to_np_dtype(node.type.tensor_type.elem_type)
        if np.dtype(dtype).name != spec.dtype:
            raise RuntimeError(
                f"exported input {spec.name} has dtype {dtype}, expected {spec.dtype}"
            )
        shape = [d.dim_param or d.dim_value for d in node.type.tensor_type.shape.dim]
        if shape[1:] != spec.shape[1:]:
            raise RuntimeError(
                f"exported input {spec.name} has shape {shape}, expected {spec.shape}"
            )
