"""Calibrated static int8 (QDQ) of the demo model behind the parity gate (`python -m bench.int8`).

The shipped model (int8-FC weights, fp16 storage) is first folded to a plain fp32 graph (ONNX
Runtime's basic optimisation: the weight DequantizeLinear / Cast nodes become constants), then
``onnxruntime.quantization.quantize_static`` writes QDQ models (per-channel int8 weights, uint8
activations with one fixed scale per tensor, MinMax calibration: static, so batch-invariant) for
a set of MatMul / Gemm nodes: every one, or only the ``--largest`` ones by FLOPs. Calibration
clouds: the demo map's prepared submaps (every ``--calib-step``-th); gate clouds: the shipped
examples of another traversal (the service's gate: cosine >= 0.999 to ONNX Runtime fp32 and the
same nearest other cloud). Each quantised model runs on ONNX Runtime and on OpenVINO (which maps
QDQ onto its int8 kernels); model time at batch 1, 1 thread, in turns with both fp32 engines.
Needs the ``train`` extra (``onnx``); a benchmark: prints a table, asserts nothing.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bench.engines import cpu_flags
from bench.grouping import cpu_model
from service.model.engine import _gate_clouds, parity
from service.pointcloud.grouping import GroupingParams, group_batch
from service.settings import DEMO_MODEL

DEMO_MAP = DEMO_MODEL.parent / "demo_map.npz"


def fold_to_fp32(model: Path, out: Path) -> None:
    """The model with its weight DequantizeLinear / Cast nodes folded into fp32 constants."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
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
    sess = ort.InferenceSession(graph.SerializeToString(), providers=["CPUExecutionProvider"])
    names = [n.input[0] for n in nodes]
    shapes = {name: a.shape for name, a in zip(names, sess.run(names, feeds), strict=True)}
    out = {}
    for n in nodes:
        rows = int(np.prod(shapes[n.input[0]][:-1]))
        k, m = weights[n.input[1]]
        out[n.name] = 2.0 * rows * k * m
    return out


def quantise(fp32: Path, out: Path, nodes: list[str], calib: list[dict]) -> float:
    """QDQ int8 of ``nodes`` with MinMax calibration on ``calib``; seconds taken."""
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

    t0 = time.perf_counter()
    quantize_static(
        str(fp32),
        str(out),
        Reader(),
        quant_format=QuantFormat.QDQ,
        nodes_to_quantize=nodes,
        per_channel=True,
        activation_type=QuantType.QUInt8,
        weight_type=QuantType.QInt8,
        calibrate_method=CalibrationMethod.MinMax,
    )
    return time.perf_counter() - t0


def ort_call(path: Path) -> Callable[[dict], np.ndarray]:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = 1, 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    return lambda f: sess.run(["descriptor"], f)[0]


def ov_call(path: Path) -> Callable[[dict], np.ndarray]:
    import openvino as ov

    config = {"INFERENCE_NUM_THREADS": 1, "NUM_STREAMS": 1, "PERFORMANCE_HINT": "LATENCY"}
    compiled = ov.Core().compile_model(str(path), "CPU", config)
    request, out = compiled.create_infer_request(), compiled.output("descriptor")
    return lambda f: np.asarray(request.infer(f)[out])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--largest", type=int, nargs="+", default=[3, 5, 8])
    ap.add_argument("--calib-step", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args()
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    grouping = GroupingParams()
    calib_clouds = np.load(DEMO_MAP)["clouds"].astype(np.float32)[:: args.calib_step]
    calib = [group_batch(c[None], grouping) for c in calib_clouds]
    gate = [group_batch(c[None], grouping) for c in _gate_clouds(4096)]
    tmp = Path(tempfile.mkdtemp(prefix="pcan-int8-"))
    fp32 = tmp / "fp32.onnx"
    fold_to_fp32(DEMO_MODEL, fp32)
    flops = matmul_flops(fp32, gate[0])
    total = sum(flops.values())
    ranked = sorted(flops, key=flops.get, reverse=True)
    print(f"{len(flops)} MatMul / Gemm nodes with constant weights, {total / 1e9:.2f} GFLOP")
    print(f"calibration: {len(calib)} demo-map submaps; gate: {len(gate)} shipped examples\n")

    ref = ort_call(DEMO_MODEL)
    reference = np.concatenate([ref(f) for f in gate])
    calls = {"onnxruntime fp32": ref, "openvino fp32": ov_call(DEMO_MODEL)}
    rows = []
    for n in [*args.largest, len(ranked)]:
        nodes = ranked[:n]
        name = "all" if n == len(ranked) else f"largest {n}"
        path = tmp / f"int8_{n}.onnx"
        secs = quantise(fp32, path, nodes, calib)
        share = sum(flops[x] for x in nodes) / total
        for engine, make in (("onnxruntime", ort_call), ("openvino", ov_call)):
            call = make(path)
            cos, same, ok = parity(reference, np.concatenate([call(f) for f in gate]))
            calls[f"{engine} int8 ({name})"] = call
            rows.append((name, share, secs, engine, cos, same, ok))
    times: dict[str, list[float]] = {k: [] for k in calls}
    for call in calls.values():
        call(gate[0])
    for r in range(args.rounds):
        for k, call in calls.items():
            t0 = time.perf_counter()
            call(gate[r % len(gate)])
            times[k].append((time.perf_counter() - t0) * 1e3)
    ms = {k: float(np.median(v)) for k, v in times.items()}
    print(f"batch 1, 1 thread, median of {args.rounds} rounds in turns")
    print(f"onnxruntime fp32 {ms['onnxruntime fp32']:.1f} ms, openvino fp32 "
          f"{ms['openvino fp32']:.1f} ms\n")  # fmt: skip
    print("| int8 nodes | share of FLOPs | engine | cosine (min) | same top-1 | gate "
          "| model ms | vs same engine fp32 |")  # fmt: skip
    print("|---|---:|---|---:|---|---|---:|---:|")
    for name, share, _secs, engine, cos, same, ok in rows:
        t, base = ms[f"{engine} int8 ({name})"], ms[f"{engine} fp32"]
        verdict = "pass" if ok else "FAIL"
        print(f"| {name} | {share:.0%} | {engine} | {cos:.5f} | {same} | {verdict} "
              f"| {t:.1f} | {base / t:.2f}x |")  # fmt: skip
    print(f"\nquantisation took {rows[-1][2]:.0f} s for every node ({tmp})")


if __name__ == "__main__":
    main()
