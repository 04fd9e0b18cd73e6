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

A failed or stopped rollout leaves the old model serving, untouched. The change log is not
pruned past the rollout's cursor while it runs (``MapIndex.prune_floor``).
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
from service.errors import AlreadyExists, InvalidInput, ManifestError, PcanError
from service.pipeline import Serving

log = logging.getLogger(__name__)

CATCH_UP_ROUNDS = 20  # unlocked catch-up passes before the locked switch
SMALL_DELTA = 32  # changes left at which the switch takes the lock
META_PATH, META_SHA = "rollout_model_path", "rollout_model_sha"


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
        try:
            engine = self._load_checked(Path(model_path), expect_sha)
        except BaseException:
            with self._lock:
                self._busy = False
            raise
        index = self.pipeline.index
        with self._lock:
            self._stop.clear()
            self._status = RolloutStatus(
                state="embedding",
                model_path=str(model_path),
                from_sha=index.model_sha,
                to_sha=engine.sha,
                started_at=time.time(),
            )
            self._thread = threading.Thread(
                target=self._run, args=(engine,), name="pcan-rollout", daemon=True
            )
            self._thread.start()
            return self._status.public()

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
        if getattr(index, "backend", "faiss") != "faiss":
            raise AlreadyExists(
                f"an online rollout builds the new generation in faiss; this index runs on "
                f"{index.backend}: run `pcan reindex` with the service stopped instead",
                field="model_path",
            )
        if index.is_shared:
            raise AlreadyExists(
                "an online rollout switches one process; on a catalog shared by replicas "
                "(PostgreSQL) the others would read the new model's descriptors with the old "
                "model: stop the replicas and run `pcan reindex` instead",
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

    def _run(self, engine) -> None:
        index = self.pipeline.index
        if self.nice > 0:
            try:
                import os

                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.nice)
            except (AttributeError, OSError):  # not Linux: same priority
                pass
        try:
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
        finally:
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
            clouds = catalog.clouds_for(int_ids[start : start + self.batch_size])
            by_shape: dict[tuple[int, ...], list[int]] = {}
            for int_id, cloud in clouds.items():
                by_shape.setdefault(cloud.shape, []).append(int_id)
            for group in by_shape.values():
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
        log.info(
            "model rollout %s -> %s: re-embedding %d submaps",
            old_sha[:12],
            engine.sha[:12],
            len(todo),
        )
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
        store = index.new_store()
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
            # the new model's calibrated confidence (its own confidence.json), or none: the old
            # model's calibration does not describe the new model's distances
            confidence = ConfidenceModel.beside(engine.model_path)
            params = pipeline.verify_params
            if pipeline.gate_follows_model:
                params = replace(params, max_descriptor_distance=descriptor_gate(confidence))
            # one swap, under the lock: a waiting write sees the index and the model switched
            pipeline.switch(Serving(engine, confidence, params))
            catalog.set_meta(META_PATH, str(self._status.model_path))
            catalog.set_meta(META_SHA, engine.sha)
        self._set(state="done", finished_at=time.time())
        log.info("model rollout done: model %s serves %d submaps", engine.sha[:12], len(ids))
