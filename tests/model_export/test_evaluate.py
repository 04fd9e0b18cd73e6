import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from model_export.baselines import handcrafted_embed
from model_export.benchmark import EvalSets, Submap, build_eval_sets
from model_export.commands.evaluate import register
from model_export.evaluate import (
    EvalResult,
    chance_recall,
    evaluate,
    evaluate_descriptors,
    nearest,
    one_percent_k,
    write_report,
)
from service.errors import InvalidInput
from support.toybench import make_toy_benchmark


def hand_sets(
    db_sizes: dict[str, int],
    query_index: dict[str, list[int]],
    truth: dict[tuple[str, str], list[list[int]]],
) -> EvalSets:
    """EvalSets from sizes, query rows and hand-written true neighbours (query_run, db_run)."""
    database = {
        r: [Submap(Path(f"{r}/{i}.bin"), r, str(i), 0.0, 0.0) for i in range(n)]
        for r, n in db_sizes.items()
    }
    queries = {r: [database[r][i] for i in query_index[r]] for r in db_sizes}
    tn = {k: [np.asarray(t, dtype=np.int64) for t in v] for k, v in truth.items()}
    qi = {r: np.asarray(v, dtype=np.int64) for r, v in query_index.items()}
    return EvalSets(database, queries, tn, qi)


def col(*values: float) -> np.ndarray:
    """1-D descriptors as an (n, 1) array."""
    return np.asarray(values, dtype=np.float32)[:, None]


# --- protocol on hand-built sets -----------------------------------------------------------------
def test_perfect_descriptor_gives_100() -> None:
    # Two runs over the same three places; each query's only true neighbour is the same place.
    sets = hand_sets(
        {"a": 3, "b": 3},
        {"a": [0, 1, 2], "b": [0, 1, 2]},
        {("a", "b"): [[0], [1], [2]], ("b", "a"): [[0], [1], [2]]},
    )
    place = col(0.0, 10.0, 20.0)
    res = evaluate_descriptors(sets, {"a": place, "b": place + 0.1})
    assert res.n_pairs == 2
    assert res.ar1 == res.ar5 == res.ar1p == 100.0
    np.testing.assert_allclose(res.recall_curve, 100.0)
    assert res.recall_curve.shape == (25,)


def test_chance_recall_by_hand_and_by_sampling() -> None:
    # M = 4, t = 1: recall@1 = 1/4, recall@2 = 1 - (3/4)(2/3) = 1/2; t = 4: always found.
    assert chance_recall(4, np.array([1]), 1) == pytest.approx(25.0)
    assert chance_recall(4, np.array([1]), 2) == pytest.approx(50.0)
    assert chance_recall(4, np.array([4, 1]), 1) == pytest.approx(62.5)
    assert chance_recall(3, np.array([1]), 10) == pytest.approx(100.0)
    # Against random rankings of a 30-row database with 3 true rows, k = 5.
    rng = np.random.default_rng(0)
    hits = [(rng.permutation(30)[:5] < 3).any() for _ in range(20000)]
    assert chance_recall(30, np.array([3]), 5) == pytest.approx(100 * np.mean(hits), abs=1.0)
    # The result carries the chance level of the same pairs.
    sets = hand_sets(
        {"a": 4, "b": 4},
        {"a": [0], "b": [0]},
        {("a", "b"): [[0]], ("b", "a"): [[0, 1]]},
    )
    res = evaluate_descriptors(sets, {"a": col(0, 1, 2, 3), "b": col(0, 1, 2, 3)})
    assert res.chance_ar1 == pytest.approx((25.0 + 50.0) / 2)
    assert res.to_json()["chance_ar@1"] == res.chance_ar1


def test_wrong_first_right_second() -> None:
    # Place k of run b is e_k (one-hot, 3-D); run a's is a_k = 0.9 e_(k+1) + 0.1 e_k.
    # Queries a against db b: |a_k - e_(k+1)|^2 = 0.02 < |a_k - e_k|^2 = 1.62 < |a_k - e_(k+2)|^2
    # = 1.82, so the wrong place comes first and the true one second.
    # Queries b against db a: |e_k - a_(k-1)|^2 = 0.02 < |e_k - a_k|^2 = 1.62 < 1.82: same.
    # Both pairs: recall@1 = 0, recall@2..25 = 100; len(db) = 3 -> k1% = 1 -> top-1% = 0.
    sets = hand_sets(
        {"a": 3, "b": 3},
        {"a": [0, 1, 2], "b": [0, 1, 2]},
        {("a", "b"): [[0], [1], [2]], ("b", "a"): [[0], [1], [2]]},
    )
    e = np.eye(3, dtype=np.float32)
    a = 0.9 * np.roll(e, -1, axis=0) + 0.1 * e  # row k = 0.9 e_(k+1) + 0.1 e_k
    res = evaluate_descriptors(sets, {"a": a, "b": e})
    assert res.ar1 == 0.0 and res.ar5 == 100.0 and res.ar1p == 0.0
    assert res.recall_curve[0] == 0.0 and np.all(res.recall_curve[1:] == 100.0)
    assert all(p["one_percent_k"] == 1 for p in res.pairs)


def test_wrong_first_right_second_single_pair() -> None:
    # Only run a has queries (b's are outside the test region): the single pair is db b, queries a.
    sets = hand_sets(
        {"a": 3, "b": 3},
        {"a": [0, 1, 2], "b": []},
        {("a", "b"): [[0], [1], [2]], ("b", "a"): []},
    )
    res = evaluate_descriptors(sets, {"a": col(6, 16, 14), "b": col(0, 10, 20)})
    assert res.ar1 == 0.0 and res.ar5 == 100.0 and res.ar1p == 0.0
    assert res.n_pairs == 1
    empty = next(p for p in res.pairs if p["db_run"] == "a")
    assert empty["n_queries"] == 0 and empty["recall@1"] is None


def test_skipped_queries_are_not_counted() -> None:
    # Queries a0, a1, a2 against b; a2 has no true neighbour in b -> skipped.
    # a0 hits at rank 1, a1 misses within the whole database: recall@1 = 1/2 = 50 %.
    sets = hand_sets(
        {"a": 3, "b": 2},
        {"a": [0, 1, 2], "b": []},
        {("a", "b"): [[0], [1], []], ("b", "a"): []},
    )
    res = evaluate_descriptors(sets, {"a": col(0, 10, 5), "b": col(0, 50)})
    # a1 = 10: nearest b0 (10), then b1 (40): true b1 at rank 2 -> recall@2 = 100.
    (pair,) = [p for p in res.pairs if p["n_queries"]]
    assert pair["n_queries"] == 2 and pair["n_skipped"] == 1
    assert res.ar1 == 50.0
    assert res.recall_curve[1] == 100.0
    # Only two database entries: ranks beyond 2 keep the last value.
    assert res.recall_curve[-1] == 100.0


def test_unweighted_mean_over_pairs() -> None:
    # Pair (db a, queries b): b has 1 query, a hit -> 100 %.
    # Pair (db b, queries a): a has 4 queries, 1 hit at rank 1, 3 misses -> 25 %.
    # Unweighted mean = 62.5 (a query-weighted mean would be 2/5 = 40 %).
    sets = hand_sets(
        {"a": 4, "b": 4},
        {"a": [0, 1, 2, 3], "b": [0]},
        {("a", "b"): [[0], [1], [2], [3]], ("b", "a"): [[0]]},
    )
    db_a = col(0, 10, 20, 30)
    db_b = col(0, 100, 200, 300)  # a1..a3 are all nearest to b0, which is wrong for them
    res = evaluate_descriptors(sets, {"a": db_a, "b": db_b})
    # a1 = 10, a2 = 20, a3 = 30 -> b0 first, so they miss at rank 1.
    assert res.ar1 == pytest.approx(62.5)
    assert res.n_pairs == 2


@pytest.mark.parametrize(
    ("n", "k"),
    [(1, 1), (50, 1), (149, 1), (150, 2), (250, 2), (350, 4), (449, 4), (450, 4), (2600, 26)],
)
def test_one_percent_k(n: int, k: int) -> None:
    # max(int(round(n / 100.0)), 1) with Python 3 round (halves to even):
    # 0.5 -> 0 -> 1, 1.49 -> 1, 1.5 -> 2, 2.5 -> 2, 3.5 -> 4, 4.5 -> 4.
    assert one_percent_k(n) == k


@pytest.mark.parametrize(("n_db", "expected"), [(149, 0.0), (150, 100.0), (50, 0.0), (250, 100.0)])
def test_top_one_percent_uses_k(n_db: int, expected: float) -> None:
    # Database descriptors 0, 1, 2, ...; the query (0.4) has true neighbour 1 only, which is at
    # rank 2 (0 is nearer). k = 1 for 50 and 149 -> miss; k = 2 for 150 and 250 -> hit.
    sets = hand_sets({"a": 1, "b": n_db}, {"a": [0], "b": []}, {("a", "b"): [[1]], ("b", "a"): []})
    res = evaluate_descriptors(sets, {"a": col(0.4), "b": col(*range(n_db))})
    assert res.ar1 == 0.0
    assert res.ar1p == expected
    assert res.pairs[1]["one_percent_k"] == one_percent_k(n_db)


def test_query_without_neighbour_in_one_run_but_in_another() -> None:
    # a0 has a true neighbour in b (b0) but none in c: pair (db c, a) skips it, (db b, a) uses it.
    sets = hand_sets(
        {"a": 1, "b": 2, "c": 2},
        {"a": [0], "b": [], "c": []},
        {
            ("a", "b"): [[0]],
            ("a", "c"): [[]],
            ("b", "a"): [],
            ("b", "c"): [],
            ("c", "a"): [],
            ("c", "b"): [],
        },
    )
    res = evaluate_descriptors(sets, {"a": col(0), "b": col(0, 9), "c": col(0, 9)})
    pair = {(p["db_run"], p["query_run"]): p for p in res.pairs}
    assert pair[("b", "a")]["n_queries"] == 1 and pair[("b", "a")]["recall@1"] == 100.0
    assert pair[("c", "a")]["n_queries"] == 0 and pair[("c", "a")]["n_skipped"] == 1
    assert len(res.pairs) == 6 and res.n_pairs == 1
    assert res.ar1 == 100.0


def test_explicit_query_descriptors_match_subset() -> None:
    sets = hand_sets(
        {"a": 3, "b": 3},
        {"a": [1, 2], "b": [0]},
        {("a", "b"): [[1], [2]], ("b", "a"): [[0]]},
    )
    db = {"a": col(5, 11, 19), "b": col(0, 10, 20)}
    implicit = evaluate_descriptors(sets, db)
    explicit = evaluate_descriptors(sets, db, {"a": col(11, 19), "b": col(0)})
    assert implicit.to_json() == explicit.to_json()
    assert implicit.ar1 == 100.0


def test_no_evaluable_pair_and_bad_descriptors() -> None:
    sets = hand_sets({"a": 2, "b": 2}, {"a": [0], "b": []}, {("a", "b"): [[]], ("b", "a"): []})
    with pytest.raises(InvalidInput, match="nothing to evaluate"):
        evaluate_descriptors(sets, {"a": col(0, 1), "b": col(0, 1)})
    with pytest.raises(InvalidInput, match="shape"):
        evaluate_descriptors(sets, {"a": col(0, 1, 2), "b": col(0, 1)})
    with pytest.raises(InvalidInput, match="NaN"):
        evaluate_descriptors(sets, {"a": col(0, np.nan), "b": col(0, 1)})
    with pytest.raises(InvalidInput, match="runs"):
        evaluate_descriptors(sets, {"a": col(0, 1)})
    with pytest.raises(InvalidInput, match="dimension"):
        evaluate_descriptors(sets, {"a": col(0, 1), "b": np.zeros((2, 2))})


def test_nearest_matches_brute_force() -> None:
    rng = np.random.default_rng(0)
    db = rng.normal(size=(300, 16))
    q = rng.normal(size=(40, 16))
    got = nearest(db, q, 25)
    d = np.linalg.norm(q[:, None] - db[None], axis=2)
    np.testing.assert_array_equal(got, np.argsort(d, axis=1, kind="stable")[:, :25])
    # Ties go to the lower index; k is capped by the database size.
    np.testing.assert_array_equal(nearest(np.zeros((3, 2)), np.zeros((1, 2)), 25), [[0, 1, 2]])


# --- whole path on the toy benchmark -------------------------------------------------------------
@pytest.fixture(scope="module")
def toy_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_toy_benchmark(tmp_path_factory.mktemp("bench"), runs=3, n=12, with_train=False)


def test_evaluate_embeds_each_submap_once(toy_root: Path) -> None:
    sets = build_eval_sets(toy_root, "toy")
    seen: list[str] = []
    inner = handcrafted_embed("ring-fft")

    def embed(submaps: list[Submap]) -> np.ndarray:
        seen.extend(s.rel_path for s in submaps)
        return inner(submaps)

    res = evaluate(sets, embed, name="ring-fft", batch_size=5, progress=False)
    assert sorted(seen) == sorted(s.rel_path for r in sets.runs for s in sets.database[r])
    assert res.n_pairs == 6
    assert 0.0 <= res.ar1 <= res.ar5 <= 100.0
    assert np.all(np.diff(res.recall_curve) >= 0)


def test_toy_path_to_report(toy_root: Path, tmp_path: Path) -> None:
    sets = build_eval_sets(toy_root, "toy", runs=["run_00", "run_02"])
    res = evaluate(sets, handcrafted_embed("range-height"), name="range-height", progress=False)
    assert isinstance(res, EvalResult) and res.n_pairs == 2
    json_path, png_path = write_report(res, tmp_path / "rep", prefix="toy")
    body = json.loads(json_path.read_text())
    assert body["descriptor"] == "range-height"
    assert body["ar@1%"] == res.ar1p and len(body["recall@N"]) == 25
    assert len(body["pairs"]) == 2
    if png_path is not None:
        assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- CLI -----------------------------------------------------------------------------------------
def cli_app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _main() -> None:  # keeps "evaluate" a subcommand
        pass

    register(app)
    return app


def test_cli_handcrafted(toy_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(
        cli_app(),
        ["evaluate", str(toy_root), "--dataset", "toy", "--descriptor", "ring-key"]
        + ["--runs", "run_00,run_01", "--out", str(out), "--no-progress"],
    )
    assert result.exit_code == 0, result.output
    assert "AR@1" in result.output and "AR@1%" in result.output
    assert "run_00" in result.output and "run_01" in result.output
    assert (out / "eval_toy_ring-key.json").is_file()


def test_cli_argument_errors(toy_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    runner, app = CliRunner(), cli_app()
    base = ["evaluate", str(toy_root), "--dataset", "toy"]
    r = runner.invoke(app, base)
    assert r.exit_code == 2 and "exactly one" in r.output
    r = runner.invoke(app, base + ["--descriptor", "ring-key", "--onnx", "m.onnx"])
    assert r.exit_code == 2 and "exactly one" in r.output
    r = runner.invoke(app, base + ["--descriptor", "nope"])
    assert r.exit_code == 2 and "ring-fft" in r.output
    r = runner.invoke(
        app, ["evaluate", str(toy_root), "--dataset", "zzz", "--descriptor", "ring-key"]
    )
    assert r.exit_code == 2 and "no dataset" in r.output
    # Modules built by other issues: a failed import is a clear exit 2.
    monkeypatch.setitem(sys.modules, "model_export.network_embed", None)
    monkeypatch.setitem(sys.modules, "service.model.engine", None)
    r = runner.invoke(app, base + ["--checkpoint", "x.pt"])
    assert r.exit_code == 2 and "--checkpoint needs" in r.output
    r = runner.invoke(app, base + ["--onnx", "x.onnx"])
    assert r.exit_code == 2 and "--onnx needs" in r.output


def test_protocol_modules_do_not_import_torch() -> None:
    code = (
        "import sys, model_export.benchmark, model_export.evaluate, model_export.baselines, "
        "support.toybench, model_export.commands.evaluate; "
        "assert 'torch' not in sys.modules and 'matplotlib' not in sys.modules"
    )
    tests = Path(__file__).resolve().parents[1]  # support/ is imported from tests/
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(tests), os.environ.get("PYTHONPATH", "")]),
    }
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
