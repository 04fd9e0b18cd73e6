"""Online model rollout: a new model beside the serving one, a new index generation built in the
background, one atomic switch.

1. ``start`` loads the new model next to the old one and checks that it can replace it (same
   descriptor size and preprocessing, every submap has a stored prepared cloud).
2. A background thread re-embeds every stored cloud with the new model into a new vector store,
   batch by batch (progress in ``status()``: ``/v1/info`` and ``GET /v1/admin/reindex``).
   Meanwhile the old model and the old vectors answer every query, and writes go on as usual
   (embedded by the old model, committed to the catalog and its change log).
3. Catch-up: the change log since the start is replayed into the new generation (writes
   re-embedded from their stored clouds by the new model, deletes removed), until little is left.
4. Switch, with the index's mutation lock held (writes wait, queries do not): the last changes
   are replayed, the new descriptors replace the old in one catalog transaction, the new store
   and the new model start serving together. A write embedded by the old model that commits
   after the switch is refused by the index and embedded again (``Pipeline.store_embedded``);
   a query embedded by the old model is embedded again (``Pipeline._embed_and_search``).

A failed or stopped rollout leaves the old model serving, untouched. On one replica the change
log is not pruned past the rollout's cursor while it runs (``MapIndex.prune_floor``, which the
checkpoints of faiss and of Milvus both respect). Across replicas no floor is needed: PostgreSQL
checkpoints do not prune the log (``PgCatalog.prune_changes``), so a follower's replay from the
generation its snapshot reflects always finds it.

Across replicas (a PostgreSQL catalog; the vectors in faiss per replica, or in Milvus: see the
end), the catalog coordinates:

1. ``start`` on any replica loads and checks the model, takes the rollout's session advisory
   lock (``pg_try_advisory_lock``: that replica leads; a second start anywhere is 409) and
   records the target (``rollout_target_sha`` / ``_path``, ``rollout_state=embedding``) in the
   catalog's meta table.
2. Every replica's change-log tail polls those keys (``poll``): a follower loads the target
   model from its own models folder in the background, so it holds it before the switch.
3. The leader embeds every submap not yet staged with the new model into the catalog's
   ``rollout_descriptors`` table (so the work survives the leader), re-reads what was written
   meanwhile until little is left, then switches in one write transaction
   (``PgCatalog.switch_model``): the last few are embedded, every descriptor is replaced by its
   staged one, ``serving_model_sha`` becomes the new sha. Every replica's writes wait for that
   transaction (the catalog's write lock); from then on a write of the old model's descriptors is
   refused in its own transaction (``CatalogBase.put_many``), so a replica that has not switched
   yet cannot store them: ``Pipeline`` follows the switch at once (``follow``) and embeds it
   again with the new model. No write is lost.
4. The leader, then each follower at its next poll (``follow``), builds a new faiss store from
   the catalog's snapshot (new descriptors only), replays the changes after it and swaps store
   and model together under its mutation lock (a replay that fails swaps nothing, and a replica
   whose index or pipeline is not on the catalog's model follows again at its next poll). Until
   then it answers queries with the old model and the old store, consistently; its tail never
   mixes new descriptors into the old store (``MapIndex`` raises ``ModelSwitchPending``
   instead).

The leader dying (kill -9, a stop, a restart) releases its lock with its connection: the target
stays pending, and the next replica to poll takes the lock and resumes from the staged
descriptors (or a restarted replica does). ``DELETE /v1/admin/reindex`` aborts: the target is
marked ``aborted`` under the write lock (so it cannot race the switch), the leader stops and the
staging is emptied; the old model keeps serving everywhere. A switch that committed is final: a
replica restarted with the old ``PCAN_MODEL__PATH`` serves the rolled-out model (``factory``).

With the vectors in Milvus (``service/index/milvus_generations.py``) the new generation is a new
collection set (``<prefix>_g<n>``) beside the serving one, and the catalog names the serving one:
- on one replica, ``index.new_store`` creates it at the start, it is filled and caught up as the
  faiss store is, and ``adopt_generation`` names it in the catalog at the switch;
- across replicas, ``index.stage_store`` creates it (or resumes the pending one a dead leader
  filled) and records it as the target; the leader writes each batch into it before staging it,
  the switch's transaction names it (``index.switch_meta``), and every replica's
  ``snapshot_store`` opens it (no rebuild: the leader filled it) and ``adopt_store`` replays the
  change log after the point its fill started, checks the count at Strong consistency and swaps.
The old generation is dropped by the last replica to leave it (session advisory locks, shared
while serving); an abort or a failure drops the half-built one (``index.discard_generation``).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from service.confidence import ConfidenceModel, descriptor_gate
from service.errors import (
    AlreadyExists,
    InvalidInput,
    ManifestError,
    PcanError,
    StorageUnavailable,
    VectorStoreUnavailable,
)
from service.index.catalog.base import SERVING_MODEL_KEY
from service.pipeline import Serving

log = logging.getLogger(__name__)

CATCH_UP_ROUNDS = 20  # unlocked catch-up passes before the locked switch
SMALL_DELTA = 32  # changes left at which the switch takes the lock
META_PATH, META_SHA = "rollout_model_path", "rollout_model_sha"
# a rollout across replicas: the catalog's meta keys and the leader's session advisory lock
TARGET_SHA, TARGET_PATH, TARGET_STATE = "rollout_target_sha", "rollout_target_path", "rollout_state"
SHARED_KEYS = (SERVING_MODEL_KEY, TARGET_SHA, TARGET_PATH, TARGET_STATE, META_PATH, META_SHA)
ROLLOUT_LOCK_KEY = 0x70636172  # "pcar"; the catalog's write lock is "pcan"
LEAD_RETRY_S = 2.0  # a follower tries to take over a pending rollout's lead at most this often
LOAD_RETRY_S = 30.0  # a follower that could not load the target model retries this often


class RolloutBusy(AlreadyExists):
    type = "rollout-in-progress"
    title = "A model rollout is in progress"


class _Stopped(Exception):
    pass


@dataclass
class RolloutStatus:
    """What the last rollout did (``state``: idle, embedding, catching-up, switching, done,
    failed)."""

    state: str = "idle"
    model_path: str | None = None
    from_sha: str | None = None
    to_sha: str | None = None
    total: int = 0  # submaps at the start
    done: int = 0  # of them re-embedded
    replayed: int = 0  # change-log entries applied to the new generation
    started_at: float | None = None
    finished_at: float | None = None
    error: str | None = None
    role: str | None = None  # across replicas: "leader" (re-embeds, switches) or "follower"

    def public(self) -> dict[str, Any]:
        return asdict(self)


class Rollout:
    """One rollout at a time for one pipeline; ``load_engine(path)`` builds an engine."""

    def __init__(
        self,
        pipeline,
        load_engine: Callable[[Path], Any],
        *,
        batch_size: int = 16,
        store_clouds: bool = True,
        nice: int = 0,
        models_dir: Path | None = None,
    ) -> None:
        self.pipeline = pipeline
        self.load_engine = load_engine
        self.models_dir = None if models_dir is None else Path(models_dir).resolve()
        self.batch_size = int(batch_size)
        self.store_clouds = store_clouds
        self.nice = int(nice)
        self._status = RolloutStatus()
        self._lock = threading.Lock()  # guards _status, _busy and _thread
        self._busy = False  # a rollout is loading its model or running
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        # across replicas (a shared PostgreSQL catalog, faiss per replica): the target models
        # loaded ahead of the switch, and who follows it
        self._engines: dict[str, Any] = {}
        self._loading = False
        self._load_retry_at = 0.0  # time.monotonic() before which a failed load is not retried
        self._lead_retry_at = 0.0
        self._follow_lock = threading.Lock()  # one switch at a time (the tail's, a write's)
        self._follow_error: str | None = None
        index = pipeline.index
        self.shared = bool(index.is_shared)
        if self.shared:
            index.coordinator = self  # polled by the index's change-log tail

    # --- control ------------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        with self._lock:
            return self._status.public()

    @property
    def running(self) -> bool:
        with self._lock:
            return self._busy

    def start(self, model_path: str | Path, *, expect_sha: str | None = None) -> dict[str, Any]:
        """Load and check the new model, then rebuild in the background; the status."""
        with self._lock:
            if self._busy:
                raise RolloutBusy(
                    f"a rollout ({self._status.state}, {self._status.done}/"
                    f"{self._status.total}) is running; wait for it",
                    field="model_path",
                )
            self._busy = True  # taken before the (slow) model load: a second start is refused
        lock = None
        try:
            engine = self._load_checked(Path(model_path), expect_sha)
            lock = self._claim(engine, str(model_path)) if self.shared else None
            return self._begin(engine, str(model_path), lock)
        except BaseException:
            if lock is not None:  # claimed, but the rebuild never started: give up the lead
                lock.close()
            with self._lock:
                self._busy = False
            raise

    def _begin(self, engine, path: str, lock) -> dict[str, Any]:
        """Run the rebuild in the background (``_busy`` is held); the status."""
        index = self.pipeline.index
        with self._lock:
            self._stop.clear()
            self._status = RolloutStatus(
                state="embedding",
                model_path=path,
                from_sha=index.model_sha,
                to_sha=engine.sha,
                started_at=time.time(),
                role=None if lock is None else "leader",
            )
            self._thread = threading.Thread(
                target=self._run, args=(engine, lock), name="pcan-rollout", daemon=True
            )
            self._thread.start()
            return self._status.public()

    def _claim(self, engine, path: str):
        """Lead a rollout across replicas: the session lock, the target in the catalog."""
        catalog = self.pipeline.index
        meta = catalog.get_metas(SHARED_KEYS)
        serving = meta.get(SERVING_MODEL_KEY)
        if serving and not self._followed(serving):
            # its index (e.g. its Milvus generation) is not the catalog's: what it would build
            # and switch to would start from the wrong one
            raise RolloutBusy(
                f"this replica has not followed the catalog's switch to model {serving[:12]} "
                f"yet (it serves {self.pipeline.index.model_sha[:12]}): start the rollout on a "
                "replica that serves it, or once this one follows (GET /v1/info)",
                field="model_path",
            )
        pending = meta.get(TARGET_SHA) if meta.get(TARGET_STATE) == "embedding" else None
        if pending and pending != engine.sha:
            raise RolloutBusy(
                f"a rollout to model {pending[:12]} is pending on this catalog: wait for it or "
                "abort it (DELETE /v1/admin/reindex)",
                field="model_path",
            )
        lock = catalog.try_session_lock(ROLLOUT_LOCK_KEY)
        if lock is None:
            raise RolloutBusy(
                "another replica leads a rollout on this catalog (GET /v1/admin/reindex there "
                "shows it; every replica switches when it is done)",
                field="model_path",
            )
        try:  # the state last: a follower reads a pending target only once sha and path are set
            for key, value in ((TARGET_SHA, engine.sha), (TARGET_PATH, path)):
                catalog.set_meta(key, value)
            catalog.set_meta(TARGET_STATE, "embedding")
        except BaseException:
            lock.close()
            raise
        self._engines = {engine.sha: engine}
        return lock

    def abort(self) -> dict[str, Any]:
        """Stop the running rollout; across replicas also the one another replica leads (the
        target is marked aborted, the leader stops, the staging is emptied). 409 when there is
        none, or when it switched already."""
        if not self.shared:
            if not self.running:
                raise AlreadyExists("no rollout is running", field="model_path")
            self._stop.set()
            self.stop()
            self._set(error="aborted")
            return self.status()
        catalog = self.pipeline.index
        meta = catalog.get_metas(SHARED_KEYS)
        target = meta.get(TARGET_SHA)
        if not target or meta.get(TARGET_STATE) != "embedding":
            raise AlreadyExists("no rollout is pending on this catalog", field="model_path")
        # compare-and-set under the catalog's write lock: it cannot race the switch
        if not catalog.set_meta_if(TARGET_STATE, "aborted", expect="embedding"):
            raise AlreadyExists("the rollout switched already", field="model_path")
        self._stop.set()
        self.stop()
        lock = catalog.try_session_lock(ROLLOUT_LOCK_KEY)
        if lock is not None:  # no leader left (or it stopped): empty the staging here
            try:
                catalog.drop_staged()
                # Milvus: the half-built collections, best effort (the abort committed: a
                # failure here must not answer 503; a later start drops what is left)
                self._discard()
            finally:
                lock.close()
        self._engines = {}
        with self._lock:
            if self._status.to_sha == target:
                self._status.state, self._status.error = "failed", "aborted"
                self._status.finished_at = time.time()
        return self.status()

    def stop(self, timeout_s: float = 30.0) -> None:
        """Ask a running rollout to stop (the old model keeps serving) and wait for it."""
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout_s)

    def _load_checked(self, path: Path, expect_sha: str | None):
        pipeline, index = self.pipeline, self.pipeline.index
        if not self.store_clouds:
            raise AlreadyExists(
                "this service does not store prepared clouds (PCAN_INDEX__STORE_CLOUDS=false): "
                "there is nothing to re-embed; re-ingest with the new model instead",
                field="model_path",
            )
        if self.models_dir is not None and not path.resolve().is_relative_to(self.models_dir):
            # checked before the file's existence: the answer must not tell what exists elsewhere
            raise InvalidInput(
                f"model_path must lie under the models folder {self.models_dir} "
                "(PCAN_MODEL__ROLLOUT_DIR)",
                field="model_path",
            )
        if not path.is_file():
            raise InvalidInput(f"no model file at {path}", field="model_path")
        try:
            engine = self.load_engine(path)
        except ManifestError as exc:
            raise InvalidInput(
                f"the model cannot be loaded: {exc.detail}", field="model_path"
            ) from None
        except Exception as exc:  # e.g. ONNX Runtime refusing the graph: the file's fault
            log.warning("the model %s cannot be loaded", path, exc_info=True)
            raise InvalidInput(
                f"the model cannot be loaded: {type(exc).__name__}", field="model_path"
            ) from None
        if expect_sha is not None and engine.sha != expect_sha:
            raise InvalidInput(
                f"the model's sha256 is {engine.sha}, not the expected {expect_sha}",
                field="sha256",
            )
        if engine.sha == index.model_sha:
            raise AlreadyExists(
                f"model {engine.sha[:12]} is the one serving already", field="model_path"
            )
        old = pipeline.engine
        if engine.descriptor_dim != index.dim:
            raise InvalidInput(
                f"the new model's descriptors have {engine.descriptor_dim} dimensions, the "
                f"index {index.dim}: roll it out offline (pcan reindex) with a new data dir",
                field="model_path",
            )
        if (
            engine.num_points != old.num_points
            or engine.manifest.preprocess != old.manifest.preprocess
        ):
            raise InvalidInput(
                "the new model expects other preprocessing (num_points or the manifest's "
                "preprocess block) than the stored clouds were prepared with: re-ingest the "
                "original scans with it instead",
                field="model_path",
            )
        _todo, without = index.int_ids_not_of_model(engine.sha)
        if without:
            raise AlreadyExists(
                f"{len(without)} submaps have no stored cloud (e.g. {without[0]!r}) and cannot "
                "be re-embedded: re-ingest or delete them first",
                field="model_path",
            )
        return engine

    # --- the background work ------------------------------------------------------------------
    def _set(self, **changes: Any) -> None:
        with self._lock:
            for k, v in changes.items():
                setattr(self._status, k, v)

    def _run(self, engine, lock=None) -> None:
        index = self.pipeline.index
        if self.nice > 0:
            try:
                import os

                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.nice)
            except (AttributeError, OSError):  # not Linux: same priority
                pass
        try:
            if lock is not None:
                self._rebuild_shared(engine)
            else:
                self._rebuild_and_switch(engine)
        except _Stopped:
            self._set(state="failed", error="stopped", finished_at=time.time())
            log.warning("model rollout to %s stopped; the old model keeps serving", engine.sha[:12])
        except Exception as exc:
            detail = exc.detail if isinstance(exc, PcanError) else f"{type(exc).__name__}: {exc}"
            self._set(state="failed", error=detail, finished_at=time.time())
            log.exception(
                "model rollout to %s failed; the old model keeps serving", engine.sha[:12]
            )
            if (
                lock is not None
                and not isinstance(exc, (StorageUnavailable, VectorStoreUnavailable))
                and not self._stop.is_set()
            ):
                # what failed here fails on every replica: no other one resumes it (a stop, or a
                # lost catalog or Milvus, leaves it pending for the next leader: a shutdown that
                # closed the index under a leader still at work fails it here, not everywhere)
                self._mark_failed()
        finally:
            if lock is not None:
                self._release(engine, lock)
            elif self._status.state != "done":
                self._discard()
            index.prune_floor = None
            with self._lock:
                self._busy = False

    def _embed(self, engine, int_ids: list[int]) -> dict[int, np.ndarray]:
        """New-model descriptors of these submaps' stored clouds (deleted ones are left out)."""
        out: dict[int, np.ndarray] = {}
        catalog = self.pipeline.index
        for start in range(0, len(int_ids), self.batch_size):
            if self._stop.is_set():
                raise _Stopped
            out.update(
                self._embed_clouds(
                    engine, catalog.clouds_for(int_ids[start : start + self.batch_size])
                )
            )
        return out

    def _embed_clouds(self, engine, clouds: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
        """New-model descriptors of these clouds (keyed by int id), ``batch_size`` at a time."""
        out: dict[int, np.ndarray] = {}
        by_shape: dict[tuple[int, ...], list[int]] = {}
        for int_id, cloud in clouds.items():
            by_shape.setdefault(cloud.shape, []).append(int_id)
        for same in by_shape.values():
            for start in range(0, len(same), self.batch_size):
                if self._stop.is_set():
                    raise _Stopped
                group = same[start : start + self.batch_size]
                desc = engine.embed(np.stack([clouds[i] for i in group])).descriptors
                out.update(zip(group, np.asarray(desc, np.float32), strict=True))
        return out

    def _catch_up(self, engine, vecs: dict[int, np.ndarray], store, cursor: int) -> int:
        """Replay change-log entries after ``cursor`` into ``vecs`` (and ``store`` when
        built); the new cursor."""
        catalog = self.pipeline.index
        if catalog.pruned_through() > cursor:
            raise RuntimeError("the change log was pruned past the rollout's cursor")
        changes = catalog.changes_since(cursor)
        if not changes:
            return cursor
        last: dict[int, str] = {}
        for _seq, op, int_id in changes:
            last[int_id] = op
        touched = sorted(last)
        fresh = self._embed(engine, [i for i in touched if last[i] == "add"])
        gone = [i for i in touched if i not in fresh]  # removed, or added and removed again
        missing = [i for i in touched if last[i] == "add" and i not in fresh]
        if missing:
            # an add whose row exists but has no stored cloud cannot be re-embedded
            have = catalog.get_by_int_ids(np.asarray(missing, np.int64))
            if have:
                ids = ", ".join(sorted(r.id for r in have.values())[:3])
                raise InvalidInput(f"submaps written without a stored cloud meanwhile: {ids}")
        if store is not None:
            stale = np.asarray([i for i in touched if i in vecs], np.int64)
            if len(stale):
                store.remove(stale)
            if fresh:
                ids = np.asarray(sorted(fresh), np.int64)
                store.add(ids, np.stack([fresh[i] for i in ids]))
        for i in gone:
            vecs.pop(i, None)
        vecs.update(fresh)
        self._set(replayed=self._status.replayed + len(changes))
        return changes[-1][0]

    def _rebuild_and_switch(self, engine) -> None:
        pipeline, index = self.pipeline, self.pipeline.index
        catalog = index
        old_sha = index.model_sha
        # 1. where the new generation starts: the change log after this is replayed into it
        with index.lock:
            cursor = catalog.generation()
            index.prune_floor = cursor
            todo, _without = catalog.int_ids_not_of_model(engine.sha)
        self._set(total=len(todo))
        log.info("model rollout %s -> %s: re-embedding %d submaps", old_sha[:12],
                 engine.sha[:12], len(todo))  # fmt: skip
        store = index.new_store(engine.sha)  # Milvus: new collections (a new generation)
        # 2. every stored cloud, by the new model, while the old one serves
        vecs: dict[int, np.ndarray] = {}
        for start in range(0, len(todo), self.batch_size * 4):
            vecs.update(self._embed(engine, todo[start : start + self.batch_size * 4]))
            self._set(done=min(start + self.batch_size * 4, len(todo)))
        # 3. catch up with the writes made meanwhile, without blocking them
        self._set(state="catching-up")
        for _round in range(CATCH_UP_ROUNDS):
            before = catalog.generation()
            cursor = self._catch_up(engine, vecs, None, cursor)
            if before - cursor <= SMALL_DELTA and catalog.generation() - cursor <= SMALL_DELTA:
                break
        if vecs:
            ids = np.asarray(sorted(vecs), np.int64)
            store.add(ids, np.stack([vecs[i] for i in ids]))
        # 4. the switch: writes wait on the lock for the last few changes and one transaction
        self._set(state="switching")
        with index.lock:
            cursor = self._catch_up(engine, vecs, store, cursor)
            if index.model_sha != old_sha:
                raise RuntimeError("the index changed model meanwhile")
            ids = np.asarray(sorted(vecs), np.int64)
            stored = catalog.count()
            if len(ids) != stored:
                raise RuntimeError(
                    f"the new generation has {len(ids)} submaps, the catalog {stored}"
                )
            desc = (
                np.stack([vecs[i] for i in ids])
                if len(ids)
                else np.zeros((0, index.dim), np.float32)
            )
            index.adopt_generation(engine.sha, store, ids, desc)
            # one swap, under the lock: a waiting write sees the index and the model switched
            pipeline.switch(self._serving_for(engine))
            catalog.set_meta(META_PATH, str(self._status.model_path))
            catalog.set_meta(META_SHA, engine.sha)
        self._set(state="done", finished_at=time.time())
        log.info("model rollout done: model %s serves %d submaps", engine.sha[:12], len(ids))

    def _serving_for(self, engine) -> Serving:
        """What serves with ``engine``: the new model's calibrated confidence (its own
        confidence.json), or none (the old model's calibration does not describe the new
        model's distances), and the descriptor gate that follows it when the settings leave the
        gate to the model."""
        pipeline = self.pipeline
        confidence = ConfidenceModel.beside(engine.model_path)
        params = pipeline.verify_params
        if pipeline.gate_follows_model:
            params = replace(params, max_descriptor_distance=descriptor_gate(confidence))
        return Serving(engine, confidence, params)

    # --- across replicas: the leader --------------------------------------------------------------
    def _check_aborted(self, catalog) -> None:
        if self._stop.is_set() or catalog.get_meta(TARGET_STATE) == "aborted":
            raise _Stopped

    def _rebuild_shared(self, engine) -> None:
        """Stage the new model's descriptor of every submap in the catalog, then switch every
        replica in one catalog transaction (the module docstring)."""
        index = self.pipeline.index
        catalog = index
        sha = engine.sha
        self._stage_all(engine)
        self._check_aborted(catalog)

        def embed(clouds: dict[int, np.ndarray]) -> tuple[list[int], np.ndarray]:
            # the clouds come through the switch's own transaction: no second pool connection
            vecs = self._embed_clouds(engine, clouds)
            got = sorted(vecs)
            if not got:
                return got, np.zeros((0, index.dim), np.float32)
            return got, np.stack([vecs[i] for i in got])

        # this replica's writes wait on its lock, every replica's on the catalog's write lock
        with self._follow_lock, index.lock:
            catalog.switch_model(
                sha,
                embed,
                meta={
                    META_PATH: str(self._status.model_path),
                    META_SHA: sha,
                    TARGET_STATE: "done",
                    **index.switch_meta(),  # Milvus: the new generation serves
                },
                unless_meta=(TARGET_STATE, "aborted"),
            )
            generation, store = index.snapshot_store()
            self._adopt(engine, generation, store)
        self._set(state="done", finished_at=time.time())
        log.info("model rollout across replicas done: model %s serves %d submaps here",
                 sha[:12], store.ntotal)  # fmt: skip

    def _discard(self) -> None:
        """A rollout that did not switch: what it built outside this process goes."""
        try:
            self.pipeline.index.discard_generation()
        except Exception:
            log.warning("could not drop the stopped rollout's new generation", exc_info=True)

    def _stage_all(self, engine) -> None:
        """Stage the new model's descriptor of every submap (and write it into the new Milvus
        generation first, so whatever is staged is there), until few are left for the switch."""
        index = self.pipeline.index
        catalog = index
        sha, step = engine.sha, self.batch_size * 4
        # before the first listing: the change log after its cursor is replayed at the switch
        generation = index.stage_store(sha)

        def unstaged() -> list[int]:
            todo, without = catalog.unstaged(sha)
            if without:
                raise InvalidInput(
                    f"{len(without)} submaps have no stored cloud (e.g. {without[0]!r}) and "
                    "cannot be re-embedded"
                )
            return todo

        todo = unstaged()
        total = catalog.count()
        self._set(total=total, done=max(0, total - len(todo)))
        log.info("model rollout across replicas %s -> %s: %d submaps to re-embed (leading)",
                 index.model_sha[:12], sha[:12], len(todo))  # fmt: skip
        for _round in range(CATCH_UP_ROUNDS):
            for start in range(0, len(todo), step):
                self._check_aborted(catalog)
                vecs = self._embed(engine, todo[start : start + step])
                if vecs:
                    ids = sorted(vecs)
                    desc = np.stack([vecs[i] for i in ids])
                    if generation is not None:
                        generation.add(ids, desc)
                    catalog.stage_descriptors(sha, ids, desc)
                if _round == 0:
                    self._set(done=min(total, self._status.done + len(todo[start : start + step])))
            todo = unstaged()  # written (or replaced) meanwhile
            if len(todo) <= SMALL_DELTA:
                break
            self._set(state="catching-up", replayed=self._status.replayed + len(todo))
        self._set(state="switching", replayed=self._status.replayed + len(todo))

    def _mark_failed(self) -> None:
        try:
            self.pipeline.index.set_meta_if(TARGET_STATE, "failed", expect="embedding")
        except Exception:
            log.warning("could not mark the rollout failed in the catalog", exc_info=True)

    def _release(self, engine, lock) -> None:
        """After leading: an aborted or failed rollout's staging goes; the lead is given up."""
        try:
            catalog = self.pipeline.index
            if catalog.get_meta(TARGET_STATE) in ("aborted", "failed"):
                catalog.drop_staged(engine.sha)
                catalog.discard_generation()
        except Exception:
            log.warning("could not empty an aborted rollout's staging", exc_info=True)
        finally:
            try:
                lock.close()
            except Exception:
                log.debug("closing the rollout lock's connection failed", exc_info=True)

    def _adopt(self, engine, generation: int, store) -> None:
        """This replica serves ``engine`` from ``store`` (the catalog's new descriptors at
        ``generation``), model and index swapped together under the index's lock."""
        index = self.pipeline.index
        with index.lock:
            index.adopt_store(engine.sha, store, generation, checkpoint=False)
            self.pipeline.switch(self._serving_for(engine))
            index.checkpoint_or_warn()
        self._engines = {}

    # --- across replicas: every replica, from the index's change-log tail -------------------------
    def poll(self) -> None:
        """Called by the index's tail every ``poll_s``: follow a switch the catalog made, load
        a pending rollout's model ahead of it, and take over a pending rollout whose leader is
        gone."""
        if not self.shared:
            return
        index = self.pipeline.index
        meta = index.get_metas(SHARED_KEYS)
        serving = meta.get(SERVING_MODEL_KEY)
        if serving and not self._followed(serving):
            self.follow()
            return
        target, path = meta.get(TARGET_SHA), meta.get(TARGET_PATH) or ""
        state = meta.get(TARGET_STATE)
        if not target or state != "embedding" or target == index.model_sha:
            if self._engines and not self.running:
                self._engines = {}  # done or aborted: the preloaded model goes
            self._follower_ended(target, state)
            return
        if self.running:
            return
        with self._lock:
            st = self._status
            if st.role != "follower" or st.to_sha != target or st.state != "following":
                self._status = RolloutStatus(
                    state="following",
                    model_path=path,
                    from_sha=index.model_sha,
                    to_sha=target,
                    started_at=time.time(),
                    role="follower",
                )
        engine = self._prepare(target, path)
        now = time.monotonic()
        if engine is None or now < self._lead_retry_at:
            return
        self._lead_retry_at = now + LEAD_RETRY_S
        self._try_lead(engine, path)

    def _followed(self, sha: str) -> bool:
        """Whether this replica serves ``sha``: its index and its pipeline both (a follow that
        failed half-way is done again)."""
        return sha == self.pipeline.index.model_sha and sha == self.pipeline.engine.sha

    def _follower_ended(self, target: str | None, state: str | None) -> None:
        """A followed rollout that the catalog says was aborted or failed: the status says so."""
        if state not in ("aborted", "failed"):
            return
        with self._lock:
            st = self._status
            if st.role == "follower" and st.state == "following" and st.to_sha == target:
                st.state, st.finished_at = "failed", time.time()
                st.error = "aborted" if state == "aborted" else "failed on the leading replica"

    def _prepare(self, sha: str, path: str):
        """The target model when loaded; else starts loading it in the background (None)."""
        engine = self._engines.get(sha)
        if engine is not None:
            return engine
        with self._lock:
            if self._loading or time.monotonic() < self._load_retry_at:
                return None
            self._loading = True
        threading.Thread(
            target=self._load_target, args=(sha, path), name="pcan-rollout-load", daemon=True
        ).start()
        return None

    def _load_target(self, sha: str, path: str) -> None:
        try:
            self._engines = {sha: self._load_for(sha, path)}
            log.info("loaded model %s ahead of the rollout across replicas", sha[:12])
        except Exception as exc:
            detail = exc.detail if isinstance(exc, PcanError) else f"{type(exc).__name__}: {exc}"
            self._load_retry_at = time.monotonic() + LOAD_RETRY_S
            self._set(error=f"this replica cannot load the rollout's model: {detail}")
            log.error("cannot load the rollout's model %s (%s): %s", sha[:12], path, detail)
        finally:
            with self._lock:
                self._loading = False

    def _load_for(self, sha: str, path_s: str):
        """The engine of the model file ``path_s`` (under this replica's models folder), which
        must have the sha the catalog names."""
        path = Path(path_s)
        if self.models_dir is not None and not path.resolve().is_relative_to(self.models_dir):
            raise InvalidInput(
                f"the rollout's model {path} is not under this replica's models folder "
                f"{self.models_dir} (PCAN_MODEL__ROLLOUT_DIR)"
            )
        if not path.is_file():
            raise InvalidInput(f"no model file at {path} on this replica")
        engine = self.load_engine(path)
        if engine.sha != sha:
            raise InvalidInput(
                f"the model file {path} here has sha256 {engine.sha[:12]}, the rollout's is "
                f"{sha[:12]}"
            )
        return engine

    def _try_lead(self, engine, path: str) -> None:
        """Take over a pending rollout when no replica holds its lock (its leader is gone)."""
        with self._lock:
            if self._busy:
                return
            self._busy = True
        catalog = self.pipeline.index
        lock = None
        try:
            lock = catalog.try_session_lock(ROLLOUT_LOCK_KEY)
            if lock is not None:
                meta = catalog.get_metas(SHARED_KEYS)
                serving = meta.get(SERVING_MODEL_KEY)
                if (
                    meta.get(TARGET_SHA) == engine.sha
                    and meta.get(TARGET_STATE) == "embedding"
                    and serving != engine.sha
                    and (not serving or self._followed(serving))  # else it follows first
                ):
                    log.warning("resuming the rollout to model %s: no replica leads it",
                                engine.sha[:12])  # fmt: skip
                    self._begin(engine, path, lock)
                    return
        except Exception:
            log.warning("could not take over the pending rollout", exc_info=True)
        if lock is not None:
            lock.close()
        with self._lock:
            self._busy = False

    def follow(self) -> None:
        """Follow the shared catalog's switch to another model, if it made one and this replica
        has not followed yet: a new faiss store from the catalog's snapshot, swapped with the new
        model. ``StorageUnavailable`` when this replica cannot load that model (it then refuses
        writes and says why on /readyz, rather than store the old model's descriptors)."""
        if not self.shared:
            return
        index = self.pipeline.index
        with self._follow_lock:
            meta = index.get_metas(SHARED_KEYS)
            sha = meta.get(SERVING_MODEL_KEY)
            if not sha or self._followed(sha):
                return
            old, t0 = index.model_sha, time.time()
            engine = self._engines.get(sha)
            if engine is None:
                if time.monotonic() < self._load_retry_at:  # failed a moment ago: not again yet
                    raise StorageUnavailable(self._follow_error or "the model cannot be loaded")
                try:
                    engine = self._load_for(sha, meta.get(META_PATH) or "")
                except Exception as exc:
                    detail = exc.detail if isinstance(exc, PcanError) else str(exc)
                    self._set(state="failed", error=detail, role="follower", to_sha=sha)
                    self._load_retry_at = time.monotonic() + LOAD_RETRY_S
                    self._follow_error = (
                        f"the catalog switched to model {sha[:12]}, which this replica cannot "
                        f"load: {detail}"
                    )
                    raise StorageUnavailable(self._follow_error) from exc
            generation, store = index.snapshot_store()  # outside the lock: queries go on
            self._adopt(engine, generation, store)
            with self._lock:
                started = self._status.started_at if self._status.to_sha == sha else None
                self._status = RolloutStatus(
                    state="done",
                    model_path=meta.get(META_PATH),
                    from_sha=old,
                    to_sha=sha,
                    total=store.ntotal,
                    done=store.ntotal,
                    started_at=started or t0,
                    finished_at=time.time(),
                    role="follower",
                )
        log.info("followed the catalog's switch to model %s in %.2f s (%d submaps)", sha[:12],
                 time.time() - t0, store.ntotal)  # fmt: skip
