"""The map index on Milvus: the catalog stays the truth, Milvus mirrors its change log.

The same write path as ``MapIndex`` (commit to the catalog, then replay the log into the vector
store); only the store differs. Where the faiss index writes a checkpoint file, this one records
in Milvus (``MilvusStore.set_state``) the catalog generation its collections reflect, after a
flush; a start replays the log after it. Replaying is idempotent (upserts and deletes by int
id), so a crash between a Milvus write and the recorded generation only replays more.
"""

from __future__ import annotations

import logging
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
        with self._lock:
            self._connect()
            super().open()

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
            log.warning(
                "Milvus + replay holds %d vectors but the catalog has %d: rebuilding",
                count,
                catalog.count(),
            )
            self._store = None
            return False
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
            store.upsert(catalog.get_by_int_ids(added, with_descriptor=True).values())
        if removed:  # a deleted map leaves an empty collection: drop it
            store.drop_maps([m for m in store.maps() if not catalog.has_map(m)])
        if removed or added:
            store.refresh_count()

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
