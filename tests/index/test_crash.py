"""kill -9 an ingesting process at a random moment: every acknowledged submap must survive.

The child opens a MapIndex, ingests submaps (one by one and in small batches, with frequent
checkpoints so kills also land mid-checkpoint) and prints each id once its call has returned.
After the kill the parent reopens the same data dir and checks that every acknowledged id is
there with its exact descriptor and that the vector store agrees with SQLite.
"""

from __future__ import annotations

import logging
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from service.index.map_index import MapIndex

D = 64
SHA = "c" * 64
ROOT = Path(__file__).resolve().parents[2]
log = logging.getLogger(__name__)

CHILD = """
import sys
import numpy as np
from service.index.map_index import MapIndex

data_dir, trial, dim, sha = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
kind = sys.argv[5]

def desc(i):
    x = np.random.default_rng([trial, i]).normal(size=dim).astype(np.float32)
    return x / np.linalg.norm(x)

idx = MapIndex(data_dir, model_sha=sha, dim=dim, kind=kind, checkpoint_every=7)
idx.open()
print("ready", flush=True)
i = 0
while True:
    if i % 5 == 4:
        batch = [{"id": f"t{trial}-{j}", "descriptor": desc(j), "northing": float(j),
                  "easting": 0.0} for j in range(i, i + 3)]
        idx.add_many(batch)
        print("\\n".join(b["id"] for b in batch), flush=True)
        i += 3
    else:
        idx.add(id=f"t{trial}-{i}", descriptor=desc(i), northing=float(i), easting=0.0)
        print(f"t{trial}-{i}", flush=True)
        i += 1
    if i % 11 == 0:
        print(f"deleting t{trial}-{i - 11}", flush=True)
        idx.delete(f"t{trial}-{i - 11}")
        print(f"deleted t{trial}-{i - 11}", flush=True)
"""


def descriptor(trial: int, i: int) -> np.ndarray:
    x = np.random.default_rng([trial, i]).normal(size=D).astype(np.float32)
    return x / np.linalg.norm(x)


def run_and_kill(
    data_dir: Path, trial: int, rng: random.Random, kind: str = "flat"
) -> tuple[list[str], set[str], set[str]]:
    """Start the child, kill -9 it after a random delay.

    Returns (acknowledged ids, acknowledged deletes, deletes in flight at the kill).
    """
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(data_dir), str(trial), str(D), SHA, kind],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert first.strip() == "ready", proc.stderr.read() if proc.stderr else first
        time.sleep(rng.uniform(0.05, 0.6))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        lines = proc.stdout.read().splitlines()  # what the child printed before it died
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    deleting = {line.split()[1] for line in lines if line.startswith("deleting ")}
    deleted = {line.split()[1] for line in lines if line.startswith("deleted ")}
    acked = [line for line in lines if line.startswith("t")]
    return acked, deleted, deleting - deleted


def check_trials(tmp_path: Path, n_trials: int, seed: int, kind: str = "flat") -> None:
    rng = random.Random(seed)
    data_dir = tmp_path / "data"
    surviving: dict[str, np.ndarray] = {}  # acknowledged and not acknowledged-deleted
    gone: set[str] = set()
    for trial in range(n_trials):
        acked, deleted, in_flight = run_and_kill(data_dir, trial, rng, kind)
        assert acked, "the child acknowledged nothing before the kill"
        for sid in acked:
            surviving[sid] = descriptor(trial, int(sid.split("-")[1]))
        for sid in deleted | in_flight:  # an unacknowledged delete may or may not have landed
            surviving.pop(sid, None)
        gone |= deleted

        idx = MapIndex(data_dir, model_sha=SHA, dim=D, kind=kind)
        idx.open()
        log.info(
            "trial %d: %d acknowledged, %d deletes (%d in flight); reopened via %s, %d submaps",
            trial,
            len(acked),
            len(deleted),
            len(in_flight),
            idx.opened_from,
            idx.count(),
        )
        try:
            # every acknowledged id is there, with its exact descriptor
            for sid, desc in surviving.items():
                rec = idx.get(sid, with_descriptor=True)
                np.testing.assert_array_equal(rec.descriptor, desc)
            records, total = idx.list(limit=10**6)
            assert not gone & {r.id for r in records}
            # the store agrees with SQLite: the same int ids, and search finds each submap
            np.testing.assert_array_equal(idx._store.ids(), sorted(r.int_id for r in records))
            ids = [r.id for r in records]
            descs = np.stack([idx.get(s, with_descriptor=True).descriptor for s in ids])
            for sid, res in zip(ids, idx.search(descs, 1), strict=True):
                assert res[0][0].id == sid and res[0][1] < 1e-3
        finally:
            idx.close() if trial % 2 else _abandon(idx)  # alternate clean and dirty shutdowns


def _abandon(idx: MapIndex) -> None:
    idx.catalog.close()
    idx._catalog = None
    idx._store = None


@pytest.mark.parametrize("kind", ["flat", "ivf"])
def test_kill9_loses_no_acknowledged_ingest(tmp_path: Path, kind: str) -> None:
    check_trials(tmp_path, n_trials=4, seed=1, kind=kind)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["flat", "hnsw", "ivf"])
def test_kill9_many_trials(tmp_path: Path, kind: str) -> None:
    check_trials(tmp_path, n_trials=20, seed=2, kind=kind)
