"""The map index on Milvus: the catalog stays the truth, Milvus mirrors its change log.

The same write path as ``MapIndex`` (commit to the catalog, then replay the log into the vector
store); only the store differs. Where the faiss index writes a checkpoint file, this one records
in Milvus (``MilvusStore.set_state``) the catalog generation its collections reflect, after a
flush; a start replays the log after it. Replaying is idempotent (upserts and deletes by int
id), so a crash between a Milvus write and the recorded generation only replays more.

Replicas on one Milvus server (PostgreSQL catalog): the vectors are shared. Searches run at
``Session`` consistency by default (``PCAN_INDEX__MILVUS_SEARCH_CONSISTENCY``): a search waits
for this process's own writes only, so a write acknowledged by another replica is searchable here
once this replica's own change-log tail re-applies it (its next poll: an idempotent write in this
process's session), or after the server's next time tick, whichever comes first (``Strong``
waits for every replica's writes, at a cost on every search). Each replica tails the change log
and applies it (idempotent upserts and deletes by int id), so a submap committed by a replica
killed before its Milvus write reaches Milvus anyway.
- Starts are serialised through a PostgreSQL advisory lock (per collection prefix), so two
  replicas starting at once never both build the collections.
- A replica that read a row to upsert it while another deleted it (and its vector) removes the
  vector again after its upsert when the row is gone: no orphan from that race.
- At start, when Milvus and the catalog disagree on the count after the replay, ``reconcile``
  compares the id sets: vectors whose row is gone are removed (re-checked against the catalog
  first, so a write committed meanwhile is never taken out), rows without a vector are
  re-inserted from their stored descriptor. Nothing is dropped while other replicas serve.

An online model rollout fills a new generation of collections beside the serving one and every
replica switches to it with the catalog (``service/index/milvus_generations.py``).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from service.errors import StorageUnavailable, VectorStoreUnavailable
from service.index.catalog import DEFAULT_MAP, CatalogBase, Filters
from service.index.catalog.base import SERVING_MODEL_KEY
from service.index.map_index import MapIndex, ModelSwitched, ModelSwitchPending
from service.index.milvus_generations import (
    DRAIN_S,
    GENERATION_KEY,
    TARGET_KEY,
    GenerationWriter,
    Leases,
    Readers,
    belongs,
    generation_number,
    generation_prefixes,
    next_prefix,
)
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
        self.base_prefix = prefix  # the configured one; the serving generation's may differ
        self._leases: Leases | None = None
        self._readers = Readers()
        self._building: GenerationWriter | None = None  # a rollout's new generation
        self._retiring: threading.Thread | None = None

    def _connect(self) -> MilvusStore:
        """The Milvus store of the generation the catalog names (connected once; Milvus Lite
        starts here)."""
        if self._milvus is None:
            if "://" not in self.uri:
                Path(self.uri).parent.mkdir(parents=True, exist_ok=True)
            # a SQLite catalog not created yet names no generation: connect before creating it,
            # so an unreachable Milvus is a clear error with nothing written
            fresh = not self.catalog_url and not self.catalog_path.exists()
            prefix = self.base_prefix if fresh else self._serving_prefix()
            self._milvus = self._open_store(prefix)
        return self._milvus

    def _open_store(self, prefix: str) -> MilvusStore:
        return MilvusStore(**{**self._milvus_args, "prefix": prefix})

    def _lease(self) -> Leases | None:
        """The generations' locks, on a shared (PostgreSQL) catalog."""
        if not self.catalog_url:
            return None
        if self._leases is None:
            scope = "" if "://" in self.uri else str(Path(self.uri).resolve())
            self._leases = Leases(self.catalog_url, scope)
        return self._leases

    def _serving_prefix(self) -> str:
        """The generation the catalog names, held shared on a shared catalog."""
        return self._serving()[0]

    def _serving(self) -> tuple[str, str | None]:
        """(the generation the catalog names, the model it serves: ``SERVING_MODEL_KEY``, None
        before a rollout across replicas), read together; the generation held shared on a shared
        catalog (both read again once held: a switch in between is not missed)."""
        catalog, key = self.catalog, GENERATION_KEY.format(self.base_prefix)
        keys = (key, SERVING_MODEL_KEY)
        meta = self._metas(catalog, keys)
        prefix = meta.get(key) or self.base_prefix
        leases = self._lease()
        while leases is not None:
            leases.share(prefix)
            meta = self._metas(catalog, keys)
            again = meta.get(key) or self.base_prefix
            if again == prefix:
                break
            leases.unshare(prefix)
            prefix = again
        return prefix, meta.get(SERVING_MODEL_KEY)

    @staticmethod
    def _metas(catalog: CatalogBase, keys: tuple[str, ...]) -> dict[str, str]:
        """The meta settings among ``keys`` that are set: in one query on a shared catalog."""
        if catalog.shared:
            return catalog.get_metas(keys)
        return {k: v for k in keys if (v := catalog.get_meta(k)) is not None}

    # --- lifecycle --------------------------------------------------------------------------------
    def open(self) -> None:
        """Connect to Milvus (a clear error before anything is created), then open as MapIndex."""
        with self._lock, self._start_lock():
            self._connect()
            super().open()
            try:
                self.reap()
            except (StorageUnavailable, VectorStoreUnavailable) as exc:  # not fatal: next start
                log.warning("could not drop retired Milvus generations: %s", exc.detail)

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
        reason = self._state_problem(store, state, catalog, self.model_sha)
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

    @staticmethod
    def _state_problem(
        store: MilvusStore, state: dict[str, Any] | None, catalog: CatalogBase, model_sha: str
    ) -> str | None:
        """Why ``store`` (whose state row is ``state``) cannot be replayed forward for
        ``model_sha`` from this catalog, or None."""
        catalog_gen = catalog.generation()
        if state is None:
            return "it holds no state for this prefix"
        if {k: state.get(k) for k in store.signature} != store.signature:
            shown = {k: state.get(k) for k in store.signature}
            return f"it was built as {shown}, configured {store.signature}"
        if state.get("catalog_uuid") != catalog.uuid:
            return "it belongs to another catalog"
        if state.get("model_sha") != model_sha:
            return "it was built for another model"
        if not isinstance(state.get("generation"), int):
            return "its state has no generation"
        if state["generation"] > catalog_gen:
            return f"its generation {state['generation']} is ahead of the catalog's {catalog_gen}"
        if state["generation"] < catalog.pruned_through():
            return f"changes after its generation {state['generation']} are no longer logged"
        return None

    @staticmethod
    def _fill(store: MilvusStore, catalog: CatalogBase) -> tuple[int, int]:
        """Empty ``store`` and load every catalogued submap into it; (the generation it
        reflects, how many)."""
        store.reset()
        store.ensure_map(DEFAULT_MAP)  # a bad index type or parameter fails here, at start
        # the generation first: whatever commits after it is replayed by the next sync
        generation = catalog.generation()
        ids = catalog.int_ids_where(Filters())
        for start in range(0, len(ids), _REBUILD_CHUNK):
            recs = catalog.get_by_int_ids(ids[start : start + _REBUILD_CHUNK], with_descriptor=True)
            store.upsert(recs.values())
        return generation, len(ids)

    def _rebuild(self, catalog: CatalogBase) -> None:
        """Drop this prefix's collections and load every catalogued submap."""
        store = self._connect()
        generation, n = self._fill(store, catalog)
        self._store = store
        self._applied_gen = generation
        self._since_checkpoint = 0
        store.refresh_count()
        if not n:  # MapIndex checkpoints a non-empty rebuild; record an empty one too,
            # or the next replica to start finds no state and rebuilds (drops) it again
            self._set_state(store, generation, self.model_sha)
            self._checkpoint_gen = generation
        log.info("loaded %d descriptors into Milvus (%s)", n, store.kind)

    def _set_state(self, store: MilvusStore, generation: int, model_sha: str) -> None:
        store.set_state(
            generation=generation,
            catalog_uuid=self.catalog.uuid,
            model_sha=model_sha,
            base_prefix=self.base_prefix,
            **store.signature,
        )

    def close(self) -> None:
        """Record the generation if it moved on, then close the catalog and the client."""
        retiring = self._retiring
        if retiring is not None:  # it reads the catalog
            retiring.join(DRAIN_S)
        store = self._milvus
        super().close()
        if store is not None:
            store.close()
        self._milvus = None
        building, self._building = self._building, None
        if building is not None:  # a pending rollout's generation: resumed or dropped later
            building.store.close()
        if self._leases is not None:
            self._leases.close()
            self._leases = None

    # --- the change log drives the store --------------------------------------------------------
    def _apply(
        self, store: Any, catalog: CatalogBase, removed: list[int], added: list[int]
    ) -> None:
        self._mirror_milvus(store, catalog, removed, added, self.model_sha)

    @staticmethod
    def _mirror_milvus(
        store: Any, catalog: CatalogBase, removed: list[int], added: list[int], model_sha: str
    ) -> None:
        """``_apply`` into a generation that holds ``model_sha``'s descriptors."""
        # rows deleted since are left out (their remove follows in the log)
        recs = catalog.get_by_int_ids(added, with_descriptor=True) if added else {}
        if catalog.shared:
            # a rollout switched the catalog to another model: never mix its descriptors into
            # this generation (the coordinator follows the switch to the next one first)
            other = {r.model_sha for r in recs.values()} - {model_sha}
            if other:
                raise ModelSwitchPending(sorted(other)[0])
        if removed:
            store.remove(np.asarray(removed, dtype=np.int64))
        if added:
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
            store.refresh_count(after_own_write=True)

    def reconcile(self) -> tuple[int, int]:
        """Make Milvus hold exactly the catalog's int ids: re-insert the rows without a vector
        (from their stored descriptors), remove the vectors without a row; (added, removed).
        Safe while other replicas write: a vector is only in Milvus after its row committed and
        int ids are never reused, so one whose row is absent at the re-check is gone for good."""
        with self._lock:
            return self._reconcile(self._require_store(), self.model_sha)

    def _reconcile(self, store: MilvusStore, model_sha: str) -> tuple[int, int]:
        with self._lock:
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
                self._mirror_milvus(store, catalog, [], missing, model_sha)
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
                self._set_state(store, self._applied_gen, self.model_sha)
            except VectorStoreUnavailable as exc:
                self._checkpoint_error = exc.detail
                raise StorageUnavailable(
                    f"the Milvus state cannot be recorded: {exc.detail}"
                ) from exc
            self._checkpoint_error = None
            self._checkpoint_gen = self._applied_gen
            self._since_checkpoint = 0
            floor = self.prune_floor  # a rollout reads the change log from there
            catalog.prune_changes(
                self._applied_gen if floor is None else min(floor, self._applied_gen)
            )
            log.debug("Milvus state recorded at generation %d", self._applied_gen)

    # --- online rollout: generations (service/index/milvus_generations.py) ----------------------
    def new_store(self, model_sha: str | None = None) -> Any:
        """A new, empty generation for ``model_sha`` (a rollout on this replica's own catalog,
        switched by ``adopt_generation``)."""
        if model_sha is None:
            raise ValueError("a Milvus generation is built for a model: pass model_sha")
        store = self._open_store(next_prefix(self.base_prefix, self._connect().prefix))
        try:
            return self._new_generation(store, model_sha)
        except BaseException:
            store.close()
            raise

    def _new_generation(self, store: MilvusStore, model_sha: str) -> GenerationWriter:
        self._close_building()  # a writer left by an earlier start on this replica
        store.reset()
        store.ensure_map(DEFAULT_MAP)
        cursor = self.catalog.generation()  # the change log after it is replayed at the switch
        self._set_state(store, cursor, model_sha)
        self._building = GenerationWriter(store, self.catalog, model_sha, cursor)
        log.info("filling Milvus generation %s for model %s", store.prefix, model_sha[:12])
        return self._building

    def _close_building(self, *, keep: str | None = None) -> None:
        """Close the generation writer a rollout left here (its lease too, unless its prefix
        is ``keep``)."""
        building, self._building = self._building, None
        if building is None:
            return
        building.store.close()
        if self._leases is not None and building.prefix != keep:
            self._leases.unshare(building.prefix)

    def stage_store(self, model_sha: str) -> GenerationWriter:
        """The generation a rollout across replicas fills for ``model_sha`` beside the staged
        descriptors: the one the catalog names as the target when it is ``model_sha``'s (its
        leader gone), else a new one after the generation the catalog names as serving
        (recorded as the target; what was staged for ``model_sha`` before is dropped, so it is
        embedded into this one too). Only that target is ever emptied here; a replica that does
        not serve the catalog's generation yet refuses (``StorageUnavailable``: the rollout
        stays pending, and this replica follows at its next poll)."""
        catalog, leases, base = self.catalog, self._lease(), self.base_prefix
        serving_key, key = GENERATION_KEY.format(base), TARGET_KEY.format(base)
        meta = self._metas(catalog, (serving_key, key))
        named = meta.get(serving_key) or base
        mine = self._connect().prefix
        if mine != named:
            raise StorageUnavailable(
                f"this replica serves Milvus generation {mine}, the catalog names {named}: it "
                "must follow the catalog's last switch before it leads a rollout"
            )
        prefix = meta.get(key) or ""
        if generation_number(base, prefix) <= generation_number(base, named):
            prefix = next_prefix(base, named)  # none pending (or a stale one)
        self._close_building(keep=prefix)
        if leases is not None:
            leases.share(prefix)
        store = self._open_store(prefix)
        try:
            if prefix == meta.get(key):
                state = store.state()
                if self._state_problem(store, state, catalog, model_sha) is None:
                    cursor = int((state or {})["generation"])
                    log.info("resuming Milvus generation %s from generation %d", prefix, cursor)
                    self._building = GenerationWriter(store, catalog, model_sha, cursor)
                    return self._building
            catalog.drop_staged(model_sha)
            writer = self._new_generation(store, model_sha)
            catalog.set_meta(key, prefix)
            return writer
        except BaseException:
            self._building = None
            store.close()
            if leases is not None:
                with contextlib.suppress(StorageUnavailable):
                    leases.unshare(prefix)
            raise

    def switch_meta(self) -> dict[str, str]:
        """The catalog meta a rollout's switch sets: the generation it built serves. Raises
        when none is open here (e.g. the index was closed under the rollout): a switch without
        it would leave the old generation named beside the new model."""
        if self._building is None:
            raise StorageUnavailable(
                "the rollout's new Milvus generation is not open on this replica (the index was "
                "closed?): the switch is not made"
            )
        base = self.base_prefix
        return {GENERATION_KEY.format(base): self._building.prefix, TARGET_KEY.format(base): ""}

    def discard_generation(self) -> bool:
        """Drop the generation a stopped, failed or aborted rollout built (this replica's, or
        the target the catalog names) once no replica holds it; whether it is gone."""
        building, self._building = self._building, None
        key = TARGET_KEY.format(self.base_prefix)
        prefix = building.prefix if building is not None else (self.catalog.get_meta(key) or "")
        if building is not None:
            building.store.close()
            if self._leases is not None:
                self._leases.unshare(prefix)
        if not prefix or prefix == self._connect().prefix:
            return True
        if self.catalog.shared:  # no longer the target (a replica still filling it holds it)
            self.catalog.set_meta_if(key, "", expect=prefix)
        return self._drop_generation(prefix)

    def snapshot_store(self) -> tuple[int, Any]:
        """(generation, the store of the generation the catalog names): the one this replica
        filled as the leader, or opened as filled by the leader. With a Milvus of its own (Lite:
        a file per replica) a follower fills it here from the catalog; on a server, a state that
        does not fit raises ``VectorStoreUnavailable`` (the follow is tried again at the next
        poll) and nothing is emptied: other replicas may serve that set already."""
        (prefix, serving_sha), catalog = self._serving(), self.catalog
        building = self._building
        if building is not None and building.prefix == prefix:
            self._building = None
            store = building.store  # its session holds the leader's writes
        else:
            self._close_building(keep=prefix)
            store = self._open_store(prefix)
        try:
            sha = serving_sha or self.model_sha
            state = store.state()
            reason = self._state_problem(store, state, catalog, sha)
            if reason is None:
                return int((state or {})["generation"]), store
            if "://" in self.uri:  # a shared server: never empty a set others may serve
                raise VectorStoreUnavailable(
                    f"the Milvus generation {prefix} the catalog names cannot be opened: "
                    f"{reason}; the switch is followed again at the next poll"
                )
            log.warning("filling Milvus generation %s from the catalog: %s", prefix, reason)
            generation, _n = self._fill(store, catalog)
            self._set_state(store, generation, sha)
            return generation, store
        except BaseException:
            store.close()
            raise

    def adopt_store(
        self, model_sha: str, store: Any, generation: int, *, checkpoint: bool = True
    ) -> None:
        """Serve ``model_sha`` from the generation ``store`` (it reflects the catalog at
        ``generation``; the changes after it are replayed into it first, so nothing changes
        when that fails). Its count is checked at Strong consistency (this process may have no
        session timestamp of the writes that filled it) and reconciled when it differs."""
        with self._lock:
            self._require_store()

            def apply(store: Any, catalog: CatalogBase, removed: list[int], added: list[int]):
                self._mirror_milvus(store, catalog, removed, added, model_sha)

            try:
                applied, _n = self._replay(store, self.catalog, generation, apply)
                if store.refresh_count() != self.catalog.count():  # before it serves
                    added, removed = self._reconcile(store, model_sha)
                    log.warning("reconciled generation %s: %d re-added, %d removed",
                                store.prefix, added, removed)  # fmt: skip
            except BaseException:
                store.close()  # the next follow opens it again
                raise
            old = self._swap(model_sha, store, applied)
            if checkpoint:
                self.checkpoint_or_warn()
        self._retire(old)

    def adopt_generation(
        self, model_sha: str, store: Any, int_ids: NDArray[np.int64], desc: NDArray
    ) -> None:
        """A rollout on this replica's own catalog: the new descriptors replace the old, the
        catalog names the new generation (``store``, a ``GenerationWriter`` holding exactly
        them), which serves. Call with ``lock`` held and the change log caught up."""
        with self._lock:
            self._require_store()
            catalog = self.catalog
            if len(int_ids):
                catalog.set_descriptors(int_ids.tolist(), desc, model_sha=model_sha)
            catalog.set_meta(GENERATION_KEY.format(self.base_prefix), store.prefix)
            store.store.refresh_count()
            old = self._swap(model_sha, store.store, catalog.generation())
            self.checkpoint_or_warn()
        self._retire(old)

    def checkpoint_or_warn(self) -> None:
        """After a switch: on a shared catalog nothing (the new generation's state row says
        where its replay starts, PostgreSQL keeps the log, and a flush here would hold every
        write for seconds on a server; the next checkpoint records it); else ``checkpoint``."""
        if not self.catalog.shared:
            super().checkpoint_or_warn()

    def _swap(self, model_sha: str, store: MilvusStore, applied: int) -> MilvusStore | None:
        old = self._milvus
        self.model_sha = model_sha  # before the store: see MapIndex.search
        self._store = self._milvus = store
        self._applied_gen = applied
        self._checkpoint_gen = None
        self._since_checkpoint = 0
        self._building = None
        log.info("switched to model %s: Milvus generation %s (%d vectors)", model_sha[:12],
                 store.prefix, store.ntotal)  # fmt: skip
        return old

    def _retire(self, old: MilvusStore | None) -> None:
        """In the background: wait for this process's searches on the old generation, give up
        its lock, and drop it when no replica holds it any more (else the last to switch
        does, or a later start)."""
        if old is None:
            return

        def run() -> None:
            try:
                self._readers.drain(old)
                if self._leases is not None:
                    self._leases.unshare(old.prefix)
                if not self._drop_generation(old.prefix, via=old):
                    log.info("Milvus generation %s is still held by another replica", old.prefix)
            except Exception:
                log.warning("could not drop Milvus generation %s", old.prefix, exc_info=True)
            finally:
                old.close()

        self._retiring = threading.Thread(target=run, name="pcan-milvus-retire", daemon=True)
        self._retiring.start()

    def _named(self) -> set[str]:
        """The generations not to drop: the catalog's serving and target ones, this replica's."""
        base, catalog = self.base_prefix, self.catalog
        out = {catalog.get_meta(GENERATION_KEY.format(base)) or base}
        target = catalog.get_meta(TARGET_KEY.format(base))
        if target:
            out.add(target)
        for store in (self._milvus, self._building.store if self._building else None):
            if store is not None:
                out.add(store.prefix)
        return out

    def _drop_generation(self, prefix: str, *, via: MilvusStore | None = None) -> bool:
        """Drop generation ``prefix`` unless it is named or another replica holds it."""
        store = via or self._connect()
        leases = self._lease()
        with leases.exclusive(prefix) if leases else contextlib.nullcontext(True) as free:
            if not free or prefix in self._named():
                return False
            names = store.drop_prefix(prefix)
        log.info("dropped Milvus generation %s (%d collections)", prefix, len(names))
        return True

    def reap(self) -> list[str]:
        """Drop the generations of this prefix that the catalog does not name and no replica
        holds (left by a rollout that could not drop them); their prefixes."""
        store, catalog = self._connect(), self.catalog
        dropped = []
        for prefix in sorted(generation_prefixes(self.base_prefix, store.list_collections())):
            if prefix in self._named():
                continue
            state = store.state_of(prefix)
            if belongs(state, prefix, self.base_prefix, catalog.uuid) and self._drop_generation(
                prefix
            ):
                dropped.append(prefix)
        return dropped

    def generations(self) -> list[str]:
        """The generations of this prefix that have collections on the server."""
        return sorted(generation_prefixes(self.base_prefix, self._connect().list_collections()))

    # --- reads ------------------------------------------------------------------------------------
    def _search_store(
        self, store: Any, q: NDArray[np.float32], k: int, where: Filters | None
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        with self._readers.reading(store):  # a generation retired meanwhile waits for it
            try:
                return store.search(q, k, where)  # filters and the prior as an expression
            except VectorStoreUnavailable:
                if store is self._store:
                    raise
        # the generation was retired under this search (a rollout switched): embed again
        raise ModelSwitched(self.model_sha)

    def stats(self) -> dict[str, Any]:
        out = super().stats()
        out["milvus_uri"] = redact(self.uri)
        store = self._milvus
        out["milvus_prefix"] = store.prefix if store is not None else None
        return out
