"""Puts ``tests/`` on ``sys.path`` (pytest's rootdir conftest), so every suite imports the shared
``helpers`` module (``tests/helpers.py``). Also the ``pg_url`` fixture (``tests/pghelpers.py``),
the session's ``tiny_model`` (every suite's one exported test model),
and, under ``CI``, a start that fails when ../shared/data is missing."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest


def pytest_sessionstart(session: pytest.Session) -> None:
    """In CI the real data must be there: about 20 tests skip without ../shared/data, which would
    otherwise pass CI silently (the PostgreSQL tests already fail loudly)."""
    from service.paths import KITTI_ODOMETRY, OXFORD_DH3D

    if os.environ.get("CI"):
        missing = [str(p) for p in (OXFORD_DH3D, KITTI_ODOMETRY) if not p.is_dir()]
        if missing:
            pytest.exit(f"CI: the shared real data is missing: {missing}", returncode=1)


@pytest.fixture
def pg_url() -> Iterator[str]:
    """URL of a fresh PostgreSQL database, dropped after the test (fails if none is reachable)."""
    from pghelpers import temp_database

    with temp_database() as url:
        yield url


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory) -> Path:
    """A small randomly initialised PCAN (BN given real statistics), exported with parity."""
    from support.tiny import export_tiny_model

    return export_tiny_model(tmp_path_factory.mktemp("tiny_model"), seed=0)
