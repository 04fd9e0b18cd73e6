"""faiss flat vs HNSW at growing map sizes: build time, bytes per submap, latency, recall.

Random unit descriptors (D=256, seeded) at 1e3, 1e4, 1e5 (and 1e6 with ``--max 1000000``).
Indexes are built as ``service.index.store.VectorStore`` builds them (inner product on unit
vectors; HNSW M=32, efConstruction 200), searched at efSearch 64 and 128. Latency: single-query
searches, 1 faiss thread, 200 queries, p50. Recall@1 / recall@10: HNSW's top-k against exact flat
top-k, for near-duplicate queries (database vectors + small noise, like a revisit) and for pure
random queries (no true neighbour: the hard case). A benchmark: prints a table, asserts nothing.

    .venv/bin/python -m bench.index_scale [--max 100000] [--build-threads N]
"""

from __future__ import annotations

import argparse
import os
import time

import faiss
import numpy as np

D = 256
M = 32
EF_CONSTRUCTION = 200
EF_SEARCH = (64, 128)
N_QUERIES = 200
NOISE = 0.02  # per-coordinate sigma before renormalising (noise norm ~0.3 at D=256)


def unit(x: np.ndarray) -> np.ndarray:
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)


def latency_p50(index: faiss.Index, q: np.ndarray, k: int) -> float:
    index.search(q[:1], k)
    t = np.empty(len(q))
    for i in range(len(q)):
        t0 = time.perf_counter()
        index.search(q[i : i + 1], k)
        t[i] = (time.perf_counter() - t0) * 1e3
    return float(np.median(t))


def recall(truth: np.ndarray, got: np.ndarray, k: int) -> float:
    hits = [len(set(truth[i, :k]) & set(got[i, :k])) for i in range(len(truth))]
    return float(np.sum(hits) / (k * len(truth)))


def run(n: int, rng: np.random.Generator, build_threads: int) -> list[str]:
    db = unit(rng.standard_normal((n, D)))
    near = unit(db[rng.integers(0, n, N_QUERIES)] + NOISE * rng.standard_normal((N_QUERIES, D)))
    rand = unit(rng.standard_normal((N_QUERIES, D)))

    faiss.omp_set_num_threads(build_threads)
    t0 = time.perf_counter()
    flat = faiss.IndexFlatIP(D)
    flat.add(db)
    flat_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    hnsw = faiss.IndexHNSWFlat(D, M, faiss.METRIC_INNER_PRODUCT)
    hnsw.hnsw.efConstruction = EF_CONSTRUCTION
    hnsw.add(db)
    hnsw_build = time.perf_counter() - t0

    faiss.omp_set_num_threads(1)
    truth = {name: flat.search(q, 10)[1] for name, q in (("near", near), ("rand", rand))}
    flat_lat = latency_p50(flat, near, 10)
    flat_bytes = len(faiss.serialize_index(flat)) / n
    hnsw_bytes = len(faiss.serialize_index(hnsw)) / n
    rows = [
        f"| {n:.0e} | flat | - | {flat_build:.2f} | {flat_bytes:.0f} | {flat_lat:.3f} | 1.0 "
        f"| 1.000 / 1.000 | 1.000 / 1.000 |"
    ]
    for ef in EF_SEARCH:
        hnsw.hnsw.efSearch = ef
        lat = latency_p50(hnsw, near, 10)
        rec = {}
        for name, q in (("near", near), ("rand", rand)):
            got = hnsw.search(q, 10)[1]
            rec[name] = (recall(truth[name], got, 1), recall(truth[name], got, 10))
        rows.append(
            f"| {n:.0e} | hnsw | {ef} | {hnsw_build:.2f} | {hnsw_bytes:.0f} | {lat:.3f} "
            f"| {flat_lat / lat:.1f} | {rec['near'][0]:.3f} / {rec['near'][1]:.3f} "
            f"| {rec['rand'][0]:.3f} / {rec['rand'][1]:.3f} |"
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max", type=int, default=100_000, help="largest size (1e3 steps x10)")
    ap.add_argument("--build-threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    print(
        f"D={D}, HNSW M={M} efConstruction={EF_CONSTRUCTION}; build with "
        f"{args.build_threads} faiss threads, search 1 thread, {N_QUERIES} single queries, k=10"
    )
    print(
        "recall columns: recall@1 / recall@10 of HNSW vs exact flat; near = db + noise "
        f"(sigma {NOISE}/coord), rand = pure random queries\n"
    )
    print(
        "| n | index | efSearch | build s | bytes/submap | search p50 ms | speed-up vs flat "
        "| recall near @1/@10 | recall rand @1/@10 |"
    )
    print("|---:|---|---:|---:|---:|---:|---:|---|---|")
    n = 1000
    while n <= args.max:
        for row in run(n, rng, args.build_threads):
            print(row, flush=True)
        n *= 10


if __name__ == "__main__":
    main()
