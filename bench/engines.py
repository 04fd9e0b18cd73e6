"""ONNX Runtime vs OpenVINO on the demo model vs the fp32 GEMM floor (`python -m bench.engines`).

Batch 1, ``--threads`` threads, the model call only (grouping is an input), the shipped example
clouds, timed in turns (one call of each engine and of each GEMM per round) so a change of machine
load falls on all of them alike; medians of ``--rounds`` rounds. The floor: the model's GFLOP per
cloud (counted by torch's FlopCounterMode over the PyTorch network of the manifest's ``network``
block, the same restructured network that was exported) divided by the fastest fp32 SGEMM
2048^3 measured in the same rounds at the same thread count (ONNX Runtime's MatMul, i.e. MLAS,
and torch's ``matmul``, i.e. MKL). Then ``Engine(engine="auto")`` as the service builds it, with
its own measurement and parity gate. ``--rewrites`` (default: all four) times every engine on
the file as stored and with each in-memory graph rewrite for it in the same rounds: ``fold``
(BatchNormalization folded into the MatMul weights), ``long_max`` (the long max-pools in short
ReduceMax stages), ``tile`` (the T-Nets' 1024-wide layer and its max in tiles of 256 points)
and their combinations; then builds ``auto`` as the service does (its default rewrites) and
with none.
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bench.grouping import cpu_model
from service.model.engine import Engine, gate_clouds, openvino_precisions
from service.pointcloud.grouping import group_batch
from service.settings import DEMO_MODEL

# variant -> (fold_bn, long_max, tile_max) for the engine being timed
REWRITES = {
    "file": (False, False, False),
    "fold": (True, False, False),
    "long_max": (False, True, False),
    "fold+long_max": (True, True, False),
    "tile": (False, False, True),
    "tile+long_max": (False, True, True),
    "fold+tile": (True, False, True),
    "fold+tile+long_max": (True, True, True),
}
FLAGS = ("avx2", "avx512f", "avx512_bf16", "avx512_vnni", "amx_bf16", "amx_int8")
GEMM_N = 2048


def cpu_flags() -> str:
    """The flags of FLAGS this CPU has, for the report line (the service's own reading)."""
    from service.model import compiled_cache

    words = compiled_cache.cpu_flags()
    if not words:
        return "unknown"
    return " ".join(f for f in FLAGS if f in words) or "none of " + " ".join(FLAGS)


def model_gflop(engine: Engine) -> float:
    """GFLOP per cloud of the engine's model: FlopCounterMode over its PyTorch network."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from model_export.network import NetworkConfig, build_network
    from model_export.network_embed import grouped_inputs

    config = NetworkConfig.from_dict(engine.manifest.network)
    model = build_network(config).eval()
    inputs = grouped_inputs(gate_clouds(engine.num_points)[:1], config)
    with FlopCounterMode(display=False) as counter, torch.inference_mode():
        model(*inputs)
    return counter.get_total_flops() / 1e9


def gemm_calls(threads: int, n: int = GEMM_N) -> dict[str, Callable[[], object]]:
    """fp32 n x n x n matmuls at ``threads`` threads: ONNX Runtime (MLAS) and torch (MKL)."""
    import onnxruntime as ort
    import torch
    from onnx import TensorProto, helper

    rng = np.random.default_rng(0)
    a, b = (rng.standard_normal((n, n), dtype=np.float32) for _ in range(2))
    spec = [helper.make_tensor_value_info(x, TensorProto.FLOAT, [n, n]) for x in "abc"]
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["a", "b"], ["c"])], "gemm", spec[:2], spec[2:]
    )
    onnx_model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = threads, 1
    sess = ort.InferenceSession(
        onnx_model.SerializeToString(), opts, providers=["CPUExecutionProvider"]
    )
    torch.set_num_threads(threads)
    ta, tb = torch.from_numpy(a), torch.from_numpy(b)

    def ort_gemm() -> object:
        return sess.run(None, {"a": a, "b": b})

    def torch_gemm() -> object:
        with torch.inference_mode():
            return ta @ tb

    return {"SGEMM onnxruntime (MLAS)": ort_gemm, "SGEMM torch (MKL)": torch_gemm}


def bf16_gemm_calls(threads: int, n: int = GEMM_N) -> dict[str, Callable[[], object]]:
    """A bf16 n x n x n matmul (torch: oneDNN on AVX512-BF16 / AMX), where the CPU has bf16
    units; the AMX target is against this rate. Empty elsewhere (it would be emulated)."""
    from service.model.compiled_cache import cpu_flags

    if not {"avx512_bf16", "amx_bf16"} & cpu_flags():
        return {}
    import torch

    torch.set_num_threads(threads)
    rng = np.random.default_rng(1)
    a, b = (torch.from_numpy(rng.standard_normal((n, n), dtype=np.float32)) for _ in range(2))
    a, b = a.bfloat16(), b.bfloat16()

    def bf16_gemm() -> object:
        with torch.inference_mode():
            return a @ b

    return {"BF16 GEMM torch": bf16_gemm}


_START = """
import json, os, sys, time
t0 = time.perf_counter()
from service.factory import get_engine
from service.settings import Settings
t1 = time.perf_counter()
e = get_engine(Settings())  # as `pcan serve` builds it, from PCAN_* in the environment
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "engine_s": t2 - t1, "engine": e.engine_name,
                  "precision": e.precision, "rewrite": e.rewrite, "choice": e.choice,
                  "cache": [c.cache for c in e.candidates if c.cache]}))
"""


def _start_once(model: Path, engine: str, cache: str) -> dict:
    """One engine start in a fresh process, built from settings as the service builds it (its
    defaults; ``cache``: the compiled-model cache folder, "" for none)."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "PCAN_MODEL__PATH": str(model), "PCAN_MODEL__ENGINE": engine}
    env["PCAN_MODEL__COMPILE_CACHE"] = "true" if cache else "false"
    if cache:
        env["PCAN_MODEL__CACHE_DIR"] = cache
    out = subprocess.run(
        [sys.executable, "-c", _START], capture_output=True, text=True, check=True, env=env
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def start_times(model: Path, repeats: int) -> None:
    """Start-up of the service's engine (``get_engine(Settings())`` in a fresh process, the
    settings' defaults, imports the engine makes included): ONNX Runtime alone, then ``auto``
    with an empty cache folder (cold: every candidate built, gated and timed, the choice
    recorded) and with the same folder again (warm: the recorded choice, gated alone). ORT and
    the warm starts alternate, ``repeats`` of each; medians, and each as a ratio to ORT's."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="pcan-cache-") as cache:
        _start_table(model, repeats, cache)


def _start_table(model: Path, repeats: int, cache: str) -> None:
    ort_s, warm_s = [], []
    ort_s.append(_start_once(model, "onnxruntime", "")["engine_s"])
    cold = _start_once(model, "auto", cache)
    warm = []
    for _ in range(repeats):
        warm.append(_start_once(model, "auto", cache))
        warm_s.append(warm[-1]["engine_s"])
        ort_s.append(_start_once(model, "onnxruntime", "")["engine_s"])
    ort = float(np.median(ort_s))
    print(f"engine start, {model.name}: {repeats} warm starts between {len(ort_s)} ORT starts")
    print("| start | s (median) | range s | vs ORT | engine kept | choice |")
    print("|---|---:|---:|---:|---|---|")

    def row(name: str, times: list[float], r: dict | None) -> None:
        kept = "onnxruntime fp32" if r is None else f"{r['engine']} {r['precision']}"
        choice = (
            "-"
            if r is None
            else (
                "read from the record"
                if r["choice"].get("cached")
                else f"measured ({r['choice'].get('measure_s', 0):.1f} s)"
            )
        )
        med = float(np.median(times))
        print(
            f"| {name} | {med:.2f} | {min(times):.2f}-{max(times):.2f} | {med / ort:.2f}x "
            f"| {kept} | {choice} |"
        )

    row("onnxruntime (no choice)", ort_s, None)
    row("auto, cold (empty cache folder)", [cold["engine_s"]], cold)
    row("auto, warm (same folder)", warm_s, warm[-1])
    check = [w["choice"].get("check_s") for w in warm]
    print(f"warm: the chosen engine's parity gate took {check} s")
    print(f"the record: {cold['choice']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--model", type=Path, default=DEMO_MODEL)
    ap.add_argument(
        "--rewrites",
        nargs="+",
        choices=tuple(REWRITES),
        default=list(REWRITES),
        help="graph variants timed for each engine, in the same rounds",
    )
    ap.add_argument(
        "--start",
        type=int,
        default=0,
        metavar="N",
        help="only time engine start-up: ORT, auto cold (empty cache), N auto warm starts",
    )
    args = ap.parse_args()
    if args.start:
        import os

        ov = openvino_precisions()
        print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; openvino precisions: {ov}")
        load = " ".join(f"{x:.1f}" for x in os.getloadavg())
        when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        print(f"{os.cpu_count()} CPUs, load average {load}; {when}")
        start_times(args.model, args.start)
        return
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; openvino precisions: {openvino_precisions()}")
    print(
        f"python {platform.python_version()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
    )
    kinds = [("onnxruntime", "fp32")] + [("openvino", p) for p in openvino_precisions()]
    engines: dict[str, Engine] = {}
    for eng, prec in kinds:
        for variant in args.rewrites:  # each engine with its own sessions rewritten
            fold, long_max, tile = REWRITES[variant]
            engines[f"{eng} {prec}|{variant}"] = Engine(
                args.model,
                threads=args.threads,
                engine=eng,
                precision=prec,
                fold_bn=(eng,) if fold else (),
                long_max=(eng,) if long_max else (),
                tile_max=(eng,) if tile else (),
            )
    ref = Engine(args.model, threads=args.threads)  # FLOPs and grouping: the file as stored
    gflop = model_gflop(ref)
    gemms = gemm_calls(args.threads)
    bf16_gemms = bf16_gemm_calls(args.threads)
    feeds = [group_batch(c[None], ref.grouping) for c in gate_clouds(ref.num_points)]
    calls: dict[str, Callable[[int], object]] = {
        name: (lambda r, e=e: e.run(feeds[r % len(feeds)])) for name, e in engines.items()
    }
    calls.update({name: (lambda r, g=g: g()) for name, g in {**gemms, **bf16_gemms}.items()})
    for call in calls.values():  # warm-up
        call(0)
    times: dict[str, list[float]] = {name: [] for name in calls}
    cpu: dict[str, list[float]] = {name: [] for name in calls}
    for r in range(args.rounds):
        for name, call in calls.items():
            t0, c0 = time.perf_counter(), time.process_time()
            call(r)
            times[name].append((time.perf_counter() - t0) * 1e3)
            cpu[name].append((time.process_time() - c0) * 1e3)
    ms = {name: float(np.median(t)) for name, t in times.items()}
    cpu_ms = {name: float(np.median(t)) for name, t in cpu.items()}
    cpu_rate = max(2 * GEMM_N**3 / cpu_ms[name] / 1e6 for name in gemms)
    cpu_floor = gflop / cpu_rate * 1e3
    rates = {name: 2 * GEMM_N**3 / ms[name] / 1e6 for name in gemms}
    rate = max(rates.values())
    floor = gflop / rate * 1e3
    print(f"\nbatch 1, {args.threads} thread(s), median of {args.rounds} rounds in turns")
    print(f"model: {gflop:.2f} GFLOP per cloud (torch FlopCounterMode, matmul FLOPs)")
    for name, g in rates.items():
        print(
            f"{name} {GEMM_N}^3: {ms[name]:.1f} ms wall = {g:.1f} GFLOP/s; "
            f"{cpu_ms[name]:.1f} ms CPU"
        )
    print(f"fp32 floor = {gflop:.2f} GFLOP / {rate:.1f} GFLOP/s = {floor:.1f} ms wall")
    print(f"  (by process CPU time: {gflop:.2f} / {cpu_rate:.1f} = {cpu_floor:.1f} ms)")
    floors = {"fp32": floor}
    for name in bf16_gemms:
        g = 2 * GEMM_N**3 / ms[name] / 1e6
        floors["bf16"] = gflop / g * 1e3
        print(f"{name} {GEMM_N}^3: {ms[name]:.1f} ms wall = {g:.1f} GFLOP/s")
        print(f"bf16 floor = {gflop:.2f} GFLOP / {g:.1f} GFLOP/s = {floors['bf16']:.1f} ms wall")
    print()
    base = ms.get("onnxruntime fp32|file", ms[next(iter(engines))])
    print(
        "| engine | rewrite | model ms wall | vs ONNX Runtime on the file | vs the same engine "
        "on the file | vs fp32 floor | GFLOP/s | model ms CPU | vs floor (CPU) | parity cosine "
        "(min) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, e in engines.items():
        cos = e.candidates[0].cosine_min if e.candidates else 1.0
        kind, _ = name.split("|")
        plain = f"{kind}|file"
        speed = f"{ms[plain] / ms[name]:.3f}x" if name != plain and plain in ms else "-"
        print(
            f"| {kind} | {e.rewrite or '-'} | {ms[name]:.1f} | {base / ms[name]:.2f}x | {speed} "
            f"| {ms[name] / floor:.2f}x | {gflop / ms[name] * 1e3:.1f} | {cpu_ms[name]:.1f} "
            f"| {cpu_ms[name] / cpu_floor:.2f}x | {cos:.6f} |"
        )
    for service in (True, False):  # as the service builds it (its default rewrites), and none
        auto = Engine(
            args.model,
            threads=args.threads,
            engine="auto",
            fold_bn=service,
            long_max=service,
            tile_max=service,
        )
        applied = tuple(e in auto.rewrite for e in ("fold_bn", "long_max", "tile_max"))
        variant = next((v for v, r in REWRITES.items() if r == applied), "")
        kept = f"{auto.engine_name} {auto.precision}|{variant}"
        own = floors.get(auto.precision, floor)  # the floor of the precision it runs in
        print(
            f"\nengine=auto, {'the service defaults' if service else 'no rewrites'}: kept "
            f"{auto.engine_name} {auto.precision} {auto.rewrite or '(the file)'}: "
            f"{ms.get(kept, float('nan')) / floor:.2f}x the fp32 floor, "
            f"{ms.get(kept, float('nan')) / own:.2f}x the {auto.precision} floor where measured "
            "(timed above, wall)"
        )
        print("its own measurement at start:")
        for c in auto.candidates:
            t = "-" if c.model_ms is None else f"{c.model_ms:.1f} ms"
            print(
                f"  {c.engine} {c.precision} {c.rewrite or '-'}: {t}, cosine {c.cosine_min}, "
                f"passed {c.passed} {c.note}"
            )


if __name__ == "__main__":
    main()
