"""``create_app(settings)``: the FastAPI application. Nothing heavy happens at import."""

from __future__ import annotations

import logging
import threading
from contextlib import asynccontextmanager

import anyio
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import DEFAULT_EXCLUDED_CONTENT_TYPES, GZipMiddleware

from service import __version__
from service.api.admission import AdmissionController, AdmissionMiddleware, BodyTimeoutMiddleware
from service.api.auth_rules import AuthRules
from service.api.docs import install_offline_docs
from service.api.errors import install_error_handlers
from service.api.metrics import Metrics
from service.api.middleware import (
    AuthGateMiddleware,
    BodyLimitMiddleware,
    RequestContextMiddleware,
)
from service.api.routes import admin, maps, ops, query, submaps, ui
from service.errors import StorageUnavailable
from service.factory import effective_preprocess, get_pipeline, set_blas_threads
from service.index.lock import DataDirLock
from service.settings import Settings

log = logging.getLogger(__name__)


def not_ready_reason(exc: BaseException) -> str:
    """A reason code and a short message for anyone to read; paths and details go to the log."""
    from service.errors import ManifestError, ModelMismatch, VectorStoreUnavailable
    from service.index.lock import DataDirBusy

    if isinstance(exc, DataDirBusy):
        return (
            "data-dir-busy: another process (pcan reindex, or a second pcan serve) holds the "
            "data directory"
        )
    if isinstance(exc, ModelMismatch):
        return "index-model-mismatch: the map was built by another model (run `pcan reindex`)"
    if isinstance(exc, VectorStoreUnavailable):
        return "vector-store-unavailable: Milvus cannot be used (see the server log)"
    if isinstance(exc, ManifestError):
        return "model-invalid: the model or its manifest cannot be loaded (see the server log)"
    if isinstance(exc, OSError | MemoryError):
        return "storage-unavailable: the data directory cannot be opened (see the server log)"
    return "load-failed: the model or the map index cannot be loaded (see the server log)"


OPEN_RETRY_S = (1.0, 2.0, 4.0, 8.0, 15.0, 30.0)  # waits between tries; then 30 s each


def _open_later(app: FastAPI, settings: Settings, stop: threading.Event, owned: list) -> None:
    """Open the pipeline until the catalog answers (backoff ``OPEN_RETRY_S``), then serve it."""
    attempt = 0
    while not stop.wait(OPEN_RETRY_S[min(attempt, len(OPEN_RETRY_S) - 1)]):
        attempt += 1
        try:
            pipeline = get_pipeline(settings)
        except StorageUnavailable as exc:
            app.state.not_ready_reason = (
                f"storage-unavailable: {exc.detail}; retrying (attempt {attempt})"
            )
            continue
        except Exception as exc:
            log.exception("could not load model/index")
            app.state.not_ready_reason = not_ready_reason(exc)
            return
        if stop.is_set():  # shutting down meanwhile
            pipeline.index.close()
            return
        owned.append(pipeline)
        serve_pipeline(app, pipeline)
        set_blas_threads(settings.api.blas_threads)
        log.info("ready after %d retries: settings %s", attempt,
                 effective_settings(settings, pipeline))  # fmt: skip
        return


def serve_pipeline(app: FastAPI, pipeline) -> None:
    """Serve ``pipeline``: the routes use it, and its stage timings and answers reach
    ``/metrics`` through the observer it is given."""
    pipeline.observer = app.state.metrics
    app.state.pipeline = pipeline
    index = pipeline.index
    if getattr(index, "is_shared", False):
        # replicas follow a rollout another replica leads from the start (service/rollout.py)
        from service.factory import get_rollout

        app.state.rollout = get_rollout(app.state.settings, pipeline)


def effective_settings(settings: Settings, pipeline) -> dict:
    """Settings without secrets, ``preprocess`` as applied (manifest + overrides, and the seed)."""
    data = settings.public_dict()
    data["preprocess"] = effective_preprocess(pipeline)
    return data


ROUTERS = (  # included without a prefix
    query.router,
    submaps.router,
    maps.router,
    maps.submaps_router,
    maps.query_router,
    ops.router,
    admin.router,
)


def route_rules() -> AuthRules:
    """Which route needs which key: one table from the routes' dependencies (auth_rules.py)."""
    return AuthRules.from_routes(route for router in ROUTERS for route in router.routes)


def make_lifespan(settings: Settings, metrics: Metrics):
    """The app's lifespan: load model + index (unless a pipeline was given), retry a catalog
    that is down at start, and close everything in order at the end."""

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.cpu_limiter = anyio.CapacityLimiter(settings.api.worker_threads)
        app.state.admission = AdmissionController(settings.api, metrics)
        owned: list = []  # the pipeline this lifespan opened (now, or by the retry thread)
        lock = None
        stop = threading.Event()
        retry: threading.Thread | None = None
        if app.state.pipeline is None:
            try:
                # one process per data directory (pcan reindex takes the same lock)
                lock = DataDirLock(settings.index.data_dir, "pcan serve").acquire()
                owned.append(await anyio.to_thread.run_sync(get_pipeline, settings))
                serve_pipeline(app, owned[0])
            except StorageUnavailable as exc:
                # the catalog's server is down at start: keep trying
                # in the background, not-ready meanwhile, instead of staying not-ready for good
                log.warning("catalog unavailable at start, retrying: %s", exc.detail)
                app.state.not_ready_reason = f"storage-unavailable: {exc.detail}; retrying"
                retry = threading.Thread(
                    target=_open_later, args=(app, settings, stop, owned), daemon=True
                )
                retry.start()
            except Exception as exc:  # keep serving /healthz and a 503 /readyz with the reason
                log.exception("could not load model/index")
                app.state.not_ready_reason = not_ready_reason(exc)
        # after the pipeline's imports, so every BLAS loaded by then (NumPy's, SciPy's) is set
        app.state.blas_threads = (
            settings.api.blas_threads,
            set_blas_threads(settings.api.blas_threads),
        )  # (requested, what each OpenBLAS runs)
        if app.state.pipeline is not None:
            log.info("ready: settings %s", effective_settings(settings, app.state.pipeline))
        try:
            yield
        finally:
            # a running bulk ingest commits before the index closes; a rollout stops (the old
            # model keeps the data dir)
            await anyio.to_thread.run_sync(app.state.admission.close)
            stop.set()
            if retry is not None:
                await anyio.to_thread.run_sync(retry.join)
            rollout = getattr(app.state, "rollout", None)
            if rollout is not None:
                await anyio.to_thread.run_sync(rollout.stop)
            for pipeline in owned:
                pipeline.index.close()
            if lock is not None:
                lock.release()

    return lifespan


def create_app(settings: Settings | None = None, *, pipeline=None) -> FastAPI:
    """The app; the lifespan loads model + index unless a ready ``pipeline`` is given."""
    settings = settings or Settings()
    metrics = Metrics()

    app = FastAPI(
        title="pcan-service",
        version=__version__,
        summary="LiDAR place recognition (PCAN): query a map of submaps with a point cloud.",
        lifespan=make_lifespan(settings, metrics),
        docs_url=None,  # /docs and /redoc from local assets: install_offline_docs below
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.metrics = metrics
    # Gauges read their value at scrape time: no hand-kept copies after each write.
    metrics.index_size.set_function(
        lambda: app.state.pipeline.index.size if app.state.pipeline is not None else 0
    )
    app.state.pipeline = None
    app.state.rollout = None  # service.api.routes.admin makes it on first use (shared: at once)
    if pipeline is not None:
        serve_pipeline(app, pipeline)
    app.state.not_ready_reason = "starting: model and index not loaded yet"
    install_error_handlers(app)
    for router in ROUTERS:
        app.include_router(router)
    # the web page (open, outside the OpenAPI document) and the docs, from files on this machine
    app.include_router(ui.router)
    app.mount(ui.UI_STATIC_URL, StaticFiles(directory=ui.UI_DIR), name="ui-static")
    install_offline_docs(app)
    # Outermost first: request id + metrics, the auth gate (before any body is read), the limit.
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.api.max_body_bytes)
    # after the auth gate, before any body is read: admit or shed, then time the body's chunks
    app.add_middleware(
        BodyTimeoutMiddleware, timeout_s=settings.api.body_timeout_s, metrics=metrics
    )
    app.add_middleware(AdmissionMiddleware)
    app.add_middleware(AuthGateMiddleware, auth=settings.auth, rules=route_rules())
    # gzip for clients that accept it, inside the request context (so its metrics and access
    # log see the answer as sent); binary attention files are left as they are
    if settings.api.gzip_level > 0:
        app.add_middleware(
            GZipMiddleware,
            minimum_size=settings.api.gzip_min_bytes,
            compresslevel=settings.api.gzip_level,
            exclude_content_types=(*DEFAULT_EXCLUDED_CONTENT_TYPES, "application/octet-stream"),
        )
    app.add_middleware(RequestContextMiddleware, metrics=metrics)
    return app
