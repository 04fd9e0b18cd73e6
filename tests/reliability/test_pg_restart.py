"""PostgreSQL restarted (crash-like, ``pg_ctl restart -m immediate``) under HTTP ingest: clean
503 storage-unavailable answers while it is down (never a 500), then recovery by itself, and
nothing acknowledged is lost. The server here is a private one (initdb in a temporary dir), so
the shared server of the machine is never restarted."""

from __future__ import annotations

import socket
import sys
import threading
from collections import Counter
from pathlib import Path

import httpx
import pytest
from relhelpers import COUNTS
from replicahelpers import Replica, wait_until

from pghelpers import PrivateServer


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server():
    s = PrivateServer(free_port())
    s.start()
    yield s
    s.stop()


def test_postgres_restart_under_ingest(tiny_model: Path, tmp_path: Path, server) -> None:
    rep = Replica(
        tiny_model, tmp_path / "a", server.url, tmp_path / "a.log", PCAN_CATALOG__TIMEOUT_S="1"
    )
    statuses: Counter[str] = Counter()
    acked: dict[str, int] = {}
    stop = threading.Event()
    errors: list[str] = []

    def ingest() -> None:
        i = 0
        while not stop.is_set():
            sid = f"p{i}"
            try:
                r = rep.put(sid, 70_000 + i, create=True)
            except httpx.TransportError as exc:
                errors.append(f"{sid}: {exc!r}")
                return
            if r.status_code == 201:
                acked[sid] = 70_000 + i
            elif r.status_code == 503 and r.json().get("type") == "storage-unavailable":
                pass  # the outcome of a write cut at COMMIT is unknown: not acknowledged
            else:
                errors.append(f"{sid}: {r.status_code} {r.text[:200]}")
            statuses[str(r.status_code)] += 1
            i += 1

    try:
        rep.wait_ready()
        worker = threading.Thread(target=ingest, daemon=True)
        worker.start()
        wait_until(lambda: len(acked) >= 3, "first writes", deadline_s=60)
        for _ in range(2):
            before = statuses["503"]
            server.restart()
            n = len(acked)
            wait_until(lambda n=n: len(acked) >= n + 3, "writes after the restart", 60)
            print(f"restart: 503s {statuses['503'] - before}", file=sys.stderr)
        stop.set()
        worker.join(timeout=60)
        assert not errors, errors
        assert set(statuses) <= {"201", "503"}, statuses
        wait_until(lambda: rep.client.get("/readyz").json()["status"] == "ready", "ready", 30)
        idx = rep.index()
        assert idx["size"] == idx["count"] >= len(acked), idx
        for sid in acked:
            assert rep.client.get(f"/v1/submaps/{sid}").status_code == 200, sid
        last = max(acked, key=lambda s: int(s[1:]))
        top = rep.top(acked[last])
        assert top["submap"]["id"] == last and top["distance"] < 1e-3
        COUNTS["pg restarts"] += 2
        COUNTS["pg restart 503s"] += statuses["503"]
        print(f"2 restarts: {dict(statuses)}, {len(acked)} acknowledged, 0 lost", file=sys.stderr)
    finally:
        stop.set()
        rep.stop()
