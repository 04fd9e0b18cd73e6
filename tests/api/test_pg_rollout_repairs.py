"""Regressions of the rollout across replicas on a real PostgreSQL catalog, in one process (the
replicas' part that needs no second process): a follow whose replay fails changes nothing and is
done again at the next follow; the leader's switch works with a pool of one connection; a stop
at shutdown leaves the rollout pending for the next leader; a follower's status follows an abort;
a catalog that refuses the rollout's lock answers 503.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

import numpy as np
import psycopg
import pytest
from apihelpers import GatedEngine, make_settings, query_top1
from apihelpers import put_submap as _put
from fastapi.testclient import TestClient
from psycopg import sql
from pydantic import SecretStr

from pghelpers import outage
from service.api.app import create_app
from service.errors import StorageUnavailable
from service.factory import get_engine_at
from service.index.catalog.postgres import PgCatalog
from service.rollout import (
    META_PATH,
    ROLLOUT_LOCK_KEY,
    TARGET_PATH,
    TARGET_SHA,
    TARGET_STATE,
    Rollout,
)

ADMIN = {"X-API-Key": "test-admin-key"}


@pytest.fixture(scope="module")
def new_model(tmp_path_factory) -> Path:
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model_b"), seed=1)


def _settings(model: Path, data_dir: Path, pg_url: str, pool_size: int = 4):
    s = make_settings(model, data_dir)
    s.auth.admin_keys = [SecretStr("test-admin-key")]
    s.model.max_batch = 4
    s.catalog.url, s.catalog.timeout_s, s.catalog.poll_s = pg_url, 1.0, 0.0  # no tail: the test
    s.catalog.pool_size = pool_size  # polls and follows by itself
    return s


def _query_model(c: TestClient, seed: int) -> str:
    r = query_top1(c, seed)
    assert r.status_code == 200, r.text
    return r.json()["model"]


def _start_held_rollout(c: TestClient, s, new_model: Path) -> tuple[GatedEngine, Rollout]:
    """Three submaps written, then a rollout to ``new_model`` started and held at the new
    engine's first batch (open ``gated.gate`` to let it go on)."""
    for i in range(3):
        _put(c, f"s{i}", i)
    gated = GatedEngine(get_engine_at(s, new_model))
    rollout = Rollout(c.app.state.pipeline, lambda _path: gated, batch_size=4, store_clouds=True)
    c.app.state.rollout = rollout
    r = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
    assert r.status_code == 202, r.text
    assert gated.waiting.wait(30)
    return gated, rollout


def _wait_idle(rollout: Rollout, timeout_s: float = 30.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while rollout.running:
        assert time.monotonic() < deadline, rollout.status()
        time.sleep(0.05)
    return rollout.status()


def test_a_follow_whose_replay_fails_changes_nothing_and_is_done_at_the_next_one(
    tiny_model, new_model, tmp_path, pg_url
):
    """Regression: adopt_store switched the index's model and store before replaying the change
    log; a replay that failed left the index on the new model and the pipeline on the old, and
    follow() (comparing the index's sha only) never repaired it: every query 409."""
    s = _settings(tiny_model, tmp_path / "data", pg_url)
    with TestClient(create_app(s)) as c:
        pipeline = c.app.state.pipeline
        index, rollout = pipeline.index, c.app.state.rollout
        old = pipeline.engine.sha
        for i in range(3):
            _put(c, f"s{i}", i)
        new = get_engine_at(s, new_model)
        with PgCatalog(pg_url, descriptor_dim=index.dim) as other:  # "another replica" switches

            def embed(clouds):
                ids = sorted(clouds)
                return ids, new.embed(np.stack([clouds[i] for i in ids])).descriptors

            other.switch_model(new.sha, embed, meta={META_PATH: str(new_model)})
        generation, store = index.snapshot_store()
        with outage(pg_url), pytest.raises(StorageUnavailable):
            index.adopt_store(new.sha, store, generation, checkpoint=False)
        assert index.model_sha == old and index.vector_store() is not store  # nothing swapped
        # a follow that stopped half-way (the index switched, the pipeline not) is done again
        generation, store = index.snapshot_store()
        with index.lock:
            index.adopt_store(new.sha, store, generation, checkpoint=False)
        assert pipeline.engine.sha == old
        rollout.follow()
        assert pipeline.engine.sha == new.sha == index.model_sha
        assert _query_model(c, 1) == new.sha
        _put(c, "after", 7)
        assert index.get("after").model_sha == new.sha


def test_the_switch_works_with_a_pool_of_one_connection(tiny_model, new_model, tmp_path, pg_url):
    """Regression: the switch's embed read the clouds written since the staging through a
    second pool connection inside the write transaction: with PCAN_CATALOG__POOL_SIZE=1 it timed
    out, rolled back, and the lead was retaken for ever."""
    s = _settings(tiny_model, tmp_path / "data", pg_url, pool_size=1)
    with TestClient(create_app(s)) as c:
        pipeline = c.app.state.pipeline
        gated, rollout = _start_held_rollout(c, s, new_model)
        _put(c, "late", 9)  # after the staging's listing: embedded in the switch's transaction
        gated.gate.set()
        st = _wait_idle(rollout)
        assert st["state"] == "done", st
        assert pipeline.engine.sha == gated.sha == pipeline.index.model_sha
        assert pipeline.index.model_shas() == {gated.sha: 4}


def test_a_stop_at_shutdown_leaves_the_rollout_pending(tiny_model, new_model, tmp_path, pg_url):
    """Regression: a leader still at work when stop()'s wait ran out failed on what the
    shutdown did under it, and marked the shared rollout failed for every replica."""
    s = _settings(tiny_model, tmp_path / "data", pg_url)
    with TestClient(create_app(s)) as c:
        pipeline = c.app.state.pipeline
        gated, rollout = _start_held_rollout(c, s, new_model)
        rollout.stop(timeout_s=0.1)  # the shutdown's wait runs out: the leader is embedding
        with PgCatalog(pg_url, descriptor_dim=pipeline.index.dim) as other:
            # what fails the leader once it goes on: a submap it cannot re-embed
            other.put(id="nocloud", descriptor=np.ones(pipeline.index.dim, np.float32),
                      model_sha=pipeline.engine.sha)  # fmt: skip
            gated.gate.set()
            st = _wait_idle(rollout)
            assert st["state"] == "failed", st
            assert other.get_meta(TARGET_STATE) == "embedding"  # pending for the next leader


def test_a_followers_status_follows_an_abort(tiny_model, tmp_path, pg_url):
    """Regression: once the leader's rollout was aborted (or failed), a follower kept
    reporting state "following"."""
    s = _settings(tiny_model, tmp_path / "data", pg_url)
    with TestClient(create_app(s)) as c:
        rollout = c.app.state.rollout
        with PgCatalog(pg_url, descriptor_dim=c.app.state.pipeline.index.dim) as leader:
            target = "c" * 64  # "another replica" leads (holds the lock) a rollout to it
            lock = leader.try_session_lock(ROLLOUT_LOCK_KEY)
            assert lock is not None
            try:
                leader.set_meta(TARGET_SHA, target)
                leader.set_meta(TARGET_PATH, str(tmp_path / "absent" / "model.onnx"))
                leader.set_meta(TARGET_STATE, "embedding")
                rollout.poll()
                st = c.get("/v1/admin/reindex", headers=ADMIN).json()
                assert st["state"] == "following" and st["role"] == "follower", st
                assert leader.set_meta_if(TARGET_STATE, "aborted", expect="embedding")
                rollout.poll()
                st = c.get("/v1/admin/reindex", headers=ADMIN).json()
                assert st["state"] == "failed" and st["error"] == "aborted", st
                assert st["to_sha"] == target and st["finished_at"] is not None
            finally:
                lock.close()


@contextmanager
def _role_without_try_lock(pg_url: str) -> Iterator[str]:
    """The test database owned by a role of its own, which may not call pg_try_advisory_lock
    there (a catalog that refuses the rollout's lock: no mock, the server's own refusal); the
    URL of that role."""
    role = sql.Identifier(name := f"pcan_test_role_{secrets.token_hex(4)}")
    db = sql.Identifier(pg_url.rpartition("/")[2])
    with psycopg.connect(pg_url, autocommit=True) as conn:
        conn.execute(sql.SQL("CREATE ROLE {} LOGIN").format(role))
        conn.execute(sql.SQL("ALTER DATABASE {} OWNER TO {}").format(db, role))
        conn.execute(sql.SQL("ALTER SCHEMA public OWNER TO {}").format(role))
        conn.execute("REVOKE EXECUTE ON FUNCTION pg_try_advisory_lock(bigint) FROM PUBLIC")
    u = urlsplit(pg_url)
    try:
        netloc = f"{name}@{u.hostname}:{u.port or 5432}"
        yield urlunsplit((u.scheme, netloc, u.path, u.query, u.fragment))
    finally:
        with psycopg.connect(pg_url, autocommit=True) as conn:
            conn.execute(sql.SQL("REASSIGN OWNED BY {} TO CURRENT_USER").format(role))
            conn.execute(sql.SQL("DROP OWNED BY {}").format(role))
            conn.execute(sql.SQL("DROP ROLE {}").format(role))


def test_a_catalog_refusing_the_rollout_lock_answers_503(tiny_model, new_model, tmp_path, pg_url):
    """Regression: a failed pg_try_advisory_lock escaped as a raw psycopg error (500)."""
    with _role_without_try_lock(pg_url) as url:
        s = _settings(tiny_model, tmp_path / "data", url)
        with TestClient(create_app(s)) as c:
            _put(c, "a", 1)
            for _ in range(2):  # the second one too: the first left no rollout "running"
                r = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
                assert r.status_code == 503, r.text
                assert r.json()["type"] == "storage-unavailable", r.text
            assert c.get("/v1/admin/reindex", headers=ADMIN).json()["state"] == "idle"
            assert _query_model(c, 1) == c.app.state.pipeline.engine.sha
