"""Two real ``pcan serve`` replicas on one PostgreSQL database, each with its own data dir and
faiss index kept current by tailing the catalog's change log.

- a write on one replica is found by queries on the other within a bounded time;
- concurrent upserts of one id through both replicas end in one record, and both replicas'
  vectors agree with it;
- kill -9 of a replica during HTTP ingest: every acknowledged submap is on the surviving replica
  and on the restarted one, whose index agrees with the catalog.
"""

from __future__ import annotations

import random
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest
from relhelpers import COUNTS
from replicahelpers import H, Replica, upsert_from_both, wait_until


@pytest.fixture
def replicas(tiny_model: Path, tmp_path: Path, pg_url: str):
    started: list[Replica] = []

    def start(name: str) -> Replica:
        r = Replica(tiny_model, tmp_path / name, pg_url, tmp_path / f"{name}.log")
        started.append(r)
        return r

    yield start
    for r in started:
        r.stop()


def in_sync(*reps: Replica) -> bool:
    """Every replica's vectors reflect the catalog's latest generation."""
    idx = [r.index() for r in reps]
    gen = idx[0]["generation"]
    return all(i["applied_generation"] == gen and i["size"] == i["count"] for i in idx)


def test_write_on_one_replica_is_found_on_the_other(replicas) -> None:
    a = replicas("a")
    b = replicas("b")
    a.wait_ready()
    b.wait_ready()
    assert a.put("x1", 11, create=True).status_code == 201
    delay = wait_until(lambda: (b.top(11) or {}).get("submap", {}).get("id") == "x1", "x1 on b")
    top = b.top(11)
    assert top["distance"] < 1e-3 and b.client.get("/v1/submaps/x1").status_code == 200
    print(f"write on a -> found by a query on b after {delay:.2f} s", file=sys.stderr)
    # the other way round, and a delete
    assert b.put("x2", 12, create=True).status_code == 201
    assert a.put("x2", 12, create=True).status_code == 409  # one catalog
    assert b.client.delete("/v1/submaps/x1", headers=H).status_code == 204
    wait_until(lambda: (a.top(11) or {}).get("submap", {}).get("id") != "x1", "x1 gone on a")
    wait_until(lambda: in_sync(a, b), "both replicas at the catalog's generation")
    assert a.index()["size"] == b.index()["size"] == 1


def test_concurrent_upserts_of_one_id_end_in_one_record(replicas) -> None:
    a = replicas("a")
    b = replicas("b")
    a.wait_ready()
    b.wait_ready()
    errors = upsert_from_both(a, b, "same", 8)
    assert not errors, errors
    wait_until(lambda: in_sync(a, b), "both replicas at the catalog's generation")
    recs = [r.client.get("/v1/submaps/same").json() for r in (a, b)]
    assert recs[0] == recs[1]
    winner = int(recs[0]["run"].split("-")[1])
    for rep in (a, b):
        idx = rep.index()
        assert idx["count"] == idx["size"] == 1, idx
        top = rep.top(winner)
        assert top["submap"]["id"] == "same" and top["distance"] < 1e-3, top
        assert top["submap"]["run"] == recs[0]["run"]


def ingest_until_dead(rep: Replica, trial: int, acked: list[str], stop: threading.Event) -> None:
    i = 0
    while not stop.is_set():
        sid = f"k{trial}-{i}"
        try:
            r = rep.put(sid, 50_000 + 100 * trial + i, create=True)
        except httpx.TransportError:
            return  # killed mid-request: not acknowledged
        COUNTS["replica ingest requests"] += 1
        if r.status_code != 201:
            raise AssertionError(f"{sid}: {r.status_code} {r.text}")
        acked.append(sid)
        i += 1


def test_kill9_of_a_replica_during_ingest_loses_nothing_acknowledged(replicas) -> None:
    kill_trials(replicas, 3, seed=3)


@pytest.mark.slow
def test_kill9_of_a_replica_ten_trials(replicas) -> None:
    kill_trials(replicas, 10, seed=4)


def kill_trials(replicas, n_trials: int, seed: int) -> None:
    rng = random.Random(seed)
    a = replicas("a")
    b = replicas("b")
    a.wait_ready()
    b.wait_ready()
    acked_all: dict[str, int] = {}
    for trial in range(n_trials):
        acked: list[str] = []
        stop = threading.Event()
        errors: list[BaseException] = []

        def client(rep=a, trial=trial, acked=acked, stop=stop, errors=errors) -> None:
            try:
                ingest_until_dead(rep, trial, acked, stop)
            except BaseException as exc:
                errors.append(exc)

        worker = threading.Thread(target=client, daemon=True)
        worker.start()
        time.sleep(rng.uniform(0.5, 2.0))
        a.kill9()
        stop.set()
        worker.join(timeout=60)
        assert not worker.is_alive() and not errors, errors
        assert acked, "nothing was acknowledged before the kill"
        acked_all.update({sid: 50_000 + 100 * trial + int(sid.split("-")[1]) for sid in acked})
        a.stop()
        # the surviving replica has every acknowledged write
        wait_until(lambda: b.index()["size"] >= len(acked_all), "acknowledged writes on b")
        a = replicas("a").wait_ready()  # same data dir: checkpoint + replay of the log
        wait_until(lambda a=a: in_sync(a, b), "both replicas at the catalog's generation")
        for rep in (a, b):
            idx = rep.index()
            assert idx["size"] == idx["count"] >= len(acked_all), idx
            for sid in rng.sample(sorted(acked_all), min(6, len(acked_all))):
                top = rep.top(acked_all[sid])
                assert top["submap"]["id"] == sid and top["distance"] < 1e-3, (sid, top)
        for sid in acked_all:
            assert b.client.get(f"/v1/submaps/{sid}").status_code == 200, sid
        COUNTS["replica kill trials"] += 1
    print(f"{n_trials} replica kills, {len(acked_all)} acknowledged, 0 lost", file=sys.stderr)
