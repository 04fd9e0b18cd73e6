"""The map index the API uses: the catalog (truth: SQLite, or PostgreSQL shared by replicas) +
the faiss vector store (derived, checkpointed in the data dir).

Write path: commit to SQLite first (the ingest is durable once that returns), then bring the store
up to date by replaying the catalog's change log after the generation the store reflects. The same
replay runs at start-up after loading a checkpoint, so one code path keeps the two in agreement.

Concurrency: one RLock serialises mutations (catalog write + store replay + checkpoint). Searches
take no MapIndex lock: the store's shared lock lets them run in parallel with each other and with
checkpoints, and catalog reads use per-thread WAL reader connections.

Replicas: on a shared catalog (PostgreSQL) other processes write too, so a background thread
replays the change log every ``poll_s`` seconds (the same ``sync`` as after a local write); a
write acknowledged by another replica is searchable here within about ``poll_s``.
"""

from __future__ import annotations

import logging
import os
import re
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from service.errors import InvalidInput, ModelMismatch, NotReady, StorageUnavailable
from service.index.catalog import (
    Catalog,
    CatalogBase,
    Filters,
    SubmapRecord,
    SubmapWrite,
    repair_map_names,
)
from service.index.catalog.base import SERVING_MODEL_KEY
from service.index.store import CheckpointError, VectorStore, fsync_dir

log = logging.getLogger(__name__)

CATALOG_FILE = "catalog.sqlite3"
CHECKPOINT_FILE = "vectors.faiss"
_TMP_RE = re.compile(re.escape(CHECKPOINT_FILE) + r"\.tmp-(\d+)-[0-9a-f]+$")
CHECKPOINT_RETRY_S = 30.0  # after a failed automatic checkpoint, wait this long before the next
WRITE_PROBE_INTERVAL_S = 5.0  # write_health() re-tests a failing catalog at most this often

Match = tuple[SubmapRecord, float]


class ModelSwitched(Exception):
    """A search with a descriptor of a model the index no longer serves (an online rollout
    switched meanwhile): embed again with the pipeline's current model."""


class ModelSwitchPending(Exception):
    """The shared catalog holds descriptors of another model than this replica's store: an
    online rollout across replicas switched the catalog, and this replica must follow
    (``service/rollout.py``) before it replays more of the change log."""


class MapIndex:
    """Catalog + vector store behind one object: ingest, delete, search, checkpoint, reindex."""

    backend = "faiss"  # the vector backend (service/index/milvus_index.py: "milvus")

    def __init__(
        self,
        data_dir: str | Path,
        *,
        model_sha: str,
        dim: int = 256,
        kind: str = "flat",
        checkpoint_every: int = 1000,
        threads: int = 1,
        hnsw_m: int = 32,
        ef_search: int = 256,
        ef_construction: int = 200,
        ivf_nprobe: int = 32,
        tombstone_fraction: float = 0.2,
        catalog_url: str = "",
        catalog_pool: int = 4,
        catalog_timeout_s: float = 5.0,
        poll_s: float = 0.5,
    ) -> None:
        if not model_sha:
            raise ValueError("model_sha must be a non-empty string")
        self.data_dir = Path(data_dir)
        self.model_sha = model_sha
        self.dim = int(dim)
        self.kind = kind
        self.checkpoint_every = int(checkpoint_every)
        self.threads = int(threads)
        self._store_args: dict[str, Any] = {
            "hnsw_m": hnsw_m,
            "ef_search": ef_search,
            "ef_construction": ef_construction,
            "ivf_nprobe": ivf_nprobe,
            "threads": threads,
            "tombstone_fraction": tombstone_fraction,
        }
        self.catalog_url = catalog_url  # "": SQLite in the data dir; postgresql://...: shared
        self._catalog_args = {"pool_size": int(catalog_pool), "timeout_s": float(catalog_timeout_s)}
        self.poll_s = float(poll_s)  # change-log tailing of a shared catalog; 0: off
        self._tail_stop = threading.Event()
        self._tail_thread: threading.Thread | None = None
        self.tail_error: str | None = None  # why the last poll of a shared catalog failed
        self._lock = threading.RLock()
        self._catalog: CatalogBase | None = None
        self._store: VectorStore | None = None
        self._applied_gen = 0  # catalog generation the store reflects
        self._checkpoint_gen: int | None = None  # generation of the checkpoint on disk
        self._since_checkpoint = 0
        self.reindex_skipped: list[str] = []  # ids the last reindex could not recompute
        self.opened_from: str | None = None  # "checkpoint", "checkpoint+replay" or "rebuild"
        self.checkpoint_set_aside: Path | None = None  # where an unreadable checkpoint went
        self.write_probe_interval_s = WRITE_PROBE_INTERVAL_S
        self._checkpoint_error: str | None = None  # why the last checkpoint failed, if it did
        self._checkpoint_retry_at = 0.0  # time.monotonic() before which no automatic retry
        self._last_probe = 0.0
        # an online rollout reads the change log from here on: checkpoints must not prune it
        self.prune_floor: int | None = None
        # on a shared catalog: follows rollouts across replicas (service/rollout.py), polled by
        # the tail thread before each replay
        self.coordinator: Any = None

    @property
    def catalog_path(self) -> Path:
        return self.data_dir / CATALOG_FILE

    @property
    def checkpoint_path(self) -> Path:
        return self.data_dir / CHECKPOINT_FILE

    @property
    def catalog(self) -> CatalogBase:
        """The open catalog (opened on first use, even when the store is not)."""
        with self._lock:
            if self._catalog is None:
                self.data_dir.mkdir(parents=True, exist_ok=True)
                if self.catalog_url:
                    from service.index.catalog.postgres import PgCatalog

                    self._catalog = PgCatalog(
                        self.catalog_url, descriptor_dim=self.dim, **self._catalog_args
                    )
                else:
                    self._catalog = Catalog(self.catalog_path, descriptor_dim=self.dim)
            return self._catalog

    @property
    def is_open(self) -> bool:
        return self._store is not None

    @property
    def lock(self) -> threading.RLock:
        """The mutation lock (held: no write commits, no checkpoint runs)."""
        return self._lock

    # --- lifecycle --------------------------------------------------------------------------------
    def open(self) -> None:
        """Load the checkpoint and replay newer changes, or rebuild from the catalog."""
        with self._lock:
            if self._store is not None:
                return
            catalog = self.catalog
            self._check_models(catalog)
            self._remove_stale_temp_files()
            if not self._load_checkpoint(catalog):
                self._rebuild(catalog)
                self.opened_from = "rebuild"
                if catalog.count():
                    try:
                        self.checkpoint()
                    except StorageUnavailable as exc:  # serve anyway: the checkpoint is derived
                        log.warning("no checkpoint after the rebuild: %s", exc.detail)
            if repair_map_names(catalog):  # logged writes: the store replays them
                self._sync_locked()
            log.info(
                "map index open: %d submaps, %s store, generation %d, model %s",
                self._require_store().ntotal,
                self.kind,
                self._applied_gen,
                self.model_sha[:12],
            )
            self._start_tail(catalog)

    def close(self) -> None:
        """Checkpoint if the store moved on since the last one, then close the catalog."""
        self._stop_tail()
        with self._lock:
            if self._store is not None and self._catalog is not None:
                try:
                    self._sync_locked()
                    if self._checkpoint_gen != self._applied_gen:
                        self.checkpoint()
                except Exception:
                    log.exception("checkpoint on close failed; the next start replays SQLite")
            self._store = None
            if self._catalog is not None:
                self._catalog.close()
                self._catalog = None

    def __enter__(self) -> MapIndex:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_models(self, catalog: CatalogBase) -> None:
        """Refuse descriptors computed by another model: they are not comparable with ours."""
        others = {sha: n for sha, n in catalog.model_shas().items() if sha != self.model_sha}
        if not others:
            return
        total = sum(others.values())
        shown = ", ".join(f"{sha[:12]} ({n})" for sha, n in sorted(others.items()))
        raise ModelMismatch(
            f"{total} stored descriptors in {self.catalog_path} were computed with another model "
            f"({shown}), but this service runs model {self.model_sha[:12]}. Run `pcan reindex` "
            "to recompute them from the stored clouds, or serve with the model they came from.",
            field="model_sha",
        )

    def _remove_stale_temp_files(self) -> None:
        """Delete checkpoint temp files left by processes that died mid-write."""
        for path in self.data_dir.glob(CHECKPOINT_FILE + ".tmp-*"):
            m = _TMP_RE.match(path.name)
            if m and _pid_alive(int(m.group(1))) and int(m.group(1)) != os.getpid():
                continue
            log.info("removing stale checkpoint temp file %s", path)
            try:
                path.unlink(missing_ok=True)
            except OSError as exc:  # a directory of that name, a read-only dir: not fatal
                log.warning("cannot remove %s: %s", path, exc)

    def _load_checkpoint(self, catalog: CatalogBase) -> bool:
        """Adopt the checkpoint when it belongs to this catalog and can be replayed forward."""
        path = self.checkpoint_path
        if not os.path.lexists(path):
            log.info("no checkpoint at %s: rebuilding the vector store from SQLite", path)
            return False
        args = {k: v for k, v in self._store_args.items() if k not in ("hnsw_m", "threads")}
        try:
            store, gen = VectorStore.load(path, threads=self.threads, **args)
        except CheckpointError as exc:
            self._set_aside(path, exc)
            return False
        catalog_gen = catalog.generation()
        reason = None
        if store.kind != self.kind or store.dim != self.dim:
            reason = f"it is a {store.kind}/{store.dim} store, configured {self.kind}/{self.dim}"
        elif store.extra.get("catalog_uuid") != catalog.uuid:
            reason = "it belongs to another catalog"
        elif store.extra.get("model_sha") != self.model_sha:
            reason = "it was built for another model"
        elif gen > catalog_gen:
            reason = f"its generation {gen} is ahead of the catalog's {catalog_gen}"
        elif gen < catalog.pruned_through():
            reason = f"changes after its generation {gen} are no longer in the change log"
        if reason:
            log.warning("ignoring checkpoint %s: %s", path, reason)
            return False
        self._store = store
        self._applied_gen = gen
        self._checkpoint_gen = gen
        self._since_checkpoint = 0
        replayed = self._sync_locked()
        if store.ntotal != catalog.count():
            log.warning(
                "checkpoint + replay gave %d vectors but the catalog has %d: rebuilding",
                store.ntotal,
                catalog.count(),
            )
            self._store = None
            return False
        self.opened_from = "checkpoint+replay" if replayed else "checkpoint"
        log.info("loaded checkpoint at generation %d, replayed %d changes", gen, replayed)
        return True

    def _set_aside(self, path: Path, exc: CheckpointError) -> None:
        """Move an unreadable checkpoint out of the way (kept for a post-mortem), never fail."""
        # Renamed, not deleted or overwritten in place: a directory or FIFO there would also make
        # every later checkpoint fail, and the bytes may tell what went wrong.
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        dest = path.with_name(f"{path.name}.corrupt-{stamp}")
        n = 1
        while os.path.lexists(dest):
            dest = path.with_name(f"{path.name}.corrupt-{stamp}-{n}")
            n += 1
        try:
            os.rename(path, dest)
        except OSError as err:
            log.error("unreadable checkpoint (%s) cannot be moved aside: %s", exc, err)
            return
        fsync_dir(path.parent)
        self.checkpoint_set_aside = dest
        log.warning(
            "unreadable checkpoint (%s): moved to %s, rebuilding the vector store from SQLite",
            exc,
            dest.name,
        )

    def _rebuild(self, catalog: CatalogBase) -> None:
        """Build the store from every descriptor in the catalog."""
        generation, ids, desc = catalog.snapshot()
        store = VectorStore(self.dim, self.kind, **self._store_args)
        store.add(ids, desc)
        self._store = store
        self._applied_gen = generation
        self._since_checkpoint = 0
        log.info("rebuilt %s store from %d descriptors", self.kind, len(ids))

    def vector_store(self) -> VectorStore:
        """The open vector store (NotReady before open)."""
        return self._require_store()

    def _require_store(self) -> VectorStore:
        store = self._store
        if store is None:
            raise NotReady("the map index is not open")
        return store

    # --- the change log drives the store --------------------------------------------------------
    def sync(self) -> int:
        """Apply catalog changes not yet in the store (e.g. made by another process)."""
        with self._lock:
            return self._sync_locked()

    def _sync_locked(self) -> int:
        store = self._require_store()
        catalog = self.catalog
        if catalog.pruned_through() > self._applied_gen:
            log.warning("change log was pruned past the store's generation: rebuilding")
            self._rebuild(catalog)
            return 0
        generation, n = self._replay(store, catalog, self._applied_gen, self._apply)
        self._applied_gen = generation
        self._since_checkpoint += n
        return n

    @staticmethod
    def _replay(
        store: Any, catalog: CatalogBase, since: int, apply: Callable[..., None]
    ) -> tuple[int, int]:
        """Apply the change log after ``since`` to ``store`` through ``apply(store, catalog,
        removed, added)``; (the generation it reflects then, how many entries)."""
        changes = catalog.changes_since(since)
        if not changes:
            return since, 0
        removed = sorted({i for _, op, i in changes if op == "remove"})
        last_op: dict[int, str] = {}
        for _, op, int_id in changes:
            last_op[int_id] = op
        added = sorted(i for i, op in last_op.items() if op == "add")
        apply(store, catalog, removed, added)
        return changes[-1][0], len(changes)

    def _apply(self, store: Any, catalog: Catalog, removed: list[int], added: list[int]) -> None:
        """Mirror removed, then added int ids into the store (the vector backend's hook)."""
        self._mirror(store, catalog, removed, added, self.model_sha)

    @staticmethod
    def _mirror(
        store: Any, catalog: CatalogBase, removed: list[int], added: list[int], model_sha: str
    ) -> None:
        """``_apply`` into a faiss store that holds ``model_sha``'s descriptors."""
        if removed:
            store.remove(np.asarray(removed, dtype=np.int64))
        if not added:
            return
        # one read, rows deleted since left out: the descriptors checked are the ones added (a
        # second read could see a switch that committed in between)
        recs = catalog.get_by_int_ids(added, with_descriptor=True)
        if catalog.shared:
            # another replica's rollout may have switched the catalog to another model: never
            # mix its descriptors into this store (the coordinator follows the switch first)
            other = {r.model_sha for r in recs.values()} - {model_sha}
            if other:
                raise ModelSwitchPending(sorted(other)[0])
        if recs:
            ids = np.array(sorted(recs), dtype=np.int64)
            desc = np.stack([recs[int(i)].descriptor for i in ids]).astype(np.float32, copy=False)
            store.add(ids, desc)

    def _after_write(self) -> None:
        """Bring the store up to date after a commit; checkpoint when enough has changed."""
        try:
            self._sync_locked()
        except ModelSwitchPending:
            log.info("the catalog switched model: the rollout coordinator follows it")
            return
        except Exception:
            # the write is committed; the next mutation, checkpoint or start-up replays it
            log.exception("vector store update failed after commit (will be replayed)")
            return
        self._maybe_checkpoint()

    # --- tailing a shared catalog ----------------------------------------------------------------
    def _start_tail(self, catalog: CatalogBase) -> None:
        """Start the change-log poll when other processes write this catalog (once)."""
        if not catalog.shared or self.poll_s <= 0:
            return
        if self._tail_thread is not None and self._tail_thread.is_alive():
            return
        self._tail_stop.clear()
        self._tail_thread = threading.Thread(
            target=self._tail, name="pcan-catalog-tail", daemon=True
        )
        self._tail_thread.start()

    def _stop_tail(self) -> None:
        self._tail_stop.set()
        thread, self._tail_thread = self._tail_thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=30)

    def _tail(self) -> None:
        """Every ``poll_s``: replay the changes other replicas committed, checkpoint when due."""
        while not self._tail_stop.wait(self.poll_s):
            try:
                coordinator = self.coordinator
                if coordinator is not None:
                    coordinator.poll()  # a rollout across replicas: lead, follow or switch
                with self._lock:
                    if self._store is None:  # closing, or a reindex rebuilds it
                        continue
                    if self._sync_locked():
                        self._maybe_checkpoint()
            except ModelSwitchPending:
                continue  # the next poll's coordinator follows the switch
            except StorageUnavailable as exc:
                if self.tail_error is None:
                    log.warning("cannot tail the catalog's change log: %s", exc.detail)
                self.tail_error = exc.detail
                continue
            except Exception as exc:
                log.exception("tailing the catalog's change log failed")
                self.tail_error = f"{type(exc).__name__}: {exc}"
                continue
            if self.tail_error is not None:
                log.info("catalog change log reachable again: tailing resumed")
                self.tail_error = None

    def _maybe_checkpoint(self) -> None:
        """Checkpoint when ``checkpoint_every`` changes were applied since the last one."""
        if 0 < self.checkpoint_every <= self._since_checkpoint:
            if time.monotonic() < self._checkpoint_retry_at:
                return  # the last one failed: do not rewrite the whole index on every write
            try:
                self.checkpoint()
            except Exception as exc:
                # the write is committed and must answer success; the next start replays SQLite
                self._checkpoint_retry_at = time.monotonic() + CHECKPOINT_RETRY_S
                if isinstance(exc, StorageUnavailable):
                    log.warning("checkpoint failed (%s); the next start replays SQLite", exc)
                else:
                    log.exception("checkpoint failed; the next start replays SQLite")

    def checkpoint(self) -> None:
        """Write the store atomically with the catalog generation it reflects."""
        with self._lock:
            store = self._require_store()
            self._sync_locked()
            catalog = self.catalog
            store.extra = {"catalog_uuid": catalog.uuid, "model_sha": self.model_sha}
            try:
                store.save(self.checkpoint_path, generation=self._applied_gen)
            except OSError as exc:
                reason = exc.strerror or type(exc).__name__  # no path: it may reach an answer
                self._checkpoint_error = reason
                log.error("cannot write checkpoint %s: %s", self.checkpoint_path, exc)
                raise StorageUnavailable(
                    f"the index checkpoint cannot be written: {reason}"
                ) from exc
            self._checkpoint_error = None
            self._checkpoint_gen = self._applied_gen
            self._since_checkpoint = 0
            floor = self.prune_floor
            catalog.prune_changes(
                self._applied_gen if floor is None else min(floor, self._applied_gen)
            )
            log.debug("checkpoint written at generation %d", self._applied_gen)

    def write_health(self) -> tuple[bool, str | None]:
        """(True, None) while the data dir takes writes, else (False, a short reason).

        Catalog writes failing for a storage reason come first; then failing checkpoints (writes
        still work, but a restart replays more). ``write_probe_interval_s`` after the last failed
        write (and after the last probe) a tiny write re-tests the catalog, so this clears once
        the fault is gone even if no client writes; any later failing write sets it again.
        """
        catalog = self._catalog
        if catalog is not None and catalog.write_error is not None:
            now = time.monotonic()
            if now - max(catalog.write_error_at, self._last_probe) >= self.write_probe_interval_s:
                self._last_probe = now
                catalog.probe_write()
            error = catalog.write_error
            if error is not None:
                return False, f"storage-unavailable: writes are failing ({error})"
        if self.tail_error is not None:  # a replica that cannot follow the shared catalog
            return False, f"storage-unavailable: the change log cannot be read ({self.tail_error})"
        if self._checkpoint_error is not None:
            return False, f"checkpoint-failing: index checkpoints fail ({self._checkpoint_error})"
        return True, None

    def read_problem(self) -> str | None:
        """None while the catalog answers a read, else the reason. A shared catalog (PostgreSQL)
        that fails writes usually fails reads too, and then no data route can work."""
        try:
            self.catalog.count()
        except StorageUnavailable as exc:
            return f"storage-unavailable: the catalog cannot be read ({exc.detail})"
        return None

    # --- mutations --------------------------------------------------------------------------------
    def add(
        self,
        *,
        descriptor: ArrayLike,
        model_sha: str | None = None,
        cloud: ArrayLike | None = None,
        upsert: bool = False,
        **meta: Any,
    ) -> SubmapRecord:
        """Ingest one submap; durable in SQLite and searchable when this returns.

        ``meta``: the fields of ``service.index.catalog.SubmapIn`` (id, northing, easting, lat, lon,
        run, timestamp, tags).
        """
        item = {**meta, "descriptor": descriptor, "model_sha": model_sha, "cloud": cloud}
        return self.add_many([item], upsert=upsert)[0]

    def add_many(
        self, items: Sequence[SubmapWrite | dict[str, Any]], *, upsert: bool = False
    ) -> list[SubmapRecord]:
        """Ingest many submaps in one transaction (all or nothing). ``items``: ``SubmapWrite``s,
        or dicts of their fields (validated by ``SubmapWrite.from_item``)."""
        self._require_store()
        writes = [SubmapWrite.from_item(item, index=i) for i, item in enumerate(items)]
        with self._lock:  # the model check too: an online rollout switches under this lock
            prepared = []
            for w in writes:
                sha = w.model_sha or self.model_sha
                if sha != self.model_sha:
                    raise ModelMismatch(
                        f"descriptor computed with model {sha[:12]}, the index holds model "
                        f"{self.model_sha[:12]}",
                        field="model_sha",
                    )
                prepared.append(w.of_model(sha))
            records = self.catalog.put_many(prepared, upsert=upsert)
            self._after_write()
        return records

    def delete(self, id: str, *, map: str | None = None) -> SubmapRecord:
        """Delete one submap (of ``map`` when given) from the catalog and the store."""
        self._require_store()
        with self._lock:
            record = self.catalog.delete(id, map=map)
            self._after_write()
        return record

    def delete_where(self, where: Filters) -> int:
        """Delete every submap matching ``where`` (one catalog transaction); how many."""
        self._require_store()
        with self._lock:
            n = self.catalog.delete_where(where)
            self._after_write()
        return n

    def delete_map(self, name: str) -> int:
        """Delete a map and its submaps (one catalog transaction); how many submaps."""
        self._require_store()
        with self._lock:
            n = self.catalog.delete_map(name)
            self._after_write()
        return n

    def create_map(
        self, name: str, description: str = "", frame: str = "unspecified"
    ) -> dict[str, Any]:
        """A new, empty map in ``frame`` (its describe_map record); AlreadyExists when the name
        is taken."""
        with self._lock:
            return self.catalog.create_map(name, description, frame)

    def map_frame(self, name: str) -> str:
        """The frame of map ``name`` ('unspecified' for a map that does not exist)."""
        return self.catalog.map_frame(name)

    def move_to_map(self, where: Filters, dest: str, *, drop_tag: str | None = None) -> int:
        """Move every submap matching ``where`` into map ``dest`` (dropping tag ``drop_tag``) in
        one catalog transaction; how many."""
        self._require_store()
        with self._lock:
            n = self.catalog.move_to_map(where, dest, drop_tag=drop_tag)
            self._after_write()
        return n

    # --- reads: maps ------------------------------------------------------------------------------
    def has_map(self, name: str) -> bool:
        """Whether map ``name`` exists."""
        return self.catalog.has_map(name)

    def describe_map(self, name: str) -> dict[str, Any]:
        """Count, bounding box, runs and model shas of one map; NotFound when absent."""
        return self.catalog.describe_map(name)

    def maps(self) -> list[dict[str, Any]]:
        """Every map with its submap count, by name."""
        return self.catalog.maps()

    # --- reads: submaps ---------------------------------------------------------------------------
    def existing(self, ids: Sequence[str]) -> set[str]:
        """Which of ``ids`` are stored (one query)."""
        return self.catalog.existing(ids)

    def count_where(self, where: Filters) -> int:
        """How many submaps match ``where``."""
        return self.catalog.count_where(where)

    def int_ids_where(self, where: Filters) -> NDArray[np.int64]:
        """Int ids (n,) of the submaps matching ``where``, ascending."""
        return self.catalog.int_ids_where(where)

    def get_by_int_ids(
        self, int_ids: Sequence[int] | NDArray[np.int64], *, with_descriptor: bool = False
    ) -> dict[int, SubmapRecord]:
        """Records keyed by int id; ids that do not exist are left out."""
        return self.catalog.get_by_int_ids(int_ids, with_descriptor=with_descriptor)

    def clouds_for(self, int_ids: Sequence[int]) -> dict[int, NDArray[np.float32]]:
        """Stored prepared clouds (N, 3) keyed by int id; ids without one are left out."""
        return self.catalog.clouds_for(int_ids)

    # --- a rollout across replicas: the shared catalog's part (PostgreSQL; service/rollout.py) ----
    def get_metas(self, keys: Sequence[str]) -> dict[str, str]:
        """The catalog's meta settings among ``keys`` that are set (one query)."""
        return self.catalog.get_metas(keys)

    def set_meta_if(self, key: str, value: str, *, expect: str | None) -> bool:
        """Set meta ``key`` to ``value`` if it holds ``expect`` (one write transaction)."""
        return self.catalog.set_meta_if(key, value, expect=expect)

    def try_session_lock(self, key: int) -> Any:
        """A connection holding the catalog's session advisory lock ``key``, or None."""
        return self.catalog.try_session_lock(key)

    def unstaged(self, model_sha: str) -> tuple[list[int], list[str]]:
        """Submaps of another model without a staged ``model_sha`` descriptor: (int ids with a
        cloud, ids without one)."""
        return self.catalog.unstaged(model_sha)

    def stage_descriptors(
        self, model_sha: str, int_ids: Sequence[int], descriptors: NDArray[np.float32]
    ) -> None:
        """Stage ``model_sha``'s descriptors of ``int_ids`` for its switch."""
        self.catalog.stage_descriptors(model_sha, int_ids, descriptors)

    def drop_staged(self, model_sha: str | None = None) -> None:
        """Forget the staged descriptors of ``model_sha`` (every model's when None)."""
        self.catalog.drop_staged(model_sha)

    def switch_model(self, model_sha: str, embed: Callable, **kw: Any) -> int:
        """The catalog's switch to ``model_sha`` in one write transaction
        (``PgCatalog.switch_model``); the generation at the switch."""
        return self.catalog.switch_model(model_sha, embed, **kw)

    # --- reads: models and the change log (rollout, migrate) --------------------------------------
    @property
    def is_shared(self) -> bool:
        """Whether the catalog is shared by replicas (PostgreSQL)."""
        return bool(getattr(self.catalog, "shared", False))

    def get_meta(self, key: str, default: str | None = None) -> str | None:
        """One string setting of the catalog's meta table, or ``default``."""
        return self.catalog.get_meta(key, default)

    def set_meta(self, key: str, value: str) -> None:
        """Store one string setting in the catalog's meta table."""
        with self._lock:
            self.catalog.set_meta(key, value)

    def model_shas(self) -> dict[str, int]:
        """How many descriptors each model sha computed."""
        return self.catalog.model_shas()

    def int_ids_not_of_model(self, model_sha: str) -> tuple[list[int], list[str]]:
        """Submaps not embedded by ``model_sha``: (int ids with a cloud, ids without one)."""
        return self.catalog.int_ids_not_of_model(model_sha)

    def generation(self) -> int:
        """The catalog's highest change sequence number (0 when fresh)."""
        return self.catalog.generation()

    def changes_since(self, generation: int) -> list[tuple[int, str, int]]:
        """Change-log entries (seq, 'add' | 'remove', int_id) after ``generation``, in order."""
        return self.catalog.changes_since(generation)

    def pruned_through(self) -> int:
        """Highest change seq that may have been pruned from the log (0 when none)."""
        return self.catalog.pruned_through()

    # --- reads ------------------------------------------------------------------------------------
    def get(
        self, id: str, *, with_descriptor: bool = False, map: str | None = None
    ) -> SubmapRecord:
        """One submap by id (in ``map`` when given); NotFound when absent."""
        return self.catalog.get(id, with_descriptor=with_descriptor, map=map)

    def list(
        self,
        *,
        offset: int = 0,
        limit: int = 100,
        run: str | None = None,
        near: tuple[float, float, float] | None = None,
        where: Filters | None = None,
    ) -> tuple[list[SubmapRecord], int]:
        """A page of submaps ordered by int id and the total matching."""
        return self.catalog.list(offset=offset, limit=limit, run=run, near=near, where=where)

    def get_cloud(self, id: str) -> NDArray[np.float32] | None:
        """The stored prepared cloud (N, 3) of a submap, or None."""
        return self.catalog.get_cloud(id)

    def get_metric_cloud(self, id: str) -> NDArray[np.float32] | None:
        """The stored metric cloud (N, 3) of a submap, or None; ``CorruptCloud`` when damaged."""
        return self.catalog.get_metric_cloud(id)

    def metric_clouds_for(
        self, int_ids: Sequence[int], *, damaged: list[int] | None = None
    ) -> dict[int, NDArray[np.float32]]:
        """Metric clouds (N, 3) of these submaps (those without one, or with a damaged one, are
        left out; the damaged ones' int ids are appended to ``damaged``)."""
        return self.catalog.metric_clouds_for(int_ids, damaged=damaged)

    def count(self) -> int:
        """Number of submaps in the catalog."""
        return self.catalog.count()

    def search(
        self,
        descriptors: NDArray[np.float32],
        k: int,
        *,
        near: tuple[float, float, float] | None = None,
        where: Filters | None = None,
        model_sha: str | None = None,
    ) -> list[list[Match]]:
        """Top-k (record, L2 distance) per query descriptor (Q, D) or (D,), nearest first,
        among the submaps matching ``where`` (map, run, tags, time) and ``near``; with
        ``model_sha`` (the model that computed them), ``ModelSwitched`` when it is no longer
        the index's."""
        store = self._require_store()
        # read after the store: a switch (adopt_generation) sets the sha before the store
        if model_sha is not None and model_sha != self.model_sha:
            raise ModelSwitched(model_sha)
        q = np.asarray(descriptors, dtype=np.float32)
        if q.ndim == 1:
            q = q[None]
        if q.ndim != 2 or q.shape[1] != self.dim:
            raise InvalidInput(
                f"query descriptors must have shape (Q, {self.dim}), got {q.shape}",
                field="descriptor",
            )
        if near is not None:
            where = replace(where or Filters(), near=near)
        dist, ids = self._search_store(store, q, k, where)
        records = self.catalog.get_by_int_ids(np.unique(ids[ids >= 0]))
        out: list[list[Match]] = []
        for drow, irow in zip(dist, ids, strict=True):
            # an id deleted between the vector search and the lookup is simply dropped
            pairs = zip(drow.tolist(), irow.tolist(), strict=True)
            out.append([(records[i], d) for d, i in pairs if i in records])
        return out

    def _search_store(
        self, store: Any, q: NDArray[np.float32], k: int, where: Filters | None
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        """(distances, ids) (Q, k) among the submaps matching ``where`` (the backend's hook)."""
        subset = None
        # a map filter needs a subset only when other maps hold submaps
        if where is not None and (
            where.beyond_map()
            or (where.map is not None and self.catalog.other_maps_used(where.map))
        ):
            subset = self.catalog.int_ids_where(where)
            if not len(subset):
                return np.full((len(q), k), np.inf, np.float32), np.full((len(q), k), -1, np.int64)
        return store.search(q, k, subset=subset)

    @property
    def size(self) -> int:
        """Vectors in the store (safe for metrics and after a committed write: faiss counts in
        memory; Milvus counts again after its own writes, and returns the last count when down)."""
        store = self._store
        return store.ntotal if store is not None else 0

    def stats(self) -> dict[str, Any]:
        """Size, backend, generations and model of the index."""
        catalog = self.catalog
        store = self._store
        return {
            "backend": self.backend,
            "size": store.ntotal if store is not None else None,
            "count": catalog.count(),
            "kind": self.kind,
            "dim": self.dim,
            "generation": catalog.generation(),
            "applied_generation": self._applied_gen,
            "checkpoint_generation": self._checkpoint_gen,
            "tombstones": store.n_tombstones if store is not None else 0,
            "ivf_lists": store.ivf_lists if store is not None else None,
            "model_sha": self.model_sha,
            "model_shas": catalog.model_shas(),
            "open": store is not None,
            "opened_from": self.opened_from,
            "write_error": catalog.write_error,
            "catalog": "postgresql" if self.catalog_url else "sqlite",
            "tail_error": self.tail_error,
            "checkpoint_error": self._checkpoint_error,
        }

    # --- online rollout: a new generation built beside the serving one ---------------------------
    def new_store(self, model_sha: str | None = None) -> VectorStore:
        """An empty vector store configured like the serving one (for ``model_sha``'s
        descriptors: the faiss store does not need to know)."""
        return VectorStore(self.dim, self.kind, **self._store_args)

    def stage_store(self, model_sha: str) -> Any:
        """What a rollout across replicas fills beside the staged descriptors: nothing here
        (each replica builds its faiss store from the catalog at the switch)."""
        return None

    def switch_meta(self) -> dict[str, str]:
        """The catalog meta a rollout's switch sets for the vector backend: none here."""
        return {}

    def discard_generation(self) -> bool:
        """Drop what a stopped rollout built outside this process: nothing here."""
        return True

    def snapshot_store(self) -> tuple[int, VectorStore]:
        """(generation, a new store of every descriptor in the catalog at that generation)."""
        generation, ids, desc = self.catalog.snapshot()
        store = self.new_store()
        store.add(ids, desc)
        return generation, store

    def adopt_store(
        self, model_sha: str, store: VectorStore, generation: int, *, checkpoint: bool = True
    ) -> None:
        """Serve ``model_sha`` from ``store``, which holds the catalog's descriptors at
        ``generation`` (another replica's rollout switched the shared catalog): the changes after
        it are replayed into it. Call with ``lock`` held. Nothing changes when the replay fails
        (e.g. the catalog unreachable a moment): the old model and store go on serving."""
        with self._lock:
            self._require_store()

            def apply(store: Any, catalog: CatalogBase, removed: list[int], added: list[int]):
                self._mirror(store, catalog, removed, added, model_sha)

            # replayed into the new store before anything is swapped
            applied, _n = self._replay(store, self.catalog, generation, apply)
            old = self.model_sha
            self.model_sha = model_sha  # before the store: see search()
            self._store = store
            self._applied_gen = applied
            self._checkpoint_gen = None
            self._since_checkpoint = 0
            log.info("switched from model %s to %s (%d submaps)", old[:12], model_sha[:12],
                     store.ntotal)  # fmt: skip
            if checkpoint:
                self.checkpoint_or_warn()

    def checkpoint_or_warn(self) -> None:
        """``checkpoint``, logging instead of raising when the data dir refuses it."""
        try:
            self.checkpoint()
        except StorageUnavailable as exc:  # serve anyway: the next start rebuilds
            log.warning("no checkpoint after the switch: %s", exc.detail)

    def adopt_generation(
        self, model_sha: str, store: VectorStore, int_ids: NDArray[np.int64], desc: NDArray
    ) -> None:
        """Switch to a new model's generation atomically: its descriptors (n, D) of every
        submap ``int_ids`` (n,) replace the old ones in one catalog transaction, then ``store``
        (holding exactly them) serves. Call with ``lock`` held and the change log caught up."""
        with self._lock:
            self._require_store()
            if len(int_ids):
                self.catalog.set_descriptors(int_ids.tolist(), desc, model_sha=model_sha)
            generation = self.catalog.generation()
            old = self.model_sha
            self.model_sha = model_sha  # before the store: see search()
            self._store = store
            self._applied_gen = generation
            self._checkpoint_gen = None
            self._since_checkpoint = 0
            log.info(
                "switched from model %s to %s (%d submaps)", old[:12], model_sha[:12], len(int_ids)
            )
            try:
                self.checkpoint()
            except StorageUnavailable as exc:  # serve anyway: the next start rebuilds
                log.warning("no checkpoint after the switch: %s", exc.detail)

    # --- reindex ----------------------------------------------------------------------------------
    def reindex(
        self,
        embed_cloud: Callable[[NDArray[np.float32]], NDArray[np.float32]],
        new_model_sha: str,
        batch_size: int = 16,
        progress: Callable[[int, int], None] | None = None,
    ) -> int:
        """Recompute descriptors from stored clouds (B, N, 3) -> (B, D); returns how many."""
        # Works on an index that refused to open. One transaction per batch, so an interrupted
        # reindex resumes where it stopped. Submaps without a stored cloud are skipped and listed
        # in ``reindex_skipped``; the index opens again only once none of them is left.
        if not new_model_sha:
            raise ValueError("new_model_sha must be a non-empty string")
        if batch_size <= 0:
            raise ValueError("batch_size must be positive")
        with self._lock:
            catalog = self.catalog
            todo, skipped = catalog.int_ids_not_of_model(new_model_sha)
            done = 0
            if progress is not None:
                progress(0, len(todo))
            for start in range(0, len(todo), batch_size):
                clouds = catalog.clouds_for(todo[start : start + batch_size])
                by_shape: dict[tuple[int, ...], list[int]] = {}
                for int_id, cloud in clouds.items():
                    by_shape.setdefault(cloud.shape, []).append(int_id)
                for group in by_shape.values():
                    batch = np.stack([clouds[i] for i in group])
                    desc = np.asarray(embed_cloud(batch), dtype=np.float32)
                    if desc.shape != (len(group), self.dim):
                        raise InvalidInput(
                            f"embed_cloud returned shape {desc.shape}, "
                            f"expected ({len(group)}, {self.dim})",
                            field="descriptor",
                        )
                    catalog.set_descriptors(group, desc, model_sha=new_model_sha)
                    done += len(group)
                if progress is not None:
                    progress(done, len(todo))
            self.reindex_skipped = skipped
            if catalog.get_meta(SERVING_MODEL_KEY) is not None:  # set by a rollout across replicas
                catalog.set_meta(SERVING_MODEL_KEY, new_model_sha)
            if skipped:
                log.warning(
                    "%d submaps have no stored cloud and keep descriptors from another model "
                    "(e.g. %s): re-ingest them from the original scans or delete them; the index "
                    "will not open until every descriptor comes from model %s",
                    len(skipped),
                    ", ".join(skipped[:5]),
                    new_model_sha[:12],
                )
            log.info("reindexed %d submaps with model %s", done, new_model_sha[:12])
            # every vector changed: rebuild the store for the new model
            self.model_sha = new_model_sha
            self._store = None
            self._checkpoint_gen = None
            if not skipped:
                self.open()
        return done


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
