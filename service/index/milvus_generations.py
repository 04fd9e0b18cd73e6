"""Generations of the Milvus collections: what an online model rollout (service/rollout.py)
builds beside the serving collections and every replica switches to.

A generation is one collection set, named by its prefix: the configured prefix
(``PCAN_INDEX__MILVUS_COLLECTION_PREFIX``, e.g. ``pcan``: ``pcan_meta``, ``pcan_map_<map>``)
until the first rollout, then ``<prefix>_g1``, ``<prefix>_g2``, ... (one more than the one the
catalog names as serving). The catalog names the serving generation (meta
``milvus_generation:<prefix>``, set at the switch: in the switch's own transaction on PostgreSQL,
right after the descriptors' transaction on SQLite) and, while a rollout across replicas builds
one, the target (``milvus_rollout_target:<prefix>``, so a replica taking the lead over resumes it
and no start drops it). A rollout only ever empties its own target. Each generation's
``<gen>_meta`` state row records the catalog generation it reflects, its model, the catalog's
uuid and the configured prefix it belongs to.

Dropping a generation is safe once no replica can search it: on a shared (PostgreSQL) catalog
each replica holds a session advisory lock in shared mode on the generation it serves or builds
(``Leases``), and a generation is dropped only by whoever takes that lock exclusively, after the
catalog stopped naming it: the last replica to switch away from it, or a later start (which
drops every generation of its prefix that the catalog does not name and no replica holds). A
replica that dies releases its lock with its connection. With Milvus Lite each replica has its
own file, so its locks are keyed by that file too.
"""

from __future__ import annotations

import contextlib
import logging
import re
import threading
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from service.errors import StorageUnavailable
from service.redaction import redact_url

log = logging.getLogger(__name__)

GENERATION_KEY = "milvus_generation:{}"  # catalog meta: the prefix serving, per configured one
TARGET_KEY = "milvus_rollout_target:{}"  # catalog meta: the prefix a rollout builds
LEASE_LOCK_KEY = 0x70636167  # "pcag"; the second key: the crc of the generation's name
DRAIN_S = 30.0  # how long a retired generation waits for this process's searches on it


def next_prefix(base: str, serving: str) -> str:
    """The name of the generation after ``serving`` (``<base>_g<n+1>``)."""
    m = re.fullmatch(re.escape(base) + r"_g(\d+)", serving)
    return f"{base}_g{int(m.group(1)) + 1 if m else 1}"


def generation_number(base: str, prefix: str) -> int:
    """``n`` of generation ``<base>_g<n>``, 0 of ``base`` itself, -1 of anything else."""
    if prefix == base:
        return 0
    m = re.fullmatch(re.escape(base) + r"_g(\d+)", prefix)
    return int(m.group(1)) if m else -1


def generation_prefixes(base: str, names: Iterable[str]) -> set[str]:
    """The generations of ``base`` that have collections among ``names``."""
    pattern = re.compile(re.escape(base) + r"(_g\d+)?_(?:meta|map_.+)")
    out = set()
    for name in names:
        m = pattern.fullmatch(name)
        if m:
            out.add(base + (m.group(1) or ""))
    return out


def belongs(state: dict[str, Any] | None, prefix: str, base: str, catalog_uuid: str) -> bool:
    """Whether a generation's state says it is this catalog's, of this configured prefix (the
    first generation's state may predate ``base_prefix``)."""
    if not state or state.get("catalog_uuid") != catalog_uuid:
        return False
    return state.get("base_prefix") == base or (prefix == base and "base_prefix" not in state)


class Leases:
    """Session advisory locks (PostgreSQL, one connection of their own) on generations: shared
    while this replica serves or builds one, exclusive for the moment of dropping one.

    A lost connection loses its session's locks: the next call connects again and takes every
    generation still held here again first (TCP keepalives notice a dead peer). ``_mutex``
    guards the connection and ``_held`` only for one statement at a time, never across the body
    of ``exclusive`` (which reads the catalog: a thread holding the index lock may be waiting
    in ``share``)."""

    def __init__(self, url: str, scope: str) -> None:
        self.url = url
        self.scope = scope  # "" on a Milvus server; the Lite file (its own per replica)
        self._conn: Any = None
        self._held: set[str] = set()
        self._dropping: set[str] = set()  # held exclusively here, inside ``exclusive``
        self._mutex = threading.Lock()

    def _key(self, prefix: str) -> int:
        return zlib.crc32(f"{self.scope}|{prefix}".encode()) - 2**31

    def _connected(self) -> Any:
        """The session, connected again (and every held generation taken again) when lost."""
        import psycopg

        if self._conn is None or self._conn.closed:
            self._conn = psycopg.connect(
                self.url,
                autocommit=True,
                connect_timeout=10,
                application_name="pcan-lease",
                keepalives=1,
                keepalives_idle=30,
                keepalives_interval=10,
                keepalives_count=3,
            )
            for prefix in sorted(self._held):  # a new session holds nothing: take them again
                self._conn.execute(
                    "SELECT pg_advisory_lock_shared(%s, %s)", (LEASE_LOCK_KEY, self._key(prefix))
                )
            if self._held:
                log.warning("took the Milvus generations' locks again: %s", sorted(self._held))
        return self._conn

    def _run(self, sql: str, prefix: str) -> Any:
        """One statement on ``prefix``'s lock (call with ``_mutex`` held); once more on a new
        session when the connection was lost."""
        import psycopg

        for attempt in (0, 1):
            try:
                conn = self._connected()
                return conn.execute(sql, (LEASE_LOCK_KEY, self._key(prefix))).fetchone()[0]
            except psycopg.Error as exc:
                if attempt == 0 and self._conn is not None and self._conn.closed:
                    continue  # the session was lost (e.g. PostgreSQL restarted): connect again
                raise StorageUnavailable(
                    f"the catalog at {redact_url(self.url)} cannot hold the Milvus generation's "
                    f"lock: {type(exc).__name__}"
                ) from exc
        raise AssertionError("unreachable")

    def share(self, prefix: str) -> None:
        with self._mutex:
            if prefix in self._dropping:  # being dropped here: it is named nowhere any more
                raise StorageUnavailable(f"the Milvus generation {prefix} is being dropped")
            if prefix not in self._held:
                self._run("SELECT pg_advisory_lock_shared(%s, %s)::text", prefix)
                self._held.add(prefix)

    def unshare(self, prefix: str) -> None:
        with self._mutex:
            if prefix in self._held:
                self._held.discard(prefix)
                self._run("SELECT pg_advisory_unlock_shared(%s, %s)", prefix)

    @contextlib.contextmanager
    def exclusive(self, prefix: str) -> Iterator[bool]:
        """Whether no session (this one included) holds ``prefix``; held exclusively inside
        (``_mutex`` is not held inside: the body may wait for the index lock)."""
        with self._mutex:
            if prefix in self._held or prefix in self._dropping:
                got = False
            else:
                got = bool(self._run("SELECT pg_try_advisory_lock(%s, %s)", prefix))
                if got:
                    self._dropping.add(prefix)
        try:
            yield got
        finally:
            if got:
                with self._mutex:
                    self._dropping.discard(prefix)
                    with contextlib.suppress(StorageUnavailable):
                        self._run("SELECT pg_advisory_unlock(%s, %s)", prefix)

    def close(self) -> None:
        with self._mutex:
            if self._conn is not None:
                with contextlib.suppress(Exception):
                    self._conn.close()
            self._conn = None
            self._held.clear()


class Readers:
    """Searches in flight per store object, so a retired generation waits for them."""

    def __init__(self) -> None:
        self._n: dict[int, int] = {}
        self._cond = threading.Condition()

    @contextlib.contextmanager
    def reading(self, store: Any) -> Iterator[None]:
        with self._cond:
            self._n[id(store)] = self._n.get(id(store), 0) + 1
        try:
            yield
        finally:
            with self._cond:
                left = self._n[id(store)] - 1
                if left:
                    self._n[id(store)] = left
                else:
                    del self._n[id(store)]
                    self._cond.notify_all()

    def drain(self, store: Any, timeout_s: float = DRAIN_S) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: id(store) not in self._n, timeout_s)


class GenerationWriter:
    """A generation being filled by a rollout: ``add`` takes the new model's descriptors of int
    ids and writes them with the catalog's current fields (map, position, run, time, tags);
    ``remove`` as the store's. ``cursor``: the catalog generation it was started at (the change
    log after it is replayed into it at the switch)."""

    def __init__(self, store: Any, catalog: Any, model_sha: str, cursor: int | None) -> None:
        self.store = store
        self.catalog = catalog
        self.model_sha = model_sha
        self.cursor = cursor

    @property
    def prefix(self) -> str:
        return str(self.store.prefix)

    @property
    def ntotal(self) -> int:
        return int(self.store.ntotal)

    def add(self, int_ids: NDArray[np.int64] | list[int], desc: NDArray[np.float32]) -> None:
        vecs = dict(zip((int(i) for i in int_ids), np.asarray(desc, np.float32), strict=True))
        recs = self.catalog.get_by_int_ids(sorted(vecs))  # rows deleted since are left out
        self.store.upsert(
            replace(rec, descriptor=vecs[i], model_sha=self.model_sha) for i, rec in recs.items()
        )
        if recs and self.catalog.shared:
            # deleted between the read and the upsert: its remove may have been replayed
            # already (int ids are never reused)
            gone = set(recs) - set(self.catalog.get_by_int_ids(list(recs)))
            if gone:
                self.store.remove(np.asarray(sorted(gone), np.int64))

    def remove(self, int_ids: NDArray[np.int64] | list[int]) -> None:
        self.store.remove(int_ids)
