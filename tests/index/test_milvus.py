"""The Milvus vector backend on a real Milvus Lite (its C++ engine, no mocks) and on a real Milvus
2.3 standalone server (``tests/milvus_server.py``): each test taking ``milvus_uri`` runs on both.

Milvus Lite starts one server per database file and process (about a second), so the module
shares one file, the server is one per session, and every test uses its own collection prefix.
Each behaviour is checked against the faiss flat MapIndex on the same catalog content: same top-k
ids, distances within 1e-5.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from milvus_server import milvus_server  # noqa: F401 (the session's Milvus server fixture)
from pydantic import ValidationError

from service.errors import InvalidInput, VectorStoreUnavailable
from service.index.catalog import Filters
from service.index.map_index import MapIndex
from service.index.milvus_index import MilvusMapIndex
from service.index.milvus_store import (
    collection_suffix,
    encode_text,
    expression,
    map_from_suffix,
)
from service.settings import IndexSettings

D = 32
SHA = "a" * 64
_prefixes = itertools.count()
HOSTILE = ['a"b', "a'b", "a\\b", "ünï", "😀", "a\u2028b", "x) or (1 == 1", "", "plain"]


@pytest.fixture(scope="module")
def lite(tmp_path_factory) -> str:
    """One Milvus Lite file for the module (one server process)."""
    return str(tmp_path_factory.mktemp("milvus") / "lite.db")


@pytest.fixture(scope="module", params=["lite", "server"])
def milvus_uri(request, lite) -> str:
    """Milvus Lite's file, or the URI of the session's Milvus 2.3 server."""
    return lite if request.param == "lite" else request.getfixturevalue("milvus_server")


@pytest.fixture
def prefix() -> str:
    return f"t{next(_prefixes)}"


def unit(rng: np.random.Generator, n: int, d: int = D) -> np.ndarray:
    x = rng.normal(size=(n, d)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def items(n: int, seed: int = 0, *, map_name: str = "default", tag_values=None) -> list[dict]:
    rng = np.random.default_rng(seed)
    descs = unit(rng, n)
    pos = rng.uniform(0, 100, size=(n, 2))
    out = []
    for i in range(n):
        item = {
            "id": f"{map_name}-{seed}-{i:04d}",
            "descriptor": descs[i],
            "run": f"r{i % 3}",
            "timestamp": f"2026-01-{1 + i % 28:02d}T00:00:{i % 60:02d}",
            "tags": {"side": "left" if i % 2 else "right"},
            "map": map_name,
        }
        if i % 10:  # every tenth submap has no position (and must never match a prior)
            item["northing"], item["easting"] = float(pos[i, 0]), float(pos[i, 1])
        if tag_values is not None:
            item["run"] = tag_values[i % len(tag_values)]
            item["tags"] = {"k" + tag_values[i % len(tag_values)]: tag_values[i % len(tag_values)]}
        out.append(item)
    return out


def milvus_index(path: Path, lite: str, prefix: str, **kw) -> MilvusMapIndex:
    idx = MilvusMapIndex(
        path, model_sha=kw.pop("model_sha", SHA), dim=D, uri=lite, prefix=prefix, **kw
    )
    idx.open()
    return idx


def pair(tmp_path: Path, lite: str, prefix: str) -> tuple[MilvusMapIndex, MapIndex]:
    m = milvus_index(tmp_path / "m", lite, prefix)
    f = MapIndex(tmp_path / "f", model_sha=SHA, dim=D)
    f.open()
    return m, f


def both(m: MilvusMapIndex, f: MapIndex, call: str, *args, **kw) -> None:
    getattr(m, call)(*args, **kw)
    getattr(f, call)(*args, **kw)


def assert_same_search(m, f, q, k, **kw) -> int:
    """Same ids in the same order and distances within 1e-5; how many hits in all."""
    a = m.search(q, k, **kw)
    b = f.search(q, k, **kw)
    ids_a = [[r.id for r, _ in row] for row in a]
    ids_b = [[r.id for r, _ in row] for row in b]
    assert ids_a == ids_b, kw
    for row_a, row_b in zip(a, b, strict=True):
        np.testing.assert_allclose([d for _, d in row_a], [d for _, d in row_b], atol=1e-5)
    return sum(len(r) for r in ids_a)


def queries(n: int, seed: int = 99) -> np.ndarray:
    return unit(np.random.default_rng(seed), n)


# --- encodings ------------------------------------------------------------------------------------
def test_map_names_map_to_distinct_collection_names() -> None:
    names = ["a_b", "a-b", "a_0b", "a__b", "a-_b", "a_-b", "default", "x1"]
    suffixes = [collection_suffix(n) for n in names]
    assert len(set(suffixes)) == len(names)
    assert all(s.replace("_", "").isalnum() for s in suffixes)
    assert [map_from_suffix(s) for s in suffixes] == names


def test_text_encoding_keeps_byte_order_and_expressions_need_no_quoting() -> None:
    values = sorted(HOSTILE, key=lambda s: s.encode())
    assert sorted(values, key=encode_text) == values
    expr = expression(Filters(run='x" or run != "', time_from="a\\", tags={'"': "\n"}))
    assert expr.count('"') == 6  # three literals, no quote of the values inside them
    with pytest.raises(InvalidInput):
        expression(Filters(near=(0.0, float("nan"), 5.0)))


# --- parity with faiss flat -----------------------------------------------------------------------
def test_flat_search_matches_faiss_flat_with_every_filter(tmp_path, milvus_uri, prefix) -> None:
    m, f = pair(tmp_path, milvus_uri, prefix)
    try:
        for idx in (m, f):
            idx.catalog.create_map("city-b")
        both(m, f, "add_many", items(300, seed=1))
        both(m, f, "add_many", items(120, seed=2, map_name="city-b"))
        q = queries(6)
        cases = [
            {},
            {"where": Filters(map="default")},
            {"where": Filters(map="city-b")},
            {"where": Filters(run="r1")},
            {"where": Filters(map="default", tags={"side": "left"})},
            {"where": Filters(time_from="2026-01-05", time_to="2026-01-09T00:00:30")},
            {"where": Filters(time_to="2026-01-03")},
            {"near": (50.0, 50.0, 20.0)},
            {"near": (50.0, 50.0, 20.0), "where": Filters(map="default", run="r2")},
            {"where": Filters(run="nope")},
            {"where": Filters(map="no-such-map")},
        ]
        hits = [assert_same_search(m, f, q, 10, **kw) for kw in cases]
        assert hits[0] == 60 and hits[-2:] == [0, 0]
        assert all(h > 0 for h in hits[1:-2])
        # k larger than the matches, one query as (D,)
        assert assert_same_search(m, f, q[0], 50, near=(10.0, 10.0, 8.0)) < 50
        assert m.stats()["backend"] == "milvus" and m.size == f.size == 420
    finally:
        m.close()
        f.close()


def test_position_prior_is_the_exact_circle_not_the_box(tmp_path, milvus_uri, prefix) -> None:
    """Box corners hold the nearest descriptors: only the circle's submaps may come back."""
    m, f = pair(tmp_path, milvus_uri, prefix)
    try:
        rng = np.random.default_rng(5)
        target = unit(rng, 1)[0]
        batch = []
        for i in range(200):
            corner = i < 100  # just inside the box, outside the circle of radius 10 at (0, 0)
            angle = rng.uniform(0, 2 * np.pi)
            n, e = (
                (np.sign(rng.normal()) * 9.5, np.sign(rng.normal()) * 9.5)
                if corner
                else (6 * np.cos(angle), 6 * np.sin(angle))
            )
            vec = target + (0.05 if corner else 0.5) * rng.normal(size=D).astype(np.float32)
            batch.append({"id": f"p{i}", "descriptor": vec, "northing": n, "easting": e})
        both(m, f, "add_many", batch)
        got = m.search(target, 5, near=(0.0, 0.0, 10.0))[0]
        assert len(got) == 5 and all(int(r.id[1:]) >= 100 for r, _ in got)
        assert_same_search(m, f, target, 25, near=(0.0, 0.0, 10.0))
    finally:
        m.close()
        f.close()


def test_hostile_text_filters_match_exactly(tmp_path, milvus_uri, prefix) -> None:
    m, f = pair(tmp_path, milvus_uri, prefix)
    try:
        both(m, f, "add_many", items(90, seed=3, tag_values=HOSTILE))
        q = queries(2)
        for value in HOSTILE:
            assert assert_same_search(m, f, q, 20, where=Filters(run=value)) == 20
            tag = {"k" + value: value}
            assert assert_same_search(m, f, q, 20, where=Filters(tags=tag)) == 20
            assert_same_search(m, f, q, 40, where=Filters(time_from=value))
    finally:
        m.close()
        f.close()


# --- writes mirrored from the change log ----------------------------------------------------------
def test_upsert_delete_delete_where_and_delete_map_are_mirrored(
    tmp_path, milvus_uri, prefix
) -> None:
    m, f = pair(tmp_path, milvus_uri, prefix)
    try:
        for idx in (m, f):
            idx.catalog.create_map("gone")
        both(m, f, "add_many", items(60, seed=4))
        both(m, f, "add_many", items(30, seed=5, map_name="gone"))
        q = queries(3)
        # upsert moves a submap's descriptor onto the query: it comes first, once
        moved = dict(items(60, seed=4)[7], descriptor=q[0])
        both(m, f, "add_many", [moved], upsert=True)
        top = m.search(q[0], 3)[0]
        assert top[0][0].id == moved["id"] and top[0][1] < 1e-3
        assert [r.id for r, _ in top].count(moved["id"]) == 1
        both(m, f, "delete", moved["id"])
        assert moved["id"] not in {r.id for r, _ in m.search(q[0], 90)[0]}
        both(m, f, "delete_where", Filters(map="default", run="r1"))
        assert all(r.run != "r1" for r, _ in m.search(q[1], 90, where=Filters(map="default"))[0])
        assert m.search(q[1], 5, where=Filters(map="gone"))[0]
        store = m._store
        assert "gone" in store.maps()
        both(m, f, "delete_map", "gone")
        assert "gone" not in store.maps()  # its collection is dropped with the map
        assert m.search(q[1], 5, where=Filters(map="gone"))[0] == []
        assert m.size == f.size == m.count() == 40
        assert_same_search(m, f, q, 45)
    finally:
        m.close()
        f.close()


def test_restart_replays_the_change_log_after_the_recorded_generation(
    tmp_path, milvus_uri, prefix
) -> None:
    m = milvus_index(tmp_path / "m", milvus_uri, prefix, checkpoint_every=10_000)
    m.add_many(items(40, seed=6))
    m.checkpoint()  # Milvus state at this generation
    recorded = m._store.state()["generation"]
    assert recorded == m.catalog.generation()
    m.add_many(items(10, seed=7))
    m.delete(items(40, seed=6)[0]["id"])
    m.close()  # close records the generation again ...

    m = milvus_index(tmp_path / "m", milvus_uri, prefix, checkpoint_every=10_000)
    assert m.opened_from == "milvus" and m.size == 49
    # ... a killed process does not: catalog writes after the state are replayed at the next start
    m.add_many(items(5, seed=8))
    m.delete(items(10, seed=7)[3]["id"])
    before = m._store.state()["generation"]
    m._store.close()
    m._store = None
    m._milvus = None
    m.catalog.close()
    m._catalog = None  # abandoned: no state written

    m = milvus_index(tmp_path / "m", milvus_uri, prefix, checkpoint_every=10_000)
    try:
        assert m.opened_from == "milvus+replay"
        assert before < m._applied_gen == m.catalog.generation()
        assert m.size == m.count() == 53  # replayed upserts did not duplicate rows
        f = MapIndex(tmp_path / "m", model_sha=SHA, dim=D)  # faiss over the same catalog
        f.open()
        assert_same_search(m, f, queries(4), 60)
        f.close()
    finally:
        m.close()


def test_writes_by_another_process_are_replayed_at_start(tmp_path, milvus_uri, prefix) -> None:
    """Catalog changes made while no Milvus index was open (another writer, a crash)."""
    m = milvus_index(tmp_path / "m", milvus_uri, prefix)
    m.add_many(items(20, seed=9))
    m.close()
    f = MapIndex(tmp_path / "m", model_sha=SHA, dim=D, checkpoint_every=10_000)
    f.open()  # the faiss index writes into the same catalog
    f.add_many(items(15, seed=10))
    f.delete_where(Filters(run="r0"))
    f._store = None  # leave without pruning the log further
    f.catalog.close()
    f._catalog = None
    m = milvus_index(tmp_path / "m", milvus_uri, prefix)
    try:
        assert m.opened_from == "milvus+replay"
        assert m.size == m.count() == 35 - 12
        assert all(r.run != "r0" for r, _ in m.search(queries(1), 35)[0])
    finally:
        m.close()


def test_state_of_another_model_or_catalog_means_rebuild(tmp_path, milvus_uri, prefix) -> None:
    m = milvus_index(tmp_path / "a", milvus_uri, prefix)
    m.add_many(items(12, seed=11))
    m.close()
    # another catalog (a fresh data dir) on the same collections: rebuilt from that catalog
    other = milvus_index(tmp_path / "b", milvus_uri, prefix)
    try:
        assert other.opened_from == "rebuild" and other.size == 0
        assert other.search(queries(1), 5)[0] == []
    finally:
        other.close()
    # the first catalog again: its state is gone, so it is rebuilt too, with all 12
    m = milvus_index(tmp_path / "a", milvus_uri, prefix)
    try:
        assert m.opened_from == "rebuild" and m.size == 12
    finally:
        m.close()


# --- ANN ------------------------------------------------------------------------------------------
def test_ivf_flat_recall_against_exact(tmp_path, milvus_uri, prefix) -> None:
    m = milvus_index(
        tmp_path / "m",
        milvus_uri,
        prefix,
        index_type="IVF_FLAT",
        index_params={"nlist": 16},
        search_params={"nprobe": 8},
    )
    f = MapIndex(tmp_path / "m", model_sha=SHA, dim=D)
    f.open()
    try:
        batch = items(2000, seed=12)
        m.add_many(batch)
        f.sync()
        m.checkpoint()  # flush: sealed segments get the IVF index
        rng = np.random.default_rng(13)
        picks = rng.integers(0, 2000, 100)
        q = np.stack([batch[i]["descriptor"] for i in picks]) + 0.05 * rng.normal(size=(100, D))
        exact = [row[0][0].id for row in f.search(q, 1)]
        ann = [row[0][0].id if row else None for row in m.search(q, 1)]
        recall = np.mean([a == b for a, b in zip(ann, exact, strict=True)])
        assert recall >= 0.95, recall
        assert m.stats()["kind"] == "IVF_FLAT"
    finally:
        m.close()
        f.close()


# --- bad settings: clear errors at start ----------------------------------------------------------
def test_an_unreachable_server_is_a_clear_error_at_open(tmp_path) -> None:
    idx = MilvusMapIndex(
        tmp_path, model_sha=SHA, dim=D, uri="http://user:secret@127.0.0.1:1", timeout_s=3
    )
    with pytest.raises(VectorStoreUnavailable) as err:
        idx.open()
    assert "127.0.0.1:1" in err.value.detail and "secret" not in err.value.detail
    idx.close()


def test_an_index_type_milvus_lite_lacks_is_a_clear_error(tmp_path, lite, prefix) -> None:
    idx = MilvusMapIndex(tmp_path, model_sha=SHA, dim=D, uri=lite, prefix=prefix, index_type="HNSW")
    with pytest.raises(VectorStoreUnavailable, match="HNSW"):
        idx.open()  # the default map's collection is created at start
    assert not idx.is_open
    idx.close()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("milvus_uri", "localhost:19530"),
        ("milvus_uri", "vectors.sqlite"),
        ("milvus_index", "HNSWX"),
        ("milvus_collection_prefix", "1bad"),
        ("milvus_collection_prefix", "has-dash"),
        ("milvus_timeout_s", 0),
        ("milvus_search_consistency", "Linearizable"),
        ("backend", "qdrant"),
    ],
)
def test_bad_milvus_settings_are_refused(field, value) -> None:
    with pytest.raises(ValidationError, match=field):
        IndexSettings(**{field: value})


def test_a_failing_milvus_call_names_no_milvus_internals(caplog) -> None:
    """Regression: Milvus's own message (its source paths) reached the answer's detail.
    The log keeps it; the answer says which call failed."""
    from types import SimpleNamespace

    from pymilvus.exceptions import MilvusException

    from service.errors import VectorStoreUnavailable
    from service.index.milvus_store import MilvusStore

    def search(*args, timeout=None, **kwargs):
        raise MilvusException(message="/go/src/milvus/internal/proxy/task.go:123: expr too deep")

    fake_self = SimpleNamespace(timeout_s=1.0, _errors=(MilvusException,))
    with pytest.raises(VectorStoreUnavailable) as exc:
        MilvusStore._call(fake_self, search)
    assert "internal" not in exc.value.detail and "task.go" not in exc.value.detail
    assert "search" in exc.value.detail and "expr too deep" in exc.value.detail
    assert any("task.go" in r.getMessage() for r in caplog.records)


def test_the_size_follows_writes_read_from_another_thread(tmp_path, milvus_uri, prefix) -> None:
    """A write marks the row count stale instead of waiting for a count; a reader (the metrics
    thread) counting while writes land must not keep a count that misses them."""
    import threading

    m = milvus_index(tmp_path / "m", milvus_uri, prefix)
    try:
        done = threading.Event()
        seen: list[int] = []

        def read() -> None:
            while not done.is_set():
                seen.append(m.size)

        reader = threading.Thread(target=read)
        reader.start()
        try:
            for item in items(24, seed=8):
                m.add(**item)
        finally:
            done.set()
            reader.join()
        assert seen and max(seen) <= 24
        assert m.size == m.count() == 24
        m.delete(items(24, seed=8)[3]["id"])
        assert m.size == m.count() == 23
    finally:
        m.close()


def test_the_size_of_an_unreachable_milvus_is_the_last_count(
    tmp_path, lite, prefix, caplog
) -> None:
    """A metrics read after a write while Milvus is gone: the last count, no error, and no new
    Milvus call on every read (each would wait for the call's deadline)."""
    m = milvus_index(tmp_path / "m", lite, prefix)
    try:
        m.add_many(items(5, seed=9))
        assert m.size == 5
        store = m.vector_store()
        store.refresh_count(after_own_write=True)  # a write's mark, as _apply leaves it
        store.close()
        caplog.clear()
        with caplog.at_level("WARNING", logger="service.index.milvus_store"):
            assert m.size == 5 and m.size == 5 and m.stats()["size"] == 5
        failed = [r for r in caplog.records if " failed: " in r.getMessage()]
        assert len(failed) == 1, caplog.text  # tried once, then waits
    finally:
        m.close()
