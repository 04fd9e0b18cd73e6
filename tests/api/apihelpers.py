"""Helpers of the API tests: this suite's keys; the rest is ``tests/helpers.py``."""

from __future__ import annotations

import threading
from pathlib import Path

import helpers
from helpers import OXFORD, pnv_bytes, prepared_cloud
from service.settings import Settings

__all__ = [
    "OXFORD",
    "READ_KEY",
    "W",
    "WRITE_KEY",
    "make_settings",
    "pnv_bytes",
    "prepared_cloud",
    "put_submap",
    "query_top1",
]

WRITE_KEY = "test-write-key"
READ_KEY = "test-read-key"
W = {"X-API-Key": WRITE_KEY}


def make_settings(model: Path, data_dir: Path, **api) -> Settings:
    """Settings for a test app: tiny model, one thread, a write key, no read keys."""
    return helpers.make_settings(model, data_dir, write_key=WRITE_KEY, **api)


def put_submap(c, sid: str, seed: int, method: str = "POST") -> None:
    """Ingest the generated pnv-bin submap ``seed`` as ``sid`` (POST, or PUT: an upsert)."""
    files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
    data = {"format": "pnv-bin"}
    if method == "POST":
        r = c.post("/v1/submaps", data={**data, "id": sid}, files=files, headers=W)
        assert r.status_code == 201, r.text
    else:
        r = c.put(f"/v1/submaps/{sid}", data=data, files=files, headers=W)
        assert r.status_code in (200, 201), r.text


def query_top1(c, seed: int):
    """The response to a top-1 query with the generated pnv-bin cloud ``seed``."""
    files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
    return c.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files)


class GatedEngine:
    """The new engine (the real model), held before its first batch until the test opens the
    gate (``gate``); ``waiting`` is set once the rollout reached it."""

    def __init__(self, engine) -> None:
        self._engine = engine
        self.gate = threading.Event()
        self.waiting = threading.Event()

    def __getattr__(self, name):
        return getattr(self._engine, name)

    def embed(self, clouds, **kw):
        self.waiting.set()
        assert self.gate.wait(60), "the test never opened the gate"
        return self._engine.embed(clouds, **kw)
