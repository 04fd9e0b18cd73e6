"""Catalog: real SQLite in a tmp dir, seeded unit descriptors, brute-force references."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from service.errors import AlreadyExists, InvalidInput, ModelMismatch, NotFound
from service.index.catalog import Catalog, new_submap_id
from service.index.catalog.clouds import PREPARED_STEP

D = 32
SHA = "a" * 64


def unit(rng: np.random.Generator, n: int, d: int = D) -> np.ndarray:
    x = rng.normal(size=(n, d)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


@pytest.fixture
def cat(tmp_path: Path):
    c = Catalog(tmp_path / "c.sqlite3", descriptor_dim=D)
    yield c
    c.close()


def test_put_get_round_trip(cat: Catalog) -> None:
    rng = np.random.default_rng(0)
    desc = unit(rng, 1)[0]
    cloud = rng.uniform(-1, 1, size=(4096, 3)).astype(np.float32)
    rec = cat.put(
        id="s1",
        descriptor=desc,
        model_sha=SHA,
        northing=10.5,
        easting=-3.0,
        lat=52.1,
        lon=-1.2,
        run="2014-05-19",
        timestamp="1400505893134088",
        tags={"weather": "rain"},
        cloud=cloud,
    )
    got = cat.get("s1", with_descriptor=True)
    assert got == rec
    assert got.int_id >= 1 and got.has_cloud and got.tags == {"weather": "rain"}
    assert (got.northing, got.easting, got.lat, got.lon) == (10.5, -3.0, 52.1, -1.2)
    np.testing.assert_array_equal(got.descriptor, desc)
    assert cat.get("s1").descriptor is None
    np.testing.assert_allclose(cat.get_cloud("s1"), cloud, rtol=0, atol=PREPARED_STEP / 2)
    assert cat.count() == 1 and cat.model_shas() == {SHA: 1}


def test_generated_ids_are_unique_and_stored(cat: Catalog) -> None:
    rng = np.random.default_rng(1)
    recs = [cat.put(id=None, descriptor=d, model_sha=SHA) for d in unit(rng, 5)]
    assert len({r.id for r in recs}) == 5
    assert all(len(r.id) == 26 for r in recs)
    assert cat.get(recs[2].id).int_id == recs[2].int_id
    assert new_submap_id() != new_submap_id()


def test_already_exists_vs_upsert(cat: Catalog) -> None:
    rng = np.random.default_rng(2)
    a, b = unit(rng, 2)
    first = cat.put(id="x", descriptor=a, model_sha=SHA, tags={"v": "1"}, cloud=np.zeros((8, 3)))
    with pytest.raises(AlreadyExists):
        cat.put(id="x", descriptor=b, model_sha=SHA)
    assert cat.get("x", with_descriptor=True).tags == {"v": "1"}
    gen = cat.generation()
    second = cat.put(id="x", descriptor=b, model_sha=SHA, tags={"v": "2"}, upsert=True)
    assert second.id == "x" and second.int_id > first.int_id
    assert second.created_at == first.created_at and second.updated_at >= first.updated_at
    got = cat.get("x", with_descriptor=True)
    np.testing.assert_array_equal(got.descriptor, b)
    assert got.tags == {"v": "2"} and not got.has_cloud and cat.get_cloud("x") is None
    assert cat.count() == 1
    assert [(op, i) for _, op, i in cat.changes_since(gen)] == [
        ("remove", first.int_id),
        ("add", second.int_id),
    ]


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(D + 1, np.float32),
        np.full(D, np.nan, np.float32),
        np.r_[np.ones(D - 1), np.inf].astype(np.float32),
        np.zeros(D, np.float32),
        np.ones((2, D), np.float32),
        "not a vector",
    ],
    ids=["dims", "nan", "inf", "zero", "two-rows", "str"],
)
def test_bad_descriptor_is_invalid_and_writes_nothing(cat: Catalog, bad: object) -> None:
    gen = cat.generation()
    with pytest.raises(InvalidInput) as err:
        cat.put(id="bad", descriptor=bad, model_sha=SHA)
    assert err.value.field == "descriptor"
    assert cat.count() == 0 and cat.generation() == gen
    with pytest.raises(NotFound):
        cat.get("bad")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"northing": 1.0},
        {"northing": float("nan"), "easting": 1.0},
        {"lat": 91.0, "lon": 0.0},
        {"tags": {"a": 1}},
        {"tags": ["a"]},
        {"cloud": np.zeros((10, 2))},
        {"cloud": np.full((10, 3), np.nan)},
        {"id": ""},
        {"id": " padded "},
        {"id": "bad\nid"},
        {"model_sha": ""},
        {"run": 5},
    ],
)
def test_bad_metadata_is_invalid(cat: Catalog, kwargs: dict) -> None:
    args = {"id": "m", "descriptor": unit(np.random.default_rng(3), 1)[0], "model_sha": SHA}
    with pytest.raises(InvalidInput):
        cat.put(**{**args, **kwargs})
    assert cat.count() == 0


def test_put_many_is_all_or_nothing(cat: Catalog) -> None:
    rng = np.random.default_rng(4)
    descs = unit(rng, 5)
    items = [{"id": f"p{i}", "descriptor": descs[i], "model_sha": SHA} for i in range(5)]
    bad = [dict(it) for it in items]
    bad[3]["descriptor"] = np.full(D, np.nan, np.float32)
    with pytest.raises(InvalidInput):
        cat.put_many(bad)
    assert cat.count() == 0 and cat.generation() == 0

    cat.put(id="p2", descriptor=descs[2], model_sha=SHA)
    gen = cat.generation()
    with pytest.raises(AlreadyExists):
        cat.put_many(items)  # p0, p1 would insert before p2 collides: rolled back
    assert cat.count() == 1 and cat.generation() == gen
    with pytest.raises(InvalidInput):
        cat.put_many([items[0], items[0]])
    recs = cat.put_many(items, upsert=True)
    assert [r.id for r in recs] == [f"p{i}" for i in range(5)] and cat.count() == 5


def test_delete(cat: Catalog) -> None:
    rng = np.random.default_rng(5)
    rec = cat.put(id="d", descriptor=unit(rng, 1)[0], model_sha=SHA, cloud=np.ones((4, 3)))
    gone = cat.delete("d")
    assert gone.int_id == rec.int_id
    with pytest.raises(NotFound):
        cat.get("d")
    with pytest.raises(NotFound):
        cat.get_cloud("d")
    with pytest.raises(NotFound):
        cat.delete("d")
    assert cat.count() == 0 and cat.get_by_int_ids([rec.int_id]) == {}
    assert cat.clouds_for([rec.int_id]) == {}
    assert cat.changes_since(0)[-1][1:] == ("remove", rec.int_id)


def _fill(cat: Catalog, n: int, seed: int = 6) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    descs = unit(rng, n)
    pos = rng.uniform(0, 1000, size=(n, 2))
    cat.put_many(
        [
            {
                "id": f"s{i:04d}",
                "descriptor": descs[i],
                "model_sha": SHA,
                "northing": pos[i, 0],
                "easting": pos[i, 1],
                "run": f"run{i % 3}",
            }
            for i in range(n)
        ]
    )
    return descs, pos


def test_list_paging_and_run_filter(cat: Catalog) -> None:
    _fill(cat, 25)
    seen = []
    for offset in range(0, 30, 10):
        page, total = cat.list(offset=offset, limit=10)
        assert total == 25
        seen += [r.id for r in page]
    assert seen == [f"s{i:04d}" for i in range(25)]
    page, total = cat.list(run="run1", limit=100)
    assert total == len(page) == 8 and all(r.run == "run1" for r in page)
    assert [r.int_id for r in page] == sorted(r.int_id for r in page)
    with pytest.raises(InvalidInput):
        cat.list(offset=-1)


def test_near_filter_matches_brute_force(cat: Catalog) -> None:
    _, pos = _fill(cat, 400)
    cat.put(id="nopos", descriptor=unit(np.random.default_rng(7), 1)[0], model_sha=SHA)
    ids = np.array([cat.get(f"s{i:04d}").int_id for i in range(400)])
    rng = np.random.default_rng(8)
    for _ in range(10):
        n0, e0 = rng.uniform(0, 1000, size=2)
        r = float(rng.uniform(10, 300))
        inside = np.hypot(pos[:, 0] - n0, pos[:, 1] - e0) <= r
        expect = np.sort(ids[inside])
        np.testing.assert_array_equal(cat.int_ids_near(n0, e0, r), expect)
        page, total = cat.list(near=(n0, e0, r), limit=1000)
        assert total == inside.sum()
        assert [x.int_id for x in page] == expect.tolist()
        page, total = cat.list(near=(n0, e0, r), limit=3, offset=2, run="run0")
        assert total == sum(1 for i in np.flatnonzero(inside) if i % 3 == 0)
    with pytest.raises(InvalidInput):
        cat.int_ids_near(0.0, 0.0, -1.0)
    with pytest.raises(InvalidInput):
        cat.list(near=(0.0, float("nan"), 1.0))


def test_descriptors_and_int_id_lookup(cat: Catalog) -> None:
    descs, _ = _fill(cat, 1200)
    ids, got = cat.all_descriptors()
    assert got.shape == (1200, D) and got.dtype == np.float32
    assert np.all(np.diff(ids) > 0)
    np.testing.assert_array_equal(got, descs)
    gen, ids2, got2 = cat.snapshot()
    assert gen == cat.generation() == 1200
    np.testing.assert_array_equal(ids2, ids)
    recs = cat.get_by_int_ids([*ids[::2].tolist(), 10**9, -1])  # > one IN chunk, plus misses
    assert sorted(recs) == ids[::2].tolist()
    sub_ids, sub = cat.descriptors_for(ids[:5])
    np.testing.assert_array_equal(sub, descs[:5])
    np.testing.assert_array_equal(sub_ids, ids[:5])


def test_generation_changes_and_pruning(cat: Catalog) -> None:
    rng = np.random.default_rng(9)
    assert cat.generation() == 0 and cat.changes_since(0) == []
    a = cat.put(id="a", descriptor=unit(rng, 1)[0], model_sha=SHA)
    b = cat.put(id="b", descriptor=unit(rng, 1)[0], model_sha=SHA)
    cat.delete("a")
    assert cat.changes_since(0) == [(1, "add", a.int_id), (2, "add", b.int_id), (3, "remove", 1)]
    assert cat.changes_since(2) == [(3, "remove", a.int_id)]
    assert cat.prune_changes(3) == 3 and cat.pruned_through() == 3
    assert cat.generation() == 3  # never goes back, even with an empty log
    c = cat.put(id="c", descriptor=unit(rng, 1)[0], model_sha=SHA)
    assert c.int_id == 3  # int ids are never reused
    assert cat.changes_since(0) == [(4, "add", 3)]


def test_set_descriptors_and_model_shas(cat: Catalog) -> None:
    descs, _ = _fill(cat, 6)
    ids, _ = cat.all_descriptors()
    new = unit(np.random.default_rng(10), 2)
    gen = cat.generation()
    assert cat.set_descriptors(ids[:2], new, model_sha="b" * 64) == 2
    assert cat.model_shas() == {SHA: 4, "b" * 64: 2}
    np.testing.assert_array_equal(cat.descriptors_for(ids[:2])[1], new)
    assert [op for _, op, _ in cat.changes_since(gen)] == ["remove", "add"] * 2
    with pytest.raises(InvalidInput):
        cat.set_descriptors(ids[:1], np.full((1, D), np.nan), model_sha="c")
    with pytest.raises(NotFound):
        cat.set_descriptors([10**6], new[:1], model_sha="c")
    assert cat.model_shas() == {SHA: 4, "b" * 64: 2}
    with_cloud, without = cat.int_ids_not_of_model(SHA)
    assert with_cloud == [] and len(without) == 2


def test_meta_and_reopen(tmp_path: Path) -> None:
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.set_meta("k", "v")
        cat.put(id="keep", descriptor=unit(np.random.default_rng(11), 1)[0], model_sha=SHA)
        uid = cat.uuid
    with Catalog(path, descriptor_dim=D) as cat:
        assert cat.get_meta("k") == "v" and cat.get_meta("nope", "dflt") == "dflt"
        assert cat.get("keep").id == "keep" and cat.uuid == uid
        assert cat._conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert cat._conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    with pytest.raises(ModelMismatch, match="pcan reindex"):
        Catalog(path, descriptor_dim=D * 2)


def test_concurrent_writers_and_readers(cat: Catalog) -> None:
    descs = unit(np.random.default_rng(12), 200)
    errors: list[BaseException] = []

    def writer(w: int) -> None:
        try:
            for i in range(w, 200, 4):
                cat.put(id=f"t{i}", descriptor=descs[i], model_sha=SHA)
                cat.get(f"t{i}")
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    def reader() -> None:
        try:
            for _ in range(100):
                cat.list(limit=10)
                cat.all_descriptors()
        except BaseException as exc:  # pragma: no cover
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(w,)) for w in range(4)]
    threads += [threading.Thread(target=reader) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert cat.count() == 200 and cat.generation() == 200


def test_typed_write_is_validated_once_and_stored_like_a_dict(cat: Catalog) -> None:
    """A ``SubmapWrite`` carries ``SubmapIn`` metadata, checked when it was made; the catalog
    checks only the arrays. The same write as a dict is validated on the way in."""
    from service.index.catalog import SubmapIn, SubmapWrite

    rng = np.random.default_rng(3)
    desc = unit(rng, 2)
    with pytest.raises(InvalidInput) as bad:
        SubmapIn(id="x", lat=10.0)  # lat without lon: refused before anything is embedded
    assert bad.value.field == "lon"
    meta = SubmapIn(id="typed", northing=1.0, easting=2.0, run="r", tags={"k": "v"})
    typed = cat.put_many([SubmapWrite(meta, desc[0], SHA)])[0]
    as_dict = cat.put_many(
        [{**meta.model_dump(), "id": "plain", "descriptor": desc[1], "model_sha": SHA}]
    )[0]
    for rec in (typed, as_dict):
        got = cat.get(rec.id)
        assert got == rec and (got.northing, got.easting, got.run) == (1.0, 2.0, "r")
        assert got.tags == {"k": "v"} and got.map == "default"
    with pytest.raises(InvalidInput, match="descriptor is required"):
        cat.put_many([SubmapWrite(SubmapIn(id="nodesc"))])
    with pytest.raises(InvalidInput, match="unknown fields"):
        cat.put_many([{"id": "u", "descriptor": desc[0], "colour": "red"}])
    assert cat.count() == 2


def test_records_are_read_by_column_name(cat: Catalog) -> None:
    """A row read with the wrong number of columns is an error, not a shifted record."""
    from service.index.catalog.base import RECORD_COLUMNS

    rec = cat.put(id="n1", descriptor=unit(np.random.default_rng(4), 1)[0], model_sha=SHA)
    assert cat.get("n1", with_descriptor=True).descriptor is not None
    row = (rec.int_id, "n1", None, None, None, None, None, None, "{}", SHA, 1.0, 2.0, 0, "default")
    row = (*row, None)  # no pose
    assert len(row) == len(RECORD_COLUMNS)
    assert cat._record(row).map == "default"
    with pytest.raises(ValueError, match="14 values read as 15 columns"):
        cat._record(row[:-1])
