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

``--overload`` runs the admission-control scenario instead (see ``run_overload``): unloaded and
at-capacity baselines, then more query clients than the server has slots, alone and with
concurrent bulk ingests, with clients that honour ``Retry-After`` and with clients that retry at
once; ``--variant`` repeats the overload phases on a server with other settings and
``--compare-unbounded`` on one whose query queue is effectively unbounded (what the bound buys).
``--big-queries N`` sends N concurrent raw 2M-point scans against a 2 s request timeout and
reports when the server's CPU goes idle::

    python -m bench.load --spawn --demo --overload --clients 16 --duration 30 \
        --variant "bulk nice 0:PCAN_API__BULK_NICE=0" --compare-unbounded
    python -m bench.load --spawn --demo --big-queries 8
    python -m bench.load --spawn --slowloris 5000   # headers at 1 byte/s; server fds over time

Only loopback targets are accepted: this tool is for measuring your own instance.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import ipaddress
import json
import os
import random
import re
import secrets
import socket
import subprocess
import sys
import tarfile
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


# --- overload (admission control) ----------------------------------------------------------------
BULK_ROUTE = "/v1/submaps/bulk"


def bulk_archive(rows: int, seed0: int = 1000) -> bytes:
    """A PointNetVLAD-style run folder as a tar: locations CSV + one prepared .bin per row."""
    from service.layout import CSV_HEADER, EVAL_CSV, EVAL_FOLDER  # the names the service reads

    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tf:
        lines = [",".join(CSV_HEADER)]
        for i in range(rows):
            ts = str(1_600_000_000_000 + i)
            lines.append(f"{ts},{float(i)},{float(-i)}")
            data = cloud_bytes(seed0 + i)
            info = tarfile.TarInfo(f"bulk/{EVAL_FOLDER}/{ts}.bin")
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        csv = ("\n".join(lines) + "\n").encode()
        info = tarfile.TarInfo(f"bulk/{EVAL_CSV}")
        info.size = len(csv)
        tf.addfile(info, io.BytesIO(csv))
    return buf.getvalue()


@dataclass
class OverloadStats:
    latencies: dict[tuple[str, str], list[float]] = field(default_factory=lambda: defaultdict(list))
    rss: list[int] = field(default_factory=list)
    elapsed: float = 0.0

    def record(self, route: str, status: str, seconds: float) -> None:
        self.latencies[(route, status)].append(seconds * 1e3)

    def of(self, route: str, status: str) -> list[float]:
        return self.latencies.get((route, status), [])

    def statuses(self, route: str) -> dict[str, int]:
        return {st: len(v) for (r, st), v in sorted(self.latencies.items()) if r == route}


async def _timed_post(client, stats: OverloadStats, route: str, **kw):
    t0 = time.perf_counter()
    try:
        r = await client.post(route, **kw)
        status = str(r.status_code)
    except httpx.HTTPError as exc:
        r, status = None, type(exc).__name__
    stats.record(route, status, time.perf_counter() - t0)
    return r


async def _back_off(r, rng: random.Random, end: float) -> None:
    """Sleep for the answer's Retry-After (with jitter), never past the phase's end."""
    wait = min(float(r.headers.get("retry-after", "1")), 5.0) * (1 + 0.25 * rng.random())
    await asyncio.sleep(max(0.0, min(wait, end - time.monotonic())))


async def overload_query_loop(client, stats, cid: int, end: float, backoff: bool) -> None:
    rng = random.Random(cid)
    while time.monotonic() < end:
        files = {
            "file": ("c.bin", cloud_bytes(rng.randrange(N_CLOUDS)), "application/octet-stream")
        }
        r = await _timed_post(
            client, stats, "/v1/query", data={"format": "pnv-bin", "top_k": 5}, files=files
        )
        if backoff and r is not None and r.status_code in (429, 503):
            await _back_off(r, rng, end)


async def bulk_loop(client, stats, cid: int, end: float, archive: bytes, key: str) -> None:
    """Bulk-load the same run again and again (upsert); honour Retry-After on 429/503."""
    rng = random.Random(1000 + cid)
    while time.monotonic() < end:
        r = await _timed_post(
            client,
            stats,
            BULK_ROUTE,
            data={"format": "pnv-bin", "run": "bulk", "upsert": "true"},
            files={"file": ("run.tar", archive, "application/x-tar")},
            headers={"X-API-Key": key},
        )
        if r is not None and r.status_code in (429, 503):
            await _back_off(r, rng, end)


async def overload_phase(url, pid, *, clients, bulk_clients, duration, backoff, archive, key):
    """One phase on a running server -> OverloadStats (closed loop, bounded by ``duration``)."""
    limits = httpx.Limits(max_connections=clients + bulk_clients + 2)
    # long client timeout: a 504 must come from the server, not from this client
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        stats = OverloadStats()
        stop = asyncio.Event()

        async def sample() -> None:
            while not stop.is_set():
                rss = rss_from_proc(pid) if pid else None
                if rss is not None:
                    stats.rss.append(rss)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), timeout=1.0)

        sampler = asyncio.create_task(sample())
        t0 = time.monotonic()
        end = t0 + duration
        await asyncio.gather(
            *(overload_query_loop(client, stats, c, end, backoff) for c in range(clients)),
            *(bulk_loop(client, stats, c, end, archive, key) for c in range(bulk_clients)),
        )
        stats.elapsed = time.monotonic() - t0
        stop.set()
        await sampler
    return stats


def _p(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def overload_row(name: str, clients: int, bulk_clients: int, st: OverloadStats) -> dict:
    ok = st.of("/v1/query", "200")
    shed = st.of("/v1/query", "503") + st.of("/v1/query", "429")
    qs = st.statuses("/v1/query")
    bs = st.statuses(BULK_ROUTE)
    return {
        "phase": name,
        "clients": clients,
        "bulk_clients": bulk_clients,
        "ok_rps": len(ok) / st.elapsed,
        "ok_p50_ms": _p(ok, 50),
        "ok_p99_ms": _p(ok, 99),
        "shed": len(shed),
        "shed_p50_ms": _p(shed, 50),
        "shed_p99_ms": _p(shed, 99),
        "timeouts_504": qs.get("504", 0),
        "query_statuses": qs,
        "bulk_statuses": bs,
        "bulk_ok_p50_s": _p(st.of(BULK_ROUTE, "200"), 50) / 1e3,
        "rss_mib": [r / 2**20 for r in (st.rss[0], max(st.rss), st.rss[-1])] if st.rss else None,
    }


def print_overload(rows: list[dict], base_p99: float) -> None:
    print(
        "| phase | query clients + bulk | 200/s | 200 p50 / p99 ms | p99 / unloaded p99 "
        "| shed (503) n, p50 / p99 ms | 504 | bulk statuses, 200 p50 s "
        "| RSS start / max / end MiB |"
    )
    print("|---|---|---:|---|---:|---|---:|---|---|")
    for r in rows:
        rss = "/".join(f"{v:.0f}" for v in r["rss_mib"]) if r["rss_mib"] else "n/a"
        bulk = f"{r['bulk_statuses']}, {r['bulk_ok_p50_s']:.1f}" if r["bulk_clients"] else "-"
        shed = f"{r['shed']}, {r['shed_p50_ms']:.1f} / {r['shed_p99_ms']:.1f}" if r["shed"] else "0"
        print(
            f"| {r['phase']} | {r['clients']} + {r['bulk_clients']} | {r['ok_rps']:.1f} "
            f"| {r['ok_p50_ms']:.0f} / {r['ok_p99_ms']:.0f} | {r['ok_p99_ms'] / base_p99:.2f} "
            f"| {shed} | {r['timeouts_504']} | {bulk} | {rss} |"
        )
    other = {r["phase"]: r["query_statuses"] for r in rows}
    print(f"\nquery statuses per phase: {other}")


def run_overload(args) -> dict:
    """Baselines, then overload with bulk ingest (honouring Retry-After, then not)."""
    key = args.write_key or "load-" + secrets.token_urlsafe(12)
    archive = bulk_archive(args.bulk_rows)
    phases = [
        ("unloaded", 1, 0, args.baseline_duration, True),
        ("at capacity", args.capacity_clients, 0, args.baseline_duration, True),
        ("overload, honour Retry-After", args.clients, 0, args.duration, True),
        ("overload + bulk, honour Retry-After", args.clients, args.bulk_clients,
         args.duration, True),
        ("overload + bulk, retry at once", args.clients, args.bulk_clients,
         args.duration, False),
    ]  # fmt: skip
    servers = [("defaults", {})]
    for variant in args.variant:  # "label:KEY=VALUE,KEY=VALUE"
        label, _, assignments = variant.partition(":")
        env = dict(kv.split("=", 1) for kv in assignments.split(",") if kv)
        servers.append((label, env))
    if args.compare_unbounded:
        servers.append(("unbounded query queue", {"PCAN_API__QUERY_QUEUE": "10000"}))
    out = {"servers": {}}
    for label, env in servers:
        with tempfile.TemporaryDirectory(prefix="pcan-overload-") as tmp:
            data_dir = Path(tmp) / "data"
            model = args.model
            if args.tiny_model:
                from tests.support.tiny import export_tiny_model

                model = export_tiny_model(Path(tmp) / "model", seed=0)
            proc, url, log = spawn_server(
                model, args.demo, key, args.threads, data_dir, extra_env=env
            )
            try:
                wait_ready_sync(url, proc, args.ready_timeout)
                asyncio.run(_warm_up(url, key))
                todo = phases if not env else phases[2:4]
                rows = []
                for name, c, b, d, backoff in todo:
                    st = asyncio.run(
                        overload_phase(url, proc.pid, clients=c, bulk_clients=b, duration=d,
                                       backoff=backoff, archive=archive, key=key)
                    )  # fmt: skip
                    rows.append(overload_row(name, c, b, st))
                    print(f"  measured {label}: {name}", flush=True)
            finally:
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                log.close()
        out["servers"][label] = rows
    base = out["servers"]["defaults"][0]["ok_p99_ms"]
    for label, rows in out["servers"].items():
        print(f"\n## {label}\n")
        print_overload(rows, base)
    return out


# --- big queries past their deadline ------------------------------------------------------------
def raw_scan_bytes(n: int, seed: int = 0) -> bytes:
    """A raw KITTI-style scan (float32 x, y, z, intensity): ground plane plus some walls."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-40, 40, size=(n, 2))
    z = rng.normal(-1.7, 0.03, size=n)
    walls = rng.random(n) < 0.4
    z[walls] = rng.uniform(-1.5, 3.0, size=int(walls.sum()))
    xy[walls, 0] = np.round(xy[walls, 0] / 8) * 8 + rng.normal(0, 0.05, int(walls.sum()))
    pts = np.column_stack([xy, z, rng.random(n)]).astype("<f4")
    return pts.tobytes()


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process from /proc/<pid>/stat."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


BIG_ROUTE = "/v1/query/raw?format=kitti-bin&top_k=5"
BIG_HEADERS = {"content-type": "application/octet-stream"}


async def _one_big_query(url: str, pid: int, data: bytes) -> dict:
    """One query alone on a server without deadline pressure: what such a query costs."""
    async with httpx.AsyncClient(base_url=url, timeout=300) as client:
        await client.post(BIG_ROUTE, content=data, headers=BIG_HEADERS)  # warm-up
        c0 = cpu_seconds(pid)
        t0 = time.perf_counter()
        r = await client.post(BIG_ROUTE, content=data, headers=BIG_HEADERS)
        return {"status": r.status_code, "wall_s": time.perf_counter() - t0,
                "cpu_s": cpu_seconds(pid) - c0}  # fmt: skip


async def _big_queries(url: str, pid: int, data: bytes, n: int) -> dict:
    route, headers = BIG_ROUTE, BIG_HEADERS
    async with httpx.AsyncClient(base_url=url, timeout=300) as client:
        await client.post("/v1/query", data={"format": "pnv-bin"},
                          files={"file": ("c.bin", cloud_bytes(0))})  # fmt: skip
        c0 = cpu_seconds(pid)
        rss = [rss_from_proc(pid) or 0]
        t0 = time.perf_counter()

        async def one_query() -> tuple[int, float]:
            r = await client.post(route, content=data, headers=headers)
            return r.status_code, time.perf_counter() - t0

        async def sample_rss() -> None:
            while True:
                rss.append(rss_from_proc(pid) or 0)
                await asyncio.sleep(0.1)

        sampler = asyncio.create_task(sample_rss())
        answers = await asyncio.gather(*(one_query() for _ in range(n)))
        sampler.cancel()
        last = time.perf_counter() - t0
        c_last = cpu_seconds(pid)
        # then wait (bounded) until the server stops using CPU
        idle_at, prev = last, c_last
        for _ in range(120):
            await asyncio.sleep(0.5)
            now = cpu_seconds(pid)
            if now - prev < 0.05:
                break
            prev, idle_at = now, time.perf_counter() - t0
    return {
        "statuses": dict(Counter(str(s) for s, _ in answers)),
        "answer_s": sorted(round(t, 2) for _, t in answers),
        "last_answer_s": last,
        "cpu_idle_at_s": idle_at,
        "cpu_total_s": prev - c0,
        "cpu_after_last_answer_s": prev - c_last,
        "rss_mib": (rss[0] / 2**20, max(rss) / 2**20),
    }


def run_big_queries(args) -> dict:
    """``--big-queries N`` concurrent raw 2M-point scans against a 2 s request timeout."""
    key = args.write_key or "load-" + secrets.token_urlsafe(12)
    data = raw_scan_bytes(args.big_points)
    results = []
    for timeout, work in ((300.0, _one_big_query), (args.big_timeout, None)):
        env = {"PCAN_API__REQUEST_TIMEOUT_S": str(timeout)}
        with tempfile.TemporaryDirectory(prefix="pcan-big-") as tmp:
            data_dir = Path(tmp) / "data"
            proc, url, log = spawn_server(
                args.model, args.demo, key, args.threads, data_dir, extra_env=env
            )
            try:
                wait_ready_sync(url, proc, args.ready_timeout)
                if work is not None:
                    results.append(asyncio.run(work(url, proc.pid, data)))
                else:
                    results.append(asyncio.run(_big_queries(url, proc.pid, data, args.big_queries)))
            finally:
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                log.close()
    one, out = results
    out["one"] = one
    print(
        f"\n## {args.big_queries} concurrent raw queries of {args.big_points:,} points "
        f"({len(data) / 2**20:.1f} MiB), request timeout {args.big_timeout:g} s\n"
    )
    print(f"one query alone: {one['status']}, {one['wall_s']:.2f} s, {one['cpu_s']:.2f} CPU s\n")
    print("| statuses | answered at (s) | last answer s | server busy until s "
          "| server CPU s (x one query) | CPU s after the last answer "
          "| server RSS before / max MiB |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---|")
    ratio = out["cpu_total_s"] / one["cpu_s"] if one["cpu_s"] > 0 else float("nan")
    print(
        f"| {out['statuses']} | {out['answer_s']} | {out['last_answer_s']:.2f} "
        f"| {out['cpu_idle_at_s']:.2f} | {out['cpu_total_s']:.2f} ({ratio:.1f}x) "
        f"| {out['cpu_after_last_answer_s']:.2f} "
        f"| {out['rss_mib'][0]:.0f} / {out['rss_mib'][1]:.0f} |"
    )
    return out


# --- slow headers ------------------------------------------------------------------------------
async def _slowloris(port: int, pid: int, n: int, checkpoints: tuple[float, ...]) -> list[dict]:
    """n connections each trickling a request's headers at 1 byte/s; sample the server's fds."""
    closed = 0
    head = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Pad: " + b"a" * 200

    async def trickle() -> None:
        nonlocal closed
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
        except OSError:
            closed += 1
            return
        try:
            for byte in head:
                writer.write(bytes([byte]))
                await writer.drain()
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(reader.read(100), timeout=1.0)
                    closed += 1  # the server answered (503 / 408) or closed: done
                    return
        except OSError:
            closed += 1
        finally:
            writer.close()

    def fds() -> int:
        return len(os.listdir(f"/proc/{pid}/fd"))

    rows = [{"t_s": 0.0, "server_fds": fds(), "closed": 0}]
    t0 = time.monotonic()
    tasks = [asyncio.create_task(trickle()) for _ in range(n)]
    for t in checkpoints:
        await asyncio.sleep(max(0.0, t - (time.monotonic() - t0)))
        rows.append({"t_s": t, "server_fds": fds(), "closed": closed})
    for task in tasks:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    return rows


def run_slowloris(args) -> list[dict]:
    """``--slowloris N``: N header-trickling connections against the default limits."""
    with tempfile.TemporaryDirectory(prefix="pcan-slow-") as tmp:
        data_dir = Path(tmp) / "data"
        data_dir.mkdir()
        proc, url, log = spawn_server(args.model, False, "k", args.threads, data_dir)
        try:
            wait_ready_sync(url, proc, args.ready_timeout)
            port = int(url.rsplit(":", 1)[1])
            rows = asyncio.run(_slowloris(port, proc.pid, args.slowloris, (3, 8, 12, 20)))
        finally:
            proc.terminate()
            proc.wait(timeout=30)
            log.close()
    print(f"\n## {args.slowloris} connections trickling headers at 1 byte/s\n")
    print("| seconds | server open fds | client connections answered or closed by the server |")
    print("|---:|---:|---:|")
    for r in rows:
        print(f"| {r['t_s']:g} | {r['server_fds']} | {r['closed']} / {args.slowloris} |")
    return rows


async def _warm_up(url: str, key: str) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=120) as client:
        await seed_map(client, key)
        for i in range(5):
            files = {"file": ("c.bin", cloud_bytes(i), "application/octet-stream")}
            await client.post("/v1/query", data={"format": "pnv-bin"}, files=files)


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
    p.add_argument("--overload", action="store_true", help="--spawn: the admission scenario.")
    p.add_argument("--bulk-clients", type=int, default=2, help="--overload: bulk ingest loops.")
    p.add_argument("--bulk-rows", type=int, default=40, help="--overload: rows per bulk load.")
    p.add_argument("--capacity-clients", type=int, default=2, help="--overload: = worker slots.")
    p.add_argument("--baseline-duration", type=float, default=20.0, help="--overload: seconds.")
    p.add_argument(
        "--compare-unbounded", action="store_true", help="--overload: also an unbounded queue."
    )
    p.add_argument(
        "--variant",
        action="append",
        default=[],
        help="--overload: also a server with these settings: 'queue 1:PCAN_API__QUERY_QUEUE=1'",
    )
    p.add_argument("--big-queries", type=int, default=0, help="--spawn: N concurrent raw scans.")
    p.add_argument("--slowloris", type=int, default=0, help="--spawn: N trickling connections.")
    p.add_argument("--big-points", type=int, default=2_000_000, help="--big-queries: points.")
    p.add_argument("--big-timeout", type=float, default=2.0, help="--big-queries: timeout s.")
    args = p.parse_args(argv)
    if not 0.0 <= args.ingest_fraction <= 1.0:
        p.error("--ingest-fraction must be within [0, 1]")
    if args.clients < 1 or args.duration <= 0:
        p.error("need --clients >= 1 and --duration > 0")
    return args


def main(argv=None) -> None:
    args = parse_args(argv)
    if args.overload or args.big_queries or args.slowloris:
        if not args.spawn:
            raise SystemExit("--overload / --big-queries / --slowloris need --spawn")
        result = run_overload(args) if args.overload else {}
        if args.big_queries:
            result["big_queries"] = run_big_queries(args)
        if args.slowloris:
            result["slowloris"] = run_slowloris(args)
        if args.json:
            args.json.write_text(json.dumps(result, indent=2) + "\n")
        return
    if args.url:
        check_loopback(args.url)
        result = asyncio.run(run_load(args, args.url.rstrip("/"), args.pid))
    else:
        args.write_key = args.write_key or "load-" + secrets.token_urlsafe(12)
        with tempfile.TemporaryDirectory(prefix="pcan-load-") as tmp:
            model = args.model
            if args.tiny_model:
                from tests.support.tiny import export_tiny_model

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
