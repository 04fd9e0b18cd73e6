"""Helpers of the API tests: this suite's keys; the rest is ``tests/helpers.py``."""

from __future__ import annotations

import threading
from pathlib import Path

import helpers
from helpers import OXFORD, pnv_bytes, prepared_cloud
from service.settings import Settings

__all__ = ["OXFORD", "READ_KEY", "W", "WRITE_KEY", "make_settings", "pnv_bytes", "prepared_cloud"]

WRITE_KEY = "test-write-key"
READ_KEY = "test-read-key"
W = {"X-API-Key": WRITE_KEY}


def make_settings(model: Path, data_dir: Path, **api) -> Settings:
    """Settings for a test app: tiny model, one thread, a write key, no read keys."""
    return helpers.make_settings(model, data_dir, write_key=WRITE_KEY, **api)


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
