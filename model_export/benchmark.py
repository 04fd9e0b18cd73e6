"""Read a PointNetVLAD-layout benchmark and build its training tuples and evaluation sets.

Follows the released PointNetVLAD query-generation scripts (``generate_training_tuples_baseline.py``
and ``generate_test_sets.py``): the same region split (open squares around the test-region
centres), the same radius rules and the same pickle structures. The layout is in ``layout.py``.
"""

from __future__ import annotations

import logging
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from model_export.layout import (
    CSV_HEADER,
    DATASET_JSON,
    LABELS_SUFFIX,
    TRAIN_NEGATIVE_M,
    TRAIN_POSITIVE_M,
    TRUE_NEIGHBOUR_M,
    DatasetInfo,
)
from service.errors import CorruptFile, InvalidInput, NonFiniteValues, NotFound
from service.layout import SUBMAP_POINTS, Split, check_split, finite, read_run
from service.pointcloud.formats import read_path

logger = logging.getLogger(__name__)

POINTS_PER_SUBMAP = SUBMAP_POINTS
SUBMAP_BYTES = POINTS_PER_SUBMAP * 3 * 8  # float64 x, y, z


@dataclass(frozen=True)
class Submap:
    """One benchmark submap: its file and recorded position."""

    path: Path
    run: str
    timestamp: str
    northing: float
    easting: float

    @property
    def labels_path(self) -> Path:
        """The optional per-point label sidecar (``<timestamp>.labels.npy``), may not exist."""
        return self.path.with_name(self.path.stem + LABELS_SUFFIX)

    @property
    def rel_path(self) -> str:
        """``<dataset>/<run>/<folder>/<timestamp>.bin``, as the released pickles name files."""
        return "/".join(self.path.parts[-4:])


def _dataset_dir(root: Path | str, dataset: str) -> Path:
    """The dataset folder, or NotFound naming what is missing."""
    root = Path(root)
    if not root.is_dir():
        raise NotFound(f"benchmark root {root} is not a folder", field="root")
    ds = root / dataset
    if not ds.is_dir():
        have = sorted(p.name for p in root.iterdir() if p.is_dir())
        raise NotFound(f"no dataset {dataset!r} under {root} (found: {have})", field="dataset")
    return ds


def load_info(root: Path | str, dataset: str) -> DatasetInfo:
    """Read ``<root>/<dataset>/dataset.json``."""
    path = _dataset_dir(root, dataset) / DATASET_JSON
    if not path.is_file():
        raise NotFound(
            f"{path} is missing: write a DatasetInfo (layout.py) with the runs and test-region "
            "centres (for Oxford, the four centres of the released generate_test_sets.py)",
            field="dataset",
        )
    try:
        info = DatasetInfo.load(path)
    except (ValueError, TypeError, KeyError) as exc:
        raise InvalidInput(f"{path} is not a valid dataset description: {exc}") from exc
    if not info.runs:
        raise InvalidInput(f"{path} lists no runs")
    return info


def load_run(
    root: Path | str, dataset: str, run: str, split: Split = "eval", *, check_files: bool = True
) -> list[Submap]:
    """Read one run's location CSV (``eval``: pointcloud_20m, ``train``: 10 m overlap)."""
    folder, csv_name = check_split(split)
    run_dir = _dataset_dir(root, dataset) / run
    if not run_dir.is_dir():
        raise NotFound(f"run folder {run_dir} is missing", field="runs")
    csv_path = run_dir / csv_name
    if not csv_path.is_file():
        raise NotFound(f"location file {csv_path} is missing", field="runs")
    table = read_run(csv_path, split=split)  # the service's reader (service/layout.py)
    if table.layout != "pnv":
        raise InvalidInput(f"{csv_path}: header lacks {list(CSV_HEADER)} (a file column instead)")
    submaps: list[Submap] = []
    for row in table.rows:
        if not row.timestamp or not finite(row):
            raise InvalidInput(f"{csv_path}:{row.line}: empty timestamp or non-finite position")
        submaps.append(Submap(Path(row.file), run, row.timestamp, row.northing, row.easting))
    if check_files and table.missing:
        absent = table.missing
        raise NotFound(
            f"{len(absent)} of {len(submaps)} submaps listed in {csv_path} are missing, "
            f"e.g. {absent[0].file}"
        )
    return submaps


def read_submap(path: Path | str) -> NDArray[np.float32]:
    """Read a benchmark ``.bin`` (float64 x, y, z) as float32 (4096, 3), with the service's
    ``pnv-bin`` reader (``service/pointcloud/formats.py``)."""
    path = Path(path)
    if not path.is_file():
        raise NotFound(f"submap {path} is missing")
    size = path.stat().st_size
    if size != SUBMAP_BYTES:
        raise CorruptFile(
            f"{path}: {size} bytes, a benchmark submap is {SUBMAP_BYTES} "
            f"({POINTS_PER_SUBMAP} x 3 float64)"
        )
    try:
        return read_path(path, "pnv-bin").xyz
    except NonFiniteValues as exc:
        raise NonFiniteValues(f"{path}: {exc.detail}") from exc


def onnx_embed(
    model_path: str | Path, *, threads: int = 2, batch_size: int = 8
) -> Callable[[Sequence[Submap]], NDArray[np.float32]]:
    """A descriptor function over benchmark submaps through the serving engine (``pcan
    evaluate --onnx``)."""
    from service.model.engine import Engine

    engine = Engine(model_path, threads=threads, max_batch=batch_size)

    def embed(submaps: Sequence[Submap]) -> NDArray[np.float32]:
        clouds = np.stack([read_submap(s.path) for s in submaps])
        return engine.embed(clouds).descriptors

    embed.engine = engine  # type: ignore[attr-defined]
    return embed


def read_labels(submap: Submap) -> NDArray[np.uint8] | None:
    """The submap's per-point class ids (4096,), or None when it has no sidecar."""
    path = submap.labels_path
    if not path.is_file():
        return None
    try:
        labels = np.load(path, allow_pickle=False)
    except ValueError as exc:
        raise CorruptFile(f"{path}: unreadable labels ({exc})") from exc
    if labels.shape != (POINTS_PER_SUBMAP,) or labels.dtype != np.uint8:
        raise CorruptFile(
            f"{path}: labels are {labels.dtype} {labels.shape}, want uint8 ({POINTS_PER_SUBMAP},)"
        )
    return labels


def in_test_region(
    northing: NDArray[np.float64] | Sequence[float],
    easting: NDArray[np.float64] | Sequence[float],
    regions: Sequence[tuple[float, float]],
    half_width_m: float,
) -> NDArray[np.bool_]:
    """(N,) mask of positions strictly inside any square test region (released-code rule)."""
    n = np.asarray(northing, dtype=np.float64).reshape(-1)
    e = np.asarray(easting, dtype=np.float64).reshape(-1)
    if n.shape != e.shape:
        raise InvalidInput(f"northing {n.shape} and easting {e.shape} differ in length")
    mask = np.zeros(n.shape, dtype=bool)
    for cn, ce in regions:
        # Open square, written as check_in_test_set (c - w < x < c + w on both axes) so float
        # rounding at the edges agrees with the released code too.
        w = half_width_m
        mask |= (cn - w < n) & (n < cn + w) & (ce - w < e) & (e < ce + w)
    return mask


def _positions(submaps: Sequence[Submap]) -> NDArray[np.float64]:
    """(N, 2) northing, easting."""
    return np.array([(s.northing, s.easting) for s in submaps], dtype=np.float64).reshape(-1, 2)


def _as_index_list(groups: Sequence[Sequence[int]]) -> list[NDArray[np.int64]]:
    return [np.asarray(sorted(g), dtype=np.int64) for g in groups]


def _runs_or_default(
    info: DatasetInfo, runs: Sequence[str] | None, default: list[str]
) -> list[str]:
    runs = list(default if runs is None else runs)
    unknown = [r for r in runs if r not in info.runs]
    if unknown:
        raise NotFound(
            f"runs {unknown} are not in dataset {info.name!r} ({info.runs})", field="runs"
        )
    if not runs:
        raise InvalidInput("no runs selected", field="runs")
    return runs


# --- training ------------------------------------------------------------------------------------
class Complement(Sequence[NDArray[np.int64]]):
    """Per item i, the sorted indices in ``range(n)`` not in ``excluded[i]``, built on access.

    Negatives are nearly everything (Oxford: ~21k x ~21k), so they are not stored.
    """

    def __init__(self, n: int, excluded: Sequence[NDArray[np.int64]]) -> None:
        self.n = n
        self.excluded = list(excluded)

    def __len__(self) -> int:
        return len(self.excluded)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        keep = np.ones(self.n, dtype=bool)
        keep[self.excluded[i]] = False
        return np.flatnonzero(keep).astype(np.int64)


@dataclass
class TrainingSet:
    """Training submaps (all runs pooled) with, per submap, positive and negative indices."""

    submaps: list[Submap]
    positives: list[NDArray[np.int64]]  # within pos_m, itself excluded, sorted
    negatives: Sequence[NDArray[np.int64]]  # farther than neg_m, sorted (a Complement view)

    def __len__(self) -> int:
        return len(self.submaps)

    def queries(self, min_positives: int = 1) -> NDArray[np.int64]:
        """Indices of submaps usable as training queries (at least ``min_positives`` positives)."""
        keep = [i for i, p in enumerate(self.positives) if len(p) >= min_positives]
        return np.asarray(keep, dtype=np.int64)


def build_training_set(
    root: Path | str,
    dataset: str,
    runs: Sequence[str] | None = None,
    pos_m: float = TRAIN_POSITIVE_M,
    neg_m: float = TRAIN_NEGATIVE_M,
) -> TrainingSet:
    """Training tuples from the 10 m-overlap submaps outside the test regions, runs pooled."""
    info = load_info(root, dataset)
    runs = _runs_or_default(info, runs, info.runs)

    # 1. Pool every run's training submaps outside the test regions (as the released script).
    submaps: list[Submap] = []
    for run in runs:
        run_maps = load_run(root, dataset, run, "train")
        xy = _positions(run_maps)
        inside = in_test_region(xy[:, 0], xy[:, 1], info.test_regions, info.test_half_width_m)
        submaps.extend(s for s, held_out in zip(run_maps, inside, strict=True) if not held_out)
    if not submaps:
        raise InvalidInput(f"dataset {dataset!r}: no training submaps outside the test regions")

    # 2. Radius queries. Released code: positives = within r (<=) minus itself; negatives = the
    #    complement of the within-neg_m set, i.e. strictly farther than neg_m (it then shuffles
    #    them; we keep them sorted and let the sampler shuffle).
    xy = _positions(submaps)
    tree = cKDTree(xy)
    near = tree.query_ball_point(xy, r=pos_m)
    not_far = tree.query_ball_point(xy, r=neg_m)
    positives = [np.setdiff1d(np.asarray(g, dtype=np.int64), [i]) for i, g in enumerate(near)]
    negatives = Complement(len(submaps), _as_index_list(not_far))

    result = TrainingSet(submaps, positives, negatives)
    n_lonely = len(submaps) - len(result.queries(1))
    logger.info(
        "training set %s: %d submaps from %d runs, %d without positives",
        dataset,
        len(submaps),
        len(runs),
        n_lonely,
    )
    return result


# --- evaluation ----------------------------------------------------------------------------------
@dataclass
class EvalSets:
    """Per run: database (every eval submap), queries (those in the test regions), ground truth."""

    database: dict[str, list[Submap]]
    queries: dict[str, list[Submap]]
    # (query_run, db_run) -> per query of query_run, sorted indices into database[db_run]
    true_neighbours: dict[tuple[str, str], list[NDArray[np.int64]]]
    # run -> (Q,) index of each query inside database[run] (queries are database submaps)
    query_index: dict[str, NDArray[np.int64]]

    @property
    def runs(self) -> list[str]:
        """Evaluation runs in order."""
        return list(self.database)


def build_eval_sets(
    root: Path | str,
    dataset: str,
    runs: Sequence[str] | None = None,
    radius_m: float = TRUE_NEIGHBOUR_M,
) -> EvalSets:
    """Database and query sets of the evaluation runs, with true neighbours within ``radius_m``."""
    info = load_info(root, dataset)
    runs = _runs_or_default(info, runs, info.eval_runs or info.runs)

    # 1. Database = every eval submap; queries = those in the test regions. A dataset without
    #    test regions is all test (the released code's "business district" case).
    database: dict[str, list[Submap]] = {}
    queries: dict[str, list[Submap]] = {}
    query_index: dict[str, NDArray[np.int64]] = {}
    for run in runs:
        db = load_run(root, dataset, run, "eval")
        if not db:
            raise InvalidInput(
                f"run {run!r} of {dataset!r} has no evaluation submaps", field="runs"
            )
        xy = _positions(db)
        if info.test_regions:
            inside = in_test_region(xy[:, 0], xy[:, 1], info.test_regions, info.test_half_width_m)
        else:
            inside = np.ones(len(db), dtype=bool)
        database[run] = db
        query_index[run] = np.flatnonzero(inside).astype(np.int64)
        queries[run] = [db[i] for i in query_index[run]]
    if not info.test_regions:
        logger.info("dataset %s has no test regions: every submap is a query", dataset)

    # 2. True neighbours for every ordered pair of different runs.
    true_neighbours: dict[tuple[str, str], list[NDArray[np.int64]]] = {}
    for db_run in runs:
        tree = cKDTree(_positions(database[db_run]))
        for q_run in runs:
            if q_run == db_run:
                continue
            if not queries[q_run]:
                true_neighbours[(q_run, db_run)] = []
                continue
            hits = tree.query_ball_point(_positions(queries[q_run]), r=radius_m)
            true_neighbours[(q_run, db_run)] = _as_index_list(hits)

    logger.info(
        "eval sets %s: %d runs, %d database submaps, %d queries",
        dataset,
        len(runs),
        sum(len(v) for v in database.values()),
        sum(len(v) for v in queries.values()),
    )
    return EvalSets(database, queries, true_neighbours, query_index)


# --- released-format pickles ---------------------------------------------------------------------
def _entry(s: Submap) -> dict:
    return {"query": s.rel_path, "northing": s.northing, "easting": s.easting}


def write_pickles(sets: TrainingSet | EvalSets, out_path: Path | str) -> list[Path]:
    """Write the released PointNetVLAD pickles; returns the files written.

    TrainingSet: ``out_path`` = ``{i: {'query', 'positives', 'negatives'}}``. EvalSets: two files
    beside ``out_path``, ``<stem>_evaluation_database.pickle`` (a list per run of
    ``{i: {'query', 'northing', 'easting'}}``) and ``<stem>_evaluation_query.pickle`` (the same
    for queries, each also holding ``{db_run_index: [true neighbour indices]}``).
    """
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)

    def dump(obj: object, path: Path) -> Path:
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("wb") as fh:
            pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(path)
        return path

    if isinstance(sets, TrainingSet):
        queries = {
            i: {
                "query": s.rel_path,
                "positives": sets.positives[i].tolist(),
                "negatives": sets.negatives[i].tolist(),
            }
            for i, s in enumerate(sets.submaps)
        }
        return [dump(queries, out_path)]
    if isinstance(sets, EvalSets):
        runs = sets.runs
        database_sets = [{i: _entry(s) for i, s in enumerate(sets.database[r])} for r in runs]
        query_sets = []
        for qi, q_run in enumerate(runs):
            per_run = {}
            for k, s in enumerate(sets.queries[q_run]):
                entry = _entry(s)
                for mi, db_run in enumerate(runs):
                    if mi != qi:
                        entry[mi] = sets.true_neighbours[(q_run, db_run)][k].tolist()
                per_run[k] = entry
            query_sets.append(per_run)
        stem = out_path.name.removesuffix(".pickle")
        return [
            dump(database_sets, out_path.with_name(f"{stem}_evaluation_database.pickle")),
            dump(query_sets, out_path.with_name(f"{stem}_evaluation_query.pickle")),
        ]
    raise InvalidInput(f"write_pickles takes a TrainingSet or EvalSets, not {type(sets).__name__}")
