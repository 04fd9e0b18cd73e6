"""A real ``pcan serve`` replica on a PostgreSQL catalog in a subprocess (the replica and
PostgreSQL restart tests)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
from relhelpers import WRITE_KEY, pnv_bytes

ROOT = Path(__file__).resolve().parents[2]
READY_DEADLINE_S = 90.0
VISIBLE_DEADLINE_S = 15.0  # poll_s is 0.2 here; a loaded 2-core machine still gets there
H = {"X-API-Key": WRITE_KEY}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Replica:
    """``pcan serve`` on a PostgreSQL catalog in a subprocess; always killed by ``stop``."""

    def __init__(
        self, model: Path, data_dir: Path, pg_url: str, log_path: Path, **settings: str
    ) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {
            **os.environ,
            "PYTHONPATH": str(ROOT),
            "PCAN_MODEL__PATH": str(model),
            "PCAN_MODEL__THREADS": "1",
            "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
            "PCAN_INDEX__DATA_DIR": str(data_dir),
            "PCAN_INDEX__CHECKPOINT_EVERY": "4",
            "PCAN_CATALOG__URL": pg_url,
            "PCAN_CATALOG__POLL_S": "0.2",
            "PCAN_AUTH__WRITE_KEYS": json.dumps([WRITE_KEY]),
            "PCAN_API__INGEST_QUEUE": "16",
            **settings,
        }
        self.log = open(log_path, "ab")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(self.port)],
            env=env,
            cwd=ROOT,
            stdout=self.log,
            stderr=subprocess.STDOUT,
        )
        self.client = httpx.Client(base_url=self.url, timeout=30)

    def wait_ready(self) -> Replica:
        deadline = time.monotonic() + READY_DEADLINE_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"replica exited with {self.proc.returncode}: {self.log.name}")
            try:
                if self.client.get("/readyz", timeout=2).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        raise AssertionError(f"replica not ready after {READY_DEADLINE_S} s: {self.log.name}")

    def put(self, sid: str, seed: int, *, run: str = "r", create: bool = False) -> httpx.Response:
        files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
        data = {"format": "pnv-bin", "run": run}
        if create:
            return self.client.post("/v1/submaps", data={**data, "id": sid}, files=files, headers=H)
        return self.client.put(f"/v1/submaps/{sid}", data=data, files=files, headers=H)

    def top(self, seed: int) -> dict | None:
        files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
        r = self.client.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files)
        assert r.status_code == 200, r.text
        matches = r.json()["matches"]
        return matches[0] if matches else None

    def index(self) -> dict:
        return self.client.get("/v1/info").json()["index"]

    def kill9(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)

    def stop(self) -> None:
        self.client.close()
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)
        self.log.close()


def wait_until(pred, what: str, deadline_s: float = VISIBLE_DEADLINE_S) -> float:
    """Seconds until ``pred()`` held; fails after ``deadline_s``."""
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > deadline_s:
            raise AssertionError(f"not within {deadline_s} s: {what}")
        time.sleep(0.05)
    return time.monotonic() - t0


def upsert_from_both(a: Replica, b: Replica, sid: str, per_replica: int) -> list[str]:
    """``per_replica`` upserts of ``sid`` from each replica at once (two threads released
    together; A's seeds from 1000, B's from 2000, run ``<a|b>-<seed>``) -> the failed answers."""
    errors: list[str] = []
    go = threading.Barrier(2)

    def hammer(rep: Replica, name: str, base: int) -> None:
        go.wait()
        for i in range(per_replica):
            r = rep.put(sid, base + i, run=f"{name}-{base + i}")
            if r.status_code not in (200, 201):
                errors.append(f"{name}: {r.status_code} {r.text}")

    threads = [
        threading.Thread(target=hammer, args=(a, "a", 1000)),
        threading.Thread(target=hammer, args=(b, "b", 2000)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors
