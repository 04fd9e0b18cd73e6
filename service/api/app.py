"""``create_app(settings)``: the FastAPI application. Nothing heavy happens at import."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

import anyio
from fastapi import FastAPI

from service import __version__
from service.api.errors import install_error_handlers
from service.api.metrics import Metrics
from service.api.middleware import (
    AuthGateMiddleware,
    BodyLimitMiddleware,
    RequestContextMiddleware,
)
from service.api.routes import ops, query, submaps
from service.settings import Settings

log = logging.getLogger(__name__)


def build_pipeline(settings: Settings):
    """Load the ONNX engine and open the map index described by ``settings``."""
    from service.index.map_index import MapIndex
    from service.model.engine import Engine
    from service.pipeline import Pipeline
    from service.pointcloud.preprocess import PreprocessParams

    engine = Engine(
        settings.model.path, threads=settings.model.threads, max_batch=settings.model.max_batch
    )
    index = MapIndex(
        settings.index.data_dir,
        model_sha=engine.sha,
        dim=engine.descriptor_dim,
        kind=settings.index.kind,
        checkpoint_every=settings.index.checkpoint_every,
        threads=settings.index.threads,
    )
    index.open()
    p = settings.preprocess
    params = PreprocessParams(
        num_points=engine.num_points,
        crop_radius_m=p.crop_radius_m,
        ground=p.ground,
        ground_threshold_m=p.ground_threshold_m,
        min_points=p.min_points,
    )
    return Pipeline(engine, index, params, max_points=settings.api.max_points, seed=p.seed)


def create_app(settings: Settings | None = None, *, pipeline=None) -> FastAPI:
    """The app; the lifespan loads model + index unless a ready ``pipeline`` is given."""
    settings = settings or Settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.cpu_limiter = anyio.CapacityLimiter(settings.api.worker_threads)
        owned = None
        if app.state.pipeline is None:
            try:
                owned = await anyio.to_thread.run_sync(build_pipeline, settings)
                app.state.pipeline = owned
            except Exception as exc:  # keep serving /healthz and a 503 /readyz with the reason
                log.exception("could not load model/index")
                app.state.not_ready_reason = f"{type(exc).__name__}: {exc}"
        if app.state.pipeline is not None:
            metrics.index_size.set(app.state.pipeline.index.stats()["size"])
            log.info("ready: settings %s", settings.public_dict())
        try:
            yield
        finally:
            if owned is not None:
                owned.index.close()

    app = FastAPI(
        title="pcan-service",
        version=__version__,
        summary="LiDAR place recognition (PCAN): query a map of submaps with a point cloud.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.pipeline = pipeline
    app.state.not_ready_reason = "starting: model and index not loaded yet"
    install_error_handlers(app)
    app.include_router(query.router)
    app.include_router(submaps.router)
    app.include_router(ops.router)
    # Outermost first: request id + metrics, the auth gate (before any body is read), the limit.
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.api.max_body_bytes)
    app.add_middleware(AuthGateMiddleware, auth=settings.auth)
    app.add_middleware(RequestContextMiddleware, metrics=metrics)
    return app
