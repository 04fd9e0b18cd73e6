"""One contract for every (catalog, vector index) pair: the same ingest / upsert / delete / query /
filter / restart behaviour, on real engines (SQLite file, a throw-away PostgreSQL database, faiss,
Milvus Lite, and a Milvus 2.3 standalone server: ``tests/milvus_server.py``).

A pair is an entry of ``PAIRS``: a function of (pytest request, tmp_path) giving the ``MapIndex``
keyword arguments of that pair. Add a pair there and every test here runs on it.
"""

from __future__ import annotations

import itertools
import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from milvus_server import milvus_server  # noqa: F401 (the session's Milvus server fixture)

from service.errors import AlreadyExists, InvalidInput, NotFound
from service.index.catalog import Filters
from service.index.catalog.clouds import METRIC_STEP_M, PREPARED_STEP
from service.index.map_index import CHECKPOINT_FILE, MapIndex
from service.index.milvus_index import MilvusMapIndex
from service.index.milvus_store import MilvusStore

D = 32
SHA = "c" * 64


def _sqlite(request: pytest.FixtureRequest, tmp_path: Path) -> dict[str, Any]:
    return {}


def _postgres(request: pytest.FixtureRequest, tmp_path: Path) -> dict[str, Any]:
    return {"catalog_url": request.getfixturevalue("pg_url"), "poll_s": 0}


_milvus_prefixes = itertools.count()


def _milvus(request: pytest.FixtureRequest, tmp_path: Path) -> dict[str, Any]:
    """Milvus Lite: one file (one server) per module, a collection prefix per test."""
    uri = request.getfixturevalue("milvus_lite")
    return {"uri": uri, "prefix": f"contract{next(_milvus_prefixes)}"}


def _milvus_server(request: pytest.FixtureRequest, tmp_path: Path) -> dict[str, Any]:
    """A Milvus 2.3 standalone server: one per test session, a collection prefix per test."""
    uri = request.getfixturevalue("milvus_server")
    return {"uri": uri, "prefix": f"contract{next(_milvus_prefixes)}"}


PAIRS: dict[str, Callable[[pytest.FixtureRequest, Path], dict[str, Any]]] = {
    "sqlite+faiss": _sqlite,
    "postgres+faiss": _postgres,
    "sqlite+milvus": _milvus,
    "postgres+milvus": lambda request, tmp_path: {
        **_postgres(request, tmp_path),
        **_milvus(request, tmp_path),
    },
    "sqlite+milvus-server": _milvus_server,
    "postgres+milvus-server": lambda request, tmp_path: {
        **_postgres(request, tmp_path),
        **_milvus_server(request, tmp_path),
    },
}
OPENED_FROM = {  # how a restart that found its vectors says so, per vector backend
    "faiss": {"checkpoint", "checkpoint+replay"},
    "milvus": {"milvus", "milvus+replay"},
}


@pytest.fixture(scope="module")
def milvus_lite(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("milvus") / "contract.db")


@dataclass
class Pair:
    """One backend pair: opens MapIndexes on the same catalog and data dir (a restart)."""

    name: str
    data_dir: Path
    kwargs: dict[str, Any]
    opened: list[MapIndex] = field(default_factory=list)

    @property
    def vectors(self) -> str:
        """The vector backend: faiss or milvus (Milvus Lite and a Milvus server alike)."""
        return self.name.split("+")[1].removesuffix("-server")

    def open(self, data_dir: Path | None = None, **kw: Any) -> MapIndex:
        cls = MilvusMapIndex if self.vectors == "milvus" else MapIndex
        idx = cls(data_dir or self.data_dir, model_sha=SHA, dim=D, **{**self.kwargs, **kw})
        idx.open()
        self.opened.append(idx)
        assert idx.stats()["catalog"] == self.name.split("+")[0].replace("postgres", "postgresql")
        return idx

    def restart(self, idx: MapIndex, *, crash: bool = False) -> MapIndex:
        """Close ``idx`` (or drop it without a checkpoint, as kill -9 would) and open again."""
        if crash:
            idx._stop_tail()
            idx._store = None
            idx.catalog.close()
            idx._catalog = None
        else:
            idx.close()
        return self.open()

    def lose_vectors(self) -> None:
        """Delete the derived vector state (checkpoint file, or the Milvus collections)."""
        if self.vectors == "milvus":
            store = MilvusStore(self.kwargs["uri"], dim=D, prefix=self.kwargs["prefix"])
            store.reset()
            store.close()
        else:
            (self.data_dir / CHECKPOINT_FILE).unlink()


@pytest.fixture(params=list(PAIRS))
def pair(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Pair]:
    p = Pair(request.param, tmp_path / "data", PAIRS[request.param](request, tmp_path))
    yield p
    for idx in p.opened:
        idx.close()


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    x = rng.normal(size=(n, D)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def make_items(n: int, seed: int = 0, prefix: str = "s", **extra: Any) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed)
    descs = unit(rng, n)
    pos = rng.uniform(0, 1000, size=(n, 2))
    return [
        {
            "id": f"{prefix}{i:04d}",
            "descriptor": descs[i],
            "northing": float(pos[i, 0]),
            "easting": float(pos[i, 1]),
            "run": f"run{i % 3}",
            "timestamp": f"2024-01-{1 + i % 28:02d}T00:00:00Z",
            "tags": {"weather": "rain" if i % 2 else "sun", "lane": str(i % 4)},
            **extra,
        }
        for i in range(n)
    ]


def brute_force(items: list[dict[str, Any]], q: np.ndarray, k: int) -> list[str]:
    """Ids of the k nearest items to q by L2 distance (the reference of every search)."""
    descs = np.stack([it["descriptor"] for it in items])
    d = np.linalg.norm(descs - q[None], axis=1)
    return [items[i]["id"] for i in np.argsort(d, kind="stable")[:k]]


def assert_agrees(idx: MapIndex, expected: list[dict[str, Any]]) -> None:
    """Catalog and vectors hold exactly ``expected``; searches match brute force."""
    assert idx.count() == len(expected) == idx.size
    recs, total = idx.list(limit=100_000)
    assert total == len(expected) and {r.id for r in recs} == {it["id"] for it in expected}
    for it in expected[:: max(1, len(expected) // 10)]:
        got = idx.search(it["descriptor"], 5)[0]
        assert [r.id for r, _ in got] == brute_force(expected, it["descriptor"], 5)
        assert got[0][1] < 1e-3


# --- ingest and search ----------------------------------------------------------------------------
def test_ingest_then_search_matches_brute_force(pair: Pair) -> None:
    idx = pair.open()
    items = make_items(60)
    recs = idx.add_many(items)
    assert [r.id for r in recs] == [it["id"] for it in items]
    assert_agrees(idx, items)
    q = unit(np.random.default_rng(9), 4)
    for row, qv in zip(idx.search(q, 7), q, strict=True):
        assert [r.id for r, _ in row] == brute_force(items, qv, 7)
        dists = [d for _, d in row]
        assert dists == sorted(dists)
    rec = idx.get("s0005", with_descriptor=True)
    assert rec.run == "run2" and rec.tags == {"weather": "rain", "lane": "1"}
    np.testing.assert_array_equal(rec.descriptor, items[5]["descriptor"])


def test_a_bad_item_stores_nothing_of_its_batch(pair: Pair) -> None:
    idx = pair.open()
    idx.add_many(make_items(5))
    gen = idx.catalog.generation()
    bad = make_items(3, seed=1, prefix="b")
    bad[2]["descriptor"] = np.full(D, np.nan, dtype=np.float32)
    with pytest.raises(InvalidInput):
        idx.add_many(bad)
    bad[2]["descriptor"] = np.ones(D + 1, dtype=np.float32)
    with pytest.raises(InvalidInput):
        idx.add_many(bad)
    bad[2] = {**bad[2], "descriptor": bad[1]["descriptor"], "tags": {"a": "x\x00y"}}
    with pytest.raises(InvalidInput):
        idx.add_many(bad)
    with pytest.raises(InvalidInput, match="twice"):
        idx.add_many([bad[0], bad[0]])
    with pytest.raises(NotFound):
        idx.add_many(make_items(1, prefix="nomap", map="nosuchmap"))
    assert idx.count() == 5 == idx.size and idx.catalog.generation() == gen


# --- upsert and delete ----------------------------------------------------------------------------
def test_upsert_replaces_the_record_and_its_vector(pair: Pair) -> None:
    idx = pair.open()
    items = make_items(20)
    idx.add_many(items)
    with pytest.raises(AlreadyExists):
        idx.add(**items[3])
    created = idx.get("s0003").created_at
    new = unit(np.random.default_rng(42), 1)[0]
    rec = idx.add(**{**items[3], "descriptor": new, "run": "again", "tags": {}}, upsert=True)
    assert rec.created_at == created and rec.updated_at >= created
    items[3] = {**items[3], "descriptor": new, "run": "again"}
    assert_agrees(idx, items)
    got = idx.get("s0003")
    assert got.run == "again" and got.tags == {}
    # the old vector no longer finds it at distance 0
    old = make_items(20)[3]["descriptor"]
    assert all(d > 1e-3 for r, d in idx.search(old, 20)[0] if r.id == "s0003")


def test_delete_by_id_and_by_filter(pair: Pair) -> None:
    idx = pair.open()
    items = make_items(30)
    idx.add_many(items)
    assert idx.delete("s0000").id == "s0000"
    with pytest.raises(NotFound):
        idx.delete("s0000")
    with pytest.raises(NotFound):
        idx.get("s0000")
    # a NUL matches nothing on every backend (no stored text holds one; PostgreSQL cannot take
    # one as a parameter): the same answers, not a 422 on one and a 404 on another
    assert idx.delete_where(Filters(run="run1\x00")) == 0
    for call in (idx.get, idx.delete, idx.catalog.get_cloud):
        with pytest.raises(NotFound):
            call("s0001\x00")
    assert idx.catalog.existing(["s0001", "s0001\x00", "\x00"]) == {"s0001"}
    n = idx.delete_where(Filters(run="run1"))
    assert n == 10
    left = [it for i, it in enumerate(items) if i and i % 3 != 1]
    assert_agrees(idx, left)
    assert idx.delete_where(Filters(run="run1")) == 0


# --- filters --------------------------------------------------------------------------------------
def test_filters_on_list_search_and_count(pair: Pair) -> None:
    idx = pair.open()
    items = make_items(40)
    idx.add_many(items)

    def expect(pred: Callable[[dict[str, Any]], bool]) -> set[str]:
        return {it["id"] for it in items if pred(it)}

    n0, e0 = items[0]["northing"], items[0]["easting"]
    cases = [
        (Filters(run="run0"), lambda it: it["run"] == "run0"),
        (Filters(tags={"weather": "rain"}), lambda it: it["tags"]["weather"] == "rain"),
        (
            Filters(tags={"weather": "sun", "lane": "2"}),
            lambda it: it["tags"] == {"weather": "sun", "lane": "2"},
        ),
        (
            Filters(time_from="2024-01-05T00:00:00Z", time_to="2024-01-10T00:00:00Z"),
            lambda it: "2024-01-05T00:00:00Z" <= it["timestamp"] <= "2024-01-10T00:00:00Z",
        ),
        (
            Filters(near=(n0, e0, 300.0)),
            lambda it: (it["northing"] - n0) ** 2 + (it["easting"] - e0) ** 2 <= 300.0**2,
        ),
        (
            Filters(run="run2", tags={"weather": "rain"}),
            lambda it: it["run"] == "run2" and it["tags"]["weather"] == "rain",
        ),  # fmt: skip
        # a NUL (no stored text holds one; PostgreSQL cannot take one as a parameter): the same
        # answers on every backend as a plain string comparison gives
        (Filters(run="run0\x00"), lambda it: False),
        (Filters(tags={"weather\x00": "rain"}), lambda it: False),
        (Filters(tags={"weather": "rain\x00"}), lambda it: False),
        (
            Filters(time_from="2024-01-05T00:00:00Z\x00", time_to="2024-01-10\x00zz"),
            lambda it: "2024-01-05T00:00:00Z\x00" <= it["timestamp"] <= "2024-01-10\x00zz",
        ),
    ]
    for where, pred in cases:
        want = expect(pred)
        recs, total = idx.list(where=where, limit=1000)
        assert {r.id for r in recs} == want and total == len(want), where
        assert idx.catalog.count_where(where) == len(want)
        hits = idx.search(items[1]["descriptor"], 100, where=where)[0]
        assert {r.id for r, _ in hits} == want, where
    assert idx.search(items[0]["descriptor"], 5, where=Filters(run="nothing"))[0] == []
    with pytest.raises(InvalidInput):
        idx.list(where=Filters(near=(0.0, 0.0, -1.0)))


def test_maps_keep_their_submaps_apart(pair: Pair) -> None:
    idx = pair.open()
    cat = idx.catalog
    info = cat.create_map("city-b", "second city")
    assert info["count"] == 0 and info["description"] == "second city"
    with pytest.raises(AlreadyExists):
        cat.create_map("city-b")
    with pytest.raises(InvalidInput):
        cat.create_map("Bad Name")
    a = make_items(10, prefix="a")
    b = make_items(8, seed=3, prefix="b", map="city-b")
    idx.add_many(a)
    idx.add_many(b)
    with pytest.raises(AlreadyExists, match="unique across maps"):
        idx.add(**{**a[0], "map": "city-b"}, upsert=True)
    got = idx.search(b[0]["descriptor"], 20, where=Filters(map="default"))[0]
    assert {r.id for r, _ in got} == {it["id"] for it in a}
    got = idx.search(b[0]["descriptor"], 3, where=Filters(map="city-b"))[0]
    assert got[0][0].id == b[0]["id"] and got[0][0].map == "city-b"
    desc = cat.describe_map("city-b")
    assert desc["count"] == 8 and desc["runs"] == {"run0": 3, "run1": 3, "run2": 2}
    north = [it["northing"] for it in b]
    assert desc["bbox"]["northing"] == pytest.approx([min(north), max(north)])
    assert desc["model_shas"] == [SHA]
    assert {m["name"]: m["count"] for m in cat.maps()} == {"city-b": 8, "default": 10}
    with pytest.raises(NotFound):
        idx.get(b[0]["id"], map="default")
    with pytest.raises(AlreadyExists):
        idx.delete_map("default")
    assert idx.delete_map("city-b") == 8
    with pytest.raises(NotFound):
        cat.describe_map("city-b")
    assert_agrees(idx, a)


def test_move_to_map_is_one_logged_transaction(pair: Pair) -> None:
    idx = pair.open()
    cat = idx.catalog
    cat.create_map("town")
    items = make_items(12)
    idx.add_many(items)
    rain = Filters(map="default", tags={"weather": "rain"})
    with pytest.raises(NotFound):
        cat.move_to_map(rain, "nowhere")
    assert cat.count_where(Filters(map="default")) == 12  # nothing moved
    gen = cat.generation()
    with idx.lock:
        assert cat.move_to_map(rain, "town", drop_tag="weather") == 6
        idx.sync()
    changes = cat.changes_since(gen)
    assert len(changes) == 12
    last = {i: op for _seq, op, i in changes}
    assert set(last.values()) == {"add"}  # each moved row: remove, then add
    moved = [it for i, it in enumerate(items) if i % 2]
    recs, total = idx.list(where=Filters(map="town"), limit=100)
    assert total == 6 and {r.id for r in recs} == {it["id"] for it in moved}
    assert all("weather" not in r.tags and r.tags["lane"] for r in recs)
    assert cat.move_to_map(rain, "town") == 0  # again: nothing left to move
    got = idx.search(moved[0]["descriptor"], 3, where=Filters(map="town"))[0]
    assert got[0][0].id == moved[0]["id"] and got[0][1] < 1e-3
    assert_agrees(pair.restart(idx), items)


# --- clouds, change log, restart ----------------------------------------------------------------
def test_clouds_and_metric_clouds_round_trip(pair: Pair) -> None:
    idx = pair.open()
    rng = np.random.default_rng(5)
    cloud = rng.uniform(-1, 1, size=(64, 3)).astype(np.float32)
    metric = (cloud * 20).astype(np.float32)
    idx.catalog.put(
        id="c1", descriptor=unit(rng, 1)[0], model_sha=SHA, cloud=cloud, metric_cloud=metric
    )
    idx.add(**make_items(1, prefix="nocloud")[0])
    idx.sync()
    np.testing.assert_allclose(idx.get_cloud("c1"), cloud, rtol=0, atol=PREPARED_STEP / 2)
    assert idx.get_cloud("nocloud0000") is None
    int_id = idx.get("c1").int_id
    got = idx.metric_clouds_for([int_id])[int_id]
    np.testing.assert_allclose(got, metric, rtol=0, atol=METRIC_STEP_M / 2 + 1e-5)
    assert set(idx.catalog.clouds_for([int_id, int_id + 1])) == {int_id}
    with pytest.raises(NotFound):
        idx.get_cloud("nope")


def test_change_log_is_ordered_and_generation_moves_on(pair: Pair) -> None:
    idx = pair.open()
    cat = idx.catalog
    g0 = cat.generation()
    idx.add_many(make_items(3))
    idx.add(**make_items(3)[1], upsert=True)
    idx.delete("s0002")
    changes = cat.changes_since(g0)
    assert [op for _, op, _ in changes] == ["add", "add", "add", "remove", "add", "remove"]
    seqs = [s for s, _, _ in changes]
    assert seqs == sorted(seqs) and cat.generation() == seqs[-1]
    assert idx.stats()["applied_generation"] == seqs[-1]
    assert cat.changes_since(seqs[2]) == changes[3:]


@pytest.mark.parametrize("crash", [False, True], ids=["clean", "crash"])
def test_restart_catches_up(pair: Pair, crash: bool) -> None:
    idx = pair.open(checkpoint_every=5)
    items = make_items(23)
    idx.add_many(items[:10])
    for it in items[10:]:
        idx.add(**it)
    idx.delete("s0004")
    idx.add(**{**items[7], "run": "moved"}, upsert=True)
    expected = [it for it in items if it["id"] != "s0004"]
    idx = pair.restart(idx, crash=crash)
    assert idx.opened_from in OPENED_FROM[pair.vectors]
    assert_agrees(idx, expected)
    assert idx.get("s0007").run == "moved"
    # lost vectors (a checkpoint, Milvus collections) are rebuilt from the catalog
    idx.close()
    pair.lose_vectors()
    idx = pair.open()
    assert idx.opened_from == "rebuild"
    assert_agrees(idx, expected)


def test_concurrent_writers_end_consistent(pair: Pair) -> None:
    idx = pair.open()
    base = make_items(10)
    idx.add_many(base)
    versions = [unit(np.random.default_rng(100 + t), 1)[0] for t in range(4)]
    errors: list[BaseException] = []

    def writer(t: int) -> None:
        try:
            for _ in range(10):
                idx.add(**{**base[0], "descriptor": versions[t], "run": f"t{t}"}, upsert=True)
            idx.add_many(make_items(5, seed=t, prefix=f"w{t}-"))
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    rec = idx.get("s0000", with_descriptor=True)
    t = int(rec.run[1:])
    np.testing.assert_array_equal(rec.descriptor, versions[t])
    assert idx.count() == 30 == idx.size
    top = idx.search(versions[t], 1)[0][0]
    assert top[0].id == "s0000" and top[1] < 1e-3


def test_poses_and_map_frames_round_trip(pair: Pair) -> None:
    """A submap's pose and a map's frame are stored and read back alike on every backend;
    a pose fills a missing northing / easting; a position-only pose keeps orientation False."""
    idx = pair.open()
    info = idx.create_map("drive", "a drive", "local")
    assert info["frame"] == "local" and idx.map_frame("drive") == "local"
    assert idx.map_frame("default") == "unspecified"
    assert {m["name"]: m["frame"] for m in idx.maps()}["drive"] == "local"
    yaw = math.radians(30.0)
    T = np.eye(4)
    T[:3, :3] = [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    T[:3, 3] = [12.5, -4.0, 1.7]
    full, pos_only, none = make_items(3, seed=5, prefix="p", map="drive")
    for it in (full, pos_only):
        del it["northing"], it["easting"]
    full["pose"] = {"matrix": T.tolist()}
    pos_only["pose"] = {"translation": [1.0, 2.0, 0.0]}
    idx.add_many([full, pos_only, none])
    a, b, c = (idx.get(it["id"]) for it in (full, pos_only, none))
    np.testing.assert_allclose(a.pose.array, T, atol=1e-12)
    assert (a.northing, a.easting) == (-4.0, 12.5) and a.pose.yaw_deg() == pytest.approx(30.0)
    assert not b.pose.orientation and b.pose.yaw_deg() is None and b.northing == 2.0
    assert c.pose is None
    with pytest.raises(InvalidInput, match="frame"):
        idx.create_map("bad-frame", "", "utm:99X")
    with pytest.raises(InvalidInput, match="disagree"):
        idx.add(**{**make_items(1, seed=6, prefix="q")[0], "pose": {"translation": [0, 0, 0]}})
