"""ONNX Runtime vs OpenVINO on the demo model, what engine=auto keeps (`python -m bench.engines`).

Batch 1, ``--threads`` threads, the model call only (grouping is an input), the shipped example
clouds, timed in turns (one call of each engine per round) so a change of machine load falls on
all engines alike; medians of ``--rounds`` rounds. Then ``Engine(engine="auto")`` as the service
builds it, with its own measurement and parity gate.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from bench.grouping import cpu_model
from service.model.engine import Engine, _gate_clouds, openvino_precisions
from service.pointcloud.grouping import group_batch
from service.settings import DEMO_MODEL

FLAGS = ("avx2", "avx512f", "avx512_bf16", "avx512_vnni", "amx_bf16", "amx_int8")


def cpu_flags() -> str:
    try:
        words = set(Path("/proc/cpuinfo").read_text().split())
    except OSError:
        return "unknown"
    return " ".join(f for f in FLAGS if f in words) or "none of " + " ".join(FLAGS)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--model", type=Path, default=DEMO_MODEL)
    args = ap.parse_args()
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; openvino precisions: {openvino_precisions()}")
    engines = {"onnxruntime fp32": Engine(args.model, threads=args.threads)}
    for p in openvino_precisions():
        engines[f"openvino {p}"] = Engine(
            args.model, threads=args.threads, engine="openvino", precision=p
        )
    ref = engines["onnxruntime fp32"]
    feeds = [group_batch(c[None], ref.grouping) for c in _gate_clouds(ref.num_points)]
    times: dict[str, list[float]] = {name: [] for name in engines}
    for r in range(args.rounds):
        f = feeds[r % len(feeds)]
        for name, e in engines.items():
            t0 = time.perf_counter()
            e._run(f)
            times[name].append((time.perf_counter() - t0) * 1e3)
    base = float(np.median(times["onnxruntime fp32"]))
    print(f"\nbatch 1, {args.threads} thread(s), median of {args.rounds} rounds in turns")
    print("| engine | model ms | vs ONNX Runtime | parity cosine (min) |")
    print("|---|---:|---:|---:|")
    for name, e in engines.items():
        ms = float(np.median(times[name]))
        cos = e.candidates[0].cosine_min if e.candidates else 1.0
        print(f"| {name} | {ms:.1f} | {base / ms:.2f}x | {cos:.6f} |")
    auto = Engine(args.model, threads=args.threads, engine="auto")
    print(f"\nengine=auto kept {auto.engine_name} {auto.precision}; its measurement:")
    for c in auto.candidates:
        ms = "-" if c.model_ms is None else f"{c.model_ms:.1f} ms"
        print(
            f"  {c.engine} {c.precision}: {ms}, cosine {c.cosine_min}, passed {c.passed} {c.note}"
        )


if __name__ == "__main__":
    main()
