"""Regressions of the rollout across replicas with the vectors on one real Milvus server
(``tests/milvus_server.py``) and a real PostgreSQL catalog, two replicas in one process (no
change-log tail: the test decides when a replica follows):

- a replica that has not followed the catalog's last switch refuses to start the next rollout
  (409), and never empties the collection set the other replica serves (it computed the next set
  from its own, older one and reset the serving one);
- a follower that finds the named set's state unfit does not refill it on a server (other
  replicas serve it): the follow fails (503, tried again) and the set is left as it is;
- a switch with no new generation open raises instead of committing with the old set named;
- a Milvus failure on the leader leaves the rollout pending (it failed it on every replica).
"""

from __future__ import annotations

import os
import secrets
import time
from pathlib import Path

import pytest
from apihelpers import GatedEngine, make_settings, query_top1
from apihelpers import put_submap as _put
from fastapi.testclient import TestClient
from milvus_server import milvus_server  # noqa: F401 (the session's Milvus server fixture)
from pydantic import SecretStr
from pymilvus import MilvusClient

from service.api.app import create_app
from service.errors import StorageUnavailable, VectorStoreUnavailable
from service.factory import get_engine_at
from service.index.milvus_store import MilvusStore
from service.rollout import TARGET_STATE, Rollout

ADMIN = {"X-API-Key": "test-admin-key"}


@pytest.fixture(scope="module")
def new_model(tmp_path_factory) -> Path:
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model_b"), seed=1)


def _settings(model: Path, data_dir: Path, pg_url: str, uri: str, prefix: str, models: Path):
    s = make_settings(model, data_dir)
    s.auth.admin_keys = [SecretStr("test-admin-key")]
    s.model.rollout_dir = models
    s.model.max_batch = 4
    s.catalog.url, s.catalog.timeout_s, s.catalog.poll_s = pg_url, 5.0, 0.0  # no tail
    s.index.backend, s.index.milvus_uri, s.index.milvus_collection_prefix = "milvus", uri, prefix
    s.index.milvus_timeout_s = 30
    return s


def _top(c: TestClient, seed: int) -> dict:
    r = query_top1(c, seed)
    assert r.status_code == 200, r.text
    return r.json()


def _wait_idle(c: TestClient, timeout_s: float = 120.0) -> dict:
    rollout, deadline = c.app.state.rollout, time.monotonic() + timeout_s
    while rollout.running:
        assert time.monotonic() < deadline, rollout.status()
        time.sleep(0.05)
    return rollout.status()


def test_a_replica_behind_the_switch_refuses_a_rollout_and_empties_no_served_set(
    tiny_model,
    new_model,
    tmp_path,
    pg_url,
    milvus_server: str,  # noqa: F811
):
    prefix = f"mlag{secrets.token_hex(3)}"
    models = Path(os.path.commonpath([Path(tiny_model).resolve(), Path(new_model).resolve()]))
    sa = _settings(tiny_model, tmp_path / "a", pg_url, milvus_server, prefix, models)
    sb = _settings(tiny_model, tmp_path / "b", pg_url, milvus_server, prefix, models)
    with TestClient(create_app(sa)) as a, TestClient(create_app(sb)) as b:
        ia, ib = a.app.state.pipeline.index, b.app.state.pipeline.index
        for i in range(3):
            _put(a, f"s{i}", i)
        r = a.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
        assert r.status_code == 202, r.text
        new_sha = r.json()["to_sha"]
        assert _wait_idle(a)["state"] == "done"
        assert ia.stats()["milvus_prefix"] == f"{prefix}_g1" and ia.model_sha == new_sha
        with pytest.raises(StorageUnavailable, match="not open"):
            ia.switch_meta()  # nothing building here: a switch must not commit without it
        served = MilvusStore(milvus_server, prefix=f"{prefix}_g1", timeout_s=30)
        try:
            # b has not followed (no tail): still the old model on the first set
            assert ib.stats()["milvus_prefix"] == prefix and ib.model_sha != new_sha
            r = b.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
            assert r.status_code == 409 and "not followed" in r.json()["detail"], r.text
            with pytest.raises(StorageUnavailable, match="must follow"):
                ib.stage_store(new_sha)  # nor directly: it never resets the served set
            assert served.refresh_count() == 3 and served.state() is not None
            top = _top(a, 1)
            assert top["model"] == new_sha and top["matches"][0]["submap"]["id"] == "s1"
            # the named set's state unfit (another signature): b's follow does not refill it
            state = served.state()
            served.set_state(**{**state, "index_params": {"nlist": 7}})
            with pytest.raises(VectorStoreUnavailable, match="cannot be opened"):
                ib.snapshot_store()
            assert served.refresh_count() == 3
            served.set_state(**state)
            b.app.state.rollout.follow()  # fixed: b follows and serves the same set
            assert ib.stats()["milvus_prefix"] == f"{prefix}_g1" and ib.model_sha == new_sha
            assert _top(b, 2)["matches"][0]["submap"]["id"] == "s2"
            assert served.refresh_count() == 3
        finally:
            served.close()
        # a Milvus failure on the leader (its new set dropped under it while held) leaves the
        # rollout pending for another leader instead of failing it on every replica
        held = GatedEngine(get_engine_at(sb, tiny_model))
        b.app.state.rollout = Rollout(b.app.state.pipeline, lambda _p: held, batch_size=4)
        r = b.post("/v1/admin/reindex", json={"model_path": str(tiny_model)}, headers=ADMIN)
        assert r.status_code == 202, r.text
        assert held.waiting.wait(60)
        client = MilvusClient(uri=milvus_server)
        try:
            for name in client.list_collections():
                if name.startswith(f"{prefix}_g2_map_"):
                    client.drop_collection(name)
        finally:
            client.close()
        held.gate.set()
        st = _wait_idle(b)
        assert st["state"] == "failed" and "Milvus" in st["error"], st
        assert ib.get_meta(TARGET_STATE) == "embedding"  # pending: the next leader resumes it
        assert a.delete("/v1/admin/reindex", headers=ADMIN).status_code == 200  # and it can go
