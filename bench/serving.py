"""Serving over real HTTP: end-to-end latency vs model + search, concurrency, thread split, cores.

1. In process (no HTTP): grouping + model (``Engine.embed``, batch 1) and search (flat index of
   the demo map's size) on a prepared demo submap, p50 over ``--requests`` repeats.
2. End to end: ``pcan serve --demo`` on 127.0.0.1 (uvicorn), one client sending the same file to
   ``POST /v1/query`` ``--requests`` times; client-side p50/p90/p99 against (1).
3. Concurrency: for each thread split ``TxW`` (ONNX Runtime intra-op threads x API worker
   threads, ``PCAN_MODEL__THREADS`` / ``PCAN_API__WORKER_THREADS``), 1, 2, 4, 8 closed-loop
   clients for ``--duration`` s each (``bench.load``): throughput and p50/p99.
4. Cores: the same with the server pinned to one core (``taskset -c 0``); the ratio of the best
   2-core throughput to the best 1-core throughput.

``--engines onnxruntime openvino auto`` instead: for each engine (``PCAN_MODEL__ENGINE``, the same
in process), (1) and (2) in turns (one HTTP request, one in-process run) at 1 model thread, then
the default 1x2 split at ``--clients`` (e.g. 8) with a query queue as deep as the clients.

A benchmark: prints markdown tables, writes JSON and a PNG, asserts nothing about time.

    .venv/bin/python -m bench.serving [--duration 12] [--requests 60] [--png bench/plots/...]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import secrets
import subprocess
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import faiss
import httpx
import numpy as np

from bench.load import run_load, spawn_server, wait_ready_sync
from bench.stages import cpu_model, random_flat_store, service_engine
from service.pointcloud.formats import read_cloud
from service.pointcloud.preprocess import PreprocessParams, preprocess

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "service/model/demo/model.onnx"
EXAMPLE = ROOT / "service/model/demo/examples/run_04_1600345768178411.bin"
PLOTS = ROOT / "bench/plots"
DEFAULT_SPLITS = ("2x8", "2x2", "2x1", "1x2", "1x8")
ONE_CORE_SPLITS = ("1x1", "1x8")


def parse_split(text: str) -> tuple[int, int]:
    """'2x8' -> (ORT threads 2, API worker threads 8)."""
    try:
        t, w = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"thread split is TxW, e.g. 2x8, not {text!r}") from exc
    if t < 1 or w < 1:
        raise argparse.ArgumentTypeError("thread counts must be >= 1")
    return t, w


def pct(a: list[float] | np.ndarray, q: float) -> float:
    return float(np.percentile(np.asarray(a, dtype=np.float64), q))


# --- 1. in process -------------------------------------------------------------------------------
def in_process(
    threads: int, repeats: int, n_map: int, engine_name: str = "onnxruntime"
) -> dict[str, float]:
    """p50 ms of grouping, model and search for the prepared example, batch 1."""
    # the graph rewrites the service applies by default (its settings')
    engine = service_engine(MODEL, engine_name, threads)
    cloud = read_cloud(EXAMPLE.read_bytes(), "pnv-bin")
    pts = preprocess(cloud.xyz, PreprocessParams(), seed=0).points[None]
    store = random_flat_store(n_map, engine.descriptor_dim)
    engine.embed(pts)  # warm-up
    grouping, model, search = [], [], []
    for _ in range(repeats):
        res = engine.embed(pts)
        grouping.append(res.timings_ms["grouping"])
        model.append(res.timings_ms["model"])
        t0 = time.perf_counter()
        store.search(res.descriptors, 5)
        search.append((time.perf_counter() - t0) * 1e3)
    return {"grouping": pct(grouping, 50), "model": pct(model, 50), "search": pct(search, 50)}


# --- servers -------------------------------------------------------------------------------------
class Server:
    """``pcan serve --demo`` with a thread split, optionally pinned to some CPUs."""

    def __init__(
        self,
        data_dir: Path,
        threads: int,
        workers: int,
        cpus: str | None = None,
        engine: str = "onnxruntime",
        query_queue: int | None = None,
    ):
        env = {
            "PCAN_API__WORKER_THREADS": str(workers),
            "PCAN_INDEX__THREADS": "1",
            "PCAN_MODEL__ENGINE": engine,
        }
        if query_queue is not None:
            env["PCAN_API__QUERY_QUEUE"] = str(query_queue)
        self.proc, self.url, self.log = spawn_server(
            None, True, "bench-" + secrets.token_urlsafe(8), threads, data_dir,
            extra_env=env, cpus=cpus,
        )  # fmt: skip

    def __enter__(self) -> Server:
        try:
            wait_ready_sync(self.url, self.proc)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()


# --- 2. end to end -------------------------------------------------------------------------------
def end_to_end(url: str, repeats: int) -> dict:
    """Sequential POST /v1/query of the example -> client p50/p90/p99 and server stage p50s."""
    data = EXAMPLE.read_bytes()
    lat, stages = [], {}
    with httpx.Client(base_url=url, timeout=60) as client:
        for i in range(repeats + 3):
            files = {"file": (EXAMPLE.name, data, "application/octet-stream")}
            t0 = time.perf_counter()
            r = client.post("/v1/query", data={"format": "pnv-bin", "top_k": 5}, files=files)
            dt = (time.perf_counter() - t0) * 1e3
            if r.status_code != 200:
                raise SystemExit(f"query failed: {r.status_code} {r.text[:300]}")
            if i < 3:
                continue  # warm-up
            lat.append(dt)
            for k, v in r.json()["timings_ms"].items():
                stages.setdefault(k, []).append(v)
    return {
        "p50_ms": pct(lat, 50),
        "p90_ms": pct(lat, 90),
        "p99_ms": pct(lat, 99),
        "server_stage_p50_ms": {k: pct(v, 50) for k, v in stages.items()},
    }


def interleaved(url: str, repeats: int, n_map: int, engine_name: str) -> tuple[dict, dict]:
    """HTTP POST /v1/query and in-process grouping + model + search of the example, in turns.

    One HTTP request, then one in-process run, ``repeats`` times (after 3 warm-ups), so a change
    of machine load falls on both alike -> (HTTP p50/p90/p99, in-process stage p50s)."""
    engine = service_engine(MODEL, engine_name)
    data = EXAMPLE.read_bytes()
    pts = preprocess(read_cloud(data, "pnv-bin").xyz, PreprocessParams(), seed=0).points[None]
    store = random_flat_store(n_map, engine.descriptor_dim)
    lat, stages = [], {"grouping": [], "model": [], "search": []}
    with httpx.Client(base_url=url, timeout=60) as client:
        for i in range(repeats + 3):
            files = {"file": (EXAMPLE.name, data, "application/octet-stream")}
            t0 = time.perf_counter()
            r = client.post("/v1/query", data={"format": "pnv-bin", "top_k": 5}, files=files)
            dt = (time.perf_counter() - t0) * 1e3
            if r.status_code != 200:
                raise SystemExit(f"query failed: {r.status_code} {r.text[:300]}")
            res = engine.embed(pts)
            t0 = time.perf_counter()
            store.search(res.descriptors, 5)
            search = (time.perf_counter() - t0) * 1e3
            if i < 3:
                continue
            lat.append(dt)
            stages["grouping"].append(res.timings_ms["grouping"])
            stages["model"].append(res.timings_ms["model"])
            stages["search"].append(search)
    http = {"p50_ms": pct(lat, 50), "p90_ms": pct(lat, 90), "p99_ms": pct(lat, 99)}
    return http, {k: pct(v, 50) for k, v in stages.items()}


# --- 3-4. concurrency ----------------------------------------------------------------------------
def concurrency(url: str, clients: list[int], duration: float) -> list[dict]:
    rows = []
    for c in clients:
        args = SimpleNamespace(
            clients=c, duration=duration, ingest_fraction=0.0, write_key=None,
            timeout=120.0, ready_timeout=60.0,
        )  # fmt: skip
        r = asyncio.run(run_load(args, url, None))
        q = r["routes"].get("/v1/query", {})
        rows.append(
            {
                "clients": c,
                "requests": r["requests"],
                "errors": r["errors"],
                "throughput_rps": r["throughput_rps"],
                "ok_rps": (r["requests"] - r["errors"]) / r["duration_s"],
                "p50_ms": q.get("p50_ms", float("nan")),
                "p99_ms": q.get("p99_ms", float("nan")),
            }
        )
    return rows


def plot(results: dict, path: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    for name, rows in results.items():
        c = [r["clients"] for r in rows]
        style = "--" if name.startswith("1 core") else "-"
        a1.plot(c, [r["throughput_rps"] for r in rows], style, marker="o", label=name)
        a2.plot(c, [r["p99_ms"] for r in rows], style, marker="o", label=name)
    for ax, title in ((a1, "throughput (queries/s)"), (a2, "p99 latency (ms)")):
        ax.set_xscale("log", base=2)
        ax.set_xticks([1, 2, 4, 8], ["1", "2", "4", "8"])
        ax.set_xlabel("concurrent clients")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    a2.set_yscale("log")
    a1.legend(fontsize=7, title="ORT threads x API workers", title_fontsize=7)
    fig.suptitle(f"POST /v1/query, demo model, prepared submap ({cpu_model()})", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=60, help="sequential requests (1, 2)")
    ap.add_argument("--duration", type=float, default=12.0, help="seconds per concurrency level")
    ap.add_argument("--clients", default="1,2,4,8")
    ap.add_argument("--splits", type=parse_split, nargs="+", default=None, help="TxW, 2 cores")
    ap.add_argument("--one-core-splits", type=parse_split, nargs="+", default=None)
    ap.add_argument("--e2e-threads", type=int, nargs="+", default=[1, 2], help="ORT threads (2)")
    ap.add_argument("--e2e-only", action="store_true", help="skip the concurrency runs (3, 4)")
    ap.add_argument("--engines", nargs="+", choices=("onnxruntime", "openvino", "auto"))
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--png", type=Path, default=PLOTS / "latency_vs_concurrency.png")
    args = ap.parse_args()
    splits = args.splits or [parse_split(s) for s in DEFAULT_SPLITS]
    one_core = args.one_core_splits or [parse_split(s) for s in ONE_CORE_SPLITS]
    clients = [int(c) for c in args.clients.split(",")]
    faiss.omp_set_num_threads(1)

    print(f"CPU: {cpu_model()} ({os.cpu_count()} logical CPUs visible)")
    out: dict = {"cpu": cpu_model(), "cpus": os.cpu_count(), "duration_s": args.duration}
    if args.engines:
        by_engine(args, clients, out)
        return
    results = run_all(args, splits, one_core, clients, out)
    if results is None:
        return
    report(args, results, out)


def run_all(args, splits, one_core, clients, out) -> dict | None:
    """Sections 1-4; None when only the end-to-end part ran."""
    with tempfile.TemporaryDirectory(prefix="pcan-serving-") as tmp:
        data_dir = Path(tmp) / "data"
        # 1 + 2: in process vs end to end, per ORT thread count
        out["end_to_end"] = {}
        for t in args.e2e_threads:
            with Server(data_dir, t, max(2, t)) as srv:
                n_map = int(httpx.get(srv.url + "/v1/info", timeout=10).json()["index"]["count"])
                e2e = end_to_end(srv.url, args.requests)
            base = in_process(t, args.requests, n_map)
            ms = base["model"] + base["search"]
            gms = base["grouping"] + ms
            r1, r2 = e2e["p50_ms"] / ms, e2e["p50_ms"] / gms
            out["end_to_end"][t] = {"in_process_p50_ms": base, "http": e2e, "ratio": r1,
                                    "ratio_with_grouping": r2}  # fmt: skip
            print(f"\n## End to end vs in process (ORT threads {t}, batch 1, {args.requests} "
                  f"requests, map of {n_map})\n")  # fmt: skip
            print("| path | p50 ms | p90 ms | p99 ms |\n|---|---:|---:|---:|")
            print(f"| in process: model + search | {ms:.1f} | | |")
            print(f"| in process: grouping + model + search | {gms:.1f} | | |")
            print(f"| HTTP POST /v1/query (client side) | {e2e['p50_ms']:.1f} "
                  f"| {e2e['p90_ms']:.1f} | {e2e['p99_ms']:.1f} |")  # fmt: skip
            st = ", ".join(f"{k} {v:.1f}" for k, v in e2e["server_stage_p50_ms"].items())
            print(f"\nserver-reported stage p50 ms: {st}")
            verdict = "meets" if r1 <= 1.3 else "misses"
            print(f"HTTP p50 / (model + search) p50 = {r1:.2f} ({verdict} goal <= 1.3); "
                  f"/ (grouping + model + search) = {r2:.2f}")  # fmt: skip
        if args.e2e_only:
            if args.json:
                args.json.write_text(json.dumps(out, indent=2) + "\n")
            return None

        # 3 + 4: concurrency per thread split, on 2 cores and pinned to 1
        results: dict[str, list[dict]] = {}
        for label, cpus, todo in (("2 cores", None, splits), ("1 core", "0", one_core)):
            for t, w in todo:
                name = f"{label}, {t}x{w}"
                with Server(data_dir, t, w, cpus=cpus) as srv:
                    results[name] = concurrency(srv.url, clients, args.duration)
                print(f"  measured {name}", flush=True)
        out["concurrency"] = results
    return results


def by_engine(args, clients: list[int], out: dict) -> None:
    """Per engine: HTTP p50 vs grouping + model + search (1 thread), queries/s at clients."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="pcan-serving-") as tmp:
        data_dir = Path(tmp) / "data"
        for engine in args.engines:
            # a queue as deep as the clients: every query is served (none shed with a 503)
            with Server(data_dir, 1, 2, engine=engine, query_queue=max(clients)) as srv:
                info = httpx.get(srv.url + "/v1/info", timeout=10).json()
                n_map = int(info["index"]["count"])
                kept = f"{info['engine']['engine']} {info['engine']['precision']}"
                e2e, base = interleaved(srv.url, args.requests, n_map, engine)
                load = concurrency(srv.url, clients, args.duration)
            gms = base["grouping"] + base["model"] + base["search"]
            rows.append((engine, kept, base, gms, e2e, load))
            print(f"  measured {engine} ({kept})", flush=True)
    out["engines"] = [
        {"engine": e, "kept": k, "in_process_p50_ms": b, "http": h, "load": ld}
        for e, k, b, _, h, ld in rows
    ]
    print(f"\n## Engines over HTTP (1 model thread x 2 workers, batch 1, map of {n_map})\n")
    print("| engine (kept) | grouping + model + search p50 ms | HTTP p50 ms | ratio "
          "| clients | answered queries/s | p50 ms | p99 ms | errors |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for engine, kept, base, gms, e2e, load in rows:
        for r in load:
            print(f"| {engine} ({kept}) | {gms:.1f} ({base['grouping']:.1f} + {base['model']:.1f} "
                  f"+ {base['search']:.1f}) | {e2e['p50_ms']:.1f} | {e2e['p50_ms'] / gms:.2f} "
                  f"| {r['clients']} | {r['ok_rps']:.2f} | {r['p50_ms']:.0f} "
                  f"| {r['p99_ms']:.0f} | {r['errors']} |")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")


def report(args, results: dict, out: dict) -> None:
    """Concurrency table, the 1 vs 2 core verdict, the PNG and the JSON."""
    print(f"\n## Concurrency ({args.duration:g} s per level, closed loop, queries only)\n")
    print("| cores, ORT threads x workers | clients | req/s | p50 ms | p99 ms | errors |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, rows in results.items():
        for r in rows:
            print(f"| {name} | {r['clients']} | {r['throughput_rps']:.2f} | {r['p50_ms']:.0f} "
                  f"| {r['p99_ms']:.0f} | {r['errors']} |")  # fmt: skip
    best = {
        label: max(
            ((n, r) for n, rows in results.items() if n.startswith(label) for r in rows),
            key=lambda nr: nr[1]["throughput_rps"],
        )
        for label in ("2 cores", "1 core")
    }
    (n2, b2), (n1, b1) = best["2 cores"], best["1 core"]
    ratio = b2["throughput_rps"] / b1["throughput_rps"]
    out["best"] = {"2 cores": [n2, b2], "1 core": [n1, b1], "ratio": ratio}
    verdict = "meets" if ratio >= 1.8 else "misses"
    print(f"\nbest 2-core: {n2} at {b2['clients']} clients, {b2['throughput_rps']:.2f} req/s; "
          f"best 1-core: {n1} at {b1['clients']} clients, {b1['throughput_rps']:.2f} req/s; "
          f"ratio {ratio:.2f} ({verdict} goal >= 1.8)")  # fmt: skip
    png = plot(results, args.png)
    if png:
        print(f"plot: {png.relative_to(ROOT) if png.is_relative_to(ROOT) else png}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
