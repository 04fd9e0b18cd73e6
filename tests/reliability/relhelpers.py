"""Helpers of the reliability tests: this suite's keys, generated-request counts and the route
table; settings, clouds and hostile tags are ``tests/helpers.py``."""

from __future__ import annotations

import os
from collections import Counter
from functools import cache
from pathlib import Path

from pydantic import SecretStr

import helpers
from helpers import ANY_CHAR, HOSTILE_TAGS, TAGS, TAGS_FIELD, TEXT, pnv_bytes, prepared_cloud
from service.settings import Settings

__all__ = [
    "ANY_CHAR", "COUNTS", "HOSTILE_TAGS", "READ_KEY", "TAGS", "TAGS_FIELD", "TEXT", "W",
    "WRITE_KEY", "WRONG_KEY", "fuzz_examples", "make_settings", "pnv_bytes", "prepared_cloud",
    "route_kind",
]  # fmt: skip

WRITE_KEY = "rel-write-key"
READ_KEY = "rel-read-key"
WRONG_KEY = "rel-wrong-key"
ADMIN_KEY = "rel-admin-key"
W = {"X-API-Key": WRITE_KEY}

# what the suite generated, by kind ("api requests", "parser inputs", ...); printed at the end
COUNTS: Counter[str] = Counter()


def fuzz_examples(default: int) -> int:
    """Examples per route / property: ``PCAN_FUZZ_EXAMPLES`` when set, else ``default``."""
    raw = os.environ.get("PCAN_FUZZ_EXAMPLES")
    return int(raw) if raw else default


def make_settings(model: Path, data_dir: Path, *, read_keys: bool = False) -> Settings:
    """Settings for a test app: tiny model, one thread, a write and an admin key, optionally a
    read key."""
    s = helpers.make_settings(
        model, data_dir, write_key=WRITE_KEY, read_key=READ_KEY if read_keys else None
    )
    s.auth.admin_keys = [SecretStr(ADMIN_KEY)]
    return s


@cache
def _rules():
    from service.api.app import route_rules

    return route_rules()


def route_kind(method: str, path: str) -> str:
    """'admin' (an admin key), 'write' (a write key), 'read' (a read key when configured) or
    'open': the
    service's own table (``service/api/auth_rules.py``)."""
    return _rules().kind(method, path) or "open"
