"""PyTorch network -> ``model.onnx`` + ``manifest.json``, written only once torch/ORT parity holds.

Steps of :func:`export_onnx`:

1. trace the network with the contract inputs (positional, in forward's order) and a dynamic batch;
2. exact graph rewrites (a long ReduceMax split in two stages, see ``_split_long_reducemax``);
3. optional smaller weight storage (``fp16``: every large weight as fp16 + Cast; ``int8-fc``: the
   NetVLAD FC as per-output-channel int8 + DequantizeLinear, the other large weights fp16); compute
   stays fp32 either way, so the descriptors do not depend on the batch;
4. ``onnx.checker``, then parity against torch on real-looking clouds at batch 1 and batch 8;
5. manifest, and a move of both files into ``out_dir``.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from service.model.manifest import Manifest, TensorSpec, sha256_file
from service.paths import OXFORD_DH3D, REPO_ROOT
from service.pointcloud.grouping import contract_names

if TYPE_CHECKING:
    import onnx
    import torch

    from model_export.network import NetworkConfig, PlaceRecognitionNet

log = logging.getLogger(__name__)

DEFAULT_OPSET = 18
MODEL_NAME = "model.onnx"
OUTPUT_NAMES: tuple[str, ...] = ("descriptor", "attention")
WEIGHT_VARIANTS: tuple[str, ...] = ("fp32", "fp16", "int8-fc")
EXPORTERS: tuple[str, ...] = ("torchscript", "dynamo")
OXFORD_DIR = OXFORD_DH3D

# Weights with at least this many elements get the smaller storage; BN vectors etc. stay fp32.
_SMALL_STORAGE_MIN = 4096


@dataclass(frozen=True)
class ParityThresholds:
    """Acceptance limits of the torch/ORT comparison (None: not checked)."""

    descriptor_max_abs: float | None = 1e-4
    descriptor_min_cosine: float = 0.9999
    attention_max_abs: float | None = 1e-4


# fp32 must match torch to rounding; the smaller storages change the weights themselves, so
# they are judged by descriptor cosine (and a loose attention bound for the fp16 backbone).
THRESHOLDS: dict[str, ParityThresholds] = {
    "fp32": ParityThresholds(),
    "fp16": ParityThresholds(None, 0.9999, 5e-2),
    "int8-fc": ParityThresholds(None, 0.999, 5e-2),
}


class ParityError(RuntimeError):
    """The exported graph does not reproduce the torch model; nothing was written."""

    def __init__(self, message: str, figures: dict[str, Any]) -> None:
        super().__init__(message)
        self.figures = figures


# --- clouds for parity and BN statistics ---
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


# --- torch -> ONNX ---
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


# --- exact graph rewrites ---
def _const_value(model: onnx.ModelProto, name: str) -> NDArray | None:
    """Value of an initializer or Constant node output, else None."""
    from onnx import numpy_helper

    for init in model.graph.initializer:
        if init.name == name:
            return numpy_helper.to_array(init)
    for node in model.graph.node:
        if node.op_type == "Constant" and node.output[0] == name:
            for a in node.attribute:
                if a.name == "value":
                    return numpy_helper.to_array(a.t)
    return None


def _split_long_reducemax(model: onnx.ModelProto, min_len: int = 1024) -> int:
    """ReduceMax over axis 1 of (B, N, C), N large -> two ReduceMax over (B, a, N/a, C); exact.

    ORT's ReduceMax over a long middle axis is ~8x slower than two short ones (measured here:
    ~60 ms vs ~8 ms for (1, 4096, 1024)); max is associative, so the result is bit-identical.
    Returns the number of nodes rewritten.
    """
    import onnx
    from onnx import helper, numpy_helper

    inferred = onnx.shape_inference.infer_shapes(model, data_prop=True)
    shapes = {
        v.name: [
            d.dim_value if d.HasField("dim_value") else None for d in v.type.tensor_type.shape.dim
        ]
        for v in [*inferred.graph.value_info, *inferred.graph.input]
    }
    new_nodes, count = [], 0
    for node in model.graph.node:
        keep = {a.name: helper.get_attribute_value(a) for a in node.attribute}
        shape = shapes.get(node.input[0]) if node.op_type == "ReduceMax" else None
        axes = _const_value(model, node.input[1]) if shape and len(node.input) > 1 else None
        if (
            shape is None
            or axes is None
            or len(shape) != 3
            or [int(a) % 3 for a in np.ravel(axes)] != [1]
            or shape[1] is None
            or shape[1] < min_len
        ):
            new_nodes.append(node)
            continue
        n = shape[1]
        a = max(f for f in range(1, int(np.sqrt(n)) + 1) if n % f == 0)
        if a == 1:
            new_nodes.append(node)
            continue
        tag = f"{node.name or node.output[0]}/split"
        model.graph.initializer.extend(
            [
                numpy_helper.from_array(np.array([0, a, n // a, -1], np.int64), f"{tag}/shape"),
                numpy_helper.from_array(np.array([1], np.int64), f"{tag}/axis1"),
            ]
        )
        keepdims = int(keep.get("keepdims", 1))
        new_nodes += [
            helper.make_node(
                "Reshape", [node.input[0], f"{tag}/shape"], [f"{tag}/r"], name=f"{tag}/R"
            ),
            helper.make_node(
                "ReduceMax",
                [f"{tag}/r", f"{tag}/axis1"],
                [f"{tag}/m"],
                keepdims=0,
                name=f"{tag}/M1",
            ),
            helper.make_node(
                "ReduceMax",
                [f"{tag}/m", f"{tag}/axis1"],
                list(node.output),
                keepdims=keepdims,
                name=f"{tag}/M2",
            ),
        ]
        count += 1
    used = {name for node in new_nodes for name in node.input}
    used |= {o.name for o in model.graph.output}
    new_nodes = [n for n in new_nodes if n.op_type != "Constant" or n.output[0] in used]
    del model.graph.node[:]
    model.graph.node.extend(new_nodes)
    return count


# --- smaller weight storage ---
def _weight_consumers(model: onnx.ModelProto) -> dict[str, list[tuple[Any, int]]]:
    """initializer name -> [(node, input position)]."""
    inits = {i.name for i in model.graph.initializer}
    users: dict[str, list[tuple[Any, int]]] = {}
    for node in model.graph.node:
        for pos, name in enumerate(node.input):
            if name in inits:
                users.setdefault(name, []).append((node, pos))
    return users


def _input_mean(model: onnx.ModelProto, name: str, feeds: dict[str, NDArray]) -> NDArray:
    """Mean over the batch of the intermediate tensor ``name`` (B, C) -> (C,)."""
    import onnx
    import onnxruntime as ort

    probe = onnx.ModelProto()
    probe.CopyFrom(model)
    probe.graph.output.append(onnx.ValueInfoProto(name=name))
    sess = ort.InferenceSession(probe.SerializeToString(), providers=["CPUExecutionProvider"])
    return sess.run([name], feeds)[0].astype(np.float64).mean(axis=0)


def _int8_fc(
    model: onnx.ModelProto, fc_shape: tuple[int, int], feeds: dict[str, NDArray] | None = None
) -> list[str]:
    """The NetVLAD FC weight (K * D, out) -> int8 per output channel + DequantizeLinear.

    With calibration ``feeds``, the FC input is centred on its calibration mean m first:
    ``W x = W m + W (x - m) ~ W m + Wq (x - m)``, ``W m`` in fp32. The quantisation error then
    scales with the spread of x instead of its size (~7x smaller for PCAN's VLAD vectors);
    still one fixed affine map, so descriptors stay independent of the batch.
    """
    from onnx import TensorProto, helper, numpy_helper

    users = _weight_consumers(model)
    done, new_inits, dq_nodes = [], [], []
    candidates = [
        i
        for i in model.graph.initializer
        if tuple(i.dims) == fc_shape and i.data_type == TensorProto.FLOAT
        and [(n.op_type, p) for n, p in users.get(i.name, [])] == [("MatMul", 1)]
    ]  # fmt: skip
    if len(candidates) != 1:
        raise RuntimeError(f"expected one {fc_shape} FC weight, found {len(candidates)}")
    for init in candidates:
        node = users[init.name][0][0]
        base = init.name
        w = numpy_helper.to_array(init).astype(np.float32)  # (rows, out): channels on axis 1
        scale = np.abs(w).max(axis=0) / 127.0
        scale = np.where(scale > 0, scale, 1.0).astype(np.float32)
        q = np.clip(np.rint(w / scale), -127, 127).astype(np.int8)
        new_inits += [
            numpy_helper.from_array(q, f"{base}/int8"),
            numpy_helper.from_array(scale, f"{base}/scale"),
            numpy_helper.from_array(np.zeros_like(scale, dtype=np.int8), f"{base}/zero"),
        ]
        dq_nodes.append(
            helper.make_node(
                "DequantizeLinear",
                [f"{base}/int8", f"{base}/scale", f"{base}/zero"],
                [base],
                axis=1,
                name=f"{base}/dequantize",
            )
        )
        if feeds is not None:
            mean = _input_mean(model, node.input[0], feeds).astype(np.float16)
            offset = (mean.astype(np.float64) @ w.astype(np.float64)).astype(np.float32)
            new_inits += [
                numpy_helper.from_array(mean, f"{base}/centre_fp16"),
                numpy_helper.from_array(offset, f"{base}/offset"),
            ]
            dq_nodes.append(
                helper.make_node(
                    "Cast", [f"{base}/centre_fp16"], [f"{base}/centre"], to=TensorProto.FLOAT
                )
            )
            x, y = node.input[0], node.output[0]
            sub = helper.make_node("Sub", [x, f"{base}/centre"], [f"{base}/xc"], name=f"{base}/c")
            add = helper.make_node("Add", [f"{base}/y", f"{base}/offset"], [y], name=f"{base}/o")
            node.input[0], node.output[0] = f"{base}/xc", f"{base}/y"
            i = list(model.graph.node).index(node)
            model.graph.node.insert(i + 1, add)
            model.graph.node.insert(i, sub)
        model.graph.initializer.remove(init)
        done.append(base)
    model.graph.initializer.extend(new_inits)
    _prepend_nodes(model, dq_nodes)
    return done


def _fp16_storage(model: onnx.ModelProto) -> list[str]:
    """Every large fp32 initializer -> fp16 + a Cast back to fp32 (folded by ORT at load)."""
    from onnx import TensorProto, helper, numpy_helper

    done, casts = [], []
    for init in list(model.graph.initializer):
        if init.data_type != TensorProto.FLOAT or np.prod(init.dims) < _SMALL_STORAGE_MIN:
            continue
        w = numpy_helper.to_array(init)
        if np.abs(w).max() > 60000:  # would overflow fp16
            continue
        name = init.name
        model.graph.initializer.remove(init)
        model.graph.initializer.append(
            numpy_helper.from_array(w.astype(np.float16), f"{name}/fp16")
        )
        casts.append(
            helper.make_node(
                "Cast", [f"{name}/fp16"], [name], to=TensorProto.FLOAT, name=f"{name}/cast"
            )
        )
        done.append(name)
    _prepend_nodes(model, casts)
    return done


def _prepend_nodes(model: onnx.ModelProto, nodes: list[Any]) -> None:
    """Insert nodes at the start of the graph (they only read initializers)."""
    old = list(model.graph.node)
    del model.graph.node[:]
    model.graph.node.extend([*nodes, *old])


def apply_weight_variant(
    model: onnx.ModelProto,
    weights: str,
    config: NetworkConfig,
    calibration: NDArray[np.float32] | None = None,
) -> dict[str, list[str]]:
    """Rewrite model's weight storage in place for ``weights``; returns what was converted.

    ``calibration`` clouds (B, N, 3) centre the int8 FC's input (see ``_int8_fc``).
    """
    if weights not in WEIGHT_VARIANTS:
        raise ValueError(f"weights must be one of {WEIGHT_VARIANTS}, got {weights!r}")
    out: dict[str, list[str]] = {}
    if weights == "int8-fc":
        from service.pointcloud.grouping import group_batch

        feeds = None
        if calibration is not None and len(calibration):
            feeds = group_batch(calibration, config.grouping_params())
        fc_shape = (config.clusters * config.feature_dim, config.output_dim)
        out["int8"] = _int8_fc(model, fc_shape, feeds)
    if weights in ("fp16", "int8-fc"):
        out["fp16"] = _fp16_storage(model)
    return out


# --- parity ---
def ort_session(path: Path | str, threads: int = 2) -> Any:
    """A CPU ONNX Runtime session with explicit threads."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])


def _run_both(
    model: PlaceRecognitionNet, session: Any, clouds: NDArray[np.float32], batch: int
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """torch and ORT (descriptor, attention) over clouds in chunks of ``batch``."""
    import torch

    from model_export.network_embed import grouped_inputs

    names = contract_names(model.config.grouping_params())
    td, ta, od, oa = [], [], [], []
    for i in range(0, len(clouds), batch):
        inputs = grouped_inputs(clouds[i : i + batch], model.config)
        with torch.inference_mode():
            d, a = model(*inputs)
        td.append(d.numpy())
        ta.append(a.numpy())
        d, a = session.run(
            list(OUTPUT_NAMES), {n: t.numpy() for n, t in zip(names, inputs, strict=True)}
        )
        od.append(d)
        oa.append(a)
    return tuple(np.concatenate(x) for x in (td, ta, od, oa))  # type: ignore[return-value]


def _cosines(a: NDArray, b: NDArray) -> NDArray:
    """Row-wise cosine similarity."""
    num = (a * b).sum(axis=1)
    return num / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-30)


def check_parity(
    model: PlaceRecognitionNet,
    onnx_path: Path,
    clouds: NDArray[np.float32],
    thresholds: ParityThresholds = ParityThresholds(),  # noqa: B008 - frozen
    *,
    batches: Sequence[int] = (1, 8),
    threads: int = 2,
) -> dict[str, Any]:
    """torch vs ORT figures per batch size; ``passed`` says whether every threshold holds."""
    model.eval()
    session = ort_session(onnx_path, threads)
    figures: dict[str, Any] = {"clouds": len(clouds), "batches": {}}
    ok = True
    ort_rows = {}
    for b in batches:
        td, ta, od, oa = _run_both(model, session, clouds, b)
        ort_rows[b] = od
        f = {
            "descriptor_max_abs": float(np.abs(td - od).max()),
            "descriptor_min_cosine": float(_cosines(td, od).min()),
            "attention_max_abs": float(np.abs(ta - oa).max()),
            "attention_mean_std": float(oa.std(axis=1).mean()),  # > 0: the map is not constant
        }
        figures["batches"][str(b)] = f
        t = thresholds
        ok &= f["descriptor_min_cosine"] >= t.descriptor_min_cosine
        ok &= t.descriptor_max_abs is None or f["descriptor_max_abs"] <= t.descriptor_max_abs
        ok &= t.attention_max_abs is None or f["attention_max_abs"] <= t.attention_max_abs
    first = ort_rows[batches[0]]
    figures["ort_batch_max_abs"] = float(max(np.abs(r - first).max() for r in ort_rows.values()))
    figures["thresholds"] = asdict(thresholds)
    figures["passed"] = bool(ok)
    return figures


def time_session(
    session: Any, model_config: NetworkConfig, batch: int = 1, repeats: int = 3
) -> float:
    """Best ms per cloud of ``session`` on synthetic clouds at ``batch``."""
    from service.pointcloud.grouping import group_batch

    feeds = group_batch(
        synthetic_clouds(batch, model_config.num_points, seed=3), model_config.grouping_params()
    )
    session.run(list(OUTPUT_NAMES), feeds)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        session.run(list(OUTPUT_NAMES), feeds)
        best = min(best, time.perf_counter() - t0)
    return best * 1e3 / batch


# --- manifest ---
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
) -> Manifest:
    """The manifest of an exported model file."""
    from service.pointcloud.preprocess import PreprocessParams

    preprocess = json.loads(json.dumps(asdict(PreprocessParams(num_points=config.num_points))))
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


# --- the export ---
def _load(
    checkpoint_or_model: PlaceRecognitionNet | Path | str,
) -> tuple[PlaceRecognitionNet, dict[str, Any]]:
    """A model in eval mode and the checkpoint's extra data."""
    from model_export.network import PlaceRecognitionNet
    from model_export.network_embed import load_checkpoint

    if isinstance(checkpoint_or_model, PlaceRecognitionNet):
        return checkpoint_or_model.eval(), {}
    model, _, extra = load_checkpoint(checkpoint_or_model)
    return model, extra


def export_onnx(
    checkpoint_or_model: PlaceRecognitionNet | Path | str,
    out_dir: Path | str,
    *,
    opset: int = DEFAULT_OPSET,
    weights: str = "fp32",
    parity_clouds: NDArray[np.float32] | None = None,
    training_info: dict[str, Any] | None = None,
    evaluation: dict[str, Any] | None = None,
    exporter: str = "torchscript",
    thresholds: ParityThresholds | None = None,
    threads: int = 2,
) -> Path:
    """Export to out_dir (model.onnx + manifest.json); ParityError, writing nothing, if off."""
    import onnx

    if weights not in WEIGHT_VARIANTS:
        raise ValueError(f"weights must be one of {WEIGHT_VARIANTS}, got {weights!r}")
    model, extra = _load(checkpoint_or_model)
    config = model.config
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    clouds = (
        parity_clouds if parity_clouds is not None else default_parity_clouds(config.num_points)
    )
    tmp = Path(tempfile.mkdtemp(prefix=".export-", dir=out_dir))
    try:
        # 1. trace, check the io, exact rewrites
        t0 = time.perf_counter()
        fp32_path = tmp / "fp32.onnx"
        trace_to_onnx(model, fp32_path, opset=opset, exporter=exporter)
        graph = onnx.load(str(fp32_path))
        _check_io(graph, config)
        _set_output_shapes(graph, config)
        rewrites = {"split_reducemax": _split_long_reducemax(graph)}
        onnx.checker.check_model(graph, full_check=True)
        onnx.save(graph, str(fp32_path))
        log.info(
            "traced (%s, opset %d) in %.1f s, rewrites %s",
            exporter,
            opset,
            time.perf_counter() - t0,
            rewrites,
        )

        # 2. the weight variant, compared with fp32 ORT as well as with torch
        model_path = tmp / MODEL_NAME
        variants: dict[str, Any] = {}
        if weights == "fp32":
            shutil.copyfile(fp32_path, model_path)
        else:
            calib = synthetic_clouds(8, config.num_points, seed=1234)  # not the parity clouds
            converted = apply_weight_variant(graph, weights, config, calib)
            onnx.checker.check_model(graph, full_check=True)
            onnx.save(graph, str(model_path))
            variants[weights] = _variant_figures(
                fp32_path, model_path, config, clouds, converted, threads
            )

        # 3. parity against torch, nothing leaves tmp unless it passes
        limits = thresholds or THRESHOLDS[weights]
        parity = check_parity(model, model_path, clouds, limits, threads=threads)
        parity.update(
            weights=weights, exporter=exporter, rewrites=rewrites, torch_version=_torch_version()
        )
        if not parity["passed"]:
            figures = {**parity, "variants": variants}
            raise ParityError(
                f"ONNX/torch parity failed for weights={weights}: {json.dumps(figures)}", figures
            )
        variants.setdefault(weights, {})["file_bytes"] = model_path.stat().st_size
        variants["fp32"] = {"file_bytes": fp32_path.stat().st_size}

        # 4. manifest, then move into place (model first: a stale manifest is refused by sha)
        training = _training_info(extra, training_info)
        training.setdefault("export_git_sha", _git_sha())
        manifest = build_manifest(
            config, model_path, opset=opset, training=training, evaluation=evaluation,
            parity=parity, variants=variants,
        )  # fmt: skip
        manifest.save(tmp / "manifest.json")
        final = out_dir / MODEL_NAME
        os.replace(model_path, final)
        os.replace(tmp / "manifest.json", out_dir / "manifest.json")
        log.info(
            "wrote %s (%.1f MB, sha %s)", final, final.stat().st_size / 1e6, manifest.sha256[:12]
        )
        return final
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _torch_version() -> str:
    import torch

    return str(torch.__version__)


def _variant_figures(
    fp32_path: Path,
    variant_path: Path,
    config: NetworkConfig,
    clouds: NDArray[np.float32],
    converted: dict[str, list[str]],
    threads: int,
) -> dict[str, Any]:
    """Descriptor cosine vs the fp32 graph, file sizes and speed of a smaller weight storage."""
    from service.pointcloud.grouping import group_batch

    ref, var = ort_session(fp32_path, threads), ort_session(variant_path, threads)
    feeds = group_batch(clouds, config.grouping_params())
    d_ref, a_ref = ref.run(list(OUTPUT_NAMES), feeds)
    d_var, a_var = var.run(list(OUTPUT_NAMES), feeds)
    ms_ref, ms_var = time_session(ref, config), time_session(var, config)
    return {
        "converted": {k: len(v) for k, v in converted.items()},
        "file_bytes": variant_path.stat().st_size,
        "fp32_file_bytes": fp32_path.stat().st_size,
        "descriptor_min_cosine_vs_fp32": float(_cosines(d_ref, d_var).min()),
        "descriptor_mean_cosine_vs_fp32": float(_cosines(d_ref, d_var).mean()),
        "attention_max_abs_vs_fp32": float(np.abs(a_ref - a_var).max()),
        "ms_per_cloud_batch1": ms_var,
        "fp32_ms_per_cloud_batch1": ms_ref,
        "speed_ratio_vs_fp32": ms_ref / ms_var,
    }


# --- a tiny model for tests ---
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

    return replace(
        NetworkConfig(), num_points=num_points, num_centroids=num_centroids, **TINY_CONFIG_OVERRIDES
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
