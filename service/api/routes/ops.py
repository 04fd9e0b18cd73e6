"""Operations: liveness, readiness, metrics, info."""

from __future__ import annotations

import dataclasses

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service import __version__
from service.api.deps import ReadAuth
from service.api.errors import Problem
from service.api.schemas import Health, Info

router = APIRouter(tags=["ops"])


@router.get("/healthz", operation_id="healthz", response_model=Health, summary="Process is alive")
def healthz() -> Health:
    """Always 200 while the process serves HTTP."""
    return Health(status="ok")


@router.get(
    "/readyz",
    operation_id="readyz",
    response_model=Health,
    responses={
        200: {
            "description": 'Ready (`"ready"`), or serving reads while the data directory fails '
            'writes (`"degraded"`, detail `storage-unavailable: ...` or `checkpoint-failing: ...`).'
        },
        503: {
            "model": Health,
            "description": "Model or index not loaded, or the catalog cannot be read (with the "
            "reason).",
        },
    },
    summary="Model and index are loaded",
)
def readyz(request: Request) -> Response:
    """200 once the model and the map index are loaded; 503 with the reason before.

    While the data directory fails writes (read-only, full, I/O errors), the answer stays 200 so
    a load balancer keeps routing reads, with status "degraded" and the reason; writes answer
    503 storage-unavailable meanwhile, and it turns "ready" again once writes work. When the
    catalog cannot be read either (its PostgreSQL server is down), it answers 503.
    """
    pipeline = getattr(request.app.state, "pipeline", None)
    if pipeline is None:
        reason = getattr(request.app.state, "not_ready_reason", "still starting")
        return JSONResponse(Health(status="not-ready", detail=reason).model_dump(), status_code=503)
    writable, reason = pipeline.index.write_health()
    if not writable:
        # degraded serves reads; when the catalog cannot even be read (PostgreSQL down), no
        # data route works, and a load balancer must stop routing here
        unreadable = pipeline.index.read_problem()
        if unreadable is not None:
            body = Health(status="not-ready", detail=unreadable).model_dump()
            return JSONResponse(body, status_code=503)
        return JSONResponse(Health(status="degraded", detail=reason).model_dump())
    return JSONResponse(Health(status="ready").model_dump())


@router.get(
    "/metrics", operation_id="metrics", summary="Prometheus metrics", response_class=Response
)
def metrics(request: Request) -> Response:
    """Prometheus text exposition."""
    m = request.app.state.metrics
    pipeline = getattr(request.app.state, "pipeline", None)
    if pipeline is not None:
        engine = pipeline.engine
        m.engine.info({"engine": engine.engine_name, "precision": engine.precision})
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)


@router.get(
    "/v1/info",
    operation_id="info",
    response_model=Info,
    responses={
        401: {"model": Problem, "description": "Missing or unknown API key."},
        503: {"model": Problem, "description": "Not loaded yet."},
    },
    dependencies=[ReadAuth],
    summary="Model manifest, index and settings (no secrets)",
)
def info(request: Request) -> Info:
    """What this instance serves."""
    from service.api.app import effective_settings
    from service.api.deps import get_pipeline
    from service.api.routes.admin import rollout_status

    pipeline = get_pipeline(request)
    settings = request.app.state.settings
    return Info(
        service="pcan-service",
        version=__version__,
        model=pipeline.engine.manifest.model_dump(mode="json"),
        engine=pipeline.engine.engine_info(),
        index=pipeline.index.stats(),
        settings=effective_settings(settings, pipeline),
        rollout=rollout_status(request.app),
        verification={
            "params": dataclasses.asdict(pipeline.verify_params),
            "confidence": None if pipeline.confidence is None else pipeline.confidence.meta,
        },
    )
