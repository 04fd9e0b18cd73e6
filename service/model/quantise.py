"""Calibrated static int8 (QDQ) of the model for ONNX Runtime, built at load, never downloaded.

The recipe (``Recipe``): the model folded to a plain fp32 graph (ONNX Runtime's basic
optimisation turns the fp16 / int8 weight DequantizeLinear and Cast nodes into constants), then
``onnxruntime.quantization.quantize_static`` in QDQ format on the ``largest`` MatMul / Gemm nodes
by FLOPs (measured on a real input): per-channel int8 weights, uint8 activations with one fixed
scale per tensor from MinMax calibration on every ``calib_step``-th prepared cloud of the
shipped demo map. Static scales: no activation statistics at run time, so batch-invariant.

Two recipes, by CPU (``recipe_for_cpu``): with VNNI or AMX int8 the 3 largest MatMuls; without
(AVX2 only) the 8 largest with 7-bit weights (``reduce_range``), so that the u8 x s8 kernels'
16-bit pair sums (vpmaddubsw, no VNNI) cannot saturate on any input. Measured on an AVX2 Zen 3
(bench/RESULTS.md, "Int8 on an AVX2-only CPU"): every MatMul quantised gave cosine 0.72 there
with 8-bit weights and 0.9958 with 7-bit (fails the gate either way, also with 66 calibration
clouds or the VLAD soft assignment / heads kept in fp32); the 8 largest with 7-bit weights pass
at 0.99946 on the 69 Oxford submaps and 0.99948 on the gate clouds.
The quantised graph is stored in the compiled-model cache (its key takes ``Recipe.tag()``, which
carries ``INT8_VERSION``) and read back at the next start. It needs the ``onnx`` package
(``onnxruntime.quantization`` imports it; the BN fold at load needs it too); without it int8 is
refused with that reason. The engine gates the result like every other candidate.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import secrets
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from service.model import compiled_cache
from service.model.compiled_cache import cpu_flags  # module-level name: tests replace it

log = logging.getLogger(__name__)

# bump when the recipe's output changes: it is part of the cache key
INT8_VERSION = 1
INT8_FLAGS = ("avx512_vnni", "avx_vnni", "amx_int8")
CALIB_CLOUDS = Path(__file__).resolve().parent / "demo" / "demo_map.npz"
_BLOB, _META = "model.int8.onnx", "model.int8.json"


@dataclass(frozen=True)
class Recipe:
    """What the quantised graph is made of (all of it goes into the cache key)."""

    # python -m bench.int8 on a VNNI Zen 4 (bench/RESULTS.md): the 3 largest (61 % of FLOPs)
    # passed at cosine 0.99965; 4 (0.99889) and 5 failed, 8 passed by a hair (0.99903), all failed
    largest: int = 3
    calib_step: int = 8  # every 8th of the demo map's 132 clouds: 17, fixed
    reduce_range: bool = False  # 7-bit weights (for CPUs without VNNI)

    def tag(self) -> str:
        return (
            f"int8-qdq/{INT8_VERSION}:largest={self.largest},calib_step={self.calib_step},"
            "minmax,per_channel,u8s8" + (",reduce_range" if self.reduce_range else "")
        )


# CPUs without VNNI / AMX int8 (AVX2): python -m bench.int8 --reduce-range, Zen 3 (bench/RESULTS.md)
AVX2_RECIPE = Recipe(largest=8, reduce_range=True)


def recipe_for_cpu() -> Recipe:
    """The recipe for this CPU: ``Recipe()`` with VNNI or AMX int8, else ``AVX2_RECIPE``."""
    return Recipe() if cpu_flags() & set(INT8_FLAGS) else AVX2_RECIPE


def int8_refusal(num_points: int) -> str:
    """Why int8 is not offered here ("" where it is). Offered with or without VNNI: the recipe
    differs (``recipe_for_cpu``); the engine's parity gate decides."""
    import importlib.util

    # found, not imported: a start that reads the quantised graph from the cache never needs
    # onnx (about a second to import); one that quantises imports it, and a broken install
    # then costs int8 with the reason (the engine's candidate note), never the start
    for name in ("onnx", "onnxruntime.quantization"):
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError) as exc:
            return f"int8 is quantised at load and needs the onnx package ({exc})"
        if not found:
            return f"int8 is quantised at load and needs the onnx package (no module {name!r})"
    if not CALIB_CLOUDS.is_file():
        return f"int8 calibrates on {CALIB_CLOUDS}, which is missing"
    shape = _clouds_shape()
    if shape[1] != num_points:
        return f"int8 calibrates on {shape[1]}-point clouds, the model takes {num_points}"
    return ""


def _clouds_shape() -> tuple[int, ...]:
    """The calibration clouds' shape, from the .npy header alone (the array is 6 MB)."""
    import zipfile

    try:
        with zipfile.ZipFile(CALIB_CLOUDS) as zf, zf.open("clouds.npy") as f:
            version = np.lib.format.read_magic(f)
            read = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            return tuple(read(f)[0])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        with np.load(CALIB_CLOUDS) as z:
            return z["clouds"].shape


def calibration_clouds(recipe: Recipe) -> np.ndarray:
    with np.load(CALIB_CLOUDS) as z:
        return z["clouds"][:: recipe.calib_step].astype(np.float32)


def fold_to_fp32(model: Path | str, out: Path) -> None:
    """The model with its weight DequantizeLinear / Cast nodes folded into fp32 constants."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    so.intra_op_num_threads = 1
    so.optimized_model_filepath = str(out)
    ort.InferenceSession(str(model), so, providers=["CPUExecutionProvider"])


def matmul_flops(model: Path, feeds: dict[str, np.ndarray]) -> dict[str, float]:
    """node name -> FLOPs of each MatMul / Gemm with a constant weight, from its real input."""
    import onnx
    import onnxruntime as ort
    from onnx import numpy_helper

    graph = onnx.load(str(model))
    weights = {i.name: numpy_helper.to_array(i).shape for i in graph.graph.initializer}
    nodes = [
        n for n in graph.graph.node if n.op_type in ("MatMul", "Gemm") and n.input[1] in weights
    ]
    for n in nodes:
        graph.graph.output.append(onnx.ValueInfoProto(name=n.input[0]))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(graph.SerializeToString(), opts, ["CPUExecutionProvider"])
    names = [n.input[0] for n in nodes]
    shapes = {name: a.shape for name, a in zip(names, sess.run(names, feeds), strict=True)}
    out = {}
    for n in nodes:
        rows = int(np.prod(shapes[n.input[0]][:-1]))
        k, m = weights[n.input[1]]
        out[n.name] = 2.0 * rows * k * m
    return out


def quantise_static(
    fp32: Path, out: Path, nodes: list[str], calib: list[dict], reduce_range: bool = False
) -> None:
    """QDQ int8 of ``nodes`` with MinMax calibration on ``calib`` (feeds); ``reduce_range``:
    7-bit weights."""
    from onnxruntime.quantization import (
        CalibrationDataReader,
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.it = iter(calib)

        def get_next(self) -> dict | None:
            return next(self.it, None)

    quantize_static(
        str(fp32),
        str(out),
        Reader(),
        quant_format=QuantFormat.QDQ,
        nodes_to_quantize=nodes,
        per_channel=True,
        reduce_range=reduce_range,
        activation_type=QuantType.QUInt8,
        weight_type=QuantType.QInt8,
        calibrate_method=CalibrationMethod.MinMax,
    )


def build(model_path: Path, grouping, recipe: Recipe) -> tuple[bytes, dict]:
    """The quantised graph's bytes and what went into it."""
    from service.pointcloud.grouping import group_batch

    clouds = calibration_clouds(recipe)
    calib = [group_batch(c[None], grouping) for c in clouds]
    with tempfile.TemporaryDirectory(prefix="pcan-int8-") as tmp:
        fp32, out = Path(tmp) / "fp32.onnx", Path(tmp) / "int8.onnx"
        fold_to_fp32(model_path, fp32)
        flops = matmul_flops(fp32, calib[0])
        nodes = sorted(flops, key=flops.get, reverse=True)[: recipe.largest]
        quantise_static(fp32, out, nodes, calib, recipe.reduce_range)
        data = out.read_bytes()
    share = sum(flops[n] for n in nodes) / sum(flops.values())
    return data, {"nodes": nodes, "flops_share": round(share, 4), "calib_clouds": len(clouds)}


def load_or_build(
    model_path: Path, sha256: str, grouping, recipe: Recipe, cache_dir: Path | None
) -> tuple[bytes, dict]:
    """The quantised graph: from its cache entry when it is whole, else built (and stored)."""
    import onnxruntime as ort

    t0 = time.perf_counter()
    folder = None
    if cache_dir is not None:
        key = compiled_cache.CacheKey(
            sha256 or compiled_cache.file_sha256(model_path),
            "onnxruntime",
            ort.__version__,
            "int8",
            compiled_cache.cpu_identity(),
            recipe.tag(),
        )
        try:
            folder = compiled_cache.entry_folder(cache_dir, key)
            blob, meta = folder / _BLOB, folder / _META
            if blob.is_file() and meta.is_file():
                data, report = blob.read_bytes(), json.loads(meta.read_text())
                # a torn or edited blob is rebuilt, never served
                if hashlib.sha256(data).hexdigest() == report.pop("sha256", None):
                    secs = round(time.perf_counter() - t0, 3)
                    return data, {**report, "folder": str(folder), "hit": True, "build_s": secs}
                log.warning("int8 cache entry %s does not match its sha; rebuilding", folder)
        except (OSError, ValueError) as exc:  # unreadable entry or disk: quantise in memory
            log.warning("int8 cache %s not usable (%s); quantising in memory", cache_dir, exc)
            folder = None
    data, report = build(model_path, grouping, recipe)
    info = {**report, "hit": False, "build_s": round(time.perf_counter() - t0, 3)}
    if folder is not None:
        try:  # the blob first, its sha last: a crash in between leaves an entry that rebuilds
            meta = json.dumps({**report, "sha256": hashlib.sha256(data).hexdigest()})
            for name, payload in ((_BLOB, data), (_META, meta.encode())):
                tmp = folder / f".{name}.{os.getpid()}.{secrets.token_hex(4)}"
                tmp.write_bytes(payload)
                os.replace(tmp, folder / name)
            info["folder"] = str(folder)
        except OSError as exc:
            log.warning("int8 cache %s not writable (%s)", folder, exc)
    return data, info
