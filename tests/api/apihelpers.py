"""Helpers of the API tests: this suite's keys; the rest is ``tests/helpers.py``."""

from __future__ import annotations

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
