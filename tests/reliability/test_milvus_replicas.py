"""Two real ``pcan serve`` replicas sharing one real Milvus 2.3 server (``tests/milvus_server.py``)
and one PostgreSQL catalog (``PCAN_INDEX__BACKEND=milvus`` with a server URI, one collection
prefix per module):

- a write on one replica is found by a query on the other within the poll interval (the vectors
  are shared, so at once), and a delete likewise;
- concurrent upserts of one id through both replicas end in one record: one catalog row, and
  exactly one vector in Milvus, under the row's int id and equal to its descriptor;
- kill -9 of a replica during HTTP ingest: every acknowledged submap is found on both replicas
  after the restart, and the catalog's int ids equal Milvus's (nothing orphaned in either);
  in the default run Milvus is also set apart from the catalog while the replica is down (a
  row's vector deleted, two orphan vectors), and the restart reconciles them.

The catalog and Milvus are read directly (psycopg, pymilvus through ``MilvusStore``), not
through the replicas. Budget: one replica pair for the module, about 30 s of tests after its
start (the file alone: 128 s at a load of 10 on 2 cores, the tiny model's export and the
server's start included, which the suite shares); the ten-trial kill run is ``slow`` (280 s;
``bench/milvus_replicas.py`` reports the figures).
"""

from __future__ import annotations

import itertools
import random
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import psycopg
import pytest
from milvus_server import milvus_server  # noqa: F401 (the session's Milvus server fixture)
from pymilvus import MilvusClient
from relhelpers import COUNTS
from replicahelpers import H, Replica, upsert_from_both, wait_until

from pghelpers import temp_database
from service.index.milvus_store import MilvusStore

POLL_S = 0.2
_prefixes = itertools.count()


class Pair:
    """Replicas ``a`` and ``b`` on one Milvus prefix and one PostgreSQL database."""

    a: Replica
    b: Replica

    def __init__(self, model: Path, root: Path, pg_url: str, uri: str, prefix: str) -> None:
        self.model, self.root, self.pg_url, self.uri, self.prefix = model, root, pg_url, uri, prefix
        self.started: list[Replica] = []
        self.store = MilvusStore(uri, prefix=prefix, timeout_s=30)

    def start(self, name: str) -> Replica:
        env = {
            "PCAN_INDEX__BACKEND": "milvus",
            "PCAN_INDEX__MILVUS_URI": self.uri,
            "PCAN_INDEX__MILVUS_COLLECTION_PREFIX": self.prefix,
            "PCAN_INDEX__MILVUS_TIMEOUT_S": "30",
            # a checkpoint flushes Milvus (seconds on 2.3): not every 4 writes as with faiss
            "PCAN_INDEX__CHECKPOINT_EVERY": "50",
            "PCAN_CATALOG__POLL_S": str(POLL_S),
            # auto's first-start measurement would be paid by every fresh replica here
            "PCAN_MODEL__ENGINE": "onnxruntime",
            "PCAN_MODEL__PRECISION": "fp32",
        }
        r = Replica(self.model, self.root / name, self.pg_url, self.root / f"{name}.log", **env)
        self.started.append(r)
        return r

    def catalog_ids(self) -> dict[int, str]:
        with psycopg.connect(self.pg_url) as conn:
            return dict(conn.execute("SELECT int_id, id FROM submaps").fetchall())

    def milvus_ids(self) -> set[int]:
        return set(self.store.int_ids().tolist())

    def agree(self) -> bool:
        """The catalog's int ids are exactly Milvus's."""
        return set(self.catalog_ids()) == self.milvus_ids()

    def close(self) -> None:
        for r in self.started:
            r.stop()
        self.store.close()


@pytest.fixture(scope="module")
def pair(tiny_model: Path, tmp_path_factory, milvus_server: str) -> Iterator[Pair]:  # noqa: F811
    root = tmp_path_factory.mktemp("milvus_replicas")
    with temp_database() as pg_url:
        p = Pair(tiny_model, root, pg_url, milvus_server, f"mrep{next(_prefixes)}")
        try:
            p.a = p.start("a")
            p.b = p.start("b")  # both start at once: the start lock serialises them
            p.a.wait_ready()
            p.b.wait_ready()
            yield p
        finally:
            p.close()


def top_id(rep: Replica, seed: int) -> str | None:
    return ((rep.top(seed) or {}).get("submap") or {}).get("id")


def test_write_on_one_replica_is_found_on_the_other(pair: Pair) -> None:
    a, b = pair.a, pair.b
    assert a.index()["backend"] == b.index()["backend"] == "milvus"
    assert a.put("x1", 11, create=True).status_code == 201
    delay = wait_until(lambda: top_id(b, 11) == "x1", "x1 on b", deadline_s=POLL_S + 5)
    assert b.top(11)["distance"] < 1e-3 and b.client.get("/v1/submaps/x1").status_code == 200
    print(f"write on a -> found by a query on b after {delay:.3f} s", file=sys.stderr)
    assert b.put("x2", 12, create=True).status_code == 201
    assert a.put("x2", 12, create=True).status_code == 409  # one catalog
    wait_until(lambda: top_id(a, 12) == "x2", "x2 on a", deadline_s=POLL_S + 5)
    assert b.client.delete("/v1/submaps/x1", headers=H).status_code == 204
    wait_until(lambda: top_id(a, 11) != "x1", "x1 gone on a", deadline_s=POLL_S + 5)
    wait_until(pair.agree, "catalog and Milvus agree")
    assert set(pair.catalog_ids().values()) == {"x2"}


def test_concurrent_upserts_of_one_id_end_in_one_record(pair: Pair) -> None:
    a, b = pair.a, pair.b
    errors = upsert_from_both(a, b, "same", 5)
    assert not errors, errors
    wait_until(pair.agree, "catalog and Milvus agree")
    rows = [i for i, sid in pair.catalog_ids().items() if sid == "same"]
    assert len(rows) == 1, rows  # one catalog row ...
    int_id = rows[0]
    with psycopg.connect(pair.pg_url) as conn:
        ((blob, run),) = conn.execute(
            "SELECT descriptor, run FROM submaps WHERE int_id = %s", (int_id,)
        ).fetchall()
    vecs = pair.store.reconstruct([int_id])  # ... and one vector, under its int id
    assert set(vecs) == {int_id}
    desc = np.frombuffer(blob, dtype=np.float32)
    cos = float(vecs[int_id] @ desc / np.linalg.norm(desc))
    assert cos > 0.9999, cos
    recs = [r.client.get("/v1/submaps/same").json() for r in (a, b)]
    assert recs[0] == recs[1] and recs[0]["run"] == run
    winner = int(run.split("-")[1])
    for rep in (a, b):
        top = rep.top(winner)
        assert top["submap"]["id"] == "same" and top["distance"] < 1e-3, top


def tamper(pair: Pair) -> set[int]:
    """Milvus apart from the catalog: one row's vector deleted, two orphan vectors; the ids."""
    ids = pair.catalog_ids()
    victim = max(ids)
    mc = MilvusClient(uri=pair.uri, timeout=30)
    try:
        name = pair.store.collection("default")
        (row,) = mc.get(name, ids=[victim], output_fields=["*"])
        orphans = [{**row, "int_id": 10**9 + k} for k in range(2)]
        mc.upsert(name, orphans)
        mc.delete(name, ids=[victim])
    finally:
        mc.close()
    assert pair.milvus_ids() == set(ids) - {victim} | {10**9, 10**9 + 1}
    return {victim, 10**9, 10**9 + 1}


def ingest_until_dead(rep: Replica, trial: int, acked: list[str], stop: threading.Event) -> None:
    i = 0
    while not stop.is_set():
        sid = f"k{trial}-{i}"
        try:
            r = rep.put(sid, seed_of(sid), create=True)
        except httpx.TransportError:
            return  # killed mid-request: not acknowledged
        COUNTS["milvus replica ingest requests"] += 1
        if r.status_code != 201:
            raise AssertionError(f"{sid}: {r.status_code} {r.text}")
        acked.append(sid)
        i += 1


def seed_of(sid: str) -> int:
    trial, i = sid[1:].split("-")
    return 70_000 + 100 * int(trial) + int(i)


def kill_trials(pair: Pair, n_trials: int, seed: int, first: int, tampered: bool = False) -> None:
    """``tampered``: also set Milvus apart from the catalog while A is down (``tamper``)."""
    rng = random.Random(seed)
    acked_all: list[str] = []
    for trial in range(first, first + n_trials):
        acked: list[str] = []
        stop = threading.Event()
        errors: list[BaseException] = []

        def client(rep=pair.a, trial=trial, acked=acked, stop=stop, errors=errors) -> None:
            try:
                ingest_until_dead(rep, trial, acked, stop)
            except BaseException as exc:
                errors.append(exc)

        worker = threading.Thread(target=client, daemon=True)
        worker.start()
        time.sleep(rng.uniform(0.5, 2.0))
        pair.a.kill9()
        stop.set()
        worker.join(timeout=60)
        assert not worker.is_alive() and not errors, errors
        assert acked, "nothing was acknowledged before the kill"
        acked_all += acked
        pair.a.stop()
        if tampered:
            wait_until(pair.agree, "b applied what a committed before its death")
            tamper(pair)
        pair.a = pair.start(f"a{trial}").wait_ready()  # a fresh data dir: nothing local
        if tampered:  # the start found the counts apart and reconciled the ids
            assert pair.agree(), (pair.catalog_ids(), pair.milvus_ids())
            assert "reconciled Milvus" in Path(pair.a.log.name).read_text()
        wait_until(pair.agree, "catalog and Milvus agree after the restart")
        stored = set(pair.catalog_ids().values())
        lost = [sid for sid in acked_all if sid not in stored]
        assert not lost, f"acknowledged submaps lost: {lost}"
        for rep in (pair.a, pair.b):
            for sid in rng.sample(acked_all, min(4, len(acked_all))):
                top = rep.top(seed_of(sid))
                assert top["submap"]["id"] == sid and top["distance"] < 1e-3, (sid, top)
        COUNTS["milvus replica kill trials"] += 1
    print(f"{n_trials} kills, {len(acked_all)} acknowledged, 0 lost", file=sys.stderr)


def test_kill9_of_a_replica_during_ingest_loses_nothing_acknowledged(pair: Pair) -> None:
    kill_trials(pair, 1, seed=5, first=0, tampered=True)


@pytest.mark.slow
def test_kill9_of_a_replica_ten_trials(pair: Pair) -> None:
    kill_trials(pair, 10, seed=6, first=100)
