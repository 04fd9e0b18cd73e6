"""Ingest throughput against model-only throughput: is storage the bottleneck?

Inputs: the demo map's prepared synthetic submaps (``service/model/demo/demo_map.npz``), one at a
time (batch 1, like ``POST /v1/submaps``). Three paths, submaps/s, measured in one run:

1. model only: ``Pipeline.prepare_bytes`` + ``embed_prepared`` (decode, pass-through preprocess,
   grouping, model);
2. ingest in process: ``service.ingest.ingest`` (what the route calls), i.e. (1) +
   ``MapIndex.add_many`` (SQLite WAL with synchronous=FULL, the cloud stored, faiss add,
   checkpoints every ``--checkpoint-every`` changes);
3. ingest over HTTP: ``pcan ingest`` of the same submaps as a PointNetVLAD-layout run folder into
   ``pcan serve`` on 127.0.0.1 (upload, multipart parse, (2), JSON answer).

Goal: (2) / (1) >= 0.9. ORT threads and faiss threads are set explicitly. Prints a table.

    .venv/bin/python -m bench.ingest [--n 64] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.stages import cpu_model
from service.factory import get_pipeline
from service.layout import CSV_HEADER, EVAL_CSV, EVAL_FOLDER, read_run
from service.pipeline import Pipeline
from service.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "service/model/demo/model.onnx"
DEMO_MAP = ROOT / "service/model/demo/demo_map.npz"


def load_clouds(n: int) -> list[bytes]:
    """n prepared submaps as PointNetVLAD .bin bytes (float64 x, y, z)."""
    with np.load(DEMO_MAP) as z:
        clouds = z["clouds"][:n]
    return [np.ascontiguousarray(c, dtype="<f8").tobytes() for c in clouds]


def model_only(pipeline: Pipeline, blobs: list[bytes]) -> float:
    t0 = time.perf_counter()
    for b in blobs:
        _c, prep, _t = pipeline.prepare_bytes(b, "pnv-bin")
        pipeline.embed_prepared(prep.points[None])
    return len(blobs) / (time.perf_counter() - t0)


def ingest_in_process(pipeline: Pipeline, blobs: list[bytes]) -> float:
    """The data plane's ingest (what ``POST /v1/submaps`` calls, without HTTP), clouds stored."""
    from service.index.catalog import SubmapIn
    from service.ingest import ingest

    t0 = time.perf_counter()
    for i, b in enumerate(blobs):
        meta = SubmapIn(id=f"bench-{i}", northing=float(i), easting=0.0, run="bench")
        ingest(pipeline, b, meta, fmt="pnv-bin", store_cloud=True)
    return len(blobs) / (time.perf_counter() - t0)


def write_run_folder(folder: Path, blobs: list[bytes]) -> None:
    """A PointNetVLAD-layout run: pointcloud_20m/<ts>.bin + pointcloud_locations_20m.csv."""
    sub = folder / EVAL_FOLDER
    sub.mkdir(parents=True)
    lines = [",".join(CSV_HEADER)]
    for i, b in enumerate(blobs):
        ts = 1_600_000_000_000_000 + i * 1_000_000
        (sub / f"{ts}.bin").write_bytes(b)
        lines.append(f"{ts},{5_735_000 + 20.0 * i:.3f},620000.000")
    (folder / EVAL_CSV).write_text("\n".join(lines) + "\n")
    assert len(read_run(folder).rows) == len(blobs)  # the layout the service reads


def ingest_http(blobs: list[bytes], tmp: Path, threads: int, checkpoint_every: int) -> float:
    """``pcan ingest`` into a spawned server -> submaps/s as the client saw it."""
    from bench.load import spawn_server, wait_ready_sync

    key = "bench-" + secrets.token_urlsafe(8)
    run = tmp / "http_run"
    write_run_folder(run, blobs)
    env = {"PCAN_INDEX__THREADS": "1", "PCAN_INDEX__CHECKPOINT_EVERY": str(checkpoint_every)}
    proc, url, log = spawn_server(MODEL, False, key, threads, tmp / "http_data", extra_env=env)
    try:
        import httpx

        wait_ready_sync(url, proc, 300)
        cmd = [sys.executable, "-m", "service.cli", "ingest", str(run), "--url", url,
               "--key", key, "--format", "pnv-bin", "--prepared"]  # fmt: skip
        env_c = {**os.environ, "PYTHONPATH": str(ROOT), "HOME": str(tmp)}  # own resume state
        t0 = time.perf_counter()
        done = subprocess.run(cmd, env=env_c, capture_output=True, text=True)
        dt = time.perf_counter() - t0
        if done.returncode != 0:
            raise SystemExit(f"pcan ingest failed ({done.returncode}): {done.stderr[-500:]}")
        count = httpx.get(url + "/v1/info", headers={"X-API-Key": key}, timeout=10).json()
        if count["index"]["count"] != len(blobs):
            raise SystemExit(f"server holds {count['index']['count']} submaps, sent {len(blobs)}")
        return len(blobs) / dt
    finally:
        proc.terminate()
        proc.wait(timeout=15)
        log.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=64, help="submaps per path")
    ap.add_argument("--threads", type=int, default=2, help="ONNX Runtime intra-op threads")
    ap.add_argument("--checkpoint-every", type=int, default=1000)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical CPUs visible)")
    print(f"{args.n} prepared submaps, batch 1, ORT threads {args.threads}, faiss 1 thread\n")
    blobs = load_clouds(args.n)
    with tempfile.TemporaryDirectory(prefix="pcan-ingest-") as tmp_s:
        tmp = Path(tmp_s)
        settings = Settings()
        settings.model.path, settings.model.threads = MODEL, args.threads
        settings.model.max_batch = 1
        settings.index.data_dir, settings.index.kind = tmp / "inproc", "flat"
        settings.index.checkpoint_every, settings.index.threads = args.checkpoint_every, 1
        pipeline = get_pipeline(settings)
        index = pipeline.index
        model_only(pipeline, blobs[:4])  # warm-up
        rates = {"model only": model_only(pipeline, blobs)}
        rates["ingest, in process"] = ingest_in_process(pipeline, blobs)
        index.close()
        rates["ingest, HTTP (pcan ingest)"] = ingest_http(
            blobs, tmp, args.threads, args.checkpoint_every
        )
    base = rates["model only"]
    print("| path | submaps/s | ratio to model only |\n|---|---:|---:|")
    for name, r in rates.items():
        print(f"| {name} | {r:.2f} | {r / base:.2f} |")
    ratio = rates["ingest, in process"] / base
    verdict = "meets" if ratio >= 0.9 else "misses"
    print(f"\ningest (in process) / model only = {ratio:.2f} ({verdict} goal >= 0.9)")
    if args.json:
        args.json.write_text(json.dumps({"cpu": cpu_model(), "rates": rates}, indent=2) + "\n")


if __name__ == "__main__":
    main()
