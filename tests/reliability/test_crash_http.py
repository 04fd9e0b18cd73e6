"""kill -9 the real HTTP server while a client ingests: every acknowledged submap survives.

A subprocess runs ``python -m service.cli serve`` (uvicorn) on a free loopback port. A client
thread POSTs submaps one by one and records every id answered 2xx. The server is killed with
SIGKILL at a random moment, restarted on the same data dir, and then:

- every acknowledged id (of this and all earlier trials) is there (GET 200);
- querying with its cloud finds it first, at descriptor distance < 1e-3;
- the vector index agrees with SQLite (``/v1/info`` index size == ``/v1/submaps`` total).

Frequent index checkpoints (``PCAN_INDEX__CHECKPOINT_EVERY=3``) make kills land mid-checkpoint too.
"""

from __future__ import annotations

import json
import logging
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest
from relhelpers import COUNTS, WRITE_KEY, pnv_bytes

ROOT = Path(__file__).resolve().parents[2]
READY_DEADLINE_S = 90.0
log = logging.getLogger(__name__)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cloud_seed(trial: int, i: int) -> int:
    return 100_000 + 1000 * trial + i


class Server:
    """``pcan serve`` in a subprocess on a free port; always killed by ``stop``."""

    def __init__(self, model: Path, data_dir: Path, log_path: Path) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {
            **os.environ,
            "PYTHONPATH": str(ROOT),
            "PCAN_MODEL__PATH": str(model),
            "PCAN_MODEL__THREADS": "1",
            "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
            "PCAN_INDEX__DATA_DIR": str(data_dir),
            "PCAN_INDEX__CHECKPOINT_EVERY": "3",
            "PCAN_AUTH__WRITE_KEYS": json.dumps([WRITE_KEY]),
        }
        self.log = open(log_path, "ab")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(self.port)],
            env=env,
            cwd=ROOT,
            stdout=self.log,
            stderr=subprocess.STDOUT,
        )

    def wait_ready(self) -> None:
        deadline = time.monotonic() + READY_DEADLINE_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(
                    f"server exited with {self.proc.returncode}; see {self.log.name}"
                )
            try:
                if httpx.get(f"{self.url}/readyz", timeout=2).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        raise AssertionError(f"server not ready after {READY_DEADLINE_S} s; see {self.log.name}")

    def kill9(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)
        assert self.proc.returncode == -signal.SIGKILL

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)
        self.log.close()


def ingest_until_dead(url: str, trial: int, acked: list[str], stop: threading.Event) -> None:
    """POST submaps one by one until the server stops answering; append each 2xx id."""
    headers = {"X-API-Key": WRITE_KEY}
    with httpx.Client(base_url=url, timeout=30) as client:
        i = 0
        while not stop.is_set():
            sid = f"t{trial}-{i}"
            files = {
                "file": (f"{sid}.bin", pnv_bytes(cloud_seed(trial, i)), "application/octet-stream")
            }
            try:
                r = client.post(
                    "/v1/submaps",
                    data={"id": sid, "format": "pnv-bin"},
                    files=files,
                    headers=headers,
                )
            except httpx.TransportError:
                return  # killed mid-request: this one is not acknowledged
            COUNTS["crash ingest requests"] += 1
            if 200 <= r.status_code < 300:
                acked.append(sid)
            else:
                raise AssertionError(f"ingest {sid}: {r.status_code} {r.text}")
            i += 1


def check_survivors(url: str, acked: dict[str, int]) -> list[str]:
    """Problems found: acknowledged ids lost or not found first, index and SQLite disagreeing."""
    problems = []
    with httpx.Client(base_url=url, timeout=30) as client:
        for sid, seed in acked.items():
            r = client.get(f"/v1/submaps/{sid}")
            if r.status_code != 200:
                problems.append(f"acknowledged {sid} lost: {r.status_code} {r.text}")
                continue
            files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
            r = client.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files)
            top = r.json()["matches"][0] if r.status_code == 200 else None
            if top is None or top["submap"]["id"] != sid or not top["distance"] < 1e-3:
                problems.append(f"{sid}: query with its cloud -> {r.status_code} {top}")
        total = client.get("/v1/submaps", params={"limit": 1}).json()["total"]
        size = client.get("/v1/info").json()["index"]["size"]
        if size != total or total < len(acked):
            problems.append(
                f"faiss holds {size} vectors, SQLite {total}, acknowledged {len(acked)}"
            )
    return problems


def run_trials(model: Path, tmp_path: Path, n_trials: int, seed: int) -> None:
    rng = random.Random(seed)
    data_dir = tmp_path / "data"
    log_path = tmp_path / "server.log"
    acked_all: dict[str, int] = {}
    losses = 0  # problems found after restarts (lost ids, wrong matches, index != SQLite)
    server = Server(model, data_dir, log_path)
    try:
        server.wait_ready()
        for trial in range(n_trials):
            acked: list[str] = []
            stop = threading.Event()
            errors: list[BaseException] = []

            def client(url=server.url, trial=trial, acked=acked, stop=stop, errors=errors):
                try:
                    ingest_until_dead(url, trial, acked, stop)
                except BaseException as exc:  # reported by the main thread
                    errors.append(exc)

            worker = threading.Thread(target=client, daemon=True)
            worker.start()
            time.sleep(rng.uniform(0.3, 2.5))
            server.kill9()
            stop.set()
            worker.join(timeout=60)
            assert not worker.is_alive() and not errors, errors
            acked_all.update({sid: cloud_seed(trial, int(sid.split("-")[1])) for sid in acked})
            server.stop()

            server = Server(model, data_dir, log_path)
            server.wait_ready()
            problems = check_survivors(server.url, acked_all)
            losses += len(problems)
            COUNTS["crash trials"] += 1
            msg = f"trial {trial}: {len(acked)} acknowledged, {len(acked_all)} in all"
            log.info("%s; problems: %s", msg, problems)
            print(msg, file=sys.stderr)
            assert not problems, problems
    finally:
        server.stop()
        COUNTS["crash acknowledged ids"] += len(acked_all)
        COUNTS["crash losses"] += losses
        print(f"{n_trials} trials, {len(acked_all)} acknowledged, {losses} losses", file=sys.stderr)


def test_kill9_http_server_loses_no_acknowledged_ingest(tiny_model: Path, tmp_path: Path):
    run_trials(tiny_model, tmp_path, n_trials=3, seed=1)


@pytest.mark.slow
def test_kill9_http_server_many_trials(tiny_model: Path, tmp_path: Path):
    run_trials(tiny_model, tmp_path, n_trials=20, seed=2)
