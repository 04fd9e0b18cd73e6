"""Two ``pcan serve`` replicas on one real Milvus 2.3 server and one PostgreSQL catalog.

The server is the PyPI ``milvus`` package's standalone binary, started by
``tests/milvus_server.py`` (imported by path): 127.0.0.1 only (its own user + network namespace,
two relayed loopback ports), free ports, its own data dir, stopped by its process group at the
end. ``--server-defaults`` leaves Milvus's time tick at its default (200 ms) instead of the
tests' 50 ms (a Strong read waits for the next tick). A throw-away database
``pcan_bench_<random>`` is created on ``--pg`` and dropped at the end. Every replica is a real
``pcan serve`` subprocess on 127.0.0.1 with the demo model, ``PCAN_INDEX__BACKEND=milvus``.

1. write-to-visible: a write acknowledged by replica A (``POST /v1/submaps`` 201), until a query
   on replica B finds it first (queries back to back), ``--writes`` times at random phases
   against B's poll; also until B's own change-log tail has applied it (``/v1/info``
   ``applied_generation``), which is what B's counts wait for, not what its queries wait for.
2. kill -9 during ingest, ``--trials`` times: one client posts submaps one by one to A, A is
   killed with SIGKILL at a random moment, restarted (a fresh data dir: nothing local); then
   counted: acknowledged, acknowledged rows in the catalog, acknowledged ids in Milvus (by int
   id), catalog rows without a vector, vectors without a row (both read directly: psycopg and
   pymilvus), and a query on A and on B with each of 5 sampled acknowledged clouds.

    .venv/bin/python -m bench.milvus_replicas [--writes 60] [--trials 10] [--poll-s 0.5]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import random
import secrets
import shutil
import signal
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import psycopg
from psycopg import sql

from bench.grouping import cpu_model
from bench.load import cloud_bytes
from bench.replicas import Server

ROOT = Path(__file__).resolve().parents[1]
KEY = "bench-milvus-replicas-key"
H = {"X-API-Key": KEY}


def milvus_server_module():
    """tests/milvus_server.py, imported by path (the tests' server start)."""
    path = ROOT / "tests" / "milvus_server.py"
    spec = importlib.util.spec_from_file_location("pcan_bench_milvus_server", path)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def start_server(ms, data: Path):
    """A Milvus standalone server (``ms``: ``milvus_server_module()``) in ``data``, started
    (binaries cached as the tests cache them) and announced; stop it with ``.stop()``."""
    server = ms.MilvusServer(data)
    t0 = time.perf_counter()
    server.start(Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "pcan-tests")
    print(
        f"Milvus {ms.VERSION} standalone at {server.uri} (netns {server.netns}), ready "
        f"in {time.perf_counter() - t0:.1f} s; tuning {ms.TUNING or 'none (defaults)'}"
    )
    return server


class Replica(Server):
    key = KEY
    ready_deadline_s = 300.0

    def __init__(self, root: Path, name: str, env: dict[str, str]) -> None:
        super().__init__(root, name, env, 1)

    def post(self, sid: str, seed: int) -> httpx.Response:
        files = {"file": (f"{sid}.bin", cloud_bytes(seed), "application/octet-stream")}
        return self.client.post(
            "/v1/submaps", data={"id": sid, "format": "pnv-bin"}, files=files, headers=H
        )

    def top_id(self, seed: int) -> str | None:
        files = {"file": ("q.bin", cloud_bytes(seed), "application/octet-stream")}
        r = self.client.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files)
        if r.status_code != 200:
            raise SystemExit(f"query on {self.name}: {r.status_code} {r.text[:200]}")
        m = r.json()["matches"]
        return m[0]["submap"]["id"] if m else None

    def kill9(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)


def pct(d: list[float], q: float) -> float:
    d = sorted(d)
    return d[min(len(d) - 1, int(q * (len(d) - 1) + 0.5))]


def visible_delays(a: Replica, b: Replica, writes: int, poll_s: float) -> dict[str, list]:
    """Seconds from the ack on a until: the start of the first query on b that finds it, that
    query's answer, b's tail applied it; and how many queries it took."""
    rng = random.Random(0)
    out: dict[str, list] = {"start": [], "answer": [], "tail": [], "queries": []}
    for i in range(writes):
        time.sleep(rng.uniform(0, poll_s))
        sid, seed = f"v{i:04d}", 90_000 + i
        r = a.post(sid, seed)
        if r.status_code != 201:
            raise SystemExit(f"ingest {sid}: {r.status_code} {r.text[:200]}")
        acked = time.perf_counter()
        n = 0
        while True:  # queries back to back, the first right after the ack
            started = time.perf_counter()
            n += 1
            if b.top_id(seed) == sid:
                break
            if started - acked > 30:
                raise SystemExit(f"{sid} not found on b after 30 s")
        out["start"].append(started - acked)
        out["answer"].append(time.perf_counter() - acked)
        out["queries"].append(n)
        gen = a.index()["generation"]
        while b.index()["applied_generation"] < gen:
            time.sleep(0.005)
        out["tail"].append(time.perf_counter() - acked)
    return out


def catalog_rows(pg_url: str) -> dict[int, str]:
    with psycopg.connect(pg_url) as conn:
        return dict(conn.execute("SELECT int_id, id FROM submaps").fetchall())


def kill_trials(args, start, pg_url: str, store, b: Replica) -> list[dict]:
    rng = random.Random(1)
    out = []
    acked_all: dict[str, int] = {}
    a = start("k-a0")
    for trial in range(args.trials):
        acked: list[str] = []
        stop = threading.Event()
        errors: list[str] = []

        def client(c: int, a=a, trial=trial, acked=acked, stop=stop, errors=errors) -> None:
            i = c  # client c posts ids c, c + clients, ...
            while not stop.is_set():
                sid = f"t{trial:02d}-{i:04d}"
                try:
                    r = a.post(sid, 200_000 + 1000 * trial + i)
                except httpx.TransportError:
                    return  # killed mid-request: not acknowledged
                if r.status_code != 201:
                    errors.append(f"{sid}: {r.status_code} {r.text[:200]}")
                    return
                acked.append(sid)
                i += args.clients

        workers = [
            threading.Thread(target=client, args=(c,), daemon=True) for c in range(args.clients)
        ]
        for w in workers:
            w.start()
        time.sleep(rng.uniform(1.0, args.max_kill_s))
        a.kill9()
        stop.set()
        for w in workers:
            w.join(timeout=60)
        if errors:
            raise SystemExit(f"trial {trial}: {errors[0]}")
        acked_all.update({sid: 200_000 + 1000 * trial + int(sid[4:]) for sid in acked})
        a.stop()
        t0 = time.perf_counter()
        a = start(f"k-a{trial + 1}")
        restart_s = time.perf_counter() - t0
        # both replicas caught up, then the two id sets compared (read directly)
        deadline = time.monotonic() + 60
        while True:
            rows = catalog_rows(pg_url)
            vecs = set(store.int_ids().tolist())
            if set(rows) == vecs or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        by_id = {sid: i for i, sid in rows.items()}
        in_catalog = [s for s in acked_all if s in by_id]
        in_milvus = [s for s in in_catalog if by_id[s] in vecs]
        sample = rng.sample(sorted(acked_all), min(5, len(acked_all)))
        found = sum(rep.top_id(acked_all[s]) == s for rep in (a, b) for s in sample)
        out.append(
            {
                "trial": trial,
                "acked": len(acked),
                "acked_all": len(acked_all),
                "in_catalog": len(in_catalog),
                "in_milvus": len(in_milvus),
                "rows_no_vector": len(set(rows) - vecs),
                "vectors_no_row": len(vecs - set(rows)),
                "found": f"{found}/{2 * len(sample)}",
                "restart_s": restart_s,
                "unacked_kept": len(rows) - len(in_catalog) - args.n_visible,
            }
        )
        r = out[-1]
        print(
            f"trial {trial}: {r['acked']} acknowledged, lost "
            f"{r['acked_all'] - r['in_milvus']}, orphans {r['rows_no_vector']}/"
            f"{r['vectors_no_row']}",
            file=sys.stderr,
            flush=True,
        )
    a.stop()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pg", default="postgresql://postgres@127.0.0.1:5432/postgres")
    ap.add_argument("--writes", type=int, default=60)
    ap.add_argument("--trials", type=int, default=10, help="0: write-to-visible only")
    ap.add_argument("--poll-s", type=float, default=0.5)
    ap.add_argument("--max-kill-s", type=float, default=4.0)
    ap.add_argument("--clients", type=int, default=1, help="concurrent ingest clients on A")
    ap.add_argument("--checkpoint-every", type=int, default=200)
    ap.add_argument("--server-defaults", action="store_true", help="Milvus's own time tick")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # stop every server on the way out
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    print(f"CPU: {cpu_model()}; {os.cpu_count()} logical CPUs")
    print(f"load average before: {os.getloadavg()}")

    ms = milvus_server_module()
    if args.server_defaults:
        ms.TUNING.clear()
    name = f"pcan_bench_{secrets.token_hex(4)}"
    admin = psycopg.connect(args.pg, autocommit=True)
    admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    pg_url = args.pg.rpartition("/")[0] + "/" + name
    replicas: list[Replica] = []
    server = None
    store = None
    tmp = tempfile.mkdtemp(prefix="pcan-bench-milvus-replicas-")  # removed after the stops
    try:
        with contextlib.nullcontext():
            root = Path(tmp)
            server = start_server(ms, root / "milvus")
            from service.index.milvus_store import MilvusStore

            store = MilvusStore(server.uri, prefix="bench", timeout_s=60)
            env = {
                "PCAN_INDEX__BACKEND": "milvus",
                "PCAN_INDEX__MILVUS_URI": server.uri,
                "PCAN_INDEX__MILVUS_COLLECTION_PREFIX": "bench",
                "PCAN_INDEX__MILVUS_TIMEOUT_S": "60",
                "PCAN_INDEX__CHECKPOINT_EVERY": str(args.checkpoint_every),
                "PCAN_INDEX__THREADS": "1",
                "PCAN_CATALOG__URL": pg_url,
                "PCAN_CATALOG__POLL_S": str(args.poll_s),
                "PCAN_API__WORKER_THREADS": "2",
                "PCAN_API__INGEST_QUEUE": "16",
                "PCAN_VERIFY__MODE": "off",
                # the engine pinned: auto's first-start measurement is paid by every fresh
                # replica here (a data dir each), and it is not what this bench measures
                "PCAN_MODEL__ENGINE": "onnxruntime",
                "PCAN_MODEL__PRECISION": "fp32",
            }

            def start(rname: str) -> Replica:
                r = Replica(root, rname, env)
                replicas.append(r)
                return r.ready()

            # 1. write-to-visible
            a, b = start("a"), start("b")
            args.n_visible = args.writes
            if not args.writes:  # kill trials only
                a.stop()
                vis = None
            else:
                vis = visible_delays(a, b, args.writes, args.poll_s)
                a.stop()
            if vis is not None:
                print(
                    f"\nwrite-to-visible, 2 replicas on one Milvus server, poll_s {args.poll_s:g}, "
                    f"n {args.writes}; queries on B until found: max {max(vis['queries'])}, "
                    f"{sum(q == 1 for q in vis['queries'])}/{args.writes} found by the first query"
                )
                print("| from the ack on A until | p50 ms | p99 ms | max ms | mean ms |")
                print("|---|---|---|---|---|")
                for label, d in (
                    ("the start of the first query on B that finds it first", vis["start"]),
                    ("that query's answer (includes embedding the query)", vis["answer"]),
                    ("B's change-log tail applied it (B's counts)", vis["tail"]),
                ):
                    print(
                        f"| {label} | {1e3 * pct(d, 0.5):.0f} | {1e3 * pct(d, 0.99):.0f} | "
                        f"{1e3 * max(d):.0f} | {1e3 * statistics.mean(d):.0f} |"
                    )

            # 2. kill -9 during ingest
            rows = kill_trials(args, start, pg_url, store, b) if args.trials else []
            if not rows:
                return
            print(
                f"\nkill -9 of replica A during ingest, {len(rows)} trials, {args.clients} "
                "ingest client(s), B keeps serving"
            )
            print(
                "| trial | acked this trial | acked in all | in catalog | in Milvus | "
                "rows without vector | vectors without row | found first on A+B | restart s |"
            )
            print("|---|---|---|---|---|---|---|---|---|")
            for r in rows:
                print(
                    f"| {r['trial']} | {r['acked']} | {r['acked_all']} | {r['in_catalog']} | "
                    f"{r['in_milvus']} | {r['rows_no_vector']} | {r['vectors_no_row']} | "
                    f"{r['found']} | {r['restart_s']:.1f} |"
                )
            last = rows[-1]
            lost = last["acked_all"] - last["in_milvus"]
            bad = sum(r["rows_no_vector"] + r["vectors_no_row"] for r in rows)
            print(
                f"acknowledged {last['acked_all']}, lost {lost}; catalog and Milvus disagreed "
                f"after {sum(1 for r in rows if r['rows_no_vector'] or r['vectors_no_row'])} "
                f"of {len(rows)} trials ({bad} ids); unacknowledged rows kept (committed before "
                f"the kill, answer lost): {last['unacked_kept']}"
            )
            print(f"load average after: {os.getloadavg()}")
    finally:
        for r in replicas:
            r.stop()
        if store is not None:
            store.close()
        if server is not None:
            server.stop()
        shutil.rmtree(tmp, ignore_errors=True)
        admin.execute(
            sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
        )
        admin.close()


if __name__ == "__main__":
    main()
