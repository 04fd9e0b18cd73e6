"""Load and soak a running pcan-service on loopback (`python -m bench.load`).

A bounded-time asyncio load generator: ``--clients`` concurrent clients each loop until
``--duration`` seconds have passed, sending a query (``POST /v1/query``) or, with probability
``--ingest-fraction``, an ingest (``POST /v1/submaps``) of a benchmark-style 4096-point submap.
Reports requests, errors by status, p50/p90/p99 latency and throughput per route, and the server's
resident memory sampled every second (start / end / max), to show that it stays flat.

Examples::

    python -m bench.load --url http://127.0.0.1:8000 --clients 4 --duration 60 --write-key K
    python -m bench.load --spawn --tiny-model --clients 2 --duration 5   # smoke run
    python -m bench.load --spawn --model runs/x/model.onnx --duration 600 --json soak.json

Only loopback targets are accepted: this tool is for measuring your own instance.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import ipaddress
import json
import os
import random
import re
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
N_CLOUDS = 32
SEED_SUBMAPS = 8


# --- inputs --------------------------------------------------------------------------------------
def prepared_cloud(seed: int, n: int = 4096) -> np.ndarray:
    """A benchmark-style submap: n points in [-1, 1]^3 clustered around a few centres."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.7, 0.7, size=(12, 3))
    pts = centres[rng.integers(0, 12, n)] + rng.normal(0, 0.08, size=(n, 3))
    return np.clip(pts, -1, 1).astype("<f8")


def cloud_bytes(seed: int) -> bytes:
    """The submap as PointNetVLAD .bin bytes (float64 x, y, z)."""
    return prepared_cloud(seed).tobytes()


def check_loopback(url: str) -> None:
    """Refuse any target that is not this machine's loopback interface."""
    host = urlsplit(url).hostname or ""
    if host == "localhost":
        return
    try:
        if ipaddress.ip_address(host).is_loopback:
            return
    except ValueError:
        pass
    raise SystemExit(f"refusing {url!r}: bench.load only targets loopback (127.0.0.1, ::1)")


# --- server -------------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn_server(
    model: Path | None,
    demo: bool,
    write_key: str,
    threads: int,
    data_dir: Path,
    *,
    extra_env: dict[str, str] | None = None,
    cpus: str | None = None,
):
    """Start ``pcan serve`` on a free loopback port -> (process, url, log file).

    ``extra_env`` adds PCAN_* settings; ``cpus`` (e.g. "0") pins the server with ``taskset -c``.
    """
    port = free_port()
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "PCAN_MODEL__THREADS": str(threads),
        "PCAN_INDEX__DATA_DIR": str(data_dir),
        "PCAN_AUTH__WRITE_KEYS": json.dumps([write_key]),
        "PCAN_LOG_LEVEL": "WARNING",
        **(extra_env or {}),
    }
    if model is not None:
        env["PCAN_MODEL__PATH"] = str(model)
    cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(port)]
    if cpus is not None:
        cmd = ["taskset", "-c", cpus, *cmd]
    if demo:
        cmd += ["--demo", "--data-dir", str(data_dir)]
    log = open(data_dir.parent / "server.log", "wb")  # noqa: SIM115 - closed by the caller
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    return proc, f"http://127.0.0.1:{port}", log


async def wait_ready(client: httpx.AsyncClient, proc, deadline_s: float) -> None:
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise SystemExit(f"server exited with {proc.returncode} before it was ready")
        try:
            if (await client.get("/readyz", timeout=2)).status_code == 200:
                return
        except httpx.TransportError:
            pass
        await asyncio.sleep(0.25)
    raise SystemExit(f"server not ready after {deadline_s:g} s")


def wait_ready_sync(url: str, proc, deadline_s: float = 600.0) -> None:
    """Block until ``url``/readyz answers 200; exit when the server dies or the deadline passes."""
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited with {proc.returncode} before it was ready")
        try:
            if httpx.get(url + "/readyz", timeout=2).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.25)
    raise SystemExit(f"server not ready after {deadline_s:g} s")


def rss_from_proc(pid: int) -> int | None:
    """Resident set size in bytes from /proc/<pid>/status (None when unreadable)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"^VmRSS:\s+(\d+)\s+kB", text, re.M)
    return int(m.group(1)) * 1024 if m else None


async def rss_from_metrics(client: httpx.AsyncClient) -> int | None:
    """``process_resident_memory_bytes`` from /metrics, when the server exports it."""
    try:
        text = (await client.get("/metrics", timeout=5)).text
    except httpx.HTTPError:
        return None
    m = re.search(r"^process_resident_memory_bytes\s+([0-9.e+]+)", text, re.M)
    return int(float(m.group(1))) if m else None


# --- load ---------------------------------------------------------------------------------------
@dataclass
class Stats:
    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    statuses: dict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    rss: list[tuple[float, int]] = field(default_factory=list)

    def record(self, route: str, status: str, seconds: float) -> None:
        self.latencies[route].append(seconds * 1e3)
        self.statuses[route][status] += 1


async def one_request(client, stats: Stats, route: str, **kw) -> None:
    t0 = time.perf_counter()
    try:
        r = await client.post(route, **kw)
        status = str(r.status_code)
    except httpx.HTTPError as exc:
        status = type(exc).__name__
    stats.record(route, status, time.perf_counter() - t0)


async def client_loop(
    client, stats: Stats, cid: int, end: float, ingest_fraction: float, write_key: str | None
) -> None:
    rng = random.Random(cid)
    n = 0
    while time.monotonic() < end:
        seed = rng.randrange(N_CLOUDS)
        files = {"file": ("c.bin", cloud_bytes(seed), "application/octet-stream")}
        if write_key and rng.random() < ingest_fraction:
            sid = f"load-{os.getpid()}-{cid}-{n}"
            data = {"id": sid, "format": "pnv-bin", "northing": float(n), "easting": float(cid)}
            headers = {"X-API-Key": write_key}
            await one_request(client, stats, "/v1/submaps", data=data, files=files, headers=headers)
        else:
            data = {"format": "pnv-bin", "top_k": 5}
            await one_request(client, stats, "/v1/query", data=data, files=files)
        n += 1


async def sample_rss(client, stats: Stats, pid: int | None, stop: asyncio.Event) -> None:
    t0 = time.monotonic()
    while not stop.is_set():
        rss = rss_from_proc(pid) if pid else await rss_from_metrics(client)
        if rss is not None:
            stats.rss.append((time.monotonic() - t0, rss))
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), timeout=1.0)


async def seed_map(client, write_key: str | None) -> None:
    """A few submaps so that queries have something to match (skipped without a write key)."""
    if not write_key:
        return
    for i in range(SEED_SUBMAPS):
        files = {"file": ("s.bin", cloud_bytes(i), "application/octet-stream")}
        data = {"id": f"load-seed-{i}", "format": "pnv-bin"}
        r = await client.post(
            "/v1/submaps", data=data, files=files, headers={"X-API-Key": write_key}
        )
        if r.status_code not in (201, 409):
            raise SystemExit(f"seeding failed: {r.status_code} {r.text[:300]}")


async def run_load(args, url: str, pid: int | None, proc=None) -> dict:
    limits = httpx.Limits(max_connections=args.clients + 2)
    async with httpx.AsyncClient(base_url=url, timeout=args.timeout, limits=limits) as client:
        await wait_ready(client, proc, args.ready_timeout)
        await seed_map(client, args.write_key)
        stats = Stats()
        stop = asyncio.Event()
        sampler = asyncio.create_task(sample_rss(client, stats, pid, stop))
        t0 = time.monotonic()
        end = t0 + args.duration
        await asyncio.gather(
            *(
                client_loop(client, stats, c, end, args.ingest_fraction, args.write_key)
                for c in range(args.clients)
            )
        )
        elapsed = time.monotonic() - t0
        stop.set()
        await sampler
        final = rss_from_proc(pid) if pid else await rss_from_metrics(client)
        if final is not None:
            stats.rss.append((elapsed, final))
    return report(stats, elapsed, args)


def report(stats: Stats, elapsed: float, args) -> dict:
    routes = {}
    for route, lat in sorted(stats.latencies.items()):
        a = np.asarray(lat)
        statuses = dict(stats.statuses[route])
        errors = {s: n for s, n in statuses.items() if not s.startswith("2")}
        routes[route] = {
            "requests": len(a),
            "errors": errors,
            "statuses": statuses,
            "throughput_rps": len(a) / elapsed,
            "p50_ms": float(np.percentile(a, 50)),
            "p90_ms": float(np.percentile(a, 90)),
            "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max()),
        }
    rss = [r for _, r in stats.rss]
    out = {
        "clients": args.clients,
        "duration_s": elapsed,
        "ingest_fraction": args.ingest_fraction,
        "requests": sum(r["requests"] for r in routes.values()),
        "errors": sum(sum(r["errors"].values()) for r in routes.values()),
        "throughput_rps": sum(r["requests"] for r in routes.values()) / elapsed,
        "routes": routes,
        "rss_bytes": (
            {"start": rss[0], "end": rss[-1], "max": max(rss), "samples": len(rss)} if rss else None
        ),
        "rss_series": stats.rss,
    }
    return out


def print_report(r: dict) -> None:
    print(
        f"{r['requests']} requests in {r['duration_s']:.1f} s with {r['clients']} clients "
        f"({r['throughput_rps']:.1f} req/s), {r['errors']} errors"
    )
    print(f"{'route':<14}{'n':>7}{'req/s':>8}{'p50 ms':>9}{'p90 ms':>9}{'p99 ms':>9}  statuses")
    for route, s in r["routes"].items():
        print(
            f"{route:<14}{s['requests']:>7}{s['throughput_rps']:>8.1f}{s['p50_ms']:>9.1f}"
            f"{s['p90_ms']:>9.1f}{s['p99_ms']:>9.1f}  {s['statuses']}"
        )
    rss = r["rss_bytes"]
    if rss:
        mib = 2**20
        print(
            f"server RSS: start {rss['start'] / mib:.1f} MiB, end {rss['end'] / mib:.1f} MiB, "
            f"max {rss['max'] / mib:.1f} MiB ({rss['samples']} samples)"
        )
    else:
        print("server RSS: not available (use --spawn or --pid)")


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="python -m bench.load", description=__doc__.split("\n\n")[0].split("(")[0]
    )
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--url", help="A running service on loopback, e.g. http://127.0.0.1:8000")
    target.add_argument("--spawn", action="store_true", help="Start a server on a free port.")
    p.add_argument("--pid", type=int, help="With --url: the server's pid, to sample its RSS.")
    p.add_argument("--model", type=Path, help="--spawn: ONNX model (default: the demo model).")
    p.add_argument("--demo", action="store_true", help="--spawn: serve --demo (builds its map).")
    p.add_argument(
        "--tiny-model", action="store_true", help="--spawn: export and serve a tiny random model."
    )
    p.add_argument("--threads", type=int, default=1, help="--spawn: ONNX Runtime threads.")
    p.add_argument("--clients", type=int, default=4, help="Concurrent clients.")
    p.add_argument("--duration", type=float, default=60.0, help="Seconds of load.")
    p.add_argument("--ingest-fraction", type=float, default=0.2, help="Share of ingests (0..1).")
    p.add_argument("--write-key", help="Write key (ingests; generated with --spawn).")
    p.add_argument("--timeout", type=float, default=60.0, help="Per-request timeout in seconds.")
    p.add_argument("--ready-timeout", type=float, default=300.0, help="Seconds to wait for ready.")
    p.add_argument("--json", type=Path, help="Also write the report (with the RSS series) here.")
    args = p.parse_args(argv)
    if not 0.0 <= args.ingest_fraction <= 1.0:
        p.error("--ingest-fraction must be within [0, 1]")
    if args.clients < 1 or args.duration <= 0:
        p.error("need --clients >= 1 and --duration > 0")
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.url:
        check_loopback(args.url)
        result = asyncio.run(run_load(args, args.url.rstrip("/"), args.pid))
    else:
        args.write_key = args.write_key or "load-" + secrets.token_urlsafe(12)
        with tempfile.TemporaryDirectory(prefix="pcan-load-") as tmp:
            model = args.model
            if args.tiny_model:
                from model_export.export import export_tiny_model

                model = export_tiny_model(Path(tmp) / "model", seed=0)
            data_dir = Path(tmp) / "data"
            proc, url, log = spawn_server(model, args.demo, args.write_key, args.threads, data_dir)
            try:
                result = asyncio.run(run_load(args, url, proc.pid, proc))
            finally:
                proc.terminate()
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                log.close()
    print_report(result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
