"""SQLite catalog of map submaps: the source of truth for ids, metadata, descriptors and clouds.

Every mutation appends to a ``changes`` log (``seq`` is AUTOINCREMENT, so it never goes back). The
highest ``seq`` handed out is the catalog *generation*; the derived vector store records the
generation it reflects, and start-up replays the log after it.
"""

from __future__ import annotations

import json
import logging
import sqlite3
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from service.errors import (
    ModelMismatch,
    StorageUnavailable,
)
from service.index.catalog.base import (
    DEFAULT_MAP,
    INSERT_SUBMAP,
    RECORD_COLS,
    CatalogBase,
    SubmapRecord,
)
from service.index.filters import Filters

log = logging.getLogger(__name__)

# 2: clouds.metric (verification); 3: named maps; 4: submap poses and map frames; 5: clouds
# quantised and compressed (service/index/catalog/clouds.py; no DDL: raw float32 rows still read,
# and code that reads only float32 refuses the catalog). Older ones migrate on open
SCHEMA_VERSION = 5


_IN_CHUNK = 500  # ids per "IN (...)" query, well under SQLite's variable limit


# SQLite result codes that mean the storage failed, not the request or the code: the API answers
# 503 storage-unavailable for them. The reasons are short and name no path (the log has those).
_STORAGE_FAILURES = {
    sqlite3.SQLITE_READONLY: "the database is read-only",
    sqlite3.SQLITE_FULL: "the disk is full",
    sqlite3.SQLITE_IOERR: "disk I/O error",
    sqlite3.SQLITE_BUSY: "the database stayed locked by another writer",
    sqlite3.SQLITE_LOCKED: "the database is locked",
    sqlite3.SQLITE_CANTOPEN: "the database file cannot be opened",
    sqlite3.SQLITE_PERM: "permission denied",
    sqlite3.SQLITE_CORRUPT: "the database file is corrupt",
    sqlite3.SQLITE_NOTADB: "the database file is not a database",
    sqlite3.SQLITE_PROTOCOL: "database locking failed",
}


_BUSY_TIMEOUT_MS = 30_000


_PROBE_BUSY_TIMEOUT_MS = 200  # a readiness probe must not wait out another writer


_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS submaps (
    int_id     INTEGER PRIMARY KEY AUTOINCREMENT,
    id         TEXT NOT NULL UNIQUE,
    northing   REAL,
    easting    REAL,
    lat        REAL,
    lon        REAL,
    run        TEXT,
    timestamp  TEXT,
    tags       TEXT NOT NULL DEFAULT '{}',
    model_sha  TEXT NOT NULL,
    created_at REAL NOT NULL,
    updated_at REAL NOT NULL,
    has_cloud  INTEGER NOT NULL DEFAULT 0,
    descriptor BLOB NOT NULL,
    map        TEXT NOT NULL DEFAULT 'default',
    pose       TEXT
);
CREATE TABLE IF NOT EXISTS maps (
    name        TEXT PRIMARY KEY,
    description TEXT NOT NULL DEFAULT '',
    created_at  REAL NOT NULL,
    frame       TEXT NOT NULL DEFAULT 'unspecified'
);
CREATE INDEX IF NOT EXISTS submaps_position ON submaps (northing, easting);
CREATE INDEX IF NOT EXISTS submaps_run ON submaps (run);
CREATE INDEX IF NOT EXISTS submaps_model ON submaps (model_sha);
CREATE INDEX IF NOT EXISTS submaps_map_run ON submaps (map, run);
CREATE TABLE IF NOT EXISTS clouds (
    int_id   INTEGER PRIMARY KEY REFERENCES submaps (int_id) ON DELETE CASCADE,
    n_points INTEGER NOT NULL,
    cloud    BLOB NOT NULL,
    metric   BLOB
);
CREATE TABLE IF NOT EXISTS changes (
    seq    INTEGER PRIMARY KEY AUTOINCREMENT,
    op     TEXT NOT NULL CHECK (op IN ('add', 'remove')),
    int_id INTEGER NOT NULL
);
"""


class Catalog(CatalogBase):
    """Thread-safe SQLite catalog (one connection, WAL, synchronous=FULL, guarded by an RLock)."""

    def __init__(self, path: str | Path, *, descriptor_dim: int = 256) -> None:
        if descriptor_dim <= 0:
            raise ValueError(f"descriptor_dim must be positive, got {descriptor_dim}")
        self.path = Path(path)
        self.dim = int(descriptor_dim)
        self._lock = threading.RLock()  # guards the writer connection
        self._local = threading.local()
        self._readers: list[sqlite3.Connection] = []
        # why the last write transaction failed for a storage reason; None once one commits again
        self.write_error: str | None = None
        self.write_error_at = 0.0  # time.monotonic() of that failure
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._conn: sqlite3.Connection | None = sqlite3.connect(
            str(self.path),
            isolation_level=None,
            check_same_thread=False,
            timeout=_BUSY_TIMEOUT_MS / 1000,
        )
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute("PRAGMA foreign_keys=ON")
        with self._write() as cur:
            self._migrate(cur)
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    cur.execute(stmt)
            self._init_meta(cur)
            cur.execute(
                "INSERT OR IGNORE INTO maps (name, description, created_at) VALUES (?, ?, ?)",
                (DEFAULT_MAP, "the map of the routes without /maps/{map}", time.time()),
            )

    # --- lifecycle --------------------------------------------------------------------------------
    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._lock:
            for conn in self._readers:
                conn.close()
            self._readers.clear()
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    @staticmethod
    def _migrate(cur: sqlite3.Cursor) -> None:
        """Columns added by later schemas, on a catalog written by an earlier one (idempotent;
        the version row is set by _init_meta)."""
        tables = {r[0] for r in cur.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "submaps" not in tables:
            return  # a new catalog
        clouds = {r[1] for r in cur.execute("PRAGMA table_info(clouds)")}
        if "metric" not in clouds:  # schema 1 -> 2: rows keep NULL ("unknown" to verification)
            cur.execute("ALTER TABLE clouds ADD COLUMN metric BLOB")
        submaps = {r[1] for r in cur.execute("PRAGMA table_info(submaps)")}
        if "map" not in submaps:  # schema 2 -> 3: every existing submap is in the default map
            cur.execute("ALTER TABLE submaps ADD COLUMN map TEXT NOT NULL DEFAULT 'default'")
        if "pose" not in submaps:  # schema 3 -> 4: poses unknown, frames unspecified
            cur.execute("ALTER TABLE submaps ADD COLUMN pose TEXT")
        maps = {r[1] for r in cur.execute("PRAGMA table_info(maps)")}
        if maps and "frame" not in maps:
            cur.execute("ALTER TABLE maps ADD COLUMN frame TEXT NOT NULL DEFAULT 'unspecified'")

    def _init_meta(self, cur: sqlite3.Cursor) -> None:
        row = cur.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        if row is None:
            cur.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            cur.execute("INSERT INTO meta VALUES ('catalog_uuid', ?)", (uuid.uuid4().hex,))
        elif int(row[0]) < SCHEMA_VERSION:  # columns added by _migrate
            cur.execute(
                "UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),)
            )
        elif int(row[0]) != SCHEMA_VERSION:
            raise RuntimeError(
                f"{self.path}: catalog schema version {row[0]}, this code reads {SCHEMA_VERSION}"
            )
        row = cur.execute("SELECT value FROM meta WHERE key = 'descriptor_dim'").fetchone()
        if row is not None and int(row[0]) != self.dim:
            n = cur.execute("SELECT COUNT(*) FROM submaps").fetchone()[0]
            if n:
                raise ModelMismatch(
                    f"{self.path} holds {n} descriptors of dim {row[0]}, but dim {self.dim} "
                    "was configured; configure the matching model or run `pcan reindex`",
                    field="descriptor_dim",
                )
        cur.execute("INSERT OR REPLACE INTO meta VALUES ('descriptor_dim', ?)", (str(self.dim),))

    def _reader(self) -> sqlite3.Connection:
        """This thread's read-only connection (WAL readers never wait for the writer)."""
        conn: sqlite3.Connection | None = getattr(self._local, "conn", None)
        if conn is None:
            with self._lock:
                if self._conn is None:
                    raise RuntimeError(f"catalog {self.path} is closed")
                conn = sqlite3.connect(
                    str(self.path), isolation_level=None, check_same_thread=False, timeout=30.0
                )
                conn.execute("PRAGMA query_only=ON")
                self._readers.append(conn)
            self._local.conn = conn
        return conn

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Cursor]:
        if self._conn is None:
            raise RuntimeError(f"catalog {self.path} is closed")
        try:
            yield self._reader().cursor()
        except sqlite3.Error as exc:
            reason = self._storage_reason(exc, "read")
            if reason is None:
                raise
            raise StorageUnavailable(f"the map catalog cannot be read: {reason}") from exc

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Cursor]:
        """One IMMEDIATE transaction: committed on success, rolled back on any exception.

        Storage failures (read-only, disk full, I/O error, lock timeout), at BEGIN, in a statement
        or at COMMIT, raise StorageUnavailable; nothing of the transaction is then stored.
        """
        with self._lock:
            conn = self._conn
            if conn is None:
                raise RuntimeError(f"catalog {self.path} is closed")
            try:
                cur = conn.cursor()
                cur.execute("BEGIN IMMEDIATE")
                try:
                    yield cur
                    cur.execute("COMMIT")  # inside the try: a failed COMMIT is rolled back too
                except BaseException:
                    self._rollback(conn)
                    raise
            except sqlite3.Error as exc:
                reason = self._storage_reason(exc, "write")
                if reason is None:
                    raise
                self.write_error, self.write_error_at = reason, time.monotonic()
                raise StorageUnavailable(
                    f"the map catalog cannot be written: {reason}; reads still work, "
                    "retry the write later"
                ) from exc
            self.write_error = None

    @staticmethod
    def _rollback(conn: sqlite3.Connection) -> None:
        """Roll back what is still open, keeping the original error in flight."""
        # SQLite rolls back by itself after some failures (disk full, I/O error): a second
        # ROLLBACK would then raise "no transaction is active" and hide the real cause.
        if not conn.in_transaction:
            return
        try:
            conn.execute("ROLLBACK")
        except sqlite3.Error:
            log.exception("rollback failed")

    def _storage_reason(self, exc: sqlite3.Error, what: str) -> str | None:
        """Short reason of an SQLite storage failure (logged with the path), None for others."""
        code = getattr(exc, "sqlite_errorcode", None)
        reason = None if code is None else _STORAGE_FAILURES.get(code & 0xFF)
        if reason is not None:
            name = getattr(exc, "sqlite_errorname", code)
            log.error("catalog %s failed on %s: %s (%s)", what, self.path, exc, name)
        return reason

    def probe_write(self) -> bool:
        """Try a tiny write transaction; True (and ``write_error`` cleared) if writes work again.

        Meant for readiness checks: it neither waits for a writer of this process nor long for
        another process's, and changes only a meta row (no change-log entry).
        """
        conn = self._conn
        if conn is None or not self._lock.acquire(blocking=False):
            return self.write_error is None
        try:
            conn.execute(f"PRAGMA busy_timeout={_PROBE_BUSY_TIMEOUT_MS}")
            try:
                with self._write() as cur:
                    now = repr(time.time())
                    cur.execute("INSERT OR REPLACE INTO meta VALUES ('write_probe', ?)", (now,))
            finally:
                conn.execute(f"PRAGMA busy_timeout={_BUSY_TIMEOUT_MS}")
        except StorageUnavailable:
            return False
        finally:
            self._lock.release()
        return True

    # --- writes -----------------------------------------------------------------------------------
    def _tags_param(self, tags: dict[str, str]) -> Any:
        return json.dumps(tags, sort_keys=True)  # JSON text (PostgreSQL: jsonb)

    def _insert_submap(self, cur: Any, params: tuple) -> int:
        cur.execute(INSERT_SUBMAP, params)
        return int(cur.lastrowid)

    def delete_where(self, where: Filters) -> int:
        """Delete every submap matching ``where`` in one transaction; how many."""
        sql, params = where.sql()
        with self._write() as cur:
            ids = [int(r[0]) for r in cur.execute(f"SELECT int_id FROM submaps{sql}", params)]
            for int_id in ids:
                self._delete_row(cur, int_id)
        return len(ids)

    # --- maps -------------------------------------------------------------------------------------
    def delete_map(self, name: str) -> int:
        """Delete a map and all its submaps in one transaction; how many submaps went."""
        self._check_deletable_map(name)
        with self._write() as cur:
            self._require_map(cur, name)
            ids = [
                int(r[0]) for r in cur.execute("SELECT int_id FROM submaps WHERE map = ?", (name,))
            ]
            for int_id in ids:
                self._delete_row(cur, int_id)
            cur.execute("DELETE FROM maps WHERE name = ?", (name,))
        return len(ids)

    def move_to_map(self, where: Filters, dest: str, *, drop_tag: str | None = None) -> int:
        """Move every submap matching ``where`` into map ``dest`` (and drop tag ``drop_tag``) in
        one transaction; how many. Each moved row is logged as remove + add, so a vector index
        that keeps the map beside the vector re-reads it from the change log."""
        sql, params = where.sql()
        with self._write() as cur:
            self._require_map(cur, dest)
            ids = [int(r[0]) for r in cur.execute(f"SELECT int_id FROM submaps{sql}", params)]
            for int_id in ids:
                cur.execute("UPDATE submaps SET map = ? WHERE int_id = ?", (dest, int_id))
                if drop_tag is not None:
                    cur.execute(
                        "UPDATE submaps SET tags = json_remove(tags, ?) WHERE int_id = ?",
                        ("$." + json.dumps(drop_tag), int_id),
                    )
                cur.executemany(
                    "INSERT INTO changes (op, int_id) VALUES (?, ?)",
                    [("remove", int_id), ("add", int_id)],
                )
        return len(ids)

    def prune_changes(self, through: int) -> int:
        """Drop change-log entries with ``seq <= through`` (a checkpoint covers them)."""
        with self._write() as cur:
            cur.execute("DELETE FROM changes WHERE seq <= ?", (int(through),))
            n = cur.rowcount
            prev = self._meta(cur, "changes_pruned_through")
            if prev is None or int(prev) < through:
                cur.execute(
                    "INSERT OR REPLACE INTO meta VALUES ('changes_pruned_through', ?)",
                    (str(int(through)),),
                )
        return n

    # --- reads ------------------------------------------------------------------------------------
    def existing(self, ids: Sequence[str]) -> set[str]:
        """Which of ``ids`` are stored: one query for the whole set (SQLite's json_each)."""
        wanted = sorted({str(i) for i in ids})
        if not wanted:
            return set()
        with self._read() as cur:
            sql = "SELECT id FROM submaps WHERE id IN (SELECT value FROM json_each(?))"
            return {row[0] for row in cur.execute(sql, (json.dumps(wanted),))}

    def get_by_int_ids(
        self, int_ids: Sequence[int] | NDArray[np.int64], *, with_descriptor: bool = False
    ) -> dict[int, SubmapRecord]:
        """Records keyed by int id; ids that do not exist are left out."""
        wanted = sorted({int(i) for i in int_ids if int(i) >= 0})
        cols = RECORD_COLS + (", descriptor" if with_descriptor else "")
        out: dict[int, SubmapRecord] = {}
        with self._read() as cur:
            for start in range(0, len(wanted), _IN_CHUNK):
                chunk = wanted[start : start + _IN_CHUNK]
                marks = ",".join("?" * len(chunk))
                sql = f"SELECT {cols} FROM submaps WHERE int_id IN ({marks})"
                for row in cur.execute(sql, chunk):
                    rec = self._record(row)
                    out[rec.int_id] = rec
        return out

    def snapshot(self) -> tuple[int, NDArray[np.int64], NDArray[np.float32]]:
        """(generation, int ids (n,), descriptors (n, D)) read in one consistent transaction."""
        with self._read() as cur:
            cur.execute("BEGIN")
            try:
                row = cur.execute(
                    "SELECT seq FROM sqlite_sequence WHERE name = 'changes'"
                ).fetchone()
                rows = cur.execute(
                    "SELECT int_id, descriptor FROM submaps ORDER BY int_id"
                ).fetchall()
            finally:
                cur.execute("COMMIT")
        generation = int(row[0]) if row else 0
        ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
        blob = b"".join(r[1] for r in rows)
        desc = np.frombuffer(blob, dtype=np.float32).reshape(len(rows), self.dim)
        return generation, ids, desc

    def clouds_for(self, int_ids: Sequence[int]) -> dict[int, NDArray[np.float32]]:
        """Stored clouds (N, 3) keyed by int id; ids without a cloud are left out."""
        wanted = [int(i) for i in int_ids]
        rows: list[Any] = []
        with self._read() as cur:
            for start in range(0, len(wanted), _IN_CHUNK):
                chunk = wanted[start : start + _IN_CHUNK]
                marks = ",".join("?" * len(chunk))
                sql = f"SELECT int_id, n_points, cloud FROM clouds WHERE int_id IN ({marks})"
                rows.extend(cur.execute(sql, chunk))
        return self._decoded_clouds(rows)

    def metric_clouds_for(
        self, int_ids: Sequence[int], *, damaged: list[int] | None = None
    ) -> dict[int, NDArray[np.float32]]:
        """Metric clouds (N, 3), metres in each submap's own frame, keyed by int id; ids without
        one (no cloud stored, a pass-through cloud, or written before schema 2) are left out, and
        so is one whose blob cannot be decoded (logged; its int id appended to ``damaged``)."""
        wanted = [int(i) for i in int_ids]
        rows: list[Any] = []
        with self._read() as cur:
            for start in range(0, len(wanted), _IN_CHUNK):
                chunk = wanted[start : start + _IN_CHUNK]
                marks = ",".join("?" * len(chunk))
                sql = (
                    f"SELECT int_id, n_points, metric, cloud FROM clouds WHERE int_id IN ({marks})"
                    " AND metric IS NOT NULL"
                )
                rows.extend(cur.execute(sql, chunk))
        return self._decoded_metric(rows, damaged)

    def generation(self) -> int:
        """Highest change sequence number ever handed out (0 for a fresh catalog)."""
        with self._read() as cur:
            row = cur.execute("SELECT seq FROM sqlite_sequence WHERE name = 'changes'").fetchone()
        return int(row[0]) if row else 0

    def set_meta(self, key: str, value: str) -> None:
        """Store one string setting in the meta table."""
        with self._write() as cur:
            cur.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, str(value)))
