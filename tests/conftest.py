"""Puts ``tests/`` on ``sys.path`` (pytest's rootdir conftest), so every suite imports the shared
``helpers`` module (``tests/helpers.py``). Also the ``pg_url`` fixture (``tests/pghelpers.py``)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture
def pg_url() -> Iterator[str]:
    """URL of a fresh PostgreSQL database, dropped after the test (fails if none is reachable)."""
    from pghelpers import temp_database

    with temp_database() as url:
        yield url
