"""faiss flat vs HNSW (vs IVF) at growing map sizes: build time, bytes per submap, latency, recall.

Random unit descriptors (D=256, seeded) at 1e3, 1e4, 1e5 (and 1e6 with ``--max 1000000``).
Indexes are built as ``service.index.store.VectorStore`` builds them (inner product on unit
vectors; HNSW M=32, efConstruction 200 up to 1e5 and ``--ef-construction-large`` above, to keep
the 1e6 build within minutes on 2 cores), searched at efSearch 64 and 128. IVF-flat in plain
faiss: nlist = 4 sqrt(n), k-means on up to 40 nlist vectors, nprobe 8 and 32; and the service's
``ivf`` store (``VectorStore(kind="ivf")``: ``ivf_nlist(n)`` lists, grown in 8 ingests of
doubling size so its lists are retrained as a live map's are, searched through ``search``, its
normalisation and lock included). Latency: single-query searches, 1 faiss thread, 200 queries,
p50. Recall@1 / recall@10:
the index's top-k against exact flat top-k, for near-duplicate queries (database vectors + small
noise, like a revisit) and for pure random queries (no true neighbour: the hard case). A
benchmark: prints a table and a PNG of search cost vs map size, asserts nothing.

    .venv/bin/python -m bench.index_scale [--max 1000000] [--build-threads N] [--png PATH]
        [--skip-hnsw]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import faiss
import numpy as np

D = 256
M = 32
EF_CONSTRUCTION = 200
EF_SEARCH = (64, 128)
NPROBE = (8, 32)
PNG = Path(__file__).resolve().parent / "plots" / "search_vs_map_size.png"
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


def _recalls(index: faiss.Index, truth: dict, queries: dict) -> dict[str, tuple[float, float]]:
    out = {}
    for name, q in queries.items():
        got = index.search(q, 10)[1]
        out[name] = (recall(truth[name], got, 1), recall(truth[name], got, 10))
    return out


def _sweep(
    index: faiss.Index,
    name: str,
    knob: str,
    values,
    queries: dict,
    *,
    n: int,
    db: np.ndarray,
    build_threads: int,
    flat_lat: float,
    truth: dict,
    train: np.ndarray | None = None,
) -> list[dict]:
    """Build ``index`` on db (trained on ``train`` first, inside the build time), then one row
    per value of its search knob (``efSearch`` or ``nprobe``)."""
    faiss.omp_set_num_threads(build_threads)
    t0 = time.perf_counter()
    if train is not None:
        index.train(train)
    index.add(db)
    build_s = time.perf_counter() - t0
    faiss.omp_set_num_threads(1)
    nbytes = len(faiss.serialize_index(index)) / n
    rows = []
    for v in values:
        if knob == "efSearch":
            index.hnsw.efSearch = v
        else:
            index.nprobe = v
        lat = latency_p50(index, queries["near"], 10)
        rows.append(
            dict(
                n=n,
                index=name,
                param=f"{knob} {v}",
                build_s=build_s,
                bytes=nbytes,
                p50_ms=lat,
                speedup=flat_lat / lat,
                **_recalls(index, truth, queries),
            )
        )
    return rows


def _service_ivf(
    n: int, db: np.ndarray, queries: dict, truth: dict, flat_lat: float, build_threads: int
) -> list[dict]:
    """The service's ivf VectorStore, grown in 8 ingests of doubling size, one row per nprobe."""
    from service.index.store import VectorStore

    rows = []
    store = VectorStore(D, "ivf", threads=build_threads)
    cuts = [0, *sorted({max(1, n >> k) for k in range(7, -1, -1)})]
    t0 = time.perf_counter()
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        store.add(np.arange(a, b, dtype=np.int64), db[a:b])
    build_s = time.perf_counter() - t0
    faiss.omp_set_num_threads(1)
    nbytes = len(faiss.serialize_index(store._index)) / n
    for v in NPROBE:
        store.ivf_nprobe = v
        lat = latency_p50(_StoreAsIndex(store), queries["near"], 10)
        rows.append(
            dict(
                n=n,
                index=f"ivf service ({store.ivf_lists} lists, trained on {store.ivf_trained_on})",
                param=f"nprobe {v}",
                build_s=build_s,
                bytes=nbytes,
                p50_ms=lat,
                speedup=flat_lat / lat,
                **_recalls(_StoreAsIndex(store), truth, queries),
            )
        )
    return rows


class _StoreAsIndex:
    """``search(q, k) -> (distances, ids)`` of a VectorStore, as the helpers above call it."""

    def __init__(self, store) -> None:
        self.store = store

    def search(self, q: np.ndarray, k: int):
        return self.store.search(q, k)


def run(
    n: int,
    rng: np.random.Generator,
    build_threads: int,
    efc_large: int,
    ef_search=EF_SEARCH,
    skip_hnsw: bool = False,
) -> list[dict]:
    """Every index at size n -> result rows."""
    db = unit(rng.standard_normal((n, D)))
    queries = {
        "near": unit(
            db[rng.integers(0, n, N_QUERIES)] + NOISE * rng.standard_normal((N_QUERIES, D))
        ),
        "rand": unit(rng.standard_normal((N_QUERIES, D))),
    }
    faiss.omp_set_num_threads(build_threads)
    t0 = time.perf_counter()
    flat = faiss.IndexFlatIP(D)
    flat.add(db)
    flat_build = time.perf_counter() - t0
    faiss.omp_set_num_threads(1)
    truth = {name: flat.search(q, 10)[1] for name, q in queries.items()}
    flat_lat = latency_p50(flat, queries["near"], 10)
    rows = [
        dict(
            n=n,
            index="flat",
            param="-",
            build_s=flat_build,
            bytes=len(faiss.serialize_index(flat)) / n,
            p50_ms=flat_lat,
            speedup=1.0,
            near=(1.0, 1.0),
            rand=(1.0, 1.0),
        )
    ]
    del flat

    ctx = dict(n=n, db=db, build_threads=build_threads, flat_lat=flat_lat, truth=truth)
    if not skip_hnsw:
        efc = EF_CONSTRUCTION if n <= 100_000 else efc_large
        hnsw = faiss.IndexHNSWFlat(D, M, faiss.METRIC_INNER_PRODUCT)
        hnsw.hnsw.efConstruction = efc
        rows += _sweep(hnsw, f"hnsw efC{efc}", "efSearch", ef_search, queries, **ctx)
        del hnsw
    if n >= 10_000:
        nlist = int(4 * np.sqrt(n))
        ivf = faiss.IndexIVFFlat(faiss.IndexFlatIP(D), D, nlist, faiss.METRIC_INNER_PRODUCT)
        sample = db[rng.permutation(n)[: min(n, 40 * nlist)]]
        rows += _sweep(ivf, f"ivf{nlist}", "nprobe", NPROBE, queries, **ctx, train=sample)
        del ivf
    rows += _service_ivf(n, db, queries, truth, flat_lat, build_threads)
    return rows  # fmt: skip


def fmt_row(r: dict) -> str:
    return (
        f"| {r['n']:.0e} | {r['index']} | {r['param']} | {r['build_s']:.2f} | {r['bytes']:.0f} "
        f"| {r['p50_ms']:.3f} | {r['speedup']:.1f} | {r['near'][0]:.3f} / {r['near'][1]:.3f} "
        f"| {r['rand'][0]:.3f} / {r['rand'][1]:.3f} |"
    )


def plot(rows: list[dict], path: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.2), dpi=110)
    series: dict[str, list[tuple[int, float]]] = {}
    for r in rows:
        name = r["index"].split(" (")[0].split(" efC")[0].rstrip("0123456789")  # ivf4000 -> ivf
        label = name if r["param"] == "-" else f"{name}, {r['param']}"
        series.setdefault(label, []).append((r["n"], r["p50_ms"]))
    for label, pts in series.items():
        ax.plot(*zip(*pts, strict=True), marker="o", label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("submaps in the map")
    ax.set_ylabel("search p50, ms (1 thread, k=10)")
    ax.set_title("search cost vs map size (D=256, random unit descriptors)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max", type=int, default=100_000, help="largest size (1e3 steps x10)")
    ap.add_argument("--min", type=int, default=1000, help="smallest size")
    ap.add_argument("--build-threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ef-construction-large", type=int, default=40, help="HNSW efC above 1e5")
    ap.add_argument("--ef-search", type=int, nargs="+", default=list(EF_SEARCH))
    ap.add_argument(
        "--png",
        type=Path,
        default=None,
        help=f"plot file (default {PNG}, written only when more than one map size ran, so a "
        "one-size run does not overwrite the plot of the full sweep)",
    )
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--skip-hnsw", action="store_true", help="no HNSW rows (its build is slow)")
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    print(
        f"D={D}, HNSW M={M} efConstruction={EF_CONSTRUCTION} (<= 1e5) / "
        f"{args.ef_construction_large} (> 1e5); build with "
        f"{args.build_threads} faiss threads, search 1 thread, {N_QUERIES} single queries, k=10"
    )
    print(
        "recall columns: recall@1 / recall@10 of HNSW vs exact flat; near = db + noise "
        f"(sigma {NOISE}/coord), rand = pure random queries\n"
    )
    print(
        "| n | index | search param | build s | bytes/submap | search p50 ms | speed-up vs flat "
        "| recall near @1/@10 | recall rand @1/@10 |"
    )
    print("|---:|---|---|---:|---:|---:|---:|---|---|")
    rows: list[dict] = []
    n = args.min
    while n <= args.max:
        for row in run(
            n, rng, args.build_threads, args.ef_construction_large, args.ef_search, args.skip_hnsw
        ):
            print(fmt_row(row), flush=True)
            rows.append(row)
        n *= 10
    sizes = len({r["n"] for r in rows})
    if args.png is None and sizes < 2:
        print(f"\none map size: {PNG} left as it is (--png FILE writes this run's plot)")
        png = None
    else:
        png = plot(rows, args.png or PNG)
    if png:
        print(f"\nplot: {png}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
