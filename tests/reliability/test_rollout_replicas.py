"""Online model rollout across two real ``pcan serve`` replicas on one PostgreSQL catalog
(service/rollout.py): one replica leads (re-embeds into the catalog's staging, switches the
catalog in one transaction), the other follows from its change-log tail.

- queries to both replicas throughout the rollout never get a 5xx, writes to both made during
  the rebuild are all there after it, and both replicas serve the new model's sha at the end,
  their vectors the catalog's (which are all the new model's);
- the leader killed (kill -9) mid-rollout: the other replica takes the lead over and finishes,
  and the killed one, restarted with the old model configured, serves the rolled-out model;
- an abort asked of the follower stops the leader; the old model keeps serving everywhere;
- the same rollout with the vectors on one real Milvus server shared by both replicas
  (``tests/milvus_server.py``): the leader fills a new collection set (``<prefix>_g1``), both
  replicas switch to it with the catalog, the old set is dropped once neither serves it; an
  abort of the next rollout drops its half-built set and the old model keeps serving;
- on Milvus, the leader killed once it filled part of the new set: the other replica takes the
  lead over and resumes that set; with a Milvus Lite file per replica (PostgreSQL shared), the
  follower fills the named set from the catalog and each drops its own old one.

The aborts and the Milvus kill never race the rollout: the leader is held by a PostgreSQL lock
the test takes (``clouds_held``: at its first batch; ``second_batch_held``: once it staged one),
so each always meets a pending rollout. A submap deleted during the Milvus rollouts is absent
from the new collection set, which holds exactly the catalog's ids.

The kills, the faiss abort and the Lite pair are slow (-m slow): 20 s to over a minute each on
2 loaded cores.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import psycopg
import pytest
from milvus_server import milvus_server  # noqa: F401 (the session's Milvus server fixture)
from pymilvus import MilvusClient
from relhelpers import ADMIN_KEY, W, pnv_bytes
from replicahelpers import Replica, wait_until

from service.index.milvus_generations import generation_prefixes
from service.index.milvus_store import MilvusStore
from service.model.manifest import load_manifest

A = {"X-API-Key": ADMIN_KEY}
N_MAP = 24  # submaps before the rollout
PACE_S = 0.1  # between one client's requests: the load leaves the leader CPU on 2 cores
SWITCH_DEADLINE_S = 120.0
STEP = 8  # submaps the leader stages at a time (4 x PCAN_MODEL__MAX_BATCH)


@contextmanager
def clouds_held(pg_url: str) -> Iterator[None]:
    """Every read of a stored cloud waits while inside (the clouds table locked in an open
    transaction): a rollout's leader stops at its first batch, before it stages anything, so an
    abort asked meanwhile always finds it pending. Writes of submaps wait too."""
    with psycopg.connect(pg_url) as conn:
        conn.execute("LOCK TABLE clouds IN ACCESS EXCLUSIVE MODE")
        try:
            yield
        finally:
            conn.rollback()


def waiting_to_stage(pg_url: str) -> bool:
    """Whether a leader waits for a row lock to stage a batch (``second_batch_held``)."""
    with psycopg.connect(pg_url) as conn:
        row = conn.execute(
            "SELECT count(*) FROM pg_stat_activity WHERE datname = current_database()"
            " AND wait_event_type = 'Lock' AND query LIKE 'INSERT INTO rollout_descriptors%%'"
        ).fetchone()
    return bool(row and row[0])


@contextmanager
def second_batch_held(pg_url: str, model_sha: str) -> Iterator[None]:
    """While inside, the leader of a rollout to ``model_sha`` stages its first batch and then
    waits (holding the catalog's write lock) to stage its second: an uncommitted staged row of
    the second batch's first submap holds it."""
    with psycopg.connect(pg_url) as conn:
        ids = [r[0] for r in conn.execute("SELECT int_id FROM submaps ORDER BY int_id")]
        conn.execute(
            "INSERT INTO rollout_descriptors (model_sha, int_id, descriptor) VALUES (%s, %s, %s)",
            (model_sha, ids[STEP], b"\0"),
        )
        try:
            yield
        finally:
            conn.rollback()


@pytest.fixture(scope="module")
def new_model(tmp_path_factory) -> Path:
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model_b"), seed=1)


@pytest.fixture
def replicas(tiny_model: Path, new_model: Path, tmp_path: Path, pg_url: str):
    started: list[Replica] = []
    models_dir = Path(tiny_model).resolve().parent.parent
    assert Path(new_model).resolve().is_relative_to(models_dir)

    def start(name: str, **env: str) -> Replica:
        r = Replica(
            tiny_model,
            tmp_path / name,
            pg_url,
            tmp_path / f"{name}.log",
            PCAN_AUTH__ADMIN_KEYS=json.dumps([ADMIN_KEY]),
            PCAN_MODEL__ROLLOUT_DIR=str(models_dir),
            PCAN_MODEL__MAX_BATCH="2",
            PCAN_API__BULK_NICE="0",
            **env,
        )
        started.append(r)
        return r

    yield start
    for r in started:
        r.stop()


def model_of(rep: Replica) -> tuple[str, str]:
    """(the model answering, the index's model) of a replica."""
    info = rep.client.get("/v1/info").json()
    return info["model"]["sha256"], info["index"]["model_sha"]


def rollout(rep: Replica) -> dict:
    return rep.client.get("/v1/admin/reindex", headers=A).json()


def fill(rep: Replica, n: int, base: int = 0) -> None:
    for i in range(n):
        assert rep.put(f"m{base + i:03d}", base + i, create=True).status_code == 201


class Load:
    """Queries to every replica and writes to them in turn, until stopped; what they got."""

    def __init__(self, reps: list[Replica]) -> None:
        self.reps = reps
        self.stop = threading.Event()
        self.codes: dict[int, int] = {}
        self.errors: list[str] = []
        self.acked: dict[str, tuple[int, float]] = {}  # id -> (seed, when acknowledged)
        self.threads = [
            threading.Thread(target=self._query, args=(r,), daemon=True) for r in reps
        ] + [threading.Thread(target=self._write, daemon=True)]

    def __enter__(self) -> Load:
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=60)

    def _count(self, code: int) -> None:
        self.codes[code] = self.codes.get(code, 0) + 1

    def _query(self, rep: Replica) -> None:
        seed = 0
        while not self.stop.is_set():
            seed = (seed + 7) % N_MAP
            try:
                files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
                r = rep.client.post(
                    "/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files
                )
            except httpx.TransportError as exc:
                self.errors.append(f"query: {exc!r}")
                continue
            self._count(r.status_code)
            if r.status_code != 200:
                self.errors.append(f"query {r.status_code}: {r.text[:200]}")
            time.sleep(PACE_S)

    def _write(self) -> None:
        i = 0
        while not self.stop.is_set():
            rep = self.reps[i % len(self.reps)]
            sid, seed = f"w{i:04d}", 10_000 + i
            try:
                r = rep.put(sid, seed, create=True)
            except httpx.TransportError as exc:
                self.errors.append(f"write {sid}: {exc!r}")
                i += 1
                continue
            self._count(r.status_code)
            if r.status_code == 201:
                self.acked[sid] = (seed, time.time())
            else:
                self.errors.append(f"write {sid} {r.status_code}: {r.text[:200]}")
            i += 1
            time.sleep(PACE_S)


def check_served_by(new_sha: str, acked: dict[str, tuple[int, float]], *reps: Replica) -> None:
    """Every replica serves ``new_sha``, holds every acknowledged write, agrees with the catalog."""
    for rep in reps:
        wait_until(lambda rep=rep: model_of(rep) == (new_sha, new_sha), "new model", 30)

    def in_sync() -> bool:
        idx = [r.index() for r in reps]
        gen = idx[0]["generation"]
        return all(i["applied_generation"] == gen and i["size"] == i["count"] for i in idx)

    wait_until(in_sync, "every replica at the catalog's generation")
    for rep in reps:
        idx = rep.index()
        assert idx["model_shas"] == {new_sha: idx["count"]}, idx
        for sid in acked:
            assert rep.client.get(f"/v1/submaps/{sid}").status_code == 200, (rep.url, sid)
        for sid, (seed, _t) in list(acked.items())[:3]:  # found by the new model's embedding
            top = rep.top(seed)
            assert top["submap"]["id"] == sid and top["distance"] < 1e-3, (sid, top)


def test_rollout_across_two_replicas_serves_throughout_and_keeps_writes(replicas, new_model):
    a, b = replicas("a"), replicas("b")
    a.wait_ready()
    b.wait_ready()
    fill(a, N_MAP)
    old_sha = model_of(a)[0]
    wait_until(lambda: b.index()["size"] == N_MAP, "the map on b")
    with Load([a, b]) as load:
        time.sleep(0.5)  # the load runs before the rollout starts
        t0 = time.time()
        r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert r.status_code == 202, r.text
        new_sha = r.json()["to_sha"]
        assert new_sha != old_sha and r.json()["role"] == "leader"
        again = b.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert again.status_code == 409, again.text  # one leader across replicas
        switched = {}
        deadline = time.monotonic() + SWITCH_DEADLINE_S
        while len(switched) < 2 and time.monotonic() < deadline:
            for name, rep in (("a", a), ("b", b)):
                if name not in switched and model_of(rep)[0] == new_sha:
                    switched[name] = time.time() - t0
            time.sleep(0.05)
        assert len(switched) == 2, (switched, rollout(a), rollout(b))
        time.sleep(1.0)  # the load goes on after the switch, on the new model
    lead = rollout(a)
    assert lead["state"] == "done" and lead["role"] == "leader", lead
    assert rollout(b)["role"] == "follower" and rollout(b)["state"] == "done", rollout(b)
    during = [sid for sid, (_s, t) in load.acked.items() if t0 <= t <= lead["finished_at"]]
    print(
        f"rollout across 2 replicas: {sum(load.codes.values())} requests {load.codes}, "
        f"{len(load.acked)} writes acknowledged ({len(during)} during the rebuild), "
        f"switched after {switched}",
        file=sys.stderr,
    )
    assert not any(code >= 500 for code in load.codes), load.codes
    assert not load.errors, load.errors[:5]
    assert during, "no write was acknowledged during the rebuild"
    check_served_by(new_sha, load.acked, a, b)


@pytest.mark.slow
def test_the_leader_killed_mid_rollout_another_replica_finishes_it(replicas, new_model):
    a, b = replicas("a"), replicas("b")
    a.wait_ready()
    b.wait_ready()
    fill(a, N_MAP)
    r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
    assert r.status_code == 202, r.text
    new_sha = r.json()["to_sha"]
    a.kill9()  # the leader is gone, its lock with it: b takes the lead over
    wait_until(lambda: rollout(b)["role"] == "leader", "b leads", 60)
    wait_until(lambda: model_of(b)[0] == new_sha, "b switched", SWITCH_DEADLINE_S)
    assert rollout(b)["state"] == "done"
    a.stop()
    a = replicas("a").wait_ready()  # the old model configured: it serves the rolled-out one
    check_served_by(new_sha, {}, a, b)
    assert a.index()["count"] == N_MAP


@pytest.mark.slow
def test_an_abort_on_the_follower_stops_the_rollout_everywhere(replicas, new_model, pg_url):
    a, b = replicas("a"), replicas("b")
    a.wait_ready()
    b.wait_ready()
    fill(a, N_MAP)
    old_sha = model_of(a)[0]
    with clouds_held(pg_url):  # the leader waits at its first batch: the abort finds it pending
        r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert r.status_code == 202, r.text
        r = b.client.delete("/v1/admin/reindex", headers=A)
        assert r.status_code == 200, r.text
    wait_until(lambda: rollout(a)["state"] == "failed", "the leader stopped", 60)
    assert rollout(a)["error"] == "stopped"
    time.sleep(1.0)
    for rep in (a, b):
        assert model_of(rep) == (old_sha, old_sha)
        assert rep.index()["model_shas"] == {old_sha: N_MAP}
    assert b.client.delete("/v1/admin/reindex", headers=A).status_code == 409  # nothing left
    # the map takes writes and a new rollout
    assert b.put("after", 999, create=True).status_code == 201
    r = b.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
    assert r.status_code == 202 and r.json()["role"] == "leader", r.text
    check_served_by(r.json()["to_sha"], {}, a, b)


def assert_set_is_the_catalog(uri: str, prefix: str, pg_url: str) -> set[int]:
    """The collection set ``prefix`` holds exactly the catalog's int ids (every write, nothing
    deleted or orphaned left); those ids."""
    with psycopg.connect(pg_url) as conn:
        ids = {r[0] for r in conn.execute("SELECT int_id FROM submaps").fetchall()}
    store = MilvusStore(uri, prefix=prefix, timeout_s=30)
    try:
        assert set(store.int_ids().tolist()) == ids
    finally:
        store.close()
    return ids


def milvus_env(uri: str, prefix: str) -> dict[str, str]:
    """Both replicas' vectors in one Milvus server under ``prefix`` (as tests/reliability/
    test_milvus_replicas.py runs them)."""
    return {
        "PCAN_INDEX__BACKEND": "milvus",
        "PCAN_INDEX__MILVUS_URI": uri,
        "PCAN_INDEX__MILVUS_COLLECTION_PREFIX": prefix,
        "PCAN_INDEX__MILVUS_TIMEOUT_S": "30",
        "PCAN_INDEX__CHECKPOINT_EVERY": "50",  # a checkpoint flushes Milvus (seconds on 2.3)
    }


def milvus_pair(replicas, uri: str, prefix: str, n: int):
    """(the replicas' environment, replicas a and b on the Milvus server at ``uri``, ready, with
    ``n`` submaps written on a, and a function giving the collection sets of ``prefix`` there)."""
    env = milvus_env(uri, prefix)
    a, b = replicas("a", **env), replicas("b", **env)
    a.wait_ready()
    b.wait_ready()
    fill(a, n)
    client = MilvusClient(uri=uri)
    return env, a, b, lambda: generation_prefixes(prefix, client.list_collections())


def test_rollout_on_one_milvus_server_switches_both_replicas_to_a_new_generation(
    replicas,
    new_model,
    tiny_model,
    pg_url,
    milvus_server: str,  # noqa: F811
):
    prefix = "mroll"
    _env, a, b, generations = milvus_pair(replicas, milvus_server, prefix, N_MAP // 2)
    old_sha = model_of(a)[0]
    wait_until(lambda: b.index()["size"] == N_MAP // 2, "the map on b")
    assert generations() == {prefix}
    with psycopg.connect(pg_url) as conn:
        deleted = conn.execute("SELECT int_id FROM submaps WHERE id = 'm000'").fetchone()[0]
    with Load([a, b]) as load:
        time.sleep(0.5)
        t0 = time.time()
        r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert r.status_code == 202, r.text
        new_sha = r.json()["to_sha"]
        # deleted during the rollout: gone from the new generation too
        assert b.client.delete("/v1/submaps/m000", headers=W).status_code == 204
        wait_until(lambda: model_of(a)[0] == model_of(b)[0] == new_sha, "both switched",
                   SWITCH_DEADLINE_S)  # fmt: skip
        switched = time.time() - t0
        time.sleep(1.0)  # the load goes on after the switch, on the new generation
    lead = rollout(a)
    assert lead["state"] == "done" and rollout(b)["state"] == "done", (lead, rollout(b))
    during = [sid for sid, (_s, t) in load.acked.items() if t0 <= t <= lead["finished_at"]]
    print(f"rollout on one Milvus server: {load.codes}, {len(load.acked)} writes acknowledged "
          f"({len(during)} during the rebuild), both switched after {switched:.2f} s",
          file=sys.stderr)  # fmt: skip
    assert not any(code >= 500 for code in load.codes), load.codes
    assert not load.errors, load.errors[:5]
    assert during, "no write was acknowledged during the rebuild"
    check_served_by(new_sha, load.acked, a, b)
    assert a.index()["milvus_prefix"] == b.index()["milvus_prefix"] == f"{prefix}_g1"
    wait_until(lambda: generations() == {f"{prefix}_g1"}, "the old generation dropped")
    ids = assert_set_is_the_catalog(milvus_server, f"{prefix}_g1", pg_url)
    assert deleted not in ids
    # the next rollout, aborted on the follower once its generation exists: that one goes
    with clouds_held(pg_url):  # its leader waits at its first batch, its generation made
        r = b.client.post("/v1/admin/reindex", json={"model_path": str(tiny_model)}, headers=A)
        assert r.status_code == 202, r.text
        wait_until(lambda: f"{prefix}_g2" in generations(), "the next generation made")
        r = a.client.delete("/v1/admin/reindex", headers=A)
        assert r.status_code == 200, r.text
    wait_until(lambda: rollout(b)["state"] == "failed", "the leader stopped", 60)
    wait_until(lambda: generations() == {f"{prefix}_g1"}, "the aborted generation dropped")
    for rep in (a, b):
        assert model_of(rep) == (new_sha, new_sha) and rep.index()["size"] == len(ids)
    assert old_sha != new_sha


@pytest.mark.slow
def test_milvus_leader_killed_mid_rollout_the_other_resumes_its_generation(
    replicas,
    new_model,
    pg_url,
    milvus_server: str,  # noqa: F811
):
    prefix = "mrollk"
    env, a, b, generations = milvus_pair(replicas, milvus_server, prefix, N_MAP)

    new_sha = load_manifest(new_model).sha256
    # killed once it staged a batch (its generation holds vectors and its state row), while it
    # waits to stage the second: it cannot switch before the kill
    with second_batch_held(pg_url, new_sha):
        r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert r.status_code == 202 and r.json()["to_sha"] == new_sha, r.text
        wait_until(lambda: rollout(a)["done"] == STEP and waiting_to_stage(pg_url),
                   "the first batch staged, the second held", 60)  # fmt: skip
        a.kill9()  # its lock goes with it: b takes the lead over and resumes mrollk_g1
    # a submap deleted during the rollout (its vector is in mrollk_g1 already): gone from it
    assert b.client.delete("/v1/submaps/m000", headers=W).status_code == 204
    wait_until(lambda: rollout(b)["role"] == "leader", "b leads", 60)
    wait_until(lambda: model_of(b)[0] == new_sha, "b switched", SWITCH_DEADLINE_S)
    assert f"resuming Milvus generation {prefix}_g1" in Path(b.log.name).read_text()
    a.stop()
    a = replicas("a", **env).wait_ready()  # the old model configured: the rolled-out one
    check_served_by(new_sha, {}, a, b)
    assert a.index()["milvus_prefix"] == f"{prefix}_g1" and a.index()["count"] == N_MAP - 1
    wait_until(lambda: generations() == {f"{prefix}_g1"}, "the old generation dropped")
    assert_set_is_the_catalog(milvus_server, f"{prefix}_g1", pg_url)


@pytest.mark.slow
def test_milvus_lite_per_replica_the_follower_fills_the_generation_itself(replicas, new_model):
    # no URI: each replica's own Milvus Lite file in its data dir, one PostgreSQL catalog
    env = {"PCAN_INDEX__BACKEND": "milvus", "PCAN_INDEX__CHECKPOINT_EVERY": "50"}
    a, b = replicas("a", **env), replicas("b", **env)
    a.wait_ready()
    b.wait_ready()
    fill(a, N_MAP)
    wait_until(lambda: b.index()["size"] == N_MAP, "the map on b")
    with Load([a, b]) as load:
        r = a.client.post("/v1/admin/reindex", json={"model_path": str(new_model)}, headers=A)
        assert r.status_code == 202, r.text
        new_sha = r.json()["to_sha"]
        wait_until(lambda: model_of(a)[0] == model_of(b)[0] == new_sha, "both switched",
                   SWITCH_DEADLINE_S)  # fmt: skip
    assert not any(code >= 500 for code in load.codes), load.codes
    assert not load.errors, load.errors[:5]
    check_served_by(new_sha, load.acked, a, b)
    assert a.index()["milvus_prefix"] == b.index()["milvus_prefix"] == "pcan_g1"
    assert "filling Milvus generation pcan_g1 from the catalog" in Path(b.log.name).read_text()
    for rep in (a, b):  # each drops its own old collections (its locks are its file's)
        wait_until(lambda rep=rep: "dropped Milvus generation pcan " in Path(rep.log.name)
                   .read_text(), f"pcan dropped on {rep.url}")  # fmt: skip
