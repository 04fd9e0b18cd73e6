"""The map index on Milvus: the catalog stays the truth, Milvus mirrors its change log.

The same write path as ``MapIndex`` (commit to the catalog, then replay the log into the vector
store); only the store differs. Where the faiss index writes a checkpoint file, this one records
in Milvus (``MilvusStore.set_state``) the catalog generation its collections reflect, after a
flush; a start replays the log after it. Replaying is idempotent (upserts and deletes by int
id), so a crash between a Milvus write and the recorded generation only replays more.

Replicas on one Milvus server (PostgreSQL catalog): the vectors are shared, so a write
acknowledged by one replica is searchable on every other at once (collections are ``Strong``).
Each replica still tails the change log and applies it (idempotent upserts and deletes by int
id), so a submap committed by a replica killed before its Milvus write reaches Milvus anyway.
- Starts are serialised through a PostgreSQL advisory lock (per collection prefix), so two
  replicas starting at once never both build the collections.
- A replica that read a row to upsert it while another deleted it (and its vector) removes the
  vector again after its upsert when the row is gone: no orphan from that race.
- At start, when Milvus and the catalog disagree on the count after the replay, ``reconcile``
  compares the id sets: vectors whose row is gone are removed (re-checked against the catalog
  first, so a write committed meanwhile is never taken out), rows without a vector are
  re-inserted from their stored descriptor. Nothing is dropped while other replicas serve.
"""

from __future__ import annotations

import contextlib
import logging
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from service.errors import StorageUnavailable, VectorStoreUnavailable
from service.index.catalog import DEFAULT_MAP, CatalogBase, Filters
from service.index.map_index import MapIndex
from service.index.milvus_store import MilvusStore, redact

log = logging.getLogger(__name__)

DEFAULT_LITE_FILE = "vectors.milvus.db"
_REBUILD_CHUNK = 2000
# Session advisory lock of a start on a shared catalog ("pcao"; the second key: the prefix's crc)
START_LOCK_KEY = 0x7063616F


class MilvusMapIndex(MapIndex):
    """``MapIndex`` with its vectors in Milvus (one collection per map)."""

    backend = "milvus"

    def __init__(
        self,
        data_dir: str | Path,
        *,
        model_sha: str,
        dim: int = 256,
        uri: str = "",
        token: str = "",
        prefix: str = "pcan",
        index_type: str = "FLAT",
        index_params: dict[str, Any] | None = None,
        search_params: dict[str, Any] | None = None,
        timeout_s: float = 10.0,
        search_consistency: str = "Session",
        checkpoint_every: int = 1000,
        threads: int = 1,
        **catalog: Any,
    ) -> None:
        """``catalog``: MapIndex's catalog arguments (catalog_url, catalog_pool, ..., poll_s)."""
        super().__init__(
            data_dir,
            model_sha=model_sha,
            dim=dim,
            kind="flat",  # unused: the faiss store's kind
            checkpoint_every=checkpoint_every,
            threads=threads,
            **catalog,
        )
        self.kind = index_type
        self.uri = uri or str(Path(data_dir) / DEFAULT_LITE_FILE)
        self._milvus_args: dict[str, Any] = {
            "uri": self.uri,
            "dim": self.dim,
            "token": token,
            "prefix": prefix,
            "index_type": index_type,
            "index_params": dict(index_params or {}),
            "search_params": dict(search_params or {}),
            "timeout_s": timeout_s,
            "search_consistency": search_consistency,
        }
        self._milvus: MilvusStore | None = None

    def _connect(self) -> MilvusStore:
        """The Milvus store (connected once; Milvus Lite starts here)."""
        if self._milvus is None:
            if "://" not in self.uri:
                Path(self.uri).parent.mkdir(parents=True, exist_ok=True)
            self._milvus = MilvusStore(**self._milvus_args)
        return self._milvus

    # --- lifecycle --------------------------------------------------------------------------------
    def open(self) -> None:
        """Connect to Milvus (a clear error before anything is created), then open as MapIndex."""
        with self._lock, self._start_lock():
            self._connect()
            super().open()

    @contextlib.contextmanager
    def _start_lock(self) -> Iterator[None]:
        """On a shared (PostgreSQL) catalog: one replica of this prefix starts at a time."""
        if not self.catalog_url or self._store is not None:
            yield
            return
        import psycopg

        prefix = str(self._milvus_args["prefix"])
        key = zlib.crc32(prefix.encode("utf-8")) - 2**31  # a signed int4
        try:
            conn = psycopg.connect(self.catalog_url, autocommit=True, connect_timeout=10)
        except psycopg.Error as exc:
            raise StorageUnavailable(
                f"the catalog at {redact(self.catalog_url)} cannot be reached to start: "
                f"{type(exc).__name__}"
            ) from exc
        try:
            conn.execute("SELECT pg_advisory_lock(%s, %s)", (START_LOCK_KEY, key))
            yield
        finally:
            with contextlib.suppress(psycopg.Error):
                conn.execute("SELECT pg_advisory_unlock(%s, %s)", (START_LOCK_KEY, key))
            conn.close()

    def _load_checkpoint(self, catalog: CatalogBase) -> bool:
        """Adopt Milvus's collections when they mirror this catalog up to a replayable point."""
        store = self._connect()
        state = store.state()
        catalog_gen = catalog.generation()
        reason = None
        if state is None:
            reason = "it holds no state for this prefix"
        elif {k: state.get(k) for k in store.signature} != store.signature:
            shown = {k: state.get(k) for k in store.signature}
            reason = f"it was built as {shown}, configured {store.signature}"
        elif state.get("catalog_uuid") != catalog.uuid:
            reason = "it belongs to another catalog"
        elif state.get("model_sha") != self.model_sha:
            reason = "it was built for another model"
        elif not isinstance(state.get("generation"), int):
            reason = "its state has no generation"
        elif state["generation"] > catalog_gen:
            reason = f"its generation {state['generation']} is ahead of the catalog's {catalog_gen}"
        elif state["generation"] < catalog.pruned_through():
            reason = f"changes after its generation {state['generation']} are no longer logged"
        if reason:
            log.warning("rebuilding Milvus collections at %s: %s", redact(self.uri), reason)
            return False
        gen = int(state["generation"])
        self._store = store
        self._applied_gen = gen
        self._checkpoint_gen = gen
        self._since_checkpoint = 0
        replayed = self._sync_locked()
        count = store.refresh_count()
        if count != catalog.count():
            # e.g. a replica killed between its catalog commit and its Milvus write, with no
            # other replica to replay it: compare the ids (never drop what others serve)
            log.warning(
                "Milvus + replay holds %d vectors but the catalog has %d: reconciling",
                count,
                catalog.count(),
            )
            added, removed = self.reconcile()
            log.warning("reconciled Milvus: %d vectors re-added, %d removed", added, removed)
        self.opened_from = "milvus+replay" if replayed else "milvus"
        log.info("Milvus at generation %d, replayed %d changes", gen, replayed)
        return True

    def _rebuild(self, catalog: CatalogBase) -> None:
        """Drop this prefix's collections and load every catalogued submap."""
        store = self._connect()
        store.reset()
        store.ensure_map(DEFAULT_MAP)  # a bad index type or parameter fails here, at start
        # the generation first: whatever commits after it is replayed by the next sync
        generation = catalog.generation()
        ids = catalog.int_ids_where(Filters())
        for start in range(0, len(ids), _REBUILD_CHUNK):
            recs = catalog.get_by_int_ids(ids[start : start + _REBUILD_CHUNK], with_descriptor=True)
            store.upsert(recs.values())
        self._store = store
        self._applied_gen = generation
        self._since_checkpoint = 0
        store.refresh_count()
        if not len(ids):  # MapIndex checkpoints a non-empty rebuild; record an empty one too,
            # or the next replica to start finds no state and rebuilds (drops) it again
            store.set_state(
                generation=generation,
                catalog_uuid=catalog.uuid,
                model_sha=self.model_sha,
                **store.signature,
            )
            self._checkpoint_gen = generation
        log.info("loaded %d descriptors into Milvus (%s)", len(ids), store.kind)

    def close(self) -> None:
        """Record the generation if it moved on, then close the catalog and the client."""
        store = self._milvus
        super().close()
        if store is not None:
            store.close()
        self._milvus = None

    # --- the change log drives the store --------------------------------------------------------
    def _apply(
        self, store: Any, catalog: CatalogBase, removed: list[int], added: list[int]
    ) -> None:
        if removed:
            store.remove(np.asarray(removed, dtype=np.int64))
        if added:
            # rows deleted since are left out (their remove follows in the log)
            recs = catalog.get_by_int_ids(added, with_descriptor=True)
            store.upsert(recs.values())
            if recs and catalog.shared:
                # another replica may have deleted some (and removed their vectors) between
                # the read and the upsert: take those out again (int ids are never reused)
                gone = set(recs) - set(catalog.get_by_int_ids(list(recs)))
                if gone:
                    store.remove(np.asarray(sorted(gone), dtype=np.int64))
        if removed:  # a deleted map leaves an empty collection: drop it
            store.drop_maps([m for m in store.maps() if not catalog.has_map(m)])
        if removed or added:
            store.refresh_count()

    def reconcile(self) -> tuple[int, int]:
        """Make Milvus hold exactly the catalog's int ids: re-insert the rows without a vector
        (from their stored descriptors), remove the vectors without a row; (added, removed).
        Safe while other replicas write: a vector is only in Milvus after its row committed and
        int ids are never reused, so one whose row is absent at the re-check is gone for good."""
        with self._lock:
            store = self._require_store()
            catalog = self.catalog
            in_catalog = set(catalog.int_ids_where(Filters()).tolist())  # before Milvus's ids
            in_milvus = set(store.int_ids().tolist())
            missing = sorted(in_catalog - in_milvus)
            extra = sorted(in_milvus - in_catalog)
            if extra:
                still = catalog.get_by_int_ids(extra)  # committed after the listing
                extra = [i for i in extra if i not in still]
            if extra:
                store.remove(np.asarray(extra, dtype=np.int64))
            if missing:
                self._apply(store, catalog, [], missing)
            store.refresh_count()
            return len(missing), len(extra)

    def checkpoint(self) -> None:
        """Flush Milvus and record the generation it reflects; prune the log up to it."""
        with self._lock:
            store = self._require_store()
            self._sync_locked()
            catalog = self.catalog
            try:
                store.flush()
                store.set_state(
                    generation=self._applied_gen,
                    catalog_uuid=catalog.uuid,
                    model_sha=self.model_sha,
                    **store.signature,
                )
            except VectorStoreUnavailable as exc:
                self._checkpoint_error = exc.detail
                raise StorageUnavailable(
                    f"the Milvus state cannot be recorded: {exc.detail}"
                ) from exc
            self._checkpoint_error = None
            self._checkpoint_gen = self._applied_gen
            self._since_checkpoint = 0
            catalog.prune_changes(self._applied_gen)
            log.debug("Milvus state recorded at generation %d", self._applied_gen)

    # --- reads ------------------------------------------------------------------------------------
    def _search_store(
        self, store: Any, q: NDArray[np.float32], k: int, where: Filters | None
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        return store.search(q, k, where)  # filters and the prior as a Milvus expression

    def stats(self) -> dict[str, Any]:
        out = super().stats()
        out["milvus_uri"] = redact(self.uri)
        return out
