"""MapIndex: catalog + store together, checkpoint/replay/rebuild paths, model guard, reindex."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

from service.errors import InvalidInput, ModelMismatch, NotFound, NotReady
from service.index.map_index import CHECKPOINT_FILE, MapIndex
from service.index.store import ivf_nlist

D = 32
SHA = "a" * 64
NEW_SHA = "b" * 64


def unit(rng: np.random.Generator, n: int, d: int = D) -> np.ndarray:
    x = rng.normal(size=(n, d)).astype(np.float32)
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def items(n: int, seed: int = 0, *, clouds: bool = False, prefix: str = "s") -> list[dict]:
    rng = np.random.default_rng(seed)
    descs = unit(rng, n)
    pos = rng.uniform(0, 500, size=(n, 2))
    out = []
    for i in range(n):
        item = {
            "id": f"{prefix}{i:04d}",
            "descriptor": descs[i],
            "northing": pos[i, 0],
            "easting": pos[i, 1],
            "run": "r1",
        }
        if clouds:
            item["cloud"] = rng.uniform(-1, 1, size=(64, 3)).astype(np.float32)
        out.append(item)
    return out


def open_index(path: Path, **kwargs: object) -> MapIndex:
    idx = MapIndex(path, model_sha=kwargs.pop("model_sha", SHA), dim=D, **kwargs)
    idx.open()
    return idx


def abandon(idx: MapIndex) -> None:
    """Drop an index without checkpointing, as a killed process would."""
    idx._store = None
    idx.catalog.close()
    idx._catalog = None


def assert_consistent(idx: MapIndex, expected: list[dict]) -> None:
    """Catalog and store hold exactly ``expected``; each finds itself first at distance ~0."""
    ids = {it["id"] for it in expected}
    records, total = idx.list(limit=10**6)
    assert total == len(ids) and {r.id for r in records} == ids
    np.testing.assert_array_equal(idx._store.ids(), sorted(r.int_id for r in records))
    if not expected:
        return
    results = idx.search(np.stack([it["descriptor"] for it in expected]), 1)
    for it, res in zip(expected, results, strict=True):
        rec, dist = res[0]
        assert rec.id == it["id"] and dist < 1e-3
        np.testing.assert_array_equal(
            idx.get(it["id"], with_descriptor=True).descriptor, it["descriptor"]
        )


def test_add_search_each_finds_itself(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    data = items(200)
    for it in data[:20]:
        rec = idx.add(**it)
        assert rec.model_sha == SHA
    idx.add_many(data[20:])
    assert idx.stats()["size"] == idx.count() == 200
    assert_consistent(idx, data)
    top = idx.search(data[0]["descriptor"], 5)
    assert len(top) == 1 and len(top[0]) == 5
    assert [d for _, d in top[0]] == sorted(d for _, d in top[0])
    idx.close()


def test_near_search_matches_brute_force(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    data = items(300)
    idx.add_many(data)
    pos = np.array([[it["northing"], it["easting"]] for it in data])
    descs = np.stack([it["descriptor"] for it in data])
    q = unit(np.random.default_rng(1), 4)
    for n0, e0, r in [(100.0, 100.0, 80.0), (250.0, 400.0, 150.0), (-900.0, 0.0, 5.0)]:
        inside = np.flatnonzero(np.hypot(pos[:, 0] - n0, pos[:, 1] - e0) <= r)
        results = idx.search(q, 5, near=(n0, e0, r))
        for qi, res in enumerate(results):
            order = inside[np.argsort(-(descs[inside] @ q[qi]), kind="stable")][:5]
            assert [rec.id for rec, _ in res] == [data[i]["id"] for i in order]
            for rec, _ in res:
                assert np.hypot(rec.northing - n0, rec.easting - e0) <= r
    idx.close()


def test_delete_and_upsert_reach_the_store(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    data = items(50)
    idx.add_many(data)
    gone = idx.delete("s0003")
    with pytest.raises(NotFound):
        idx.get("s0003")
    with pytest.raises(NotFound):
        idx.delete("s0003")
    assert gone.int_id not in idx._store.ids()
    hits = idx.search(data[3]["descriptor"], 50)[0]
    assert "s0003" not in {rec.id for rec, _ in hits} and len(hits) == 49

    new_desc = unit(np.random.default_rng(9), 1)[0]
    old = idx.get("s0007")
    with pytest.raises(Exception, match="already exists"):
        idx.add(id="s0007", descriptor=new_desc)
    rec = idx.add(id="s0007", descriptor=new_desc, upsert=True)
    assert rec.int_id != old.int_id and old.int_id not in idx._store.ids()
    best, dist = idx.search(new_desc, 1)[0][0]
    assert best.id == "s0007" and dist < 1e-3
    data = [it for it in data if it["id"] != "s0003"]
    data[6] = {**data[6], "descriptor": new_desc}
    assert_consistent(idx, data)
    idx.close()


def test_bad_input_writes_nothing(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    data = items(5)
    data[2]["descriptor"] = np.full(D, np.nan, np.float32)
    with pytest.raises(InvalidInput):
        idx.add_many(data)
    with pytest.raises(InvalidInput):
        idx.add(id="x", descriptor=np.ones(D + 1, np.float32))
    with pytest.raises(ModelMismatch):
        idx.add(id="x", descriptor=np.ones(D, np.float32), model_sha=NEW_SHA)
    with pytest.raises(InvalidInput):
        idx.search(np.ones((2, D + 1), np.float32), 1)
    assert idx.count() == 0 and idx._store.ntotal == 0 and idx.stats()["generation"] == 0
    idx.close()


def test_reopen_from_checkpoint(tmp_path: Path) -> None:
    data = items(120)
    idx = open_index(tmp_path)
    idx.add_many(data)
    idx.delete("s0000")
    idx.close()
    idx = open_index(tmp_path)
    stats = idx.stats()
    assert idx.opened_from == "checkpoint"
    assert stats["checkpoint_generation"] == stats["generation"] == 121
    assert_consistent(idx, data[1:])
    idx.close()


def test_reopen_without_checkpoint_rebuilds(tmp_path: Path) -> None:
    data = items(80)
    idx = open_index(tmp_path)
    idx.add_many(data)
    idx.close()
    (tmp_path / CHECKPOINT_FILE).unlink()
    idx = open_index(tmp_path)
    assert idx.opened_from == "rebuild"
    assert (tmp_path / CHECKPOINT_FILE).exists()  # written right after the rebuild
    assert_consistent(idx, data)
    idx.close()


def test_stale_checkpoint_is_replayed(tmp_path: Path) -> None:
    data = items(100)
    idx = open_index(tmp_path, checkpoint_every=0)
    idx.add_many(data[:60])
    idx.checkpoint()
    for it in data[60:]:
        idx.add(**it)
    for i in range(5):
        idx.delete(f"s{i:04d}")
    fresh = unit(np.random.default_rng(77), 1)[0]
    idx.add(**{**data[10], "descriptor": fresh}, upsert=True)
    expected = data[5:]
    expected[5] = {**expected[5], "descriptor": fresh}
    abandon(idx)  # "killed": the checkpoint is 47 changes behind
    idx = open_index(tmp_path)
    assert idx.opened_from == "checkpoint+replay"
    assert_consistent(idx, expected)
    idx.close()


def test_checkpoint_behind_pruned_log_or_foreign_or_corrupt_rebuilds(tmp_path: Path) -> None:
    data = items(60)
    idx = open_index(tmp_path, checkpoint_every=0)
    idx.add_many(data[:30])
    idx.checkpoint()
    old = tmp_path / "old.faiss"
    shutil.copy(tmp_path / CHECKPOINT_FILE, old)
    idx.add_many(data[30:])
    idx.checkpoint()  # prunes the change log up to generation 60
    idx.close()

    shutil.copy(old, tmp_path / CHECKPOINT_FILE)  # an old checkpoint whose changes are gone
    idx = open_index(tmp_path)
    assert idx.opened_from == "rebuild"
    assert_consistent(idx, data)
    idx.close()

    other = tmp_path / "other"
    idx = open_index(other)
    idx.add_many(data[:30])
    abandon(idx)
    shutil.copy(old, other / CHECKPOINT_FILE)  # right generation, wrong catalog
    idx = open_index(other)
    assert idx.opened_from == "rebuild"
    idx.close()

    ckpt = tmp_path / CHECKPOINT_FILE
    ckpt.write_bytes(ckpt.read_bytes()[:-10])
    (tmp_path / f"{CHECKPOINT_FILE}.tmp-999999999-abcd").write_bytes(b"half")
    idx = open_index(tmp_path)
    assert idx.opened_from == "rebuild"
    assert not list(tmp_path.glob("*.tmp-*"))
    assert_consistent(idx, data)
    idx.close()


def test_automatic_checkpoints(tmp_path: Path) -> None:
    idx = open_index(tmp_path, checkpoint_every=10)
    for it in items(25):
        idx.add(**it)
    assert idx.stats()["checkpoint_generation"] == 20
    assert len(idx.catalog.changes_since(0)) == 5  # covered changes were pruned
    idx.close()
    idx = open_index(tmp_path)
    assert idx.stats()["checkpoint_generation"] == 25
    idx.close()


def test_model_mismatch_names_reindex(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    idx.add_many(items(3))
    idx.close()
    other = MapIndex(tmp_path, model_sha=NEW_SHA, dim=D)
    with pytest.raises(ModelMismatch, match="pcan reindex") as err:
        other.open()
    assert SHA[:12] in err.value.detail and NEW_SHA[:12] in err.value.detail
    with pytest.raises(NotReady):
        other.search(np.ones(D, np.float32), 1)
    other.close()
    empty = open_index(tmp_path / "empty", model_sha=NEW_SHA)  # no descriptors: any model opens
    empty.close()


def toy_embed(clouds: np.ndarray) -> np.ndarray:
    """A deterministic stand-in for the network: (B, N, 3) -> unit (B, D)."""
    w = np.random.default_rng(123).normal(size=(6, D)).astype(np.float32)
    feats = np.concatenate([clouds.mean(axis=1), clouds.std(axis=1)], axis=1) @ w
    return (feats / np.linalg.norm(feats, axis=1, keepdims=True)).astype(np.float32)


def test_reindex_switches_model(tmp_path: Path) -> None:
    data = items(40, clouds=True)
    idx = open_index(tmp_path)
    idx.add_many(data)
    idx.close()

    idx = MapIndex(tmp_path, model_sha=NEW_SHA, dim=D)
    with pytest.raises(ModelMismatch):
        idx.open()
    seen: list[tuple[int, int]] = []
    assert idx.reindex(toy_embed, NEW_SHA, batch_size=16, progress=lambda *a: seen.append(a)) == 40
    assert seen[0] == (0, 40) and seen[-1] == (40, 40) and len(seen) == 4
    assert idx.is_open and idx.stats()["model_sha"] == NEW_SHA
    assert idx.catalog.model_shas() == {NEW_SHA: 40}
    # of the clouds as stored (on the grid of service/index/catalog/clouds.py)
    stored = {it["id"]: idx.get_cloud(it["id"]) for it in data}
    expected = [{**it, "descriptor": toy_embed(stored[it["id"]][None])[0]} for it in data]
    for it in expected:
        np.testing.assert_allclose(
            idx.get(it["id"], with_descriptor=True).descriptor, it["descriptor"], atol=1e-6
        )
    got = idx.search(np.stack([it["descriptor"] for it in expected]), 1)
    assert [r[0][0].id for r in got] == [it["id"] for it in expected]
    assert idx.reindex(toy_embed, NEW_SHA) == 0  # nothing left to do
    idx.close()
    open_index(tmp_path, model_sha=NEW_SHA).close()


def test_reindex_skips_submaps_without_cloud(tmp_path: Path) -> None:
    idx = open_index(tmp_path)
    idx.add_many(items(6, clouds=True))
    idx.add(id="nocloud", descriptor=unit(np.random.default_rng(5), 1)[0])
    idx.close()
    idx = MapIndex(tmp_path, model_sha=NEW_SHA, dim=D)
    assert idx.reindex(toy_embed, NEW_SHA) == 6
    assert idx.reindex_skipped == ["nocloud"] and not idx.is_open
    with pytest.raises(ModelMismatch, match="pcan reindex"):
        idx.open()
    idx.catalog.delete("nocloud")
    idx.open()
    assert idx.stats()["size"] == 6
    idx.close()


def test_hnsw_index_round_trip(tmp_path: Path) -> None:
    data = items(150)
    kw = {"kind": "hnsw", "hnsw_m": 16, "ef_construction": 40}
    idx = open_index(tmp_path, **kw)
    idx.add_many(data)
    for i in range(10):
        idx.delete(f"s{i:04d}")
    assert idx.stats()["tombstones"] == 10
    assert_consistent(idx, data[10:])
    idx.close()
    idx = open_index(tmp_path, **kw)
    assert idx.opened_from == "checkpoint" and idx.stats()["tombstones"] == 10
    assert_consistent(idx, data[10:])
    idx.close()
    idx = open_index(tmp_path)  # kind changed to flat: the hnsw checkpoint is not used
    assert idx.opened_from == "rebuild"
    assert_consistent(idx, data[10:])
    idx.close()


def test_ivf_index_round_trip(tmp_path: Path) -> None:
    data = items(400)
    kw = {"kind": "ivf", "ivf_nprobe": 4}
    idx = open_index(tmp_path, **kw)
    idx.add_many(data[:100])
    for it in data[100:]:  # one ingest at a time: the lists are retrained as the map grows
        idx.add(**it)
    lists = idx.stats()["ivf_lists"]
    assert lists == ivf_nlist(400) or lists > 1
    for i in range(10):
        idx.delete(f"s{i:04d}")
    assert idx.stats()["tombstones"] == 0  # ivf removes for real
    assert_consistent(idx, data[10:])
    idx.close()
    idx = open_index(tmp_path, **kw)
    assert idx.opened_from == "checkpoint" and idx.stats()["ivf_lists"] == lists
    assert idx._store.ivf_trained_on >= 200
    assert_consistent(idx, data[10:])
    abandon(idx)
    idx = open_index(tmp_path, **kw)  # the checkpoint plus a replay of nothing
    assert_consistent(idx, data[10:])
    idx.close()
    idx = open_index(tmp_path)  # kind changed to flat: the ivf checkpoint is not used
    assert idx.opened_from == "rebuild"
    assert_consistent(idx, data[10:])
    idx.close()
    idx = open_index(tmp_path, **kw)  # and back: rebuilt from SQLite, trained on all of it
    assert idx.opened_from == "rebuild" and idx._store.ivf_trained_on == 390
    assert_consistent(idx, data[10:])
    idx.close()


def test_concurrent_searches_and_writes(tmp_path: Path) -> None:
    idx = open_index(tmp_path, checkpoint_every=40)
    data = items(160)
    idx.add_many(data[:40])
    errors: list[BaseException] = []
    stop = threading.Event()

    def searcher() -> None:
        q = np.stack([it["descriptor"] for it in data[:40]])
        try:
            while not stop.is_set():
                for res in idx.search(q, 3):
                    assert res and all(d >= 0 for _, d in res)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    def writer(part: list[dict]) -> None:
        try:
            for it in part:
                idx.add(**it)
        except BaseException as exc:  # pragma: no cover
            errors.append(exc)

    threads = [threading.Thread(target=searcher) for _ in range(2)]
    threads += [threading.Thread(target=writer, args=(data[s : s + 40],)) for s in (40, 80, 120)]
    for t in threads[2:]:
        t.start()
    for t in threads[:2]:
        t.start()
    for t in threads[2:]:
        t.join()
    stop.set()
    for t in threads[:2]:
        t.join()
    assert not errors
    assert_consistent(idx, data)
    idx.close()
