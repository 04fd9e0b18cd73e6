import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from model_export.benchmark import (
    SUBMAP_BYTES,
    EvalSets,
    Submap,
    TrainingSet,
    build_eval_sets,
    build_training_set,
    in_test_region,
    load_info,
    load_run,
    read_labels,
    read_submap,
    write_pickles,
)
from model_export.layout import (
    DATASET_JSON,
    EVAL_CSV,
    EVAL_FOLDER,
    TRAIN_CSV,
    TRAIN_FOLDER,
    DatasetInfo,
)
from service.errors import CorruptFile, InvalidInput, NotFound
from support.toybench import make_toy_benchmark


def write_bench(
    root: Path,
    positions: dict[str, list[tuple[float, float]]],
    *,
    split: str = "eval",
    regions: list[tuple[float, float]] | None = None,
    half_width: float = 50.0,
) -> Path:
    """A hand-made benchmark "hand" with the given (northing, easting) per run; zero clouds."""
    folder, csv_name = (EVAL_FOLDER, EVAL_CSV) if split == "eval" else (TRAIN_FOLDER, TRAIN_CSV)
    ds = root / "hand"
    zeros = np.zeros((4096, 3), dtype="<f8")
    for run, pos in positions.items():
        (ds / run / folder).mkdir(parents=True, exist_ok=True)
        lines = ["timestamp,northing,easting"]
        for i, (n, e) in enumerate(pos):
            zeros.tofile(ds / run / folder / f"{1000 + i}.bin")
            lines.append(f"{1000 + i},{n},{e}")
        (ds / run / csv_name).write_text("\n".join(lines) + "\n")
    DatasetInfo(
        name="hand",
        runs=list(positions),
        test_regions=regions if regions is not None else [(0.0, 0.0)],
        test_half_width_m=half_width,
    ).save(ds / DATASET_JSON)
    return root


# --- toy benchmark and readers -------------------------------------------------------------------
def test_toy_benchmark_is_valid(tmp_path: Path) -> None:
    make_toy_benchmark(tmp_path, runs=3, n=12)
    info = load_info(tmp_path, "toy")
    assert info.runs == ["run_00", "run_01", "run_02"]
    for split in ("eval", "train"):
        for run in info.runs:
            submaps = load_run(tmp_path, "toy", run, split)
            assert submaps and all(s.run == run for s in submaps)
    s = load_run(tmp_path, "toy", "run_01", "eval")[0]
    xyz = read_submap(s.path)
    assert xyz.shape == (4096, 3) and xyz.dtype == np.float32
    assert np.abs(xyz).max() <= 1.0
    labels = read_labels(s)
    assert labels is not None and labels.shape == (4096,) and labels.dtype == np.uint8
    assert s.rel_path == f"toy/run_01/{EVAL_FOLDER}/{s.timestamp}.bin"
    assert s.labels_path.name == f"{s.timestamp}.labels.npy"
    # The test region holds some but not all eval submaps of every run.
    sets = build_eval_sets(tmp_path, "toy")
    for run in info.runs:
        assert 0 < len(sets.queries[run]) < len(sets.database[run])


def test_toy_benchmark_is_deterministic(tmp_path: Path) -> None:
    make_toy_benchmark(tmp_path / "a", n=4, runs=2, seed=3, with_train=False)
    make_toy_benchmark(tmp_path / "b", n=4, runs=2, seed=3, with_train=False)
    a = load_run(tmp_path / "a", "toy", "run_01")
    b = load_run(tmp_path / "b", "toy", "run_01")
    assert [s.timestamp for s in a] == [s.timestamp for s in b]
    np.testing.assert_array_equal(read_submap(a[2].path), read_submap(b[2].path))


def test_read_submap_rejects_wrong_size(tmp_path: Path) -> None:
    p = tmp_path / "x.bin"
    p.write_bytes(b"\0" * (SUBMAP_BYTES - 8))
    with pytest.raises(CorruptFile, match="bytes"):
        read_submap(p)
    with pytest.raises(NotFound):
        read_submap(tmp_path / "missing.bin")


def test_read_labels_absent_and_corrupt(tmp_path: Path) -> None:
    s = Submap(tmp_path / "7.bin", "r", "7", 0.0, 0.0)
    assert read_labels(s) is None
    np.save(tmp_path / "7.labels.npy", np.zeros(10, dtype=np.uint8))
    with pytest.raises(CorruptFile):
        read_labels(s)


def test_missing_and_malformed_inputs(tmp_path: Path) -> None:
    with pytest.raises(NotFound):
        load_info(tmp_path / "nowhere", "hand")
    write_bench(tmp_path, {"a": [(0, 0)]})
    with pytest.raises(NotFound, match="no dataset"):
        load_info(tmp_path, "other")
    with pytest.raises(NotFound, match="run folder"):
        load_run(tmp_path, "hand", "zzz")
    with pytest.raises(NotFound, match="location file"):
        load_run(tmp_path, "hand", "a", "train")
    with pytest.raises(InvalidInput, match="split"):
        load_run(tmp_path, "hand", "a", "test")  # type: ignore[arg-type]
    with pytest.raises(NotFound, match="not in dataset"):
        build_eval_sets(tmp_path, "hand", runs=["b"])

    csv_path = tmp_path / "hand" / "a" / EVAL_CSV
    csv_path.write_text("time,n,e\n1000,0,0\n")
    with pytest.raises(InvalidInput, match="header"):
        load_run(tmp_path, "hand", "a")
    csv_path.write_text("timestamp,northing,easting\n1000,zero,0\n")
    with pytest.raises(InvalidInput, match=":2"):
        load_run(tmp_path, "hand", "a")
    csv_path.write_text("timestamp,northing,easting\n1000,0,0\n1001,5,5\n")
    with pytest.raises(NotFound, match="1 of 2 submaps"):
        load_run(tmp_path, "hand", "a")
    assert len(load_run(tmp_path, "hand", "a", check_files=False)) == 2

    csv_path.write_text("timestamp,northing,easting\n")
    with pytest.raises(InvalidInput, match="no evaluation submaps"):
        build_eval_sets(tmp_path, "hand")

    (tmp_path / "hand" / DATASET_JSON).unlink()
    with pytest.raises(NotFound, match="dataset.json"):
        load_info(tmp_path, "hand")


# --- region split --------------------------------------------------------------------------------
def test_in_test_region_open_squares() -> None:
    regions = [(0.0, 0.0), (1000.0, 1000.0)]
    n = np.array([0.0, 149.9, 150.0, -149.9, 0.0, 1100.0, 500.0])
    e = np.array([0.0, 149.9, 0.0, 0.0, -150.0, 900.0, 500.0])
    got = in_test_region(n, e, regions, 150.0)
    # Edges (exactly +-150) are outside: the released check is strict on both sides.
    np.testing.assert_array_equal(got, [True, True, False, True, False, True, False])
    assert in_test_region([], [], regions, 150.0).shape == (0,)
    assert not in_test_region([0.0], [0.0], [], 150.0).any()


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-400, 400), st.floats(-400, 400)), min_size=1, max_size=30),
    st.floats(1.0, 300.0),
)
@example(points=[(101.0, -2.225073858507e-311)], hw=100.0)  # edge: |e + 100| rounds to 100
def test_in_test_region_matches_loop(points: list[tuple[float, float]], hw: float) -> None:
    regions = [(0.0, 0.0), (200.0, -100.0)]
    pts = np.array(points)
    expected = [
        any(cn - hw < n < cn + hw and ce - hw < e < ce + hw for cn, ce in regions)
        for n, e in points
    ]
    np.testing.assert_array_equal(in_test_region(pts[:, 0], pts[:, 1], regions, hw), expected)


# --- training tuples -----------------------------------------------------------------------------
def test_training_set_by_hand(tmp_path: Path) -> None:
    # Test region: |n| < 50 and |e| < 50 around (0, 0). Submaps in it are dropped from training.
    positions = {
        "a": [(0.0, 0.0), (100.0, 0.0), (108.0, 0.0), (200.0, 0.0)],  # (0,0) is held out
        "b": [(100.0, 6.0), (160.0, 0.0), (300.0, 0.0)],
    }
    write_bench(tmp_path, positions, split="train", regions=[(0.0, 0.0)], half_width=50.0)
    ts = build_training_set(tmp_path, "hand")
    # Pooled order: a1 (100,0), a2 (108,0), a3 (200,0), b0 (100,6), b1 (160,0), b2 (300,0).
    assert [(s.run, s.northing) for s in ts.submaps] == [
        ("a", 100.0), ("a", 108.0), ("a", 200.0), ("b", 100.0), ("b", 160.0), ("b", 300.0)
    ]  # fmt: skip
    # Positives (<= 10 m, itself excluded): 0-1 8 m, 0-3 6 m, 1-3 sqrt(64+36) = 10 m (inclusive).
    assert [p.tolist() for p in ts.positives] == [[1, 3], [0, 3], [], [0, 1], [], []]
    # Negatives (> 50 m): 0 (100,0): 2 (100 m), 4 (60 m), 5 (200 m); 2 (200,0): 160 is 40 m away.
    assert ts.negatives[0].tolist() == [2, 4, 5]
    assert ts.negatives[2].tolist() == [0, 1, 3, 5]
    assert ts.negatives[4].tolist() == [0, 1, 3, 5]
    assert [n.tolist() for n in ts.negatives[0:2]] == [[2, 4, 5], [2, 4, 5]]
    assert len(ts.negatives) == len(ts) == 6
    # Queries without positives are kept but filterable.
    assert ts.queries(1).tolist() == [0, 1, 3]
    assert ts.queries(2).tolist() == [0, 1, 3]
    assert ts.queries(3).tolist() == []


def test_training_pickle_structure(tmp_path: Path) -> None:
    write_bench(tmp_path, {"a": [(100.0, 0.0), (105.0, 0.0), (300.0, 0.0)]}, split="train")
    ts = build_training_set(tmp_path, "hand")
    (path,) = write_pickles(ts, tmp_path / "out" / "training_queries_baseline.pickle")
    with path.open("rb") as fh:
        got = pickle.load(fh)
    assert got == {
        0: {"query": f"hand/a/{TRAIN_FOLDER}/1000.bin", "positives": [1], "negatives": [2]},
        1: {"query": f"hand/a/{TRAIN_FOLDER}/1001.bin", "positives": [0], "negatives": [2]},
        2: {"query": f"hand/a/{TRAIN_FOLDER}/1002.bin", "positives": [], "negatives": [0, 1]},
    }
    assert isinstance(ts, TrainingSet)


# --- evaluation sets -----------------------------------------------------------------------------
def test_eval_sets_by_hand(tmp_path: Path) -> None:
    # Region |n|, |e| < 50 around (0, 0): queries are the submaps inside it.
    positions = {
        "a": [(-100.0, 0.0), (0.0, 0.0), (20.0, 0.0)],
        "b": [(5.0, 0.0), (25.0, 0.0), (100.0, 0.0), (45.0, 0.0)],
    }
    write_bench(tmp_path, positions, regions=[(0.0, 0.0)], half_width=50.0)
    sets = build_eval_sets(tmp_path, "hand")
    assert sets.runs == ["a", "b"]
    assert [len(sets.database[r]) for r in sets.runs] == [3, 4]
    assert sets.query_index["a"].tolist() == [1, 2]
    assert sets.query_index["b"].tolist() == [0, 1, 3]
    # a's queries (0,0), (20,0) against b's database: within 25 m (inclusive).
    assert [t.tolist() for t in sets.true_neighbours[("a", "b")]] == [[0, 1], [0, 1, 3]]
    # b's queries (5,0), (25,0), (45,0) against a's database (-100, 0, 20).
    assert [t.tolist() for t in sets.true_neighbours[("b", "a")]] == [[1, 2], [1, 2], [2]]
    assert set(sets.true_neighbours) == {("a", "b"), ("b", "a")}

    db_path, q_path = write_pickles(sets, tmp_path / "out" / "hand.pickle")
    assert db_path.name == "hand_evaluation_database.pickle"
    with db_path.open("rb") as fh:
        database = pickle.load(fh)
    with q_path.open("rb") as fh:
        queries = pickle.load(fh)
    assert len(database) == 2 and len(database[1]) == 4
    assert database[0][0] == {
        "query": f"hand/a/{EVAL_FOLDER}/1000.bin",
        "northing": -100.0,
        "easting": 0.0,
    }
    assert queries[0][1] == {
        "query": f"hand/a/{EVAL_FOLDER}/1002.bin",
        "northing": 20.0,
        "easting": 0.0,
        1: [0, 1, 3],
    }
    assert queries[1][2][0] == [2] and 1 not in queries[1][2]


def test_eval_sets_without_regions_are_all_queries(tmp_path: Path) -> None:
    write_bench(tmp_path, {"a": [(0, 0), (500, 0)], "b": [(10, 0)]}, regions=[])
    sets = build_eval_sets(tmp_path, "hand", runs=["a", "b"])
    assert sets.query_index["a"].tolist() == [0, 1]
    assert [t.tolist() for t in sets.true_neighbours[("a", "b")]] == [[0], []]


def test_true_neighbours_match_brute_force(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    positions = {r: [tuple(p) for p in rng.uniform(0, 120, (12, 2))] for r in ("a", "b", "c")}
    write_bench(tmp_path, positions, regions=[(60.0, 60.0)], half_width=40.0)
    sets = build_eval_sets(tmp_path, "hand")
    for (q_run, db_run), truth in sets.true_neighbours.items():
        db = np.array(positions[db_run])
        qs = np.array(positions[q_run])[sets.query_index[q_run]]
        assert np.all(np.abs(qs - 60.0) < 40.0)
        d = np.linalg.norm(qs[:, None] - db[None], axis=2)
        assert [t.tolist() for t in truth] == [np.flatnonzero(row <= 25.0).tolist() for row in d]


def test_write_pickles_rejects_other_objects(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput):
        write_pickles({"x": 1}, tmp_path / "x.pickle")  # type: ignore[arg-type]
    assert EvalSets({}, {}, {}, {}).runs == []
