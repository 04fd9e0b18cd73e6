"""Online model rollout (service/rollout.py, POST /v1/admin/reindex): a second real tiny model is
rolled out while queries and writes go on. Queries answer throughout (never a 5xx) from the old
model until the switch; after it /v1/info shows the new sha, every stored and indexed vector is
the new model's embedding of its stored cloud, and writes and deletes made during the rebuild
are there. A restart with the old model configured serves the rolled-out one."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from apihelpers import GatedEngine, W, make_settings, pnv_bytes, prepared_cloud
from apihelpers import put_submap as _put
from apihelpers import query_top1 as _query
from fastapi.testclient import TestClient
from pydantic import SecretStr

from service.api.app import create_app
from service.factory import get_engine_at
from service.index.catalog import Filters
from service.index.catalog.clouds import PREPARED_STEP
from service.model.engine import Engine
from service.rollout import Rollout

ADMIN = {"X-API-Key": "test-admin-key"}


@pytest.fixture(scope="module")
def new_model(tmp_path_factory) -> Path:
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model_b"), seed=1)


def _settings(model: Path, data_dir: Path):
    s = make_settings(model, data_dir)
    s.auth.admin_keys = [SecretStr("test-admin-key")]
    s.model.max_batch = 4
    return s


def _ask_through_switch(c, gated, seed: int) -> tuple[dict, list[tuple[int, str | None]]]:
    """Queries on ``c`` back to back while ``gated`` lets the rollout go on to its end: (its
    final status, each answer's (status code, model sha or None))."""
    answers: list[tuple[int, str | None]] = []
    stop = threading.Event()

    def ask() -> None:
        while not stop.is_set():
            r = _query(c, seed)
            answers.append((r.status_code, r.json()["model"] if r.status_code == 200 else None))

    asker = threading.Thread(target=ask)
    asker.start()
    gated.gate.set()
    st = _wait_done(c)
    time.sleep(0.3)
    stop.set()
    asker.join(30)
    return st, answers


def _wait_done(c: TestClient, timeout_s: float = 120.0) -> dict:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        st = c.get("/v1/admin/reindex", headers=ADMIN).json()
        if st["state"] in ("done", "failed"):
            return st
        time.sleep(0.05)
    raise AssertionError(f"rollout still {st} after {timeout_s} s")


def test_online_rollout_serves_throughout_and_keeps_writes(tiny_model, new_model, tmp_path):
    settings = _settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        old_sha = pipeline.engine.sha
        for i in range(24):
            _put(c, f"s{i:02d}", i)
        gated = GatedEngine(get_engine_at(settings, new_model))
        assert gated.sha != old_sha
        # the old model calibrated (the shipped calibration stands in for its own)
        from service.confidence import CONFIDENCE_NAME, ConfidenceModel
        from service.settings import DEMO_MODEL

        pipeline.confidence = ConfidenceModel.load(DEMO_MODEL.parent / CONFIDENCE_NAME)
        pipeline.gate_follows_model = True  # as when settings leave the gate to the model
        assert _query(c, 3).json()["confidence"] is not None
        c.app.state.rollout = Rollout(
            pipeline, lambda _path: gated, batch_size=4, store_clouds=True
        )
        r = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
        assert r.status_code == 202, r.text
        assert r.json()["to_sha"] == gated.sha and r.json()["from_sha"] == old_sha
        assert gated.waiting.wait(30)
        # a second rollout while one runs: 409
        again = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
        assert again.status_code == 409, again.text
        # during the rebuild: the old model answers, writes and deletes go on
        q = _query(c, 3)
        assert q.status_code == 200 and q.json()["model"] == old_sha
        assert q.json()["matches"][0]["submap"]["id"] == "s03"
        _put(c, "during", 100)
        _put(c, "s05", 105, method="PUT")  # an upsert: a new cloud
        assert c.delete("/v1/submaps/s07", headers=W).status_code == 204
        info = c.get("/v1/info").json()
        assert info["rollout"]["state"] == "embedding" and info["index"]["model_sha"] == old_sha
        # queries keep answering through the rest of the rebuild and the switch
        st, answers = _ask_through_switch(c, gated, 11)
        codes = [code for code, _ in answers]
        models = [model for code, model in answers if code == 200]
        assert st["state"] == "done", st
        assert st["total"] == 24 and st["done"] == 24 and st["replayed"] >= 3
        assert codes and all(code == 200 for code in codes), sorted(set(codes))
        assert models[-1] == gated.sha  # the old model answered until the switch, then the new
        assert set(models) <= {old_sha, gated.sha}
        # after the switch: the new sha everywhere, and the old model's calibration is gone
        # (the new model has no confidence.json beside it: it does not describe its distances)
        assert pipeline.confidence is None and _query(c, 3).json()["confidence"] is None
        assert pipeline.verify_params.max_descriptor_distance == 1.0  # the default, not 2.0
        info = c.get("/v1/info").json()
        assert info["verification"]["confidence"] is None
        assert info["model"]["sha256"] == gated.sha
        assert info["index"]["model_sha"] == gated.sha
        assert info["index"]["model_shas"] == {gated.sha: 24}
        assert info["index"]["size"] == 24
        ids = {s["id"] for s in c.get("/v1/submaps", params={"limit": 100}).json()["items"]}
        assert "during" in ids and "s07" not in ids
        # every vector is the new model's embedding of the stored cloud
        index = pipeline.index
        _gen, int_ids, desc = index.catalog.snapshot()
        clouds = index.catalog.clouds_for(int_ids.tolist())
        want = gated._engine.embed(np.stack([clouds[i] for i in int_ids])).descriptors
        np.testing.assert_allclose(desc, want, atol=1e-5)
        for i, (rec, dist) in zip(int_ids, (m[0] for m in index.search(want, 1)), strict=True):
            assert rec.int_id == i and dist < 1e-3
        assert index.get("s05").int_id > index.get("s23").int_id  # re-stored during the rebuild
        np.testing.assert_allclose(
            index.catalog.get_cloud("s05"), prepared_cloud(105), atol=PREPARED_STEP / 2
        )  # the upsert's cloud, embedded by the new model above
        # a write after the switch is embedded by the new model
        _put(c, "after", 200)
        assert index.get("after").model_sha == gated.sha
        same = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
        assert same.status_code == 409 and "serving already" in same.json()["detail"]
    # a restart with the old model still configured serves the rolled-out one
    with TestClient(create_app(settings)) as c:
        assert c.get("/readyz").status_code == 200
        assert c.get("/v1/info").json()["model"]["sha256"] == gated.sha
        assert _query(c, 3).json()["model"] == gated.sha


def test_rollout_refusals_are_4xx_and_change_nothing(tiny_model, new_model, tmp_path):
    settings = _settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        _put(c, "a", 1)
        sha = c.app.state.pipeline.engine.sha

        def post(body, headers=ADMIN):
            return c.post("/v1/admin/reindex", json=body, headers=headers)

        assert post({"model_path": str(new_model)}, headers=W).status_code == 403
        assert post({"model_path": str(new_model)}, headers={}).status_code == 401
        r = post({"model_path": str(tmp_path / "nope.onnx")})
        assert r.status_code == 422 and "no model file" in r.json()["detail"]
        # regression: outside the models folder the answer is the same whether a file
        # exists there or not, so an admin key cannot probe the server's files
        outside = [post({"model_path": p}) for p in ("/etc/hostname", "/nonexistent/m.onnx")]
        assert all(r.status_code == 422 for r in outside)
        assert outside[0].json()["detail"] == outside[1].json()["detail"]
        assert "must lie under the models folder" in outside[0].json()["detail"]
        link = tmp_path / "escape.onnx"  # a symlink out of the folder is outside too
        link.symlink_to("/etc/hostname")
        assert "must lie under" in post({"model_path": str(link)}).json()["detail"]
        bad = tmp_path / "bad" / "model.onnx"
        bad.parent.mkdir()
        bad.write_bytes(b"not onnx")
        assert post({"model_path": str(bad)}).status_code == 422
        r = post({"model_path": str(new_model), "sha256": "0" * 64})
        assert r.status_code == 422 and "sha256" in r.json()["detail"]
        assert post({"model_path": str(tiny_model)}).status_code == 409  # serving already
        assert post({"model_path": str(new_model), "extra": 1}).status_code == 422
        assert post({}).status_code == 422
        abort = c.delete("/v1/admin/reindex", headers=ADMIN)  # nothing runs: nothing to abort
        assert abort.status_code == 409 and "no rollout" in abort.json()["detail"], abort.text
        assert c.delete("/v1/admin/reindex", headers=W).status_code == 403
        st = c.get("/v1/admin/reindex", headers=ADMIN).json()
        assert st["state"] == "idle"
        info = c.get("/v1/info").json()
        assert info["model"]["sha256"] == sha and info["index"]["model_shas"] == {sha: 1}


class SwitchingEngine(GatedEngine):
    """The old engine, which lets the switch happen right after its next model run (the race
    of a query or write that was embedded just before the switch; the data path runs the
    model through ``run``)."""

    def __init__(self, engine: Engine, switch) -> None:
        super().__init__(engine)
        self.switch = switch

    def run(self, feeds):
        out = self._engine.run(feeds)
        if self.switch is not None:
            switch, self.switch = self.switch, None
            switch()
        return out


def test_a_query_or_write_embedded_just_before_the_switch_is_embedded_again(
    tiny_model, new_model, tmp_path
):
    settings = _settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        index = pipeline.index
        for i in range(3):
            _put(c, f"s{i}", i)
        old = pipeline.engine
        new = get_engine_at(settings, new_model)

        def switch() -> None:  # what Rollout does at its end, on the stored clouds
            with index.lock:
                _g, ids, _d = index.catalog.snapshot()
                clouds = index.catalog.clouds_for(ids.tolist())
                desc = new.embed(np.stack([clouds[i] for i in ids])).descriptors
                store = index.new_store()
                store.add(ids, desc)
                index.adopt_generation(new.sha, store, ids, desc)
                pipeline.engine = new

        # a query: embedded by the old model, searched after the switch -> embedded again
        pipeline.engine = SwitchingEngine(old, switch)
        res = pipeline.query(pnv_bytes(1), "pnv-bin", top_k=1)
        assert pipeline.engine is new
        rec, dist = res.matches[0]
        assert rec.id == "s1" and dist < 1e-3  # the new model's descriptor on the new vectors
        np.testing.assert_allclose(
            res.embedded.descriptor, new.embed(prepared_cloud(1)[None]).descriptors[0], atol=1e-5
        )
        # a write: embedded by the old model, committed after the switch -> embedded again
        newer = get_engine_at(settings, tiny_model)  # back to the first model: another switch
        old, new = new, newer
        pipeline.engine = SwitchingEngine(old, switch)
        _put(c, "racing", 9)
        assert pipeline.engine is new
        rec = index.get("racing", with_descriptor=True)
        assert rec.model_sha == new.sha and index.catalog.model_shas() == {new.sha: 4}
        want = new.embed(prepared_cloud(9)[None]).descriptors[0]
        np.testing.assert_allclose(rec.descriptor, want, atol=1e-5)


def _milvus_settings(model: Path, data_dir: Path):
    s = _settings(model, data_dir)
    s.index.backend = "milvus"  # Milvus Lite in the data dir
    return s


def test_online_rollout_on_milvus_fills_a_new_generation_and_drops_the_old(
    tiny_model, new_model, tmp_path
):
    """On Milvus (Lite here) the new model's vectors go into a new collection set (``pcan_g1``)
    beside the serving one (``pcan``), the catalog names it at the switch, the old set is
    dropped; a restart opens the named one. An abort drops the half-built set, and a start
    drops one a rollout left behind (killed with its process). Checkpoints every 2 changes during
    the rollout do not prune the change log past its cursor (regression: the Milvus checkpoint
    ignored ``prune_floor`` and the rollout failed)."""
    settings = _milvus_settings(tiny_model, tmp_path / "data")
    settings.index.checkpoint_every = 2
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        index = pipeline.index
        old_sha = pipeline.engine.sha
        for i in range(8):
            _put(c, f"s{i}", i)
        assert index.generations() == ["pcan"]
        gated = GatedEngine(get_engine_at(settings, new_model))
        c.app.state.rollout = Rollout(
            pipeline, lambda _path: gated, batch_size=4, store_clouds=True
        )
        r = c.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=ADMIN)
        assert r.status_code == 202, r.text
        assert gated.waiting.wait(30)
        _put(c, "during", 100)
        assert c.delete("/v1/submaps/s6", headers=W).status_code == 204
        for i in range(2):  # more changes: more checkpoints while the rollout waits
            _put(c, f"gone{i}", 200 + i)
            assert c.delete(f"/v1/submaps/gone{i}", headers=W).status_code == 204
        assert _query(c, 3).json()["model"] == old_sha
        st, answers = _ask_through_switch(c, gated, 5)
        codes = [code for code, _ in answers]
        assert st["state"] == "done", st
        assert codes and set(codes) == {200}, sorted(set(codes))
        info = c.get("/v1/info").json()["index"]
        assert info["model_sha"] == gated.sha and info["milvus_prefix"] == "pcan_g1"
        assert info["size"] == info["count"] == 8 and info["model_shas"] == {gated.sha: 8}
        in_catalog = set(index.catalog.int_ids_where(Filters()).tolist())
        assert set(index.vector_store().int_ids().tolist()) == in_catalog  # s6, gone* absent
        top = _query(c, 100).json()
        assert top["model"] == gated.sha and top["matches"][0]["submap"]["id"] == "during"
        _wait_for(lambda: index.generations() == ["pcan_g1"], "the old generation dropped")
        # an abort drops the half-built generation; the model serving stays
        back = GatedEngine(get_engine_at(settings, tiny_model))
        c.app.state.rollout = Rollout(pipeline, lambda _path: back, batch_size=4)
        r = c.post("/v1/admin/reindex", json={"model_path": str(tiny_model)}, headers=ADMIN)
        assert r.status_code == 202, r.text
        assert back.waiting.wait(30)
        assert index.generations() == ["pcan_g1", "pcan_g2"]  # made before the rebuild
        abort = threading.Thread(target=c.delete, args=("/v1/admin/reindex",),
                                 kwargs={"headers": ADMIN})  # fmt: skip
        abort.start()
        time.sleep(0.2)
        back.gate.set()
        abort.join(30)
        assert c.get("/v1/admin/reindex", headers=ADMIN).json()["error"] == "aborted"
        assert index.generations() == ["pcan_g1"]
        assert _query(c, 100).json()["model"] == gated.sha
        index.new_store(back.sha)  # as a rollout killed with the process leaves it
        assert index.generations() == ["pcan_g1", "pcan_g2"]
    with TestClient(create_app(settings)) as c:  # the old model configured: the rolled-out one
        assert c.app.state.pipeline.index.generations() == ["pcan_g1"]  # the start dropped it
        info = c.get("/v1/info").json()
        assert info["model"]["sha256"] == gated.sha
        assert info["index"]["milvus_prefix"] == "pcan_g1" and info["index"]["size"] == 8
        assert info["index"]["opened_from"].startswith("milvus")
        assert _query(c, 100).json()["matches"][0]["submap"]["id"] == "during"


def _wait_for(cond, what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"{what}: not after {timeout_s} s"
        time.sleep(0.05)
