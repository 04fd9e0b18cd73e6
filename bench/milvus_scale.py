"""Milvus at scale: its ANN index vs exact search, and ingest over HTTP on Milvus vs faiss.

1. search: ``--n`` random unit descriptors (D=256, ``bench.index_scale``'s generator and revisit
   queries: database vectors + noise sigma 0.02 per coordinate) in one map's collection of a
   Milvus Lite 2.5 file (its C++ engine), written in the service's schema (``MilvusStore``) and
   flushed; searched through ``MilvusStore.search`` (what a query runs: normalisation, the map's
   collection, IP metric, hits -> L2 distances) with FLAT (exact), then the same rows re-indexed
   IVF_FLAT (nlist ``4 sqrt(n)``, the faiss ivf kind's rule) at several nprobe. Per row: p50 of
   ``--queries`` single-query searches, and ms per query of one batched call (all queries at
   once); recall@1 of revisits against exact top-1 (numpy over the database). faiss flat (1
   thread, in process) on the same vectors for reference. Every ratio is within this one run.
2. ingest over HTTP: one client posting prepared submaps one by one (``bench.replicas``'s
   ``Server`` / ``ingest_rate``) into ``pcan serve`` on SQLite + faiss, SQLite + Milvus Lite and,
   with ``--pg``, PostgreSQL + faiss and PostgreSQL + Milvus (Lite, or the server with
   ``--server``); submaps/s and the ratio to SQLite + faiss.

    .venv/bin/python -m bench.milvus_scale [--n 100000] [--queries 200] [--ingest-n 60]
        [--pg postgresql://postgres@127.0.0.1:5432/postgres] [--json PATH]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import secrets
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.engines import cpu_flags
from bench.grouping import cpu_model
from bench.index_scale import NOISE, D, unit

NPROBE = (8, 32, 128, 512)
FLOOR_N = 1000
_BATCH = 5000


def _records(vecs: np.ndarray, start: int):
    from service.index.catalog import SubmapRecord

    for i, v in enumerate(vecs):
        yield SubmapRecord(
            id=f"s{start + i}",
            int_id=start + i,
            northing=float(i % 1000),
            easting=float(i // 1000),
            lat=None,
            lon=None,
            run="bench",
            timestamp=None,
            tags={},
            model_sha="bench",
            created_at=0.0,
            updated_at=0.0,
            has_cloud=False,
            descriptor=v,
        )


def _latency(store, q: np.ndarray, where) -> float:
    store.search(q[:1], 10, where)
    t = []
    for i in range(len(q)):
        t0 = time.perf_counter()
        store.search(q[i : i + 1], 10, where)
        t.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(t))


def _batched(store, q: np.ndarray, where) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    _, ids = store.search(q, 10, where)
    return (time.perf_counter() - t0) * 1e3 / len(q), ids


def _measure(store, q: np.ndarray, where, level: str) -> tuple[float, float, np.ndarray]:
    """(single-query p50 ms, batched ms per query, the batched ids) at one consistency level."""
    store.search_consistency = level
    p50 = _latency(store, q, where)
    batch_ms, ids = _batched(store, q, where)
    return p50, batch_ms, ids


def _result(
    n: int,
    index: str,
    param: str,
    level: str,
    build_s: float,
    timed: tuple[float, float],
    exact: tuple[float, float] | None,
    recall1: float,
) -> dict:
    """One table row; speed-ups against ``exact`` (p50, batched) at the same level, or nan."""
    p50, batch_ms = timed
    nan = float("nan")
    return dict(
        n=n,
        index=index,
        param=param,
        level=level,
        build_s=build_s,
        p50_ms=p50,
        speedup=exact[0] / p50 if exact else nan,
        batch_ms=batch_ms,
        batch_speedup=exact[1] / batch_ms if exact else nan,
        recall1=recall1,
    )


def _filled(uri: str, db: np.ndarray, prefix: str):
    """(a MilvusStore on ``uri`` with ``db`` inserted into its default map, flushed, the
    insert + flush seconds)."""
    from service.index.milvus_store import MilvusStore

    store = MilvusStore(uri, dim=D, prefix=f"{prefix}{secrets.token_hex(3)}", timeout_s=600)
    name = store.ensure_map("default")
    t0 = time.perf_counter()
    for start in range(0, len(db), _BATCH):
        rows = [store._row(r) for r in _records(db[start : start + _BATCH], start)]
        store._call(store._client.insert, name, rows)
    store.flush()
    return store, time.perf_counter() - t0


def search_rows(
    n: int,
    n_queries: int,
    uri: str,
    seed: int,
    levels: tuple[str, ...] = ("Session",),
    nprobes: tuple[int, ...] = NPROBE,
) -> list[dict]:
    """FLAT vs IVF_FLAT on the same Milvus rows at each search consistency level, faiss flat
    for reference; speed-ups are against exact search at the same level."""
    import faiss

    from service.index.catalog import Filters

    rng = np.random.default_rng(seed)
    db = unit(rng.standard_normal((n, D)))
    picks = rng.integers(0, n, n_queries)
    q = unit(db[picks] + NOISE * rng.standard_normal((n_queries, D)))
    truth = np.argmax(q @ db.T, axis=1)  # exact top-1 (int id = row)

    faiss.omp_set_num_threads(1)
    flat = faiss.IndexFlatIP(D)
    flat.add(db)
    t = []
    for i in range(n_queries):
        t0 = time.perf_counter()
        flat.search(q[i : i + 1], 10)
        t.append((time.perf_counter() - t0) * 1e3)
    faiss_p50 = float(np.median(t))
    del flat

    store, build_s = _filled(uri, db, "bench")
    where = Filters(map="default")
    name = store.collection("default")
    assert store.refresh_count() == n

    rows_out = []
    exact: dict[str, tuple[float, float]] = {}
    for level in levels:
        p50, batch_ms, ids = _measure(store, q, where, level)
        exact[level] = (p50, batch_ms)
        recall1 = float(np.mean(ids[:, 0] == truth))
        rows_out.append(
            _result(
                n, "Milvus FLAT (exact)", "-", level, build_s, exact[level], exact[level], recall1
            )
        )
    # the same rows, re-indexed IVF_FLAT
    nlist = max(1, round(4 * math.sqrt(n)))
    client = store._client
    client.release_collection(name, timeout=600)
    client.drop_index(name, "vector", timeout=600)
    params = client.prepare_index_params()
    params.add_index("vector", index_type="IVF_FLAT", metric_type="IP", params={"nlist": nlist})
    t0 = time.perf_counter()
    client.create_index(name, params, timeout=3600)
    # every row indexed before timing (a segment still being indexed is left out of searches)
    while True:
        info = client.describe_index(name, "vector", timeout=600)
        indexed = int(info.get("indexed_rows", 0))
        # Milvus Lite reports indexed_rows 0 but state "Finished"
        if indexed >= n or info.get("state") == "Finished" or time.perf_counter() - t0 > 1200:
            break
        time.sleep(1)
    client.load_collection(name, timeout=3600)
    index_s = time.perf_counter() - t0
    print(f"IVF_FLAT index: {indexed} of {n} rows indexed ({info.get('state')})", flush=True)
    store.kind = "IVF_FLAT"
    for nprobe in nprobes:
        store.search_params = {"nprobe": nprobe}
        for level in levels:
            p50, batch_ms, ids = _measure(store, q, where, level)
            index, param = f"Milvus IVF_FLAT nlist {nlist}", f"nprobe {nprobe}"
            recall1 = float(np.mean(ids[:, 0] == truth))
            rows_out.append(
                _result(n, index, param, level, index_s, (p50, batch_ms), exact[level], recall1)
            )
    faiss = (faiss_p50, np.nan)  # single queries only; against exact at the first level
    rows_out.append(
        _result(n, "faiss flat, in process, 1 thread", "-", "-", 0.0, faiss, exact[levels[0]], 1.0)
    )
    client.drop_collection(name, timeout=600)
    store.reset()
    store.close()
    rows_out += floor_rows(uri, db[:FLOOR_N], q, levels)
    return rows_out


def floor_rows(uri: str, db: np.ndarray, q: np.ndarray, levels: tuple[str, ...]) -> list[dict]:
    """The per-call floor: FLAT search on a collection of ``FLOOR_N`` rows on the same Milvus
    (gRPC, the proxy, the query node and pymilvus's parsing of the hits; hardly any scan)."""
    from service.index.catalog import Filters

    store, _ = _filled(uri, db, "floor")
    where = Filters(map="default")
    out = []
    for level in levels:
        p50, batch_ms, _ = _measure(store, q, where, level)
        index = "floor: Milvus FLAT on a tiny collection"
        out.append(_result(len(db), index, "-", level, 0.0, (p50, batch_ms), None, np.nan))
    store.reset()
    store.close()
    return out


def ingest_rows(
    n: int,
    pg: str | None,
    threads: int,
    root: Path,
    server_uri: str | None = None,
    chunk: int = 10,
) -> list[dict]:
    """Submaps/s over HTTP into SQLite + faiss, SQLite + Milvus and, with ``pg``, PostgreSQL +
    faiss and PostgreSQL + Milvus (Milvus Lite, or the server at ``server_uri``; each pair its
    own database and collection prefix)."""
    from bench.replicas import Server, env_for

    pairs: list[tuple[str, dict[str, str]]] = [("SQLite + faiss", {})]
    milvus = {"PCAN_INDEX__BACKEND": "milvus"}  # Milvus Lite in <data_dir>/vectors.milvus.db
    kind = "Milvus Lite"
    if server_uri:
        milvus["PCAN_INDEX__MILVUS_URI"] = server_uri
        kind = "Milvus server"
    pairs.append((f"SQLite + {kind}", milvus))
    if pg:
        pairs.append(("PostgreSQL + faiss", {}))
        pairs.append((f"PostgreSQL + {kind}", milvus))
    # every pair serves at once and takes turns by chunks of posts, so load that drifts during
    # the run (two shared cores) is spread over all pairs alike
    out = []
    with contextlib.ExitStack() as stack:
        servers = []
        for i, (label, extra) in enumerate(pairs):
            db_url = stack.enter_context(
                _pg_database(pg if label.startswith("PostgreSQL") else None)
            )
            env = env_for(threads, 2, db_url, 0.5)
            if extra:
                env["PCAN_INDEX__MILVUS_COLLECTION_PREFIX"] = f"ingest{i}"
            server = Server(root, label.split()[0].lower() + str(i), {**env, **extra}, threads)
            stack.callback(server.stop)
            servers.append(server)
        spent = [0.0] * len(servers)
        for server in servers:
            server.ready()
            server.post("warm", 9_999)  # the first request pays lazy set-up
        for c in range(0, n, chunk):
            for i, server in enumerate(servers):
                t0 = time.perf_counter()
                for j in range(c, min(n, c + chunk)):
                    server.post(f"s{j:05d}", 10_000 + j)
                spent[i] += time.perf_counter() - t0
        for (label, extra), server, s_ in zip(pairs, servers, spent, strict=True):
            info = server.index()
            assert info["backend"] == ("milvus" if extra else "faiss"), info
            assert info["count"] == n + 1 == info["size"], info
            out.append({"pair": label, "rate": n / s_})
    base = out[0]["rate"]
    for row in out:
        row["ratio"] = row["rate"] / base
    return out


@contextlib.contextmanager
def _pg_database(pg: str | None):
    """-> the URL of a new database on the server at ``pg`` (dropped after), or None."""
    if not pg:
        yield None
        return
    import psycopg
    from psycopg import sql

    name = f"pcan_bench_{secrets.token_hex(4)}"
    with psycopg.connect(pg, autocommit=True) as admin:
        admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
        try:
            yield pg.rpartition("/")[0] + "/" + name
        finally:
            admin.execute(
                sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
            )


@contextlib.contextmanager
def _search_uri(root: Path, server: bool):
    """-> (a function map size -> Milvus URI: a Lite file each, or one real server for all;
    the server's URI or None)."""
    if not server:
        yield (lambda n: str(root / f"search{n}.db")), None
        return
    from bench.milvus_replicas import milvus_server_module

    ms = milvus_server_module()
    srv = ms.MilvusServer(root / "milvus")
    t0 = time.perf_counter()
    srv.start(Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "pcan-tests")
    print(f"Milvus {ms.VERSION} standalone at {srv.uri}, ready in {time.perf_counter() - t0:.1f} s")
    try:
        yield (lambda n: srv.uri), srv.uri
    finally:
        srv.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[100_000], help="map sizes")
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--ingest-n", type=int, default=60, help="submaps per ingest pair (0: skip)")
    ap.add_argument("--pg", default=None, help="PostgreSQL server URL for the PG + Milvus pair")
    ap.add_argument("--threads", type=int, default=1, help="ORT / faiss threads of the servers")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument(
        "--server",
        action="store_true",
        help="search on a real Milvus standalone server (the tests' start: the milvus package's "
        "2.3.5, 127.0.0.1 only) instead of a Milvus Lite file",
    )
    ap.add_argument(
        "--consistency",
        nargs="+",
        default=["Strong", "Session"],
        choices=["Strong", "Session", "Bounded", "Eventually"],
        help="search consistency levels, each measured on the same rows",
    )
    ap.add_argument("--nprobe", type=int, nargs="+", default=list(NPROBE))
    args = ap.parse_args()
    from importlib.metadata import version

    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical CPUs")
    print(f"pymilvus {version('pymilvus')}, milvus-lite {version('milvus-lite')}")
    print(f"load average before: {os.getloadavg()}\n")
    result: dict = {"cpu": cpu_model(), "search": [], "ingest": []}
    with (
        tempfile.TemporaryDirectory(prefix="pcan-bench-milvus-") as tmp,
        _search_uri(Path(tmp), args.server) as (uri_for, server_uri),
    ):
        root = Path(tmp)
        print(
            "| n | index | search param | consistency | build s | search p50 ms (1 query) "
            "| speed-up vs exact | batched ms/query | batched speed-up | recall@1 of revisits |"
        )
        print("|---:|---|---|---|---:|---:|---:|---:|---:|---:|")
        levels = tuple(args.consistency)
        for n in args.n:
            for r in search_rows(
                n, args.queries, uri_for(n), args.seed, levels, tuple(args.nprobe)
            ):
                result["search"].append(r)
                print(
                    f"| {r['n']:.0e} | {r['index']} | {r['param']} | {r['level']} "
                    f"| {r['build_s']:.1f} "
                    f"| {r['p50_ms']:.2f} | {r['speedup']:.2f} | {r['batch_ms']:.3f} "
                    f"| {r['batch_speedup']:.1f} | {r['recall1']:.3f} |",
                    flush=True,
                )
        if args.ingest_n:
            print(f"\ningest over HTTP, 1 client, {args.ingest_n} prepared submaps, clouds stored")
            print("| catalog + vectors | submaps/s | ratio to SQLite + faiss |\n|---|---:|---:|")
            for r in ingest_rows(args.ingest_n, args.pg, args.threads, root, server_uri):
                result["ingest"].append(r)
                print(f"| {r['pair']} | {r['rate']:.2f} | {r['ratio']:.2f} |", flush=True)
    print(f"\nload average after: {os.getloadavg()}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
