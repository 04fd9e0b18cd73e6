"""A throw-away PostgreSQL database per test: the real server of the development and CI machines
(``PCAN_TEST_POSTGRES``, default ``postgresql://postgres@127.0.0.1:5432/postgres``).

When no server answers, the PostgreSQL tests fail with a message that says so; they are skipped
only when ``PCAN_TEST_NO_POSTGRES=1`` asks for it (CI never sets it).
"""

from __future__ import annotations

import glob
import os
import secrets
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psycopg
import pytest
from psycopg import sql

ADMIN_URL = os.environ.get("PCAN_TEST_POSTGRES", "postgresql://postgres@127.0.0.1:5432/postgres")


def _admin() -> psycopg.Connection:
    try:
        return psycopg.connect(ADMIN_URL, autocommit=True, connect_timeout=5)
    except psycopg.OperationalError as exc:
        if os.environ.get("PCAN_TEST_NO_POSTGRES") == "1":
            pytest.skip("PostgreSQL tests skipped on purpose (PCAN_TEST_NO_POSTGRES=1)")
        pytest.fail(
            f"PostgreSQL is not reachable at {ADMIN_URL} ({str(exc).strip()}). These tests need "
            "a real server: start one, point PCAN_TEST_POSTGRES at it, or set "
            "PCAN_TEST_NO_POSTGRES=1 to skip them on purpose.",
            pytrace=False,
        )


def database_url(name: str) -> str:
    """The admin URL with its database replaced by ``name``."""
    base, _, _ = ADMIN_URL.rpartition("/")
    return f"{base}/{name}"


@contextmanager
def temp_database() -> Iterator[str]:
    """Create ``pcan_test_<random>``, yield its URL, drop it (connections included) after."""
    name = f"pcan_test_{secrets.token_hex(6)}"
    with _admin() as conn:
        conn.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
    try:
        yield database_url(name)
    finally:
        with _admin() as conn:
            conn.execute(
                sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name))
            )


@contextmanager
def outage(url: str) -> Iterator[None]:
    """The database refuses connections and loses the open ones until the block ends."""
    name = url.rpartition("/")[2]
    ident = sql.Identifier(name)
    with _admin() as conn:
        conn.execute(sql.SQL("ALTER DATABASE {} ALLOW_CONNECTIONS false").format(ident))
        conn.execute(
            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity"
            " WHERE datname = %s AND pid <> pg_backend_pid()",
            (name,),
        )
    try:
        yield
    finally:
        with _admin() as conn:
            conn.execute(sql.SQL("ALTER DATABASE {} ALLOW_CONNECTIONS true").format(ident))


class PrivateServer:
    """A PostgreSQL server of its own (initdb in a temporary directory, a free port), for tests
    that stop or crash the server; the shared one on 5432 is never restarted by a test."""

    def __init__(self, port: int) -> None:
        bins = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
        found = shutil.which("initdb") or (bins[-1] if bins else None)
        if found is None:
            if os.environ.get("PCAN_TEST_NO_POSTGRES") == "1":
                pytest.skip("PostgreSQL tests skipped on purpose (PCAN_TEST_NO_POSTGRES=1)")
            pytest.fail(
                "PostgreSQL server binaries (initdb, pg_ctl) not found: install the "
                "postgresql package, or set PCAN_TEST_NO_POSTGRES=1 to skip on purpose",
                pytrace=False,
            )
        self.bin = Path(found).parent
        self.port = port
        self.root = Path(tempfile.mkdtemp(prefix="pcan-pg-"))
        self.data = self.root / "data"
        self.url = f"postgresql://postgres@127.0.0.1:{port}/postgres"
        if os.geteuid() == 0:  # initdb refuses root: run the server as the postgres user
            shutil.chown(self.root, "postgres")
        self._run("initdb", "-D", str(self.data), "-A", "trust", "-U", "postgres", "--no-sync")

    def _run(self, tool: str, *args: str) -> None:
        cmd = [str(self.bin / tool), *args]
        if os.geteuid() == 0:
            cmd = ["runuser", "-u", "postgres", "--", *cmd]
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)

    def _ctl(self, action: str, *extra: str) -> None:
        opts = f"-p {self.port} -k {self.root} -c listen_addresses=127.0.0.1"
        log = str(self.root / "server.log")
        self._run("pg_ctl", "-D", str(self.data), "-l", log, "-o", opts, "-w", *extra, action)

    def start(self) -> None:
        self._ctl("start")

    def restart(self) -> None:
        """A crash-like restart: ``-m immediate`` (no shutdown checkpoint, recovery at start)."""
        self._ctl("restart", "-m", "immediate")

    def stop(self) -> None:
        try:
            self._ctl("stop", "-m", "immediate")
        finally:
            shutil.rmtree(self.root, ignore_errors=True)
