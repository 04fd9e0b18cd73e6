"""Replicas on PostgreSQL (+ faiss tailing the change log): one vs two, and ingest on PG vs SQLite.

0. the catalogs alone, in process: single-submap ``put`` (descriptor + 4096-point cloud + metric
   cloud, one committed transaction each) into SQLite and into PostgreSQL, writes/s;

Every server is a real ``pcan serve`` subprocess on 127.0.0.1 with the demo model, ORT and faiss
at 1 thread each (explicit). Measured in one run, printed as tables:

1. ingest over HTTP, one client posting prepared submaps one by one: submaps/s into a SQLite
   replica and into a PostgreSQL replica (``PCAN_CATALOG__URL``), the ratio PG / SQLite;
2. queries over HTTP, ``--clients`` closed-loop clients for ``--duration`` s, against one PG
   replica (``--workers-one`` worker threads) and against two PG replicas sharing the catalog
   (``--workers-each`` each, the clients round-robin): queries/s, p50 and p99 latency;
3. write-to-visible delay: a write acknowledged by replica A, until replica B's vectors hold it
   (B's ``/v1/info`` ``applied_generation`` reaches A's ``generation`` after the write, polled
   every 5 ms), ``--writes`` times at random phases; then a query on B must find the last write
   first.

A throw-away database ``pcan_bench_<random>`` is created on ``--pg`` (a server URL, its
database part ignored) and dropped at the end.

    .venv/bin/python -m bench.replicas [--n 120] [--clients 4] [--duration 20] [--writes 40]
"""

from __future__ import annotations

import argparse
import os
import random
import secrets
import statistics
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import psycopg
from psycopg import sql

from bench.engines import cpu_flags
from bench.grouping import cpu_model
from bench.load import cloud_bytes, spawn_server, wait_ready_sync

KEY = "bench-replicas-key"
H = {"X-API-Key": KEY}


class Server:
    """A ``pcan serve`` subprocess on 127.0.0.1 with its data in ``<root>/<name>/data`` (also the
    base of the Milvus-replica and rollout benches' servers: their own write key and deadline)."""

    key = KEY
    ready_deadline_s = 600.0

    def __init__(
        self,
        root: Path,
        name: str,
        env: dict[str, str],
        threads: int,
        model: Path | None = None,
    ) -> None:
        data = root / name / "data"
        data.mkdir(parents=True)
        self.name = name
        self.proc, self.url, self.log = spawn_server(
            model, False, self.key, threads, data, extra_env=env
        )
        self.client = httpx.Client(base_url=self.url, timeout=60)

    def ready(self):
        wait_ready_sync(self.url, self.proc, deadline_s=self.ready_deadline_s)
        return self

    def post(self, sid: str, seed: int) -> None:
        files = {"file": (f"{sid}.bin", cloud_bytes(seed), "application/octet-stream")}
        r = self.client.post(
            "/v1/submaps", data={"id": sid, "format": "pnv-bin"}, files=files, headers=H
        )
        if r.status_code != 201:
            raise SystemExit(f"ingest {sid} on {self.url}: {r.status_code} {r.text}")

    def index(self) -> dict:
        return self.client.get("/v1/info", headers={"X-API-Key": self.key}).json()["index"]

    def stop(self) -> None:
        self.client.close()
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except Exception:
                self.proc.kill()
                self.proc.wait(timeout=30)
        self.log.close()


def env_for(threads: int, workers: int, pg_url: str | None, poll_s: float) -> dict[str, str]:
    env = {
        "PCAN_INDEX__THREADS": str(threads),
        "PCAN_API__WORKER_THREADS": str(workers),
        "PCAN_API__QUERY_QUEUE": "64",  # measure service time, not admission shedding
        "PCAN_API__INGEST_QUEUE": "64",
        "PCAN_VERIFY__MODE": "off",  # retrieval only: the catalog and index are what differ
        # one engine with no start-up measurement, whatever the CPU (auto's cold start would
        # time engines in every fresh server)
        "PCAN_MODEL__ENGINE": "onnxruntime",
    }
    if pg_url:
        env["PCAN_CATALOG__URL"] = pg_url
        env["PCAN_CATALOG__POLL_S"] = str(poll_s)
    return env


def catalog_rate(catalog, n: int) -> float:
    """Committed single-submap writes per second (descriptor, cloud and metric cloud)."""
    rng = np.random.default_rng(0)
    cloud = rng.uniform(-1, 1, size=(4096, 3)).astype(np.float32)
    descs = rng.normal(size=(n + 1, 256)).astype(np.float32)
    kw = {"model_sha": "bench", "cloud": cloud, "metric_cloud": cloud * 20, "run": "bench"}
    catalog.put(id="warm", descriptor=descs[n], **kw)
    t0 = time.perf_counter()
    for i in range(n):
        catalog.put(id=f"c{i:05d}", descriptor=descs[i], northing=float(i), easting=0.0, **kw)
    return n / (time.perf_counter() - t0)


def ingest_rate(server: Server, n: int, seed0: int) -> float:
    server.post("warm", seed0 - 1)  # first request pays lazy set-up
    t0 = time.perf_counter()
    for i in range(n):
        server.post(f"s{i:05d}", seed0 + i)
    return n / (time.perf_counter() - t0)


def query_load(servers: list[Server], clients: int, duration: float, n_map: int) -> dict:
    """Closed-loop clients (client i -> servers[i % len]) for ``duration`` s."""
    lat: list[float] = []
    errors: list[str] = []
    lock = threading.Lock()
    end = time.monotonic() + duration

    def loop(i: int) -> None:
        server = servers[i % len(servers)]
        with httpx.Client(base_url=server.url, timeout=60) as c:
            k = 0
            while time.monotonic() < end:
                seed = 10_000 + (i * 7919 + k) % n_map
                files = {"file": ("q.bin", cloud_bytes(seed), "application/octet-stream")}
                t0 = time.perf_counter()
                r = c.post("/v1/query", data={"format": "pnv-bin", "top_k": 5}, files=files)
                dt = time.perf_counter() - t0
                with lock:
                    if r.status_code == 200:
                        lat.append(dt)
                    else:
                        errors.append(f"{r.status_code} {r.text[:100]}")
                k += 1

    threads = [threading.Thread(target=loop, args=(i,)) for i in range(clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    lat.sort()
    return {
        "qps": len(lat) / elapsed,
        "p50_ms": 1e3 * lat[len(lat) // 2] if lat else float("nan"),
        "p99_ms": 1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else float("nan"),
        "n": len(lat),
        "errors": len(errors),
        "first_error": errors[0] if errors else "",
    }


def visible_delays(a: Server, b: Server, writes: int, seed0: int, poll_s: float) -> list[float]:
    out = []
    rng = random.Random(0)
    for i in range(writes):
        # a random phase against b's poll: writes spaced about one poll apart would lock to it
        time.sleep(rng.uniform(0, poll_s))
        a.post(f"v{i:04d}", seed0 + i)
        acked = time.perf_counter()
        gen = a.index()["generation"]
        while b.index()["applied_generation"] < gen:
            time.sleep(0.005)
        out.append(time.perf_counter() - acked)
    files = {"file": ("q.bin", cloud_bytes(seed0 + writes - 1), "application/octet-stream")}
    top = b.client.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files).json()
    if top["matches"][0]["submap"]["id"] != f"v{writes - 1:04d}":
        raise SystemExit(f"replica b does not find the last write first: {top['matches']}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pg", default="postgresql://postgres@127.0.0.1:5432/postgres")
    ap.add_argument("--n", type=int, default=120, help="submaps ingested (the query map)")
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--writes", type=int, default=40)
    ap.add_argument("--catalog-n", type=int, default=300, help="in-process catalog writes")
    ap.add_argument("--threads", type=int, default=1, help="ORT and faiss threads per replica")
    ap.add_argument("--workers-one", type=int, default=2)
    ap.add_argument("--workers-each", type=int, default=1)
    ap.add_argument("--poll-s", type=float, default=0.5)
    args = ap.parse_args()
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(args.threads)
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical CPUs")
    print(f"load average before: {os.getloadavg()}")

    name = f"pcan_bench_{secrets.token_hex(4)}"
    admin = psycopg.connect(args.pg, autocommit=True)
    admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    pg_url = args.pg.rpartition("/")[0] + "/" + name
    servers: list[Server] = []
    try:
        with tempfile.TemporaryDirectory(prefix="pcan-bench-replicas-") as tmp:
            root = Path(tmp)

            def start(name: str, pg: str | None, workers: int) -> Server:
                env = env_for(args.threads, workers, pg, args.poll_s)
                s = Server(root, name, env, args.threads)
                servers.append(s)
                return s.ready()

            # 0. the catalogs alone
            from service.index.catalog import Catalog
            from service.index.catalog.postgres import PgCatalog

            with Catalog(root / "alone.sqlite3") as cat:
                c_lite = catalog_rate(cat, args.catalog_n)
            with PgCatalog(pg_url, pool_size=1) as cat:
                c_pg = catalog_rate(cat, args.catalog_n)
                with psycopg.connect(pg_url, autocommit=True) as conn:  # leave an empty catalog
                    conn.execute("DROP TABLE meta, changes, clouds, submaps, maps")
            print(f"\ncatalog writes in process, one submap per transaction, n {args.catalog_n}")
            print("| catalog | writes/s |\n|---|---|")
            print(f"| SQLite (WAL, synchronous=FULL) | {c_lite:.1f} |\n| PostgreSQL | {c_pg:.1f} |")
            print(f"PostgreSQL / SQLite: {c_pg / c_lite:.2f}x")

            # 1. ingest over HTTP: SQLite vs PostgreSQL (one replica each, same map)
            lite = start("sqlite", None, args.workers_one)
            r_lite = ingest_rate(lite, args.n, 10_000)
            lite.stop()
            a = start("a", pg_url, args.workers_one)
            r_pg = ingest_rate(a, args.n, 10_000)
            print("\ningest over HTTP, 1 client, prepared submaps, clouds stored")
            print("| catalog | submaps/s |\n|---|---|")
            print(f"| SQLite | {r_lite:.2f} |\n| PostgreSQL | {r_pg:.2f} |")
            print(f"PostgreSQL / SQLite: {r_pg / r_lite:.2f}x")

            # 2. queries: one PG replica, then two sharing the catalog
            one = query_load([a], args.clients, args.duration, args.n)
            a.stop()
            a = start("a1", pg_url, args.workers_each)
            b = start("b1", pg_url, args.workers_each)
            two = query_load([a, b], args.clients, args.duration, args.n)
            print(f"\nqueries over HTTP, {args.clients} closed-loop clients, {args.duration:g} s")
            print("| replicas | workers each | queries/s | p50 ms | p99 ms | queries | errors |")
            print("|---|---|---|---|---|---|---|")
            for label, w, r in (("1", args.workers_one, one), ("2", args.workers_each, two)):
                print(
                    f"| {label} | {w} | {r['qps']:.2f} | {r['p50_ms']:.1f} | {r['p99_ms']:.1f} "
                    f"| {r['n']} | {r['errors']} {r['first_error']} |"
                )
            print(f"two / one replica: {two['qps'] / one['qps']:.2f}x queries/s")

            # 3. write on a, visible in b's vectors
            d = sorted(visible_delays(a, b, args.writes, 90_000, args.poll_s))
            print(
                f"\nwrite-to-visible (ack on a -> in b's faiss), poll_s {args.poll_s:g}, n {len(d)}"
            )
            print(
                f"p50 {1e3 * d[len(d) // 2]:.0f} ms, p99 {1e3 * d[int(0.99 * (len(d) - 1))]:.0f}"
                f" ms, max {1e3 * d[-1]:.0f} ms, mean {1e3 * statistics.mean(d):.0f} ms"
            )
            print(f"load average after: {os.getloadavg()}")
    finally:
        for s in servers:
            s.stop()
        admin.execute(
            sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
        )
        admin.close()


if __name__ == "__main__":
    main()
