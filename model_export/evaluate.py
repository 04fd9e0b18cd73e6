"""The PointNetVLAD evaluation protocol (PCAN.md "Evaluation protocol"), on plain arrays.

Follows the released ``evaluate.py`` (``get_recall``): for every ordered pair of different runs
(database m, queries n), queries without a true neighbour in m are skipped, the 25 nearest database
descriptors are retrieved (exact Euclidean), recall@N counts queries whose first true neighbour is
within the top N, and top-1% uses ``k = max(int(round(len(db) / 100.0)), 1)``. Python 3's
``round`` rounds halves to even (250 -> 2, 150 -> 2, 50 -> 0 -> 1), as the released code does under
Python 3; we use the same. Like the released code, the top-1% hit is looked for among the 25
retrieved, so k is in effect ``min(k, 25)``. Results are unweighted means over run pairs.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from model_export.benchmark import EvalSets, Submap
from service.errors import InvalidInput

logger = logging.getLogger(__name__)

NUM_NEIGHBOURS = 25
DescriptorFn = Callable[[list[Submap]], NDArray[np.float32]]  # submaps -> (n, D)

_QUERY_CHUNK = 1024


def one_percent_k(n_database: int) -> int:
    """Top-1% cut-off: ``max(int(round(n / 100.0)), 1)`` (Python 3 round, halves to even)."""
    return max(int(round(n_database / 100.0)), 1)


@dataclass
class EvalResult:
    """Average recall over run pairs: AR@1, AR@5, AR@1% and AR@1..25 (percent)."""

    ar1: float
    ar5: float
    ar1p: float
    recall_curve: NDArray[np.float64]  # (25,), percent, recall_curve[N-1] = AR@N
    pairs: list[dict] = field(default_factory=list)
    n_pairs: int = 0
    descriptor_name: str = ""
    chance_ar1: float = 0.0  # what a random ranking scores (percent), same pairs and queries
    chance_ar1p: float = 0.0

    def to_json(self) -> dict:
        """Plain JSON-able dict."""
        return {
            "descriptor": self.descriptor_name,
            "ar@1": self.ar1,
            "ar@5": self.ar5,
            "ar@1%": self.ar1p,
            "recall@N": [float(x) for x in self.recall_curve],
            "n_pairs": self.n_pairs,
            "chance_ar@1": self.chance_ar1,
            "chance_ar@1%": self.chance_ar1p,
            "pairs": self.pairs,
            "protocol": {
                "name": "PointNetVLAD",
                "num_neighbours": NUM_NEIGHBOURS,
                "one_percent_k": "max(int(round(len(db) / 100.0)), 1), Python 3 round "
                "(halves to even), looked for within the top 25",
                "mean": "unweighted over ordered run pairs with at least one evaluated query",
            },
        }


def _check_descriptors(name: str, x: NDArray, rows: int, dim: int | None) -> NDArray[np.float64]:
    """Validate a (rows, D) descriptor block; returns it as float64."""
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] != rows:
        raise InvalidInput(f"descriptors of {name} have shape {x.shape}, want ({rows}, D)")
    if dim is not None and x.shape[1] != dim:
        raise InvalidInput(f"descriptors of {name} have dimension {x.shape[1]}, others {dim}")
    if not np.isfinite(x).all():
        raise InvalidInput(f"descriptors of {name} contain NaN or infinite values")
    return np.ascontiguousarray(x, dtype=np.float64)


def nearest(
    database: NDArray[np.float64], queries: NDArray[np.float64], k: int
) -> NDArray[np.int64]:
    """(Q, min(k, M)) indices of the exact Euclidean nearest database rows, nearest first."""
    k = min(k, len(database))
    db_sq = np.einsum("ij,ij->i", database, database)
    out = np.empty((len(queries), k), dtype=np.int64)
    for s in range(0, len(queries), _QUERY_CHUNK):
        q = queries[s : s + _QUERY_CHUNK]
        d2 = db_sq[None, :] - 2.0 * (q @ database.T) + np.einsum("ij,ij->i", q, q)[:, None]
        # Stable sort on the full row: ties go to the lower index, independent of k.
        out[s : s + len(q)] = np.argsort(d2, axis=1, kind="stable")[:, :k]
    return out


def chance_recall(n_database: int, n_true: NDArray[np.int64], k: int) -> float:
    """Expected recall@k (%) of a uniformly random ranking: a query with t true neighbours among
    M misses them all with probability C(M - t, k) / C(M, k)."""
    k = min(k, n_database)
    miss = np.ones(len(n_true))
    for j in range(k):
        miss *= np.clip(n_database - n_true - j, 0, None) / (n_database - j)
    return float(np.mean(1.0 - miss) * 100.0) if len(n_true) else 0.0


def _pair_recall(
    database: NDArray[np.float64],
    queries: NDArray[np.float64],
    true_neighbours: list[NDArray[np.int64]],
) -> tuple[NDArray[np.float64] | None, float | None, int, int]:
    """One (db run, query run) pair: recall@1..25 (%), top-1% recall (%), evaluated, skipped."""
    evaluated = [i for i, t in enumerate(true_neighbours) if len(t) > 0]
    n_skipped = len(true_neighbours) - len(evaluated)
    if not evaluated:
        return None, None, 0, n_skipped
    retrieved = nearest(database, queries[evaluated], NUM_NEIGHBOURS)
    k1p = one_percent_k(len(database))
    first_hit = np.zeros(NUM_NEIGHBOURS, dtype=np.int64)
    one_percent_hits = 0
    for row, i in zip(retrieved, evaluated, strict=True):
        hit = np.isin(row, true_neighbours[i])
        if hit.any():
            first_hit[int(np.argmax(hit))] += 1
        # The released code slices the 25 retrieved: k beyond 25 sees only those.
        if hit[:k1p].any():
            one_percent_hits += 1
    recall = np.cumsum(first_hit) / len(evaluated) * 100.0
    return recall, one_percent_hits / len(evaluated) * 100.0, len(evaluated), n_skipped


def evaluate_descriptors(
    eval_sets: EvalSets,
    descriptors: dict[str, NDArray[np.floating]],
    query_descriptors: dict[str, NDArray[np.floating]] | None = None,
    *,
    name: str = "",
) -> EvalResult:
    """Run the protocol on descriptors: per run, database (M, D) and optionally queries (Q, D).

    Query descriptors default to the run's database rows at ``eval_sets.query_index`` (every query
    is a database submap), so nothing is embedded twice.
    """
    runs = eval_sets.runs
    missing = [r for r in runs if r not in descriptors]
    if missing:
        raise InvalidInput(f"no database descriptors for runs {missing}")

    # 1. Validate shapes once: (len(database[run]), D) and (len(queries[run]), D).
    dim: int | None = None
    db: dict[str, NDArray[np.float64]] = {}
    qs: dict[str, NDArray[np.float64]] = {}
    for run in runs:
        db[run] = _check_descriptors(run, descriptors[run], len(eval_sets.database[run]), dim)
        dim = db[run].shape[1]
        if query_descriptors is not None and run in query_descriptors:
            rows = len(eval_sets.queries[run])
            qs[run] = _check_descriptors(f"{run} queries", query_descriptors[run], rows, dim)
        else:
            qs[run] = db[run][eval_sets.query_index[run]]

    # 2. Every ordered pair (database m, queries n), m != n.
    pairs: list[dict] = []
    curves: list[NDArray[np.float64]] = []
    one_percent: list[float] = []
    chance: list[tuple[float, float]] = []
    for db_run in runs:
        for q_run in runs:
            if q_run == db_run:
                continue
            truth = eval_sets.true_neighbours[(q_run, db_run)]
            recall, r1p, n_eval, n_skip = _pair_recall(db[db_run], qs[q_run], truth)
            pair = {
                "db_run": db_run,
                "query_run": q_run,
                "n_db": len(eval_sets.database[db_run]),
                "n_queries": n_eval,
                "n_skipped": n_skip,
                "one_percent_k": one_percent_k(len(eval_sets.database[db_run])),
                "recall@1": None if recall is None else float(recall[0]),
                "recall@5": None if recall is None else float(recall[4]),
                "recall@1%": r1p,
            }
            pairs.append(pair)
            if recall is None:
                # The released code divides by zero here; we leave the pair out of the mean.
                logger.warning(
                    "pair db=%s query=%s has no evaluable query, left out", db_run, q_run
                )
                continue
            curves.append(recall)
            one_percent.append(float(r1p))
            n_db = len(eval_sets.database[db_run])
            n_true = np.array([len(t) for t in truth if len(t) > 0], dtype=np.int64)
            chance.append(
                (
                    chance_recall(n_db, n_true, 1),
                    chance_recall(n_db, n_true, min(one_percent_k(n_db), NUM_NEIGHBOURS)),
                )
            )

    if not curves:
        raise InvalidInput("no run pair has a query with a true neighbour: nothing to evaluate")
    curve = np.mean(curves, axis=0)
    return EvalResult(
        ar1=float(curve[0]),
        ar5=float(curve[4]),
        ar1p=float(np.mean(one_percent)),
        recall_curve=curve,
        pairs=pairs,
        n_pairs=len(curves),
        descriptor_name=name,
        chance_ar1=float(np.mean([c[0] for c in chance])),
        chance_ar1p=float(np.mean([c[1] for c in chance])),
    )


def embed_submaps(
    submaps: list[Submap], embed: DescriptorFn, *, batch_size: int = 32, progress: bool = True
) -> NDArray[np.float32]:
    """(len(submaps), D) descriptors, computed in batches."""
    if batch_size < 1:
        raise InvalidInput(f"batch_size must be >= 1, not {batch_size}", field="batch_size")
    chunks = []
    starts = range(0, len(submaps), batch_size)
    for s in tqdm(starts, desc="embedding", unit="batch", disable=not progress):
        batch = submaps[s : s + batch_size]
        out = np.asarray(embed(batch), dtype=np.float32)
        if out.ndim != 2 or out.shape[0] != len(batch):
            raise InvalidInput(f"descriptor function returned {out.shape} for {len(batch)} submaps")
        chunks.append(out)
    if not chunks:
        return np.zeros((0, 0), dtype=np.float32)
    return np.concatenate(chunks)


def evaluate(
    eval_sets: EvalSets,
    embed: DescriptorFn,
    *,
    name: str = "",
    batch_size: int = 32,
    progress: bool = True,
) -> EvalResult:
    """Embed every database submap once, then run the protocol."""
    # Queries are database submaps: one pass over the databases embeds everything.
    everything = [s for run in eval_sets.runs for s in eval_sets.database[run]]
    flat = embed_submaps(everything, embed, batch_size=batch_size, progress=progress)
    descriptors: dict[str, NDArray[np.float32]] = {}
    start = 0
    for run in eval_sets.runs:
        n = len(eval_sets.database[run])
        descriptors[run] = flat[start : start + n]
        start += n
    result = evaluate_descriptors(eval_sets, descriptors, name=name)
    logger.info(
        "%s: AR@1 %.2f  AR@5 %.2f  AR@1%% %.2f over %d pairs",
        name or "descriptor",
        result.ar1,
        result.ar5,
        result.ar1p,
        result.n_pairs,
    )
    return result


def write_report(
    result: EvalResult, out_dir: Path | str, *, prefix: str = "eval"
) -> tuple[Path, Path | None]:
    """Write ``<prefix>.json`` and the recall@N curve ``<prefix>_recall.png`` (None without
    matplotlib)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / f"{prefix}.json"
    json_path.write_text(json.dumps(result.to_json(), indent=2) + "\n")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        logger.warning("matplotlib is not installed: no recall plot written")
        return json_path, None
    png_path = out_dir / f"{prefix}_recall.png"
    n = np.arange(1, len(result.recall_curve) + 1)
    fig, ax = plt.subplots(figsize=(5, 4), dpi=100)
    label = f"{result.descriptor_name or 'descriptor'} (AR@1% {result.ar1p:.1f})"
    ax.plot(n, result.recall_curve, marker="o", markersize=3, label=label)
    ax.set_xlabel("N (number of top database candidates)")
    ax.set_ylabel("average recall @N (%)")
    ax.set_xlim(1, len(n))
    ax.set_ylim(0, 100)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(f"PointNetVLAD protocol, {result.n_pairs} run pairs")
    fig.tight_layout()
    fig.savefig(png_path)
    plt.close(fig)
    return json_path, png_path
