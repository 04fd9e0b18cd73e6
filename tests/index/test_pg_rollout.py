"""The PostgreSQL catalog's part of a rollout across replicas (service/rollout.py), on the real
server: one leader at a time (a session advisory lock), staged descriptors, the switch in one
transaction, and the old model's writes refused after it in their own transaction."""

from __future__ import annotations

import numpy as np
import pytest

from service.errors import AlreadyExists, InvalidInput, ModelMismatch
from service.index.catalog.base import SERVING_MODEL_KEY
from service.index.catalog.postgres import PgCatalog

DIM = 8
OLD, NEW = "a" * 64, "b" * 64


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, DIM)).astype(np.float32)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture
def cat(pg_url: str):
    with PgCatalog(pg_url, descriptor_dim=DIM) as c:
        yield c


def put(cat: PgCatalog, sid: str, desc: np.ndarray, sha: str = OLD, cloud: bool = True):
    cloud_arr = np.zeros((16, 3), np.float32) if cloud else None
    return cat.put(id=sid, descriptor=desc, model_sha=sha, cloud=cloud_arr)


def test_one_leader_at_a_time(cat: PgCatalog) -> None:
    lock = cat.try_session_lock(12345)
    assert lock is not None
    assert cat.try_session_lock(12345) is None  # another session holds it
    lock.close()  # the leader's connection gone: the lock is free
    again = cat.try_session_lock(12345)
    assert again is not None
    again.close()


def test_the_switch_replaces_every_descriptor_and_refuses_the_old_model_after(cat) -> None:
    rng = np.random.default_rng(0)
    recs = [put(cat, f"s{i}", d) for i, d in enumerate(unit(rng, 6))]
    ids = [r.int_id for r in recs]
    todo, without = cat.unstaged(NEW)
    assert todo == ids and without == []
    new = unit(rng, 6)
    cat.stage_descriptors(NEW, ids[:4], new[:4])
    assert cat.unstaged(NEW)[0] == ids[4:]
    late = put(cat, "late", unit(rng, 1)[0])  # written after the staging: embedded at the switch
    cat.delete("s5")
    asked: list[list[int]] = []

    def embed(clouds):  # the clouds come through the switch's own transaction
        int_ids = sorted(clouds)
        asked.append(int_ids)
        return int_ids, unit(rng, len(int_ids))

    gen0 = cat.generation()
    gen = cat.switch_model(NEW, embed, meta={"rollout_state": "done"})
    assert asked == [[ids[4], late.int_id]]
    assert gen == gen0  # the switch writes no change-log entries: replicas rebuild from a snapshot
    assert cat.model_shas() == {NEW: 6}
    assert cat.get_meta(SERVING_MODEL_KEY) == NEW and cat.get_meta("rollout_state") == "done"
    _, got_ids, desc = cat.snapshot()
    by_id = dict(zip(got_ids.tolist(), desc, strict=True))
    np.testing.assert_array_equal(by_id[ids[0]], new[0])
    assert cat.unstaged(NEW) == ([], [])
    # the old model's descriptors are refused now, in the write's own transaction
    with pytest.raises(ModelMismatch, match="serves model"):
        put(cat, "stale", unit(rng, 1)[0], sha=OLD)
    assert put(cat, "fresh", unit(rng, 1)[0], sha=NEW).model_sha == NEW


def test_a_switch_refused_changes_nothing(cat: PgCatalog) -> None:
    rng = np.random.default_rng(1)
    put(cat, "a", unit(rng, 1)[0])
    put(cat, "nocloud", unit(rng, 1)[0], cloud=False)
    with pytest.raises(InvalidInput, match="without a stored cloud"):
        cat.switch_model(NEW, lambda clouds: (sorted(clouds), unit(rng, len(clouds))), meta={})
    cat.set_meta("rollout_state", "embedding")
    assert cat.set_meta_if("rollout_state", "aborted", expect="embedding")
    assert not cat.set_meta_if("rollout_state", "aborted", expect="embedding")
    cat.delete("nocloud")
    with pytest.raises(AlreadyExists, match="aborted"):
        cat.switch_model(
            NEW,
            lambda clouds: (sorted(clouds), unit(rng, len(clouds))),
            meta={},
            unless_meta=("rollout_state", "aborted"),
        )
    assert cat.model_shas() == {OLD: 1} and cat.get_meta(SERVING_MODEL_KEY) is None
    cat.drop_staged()
