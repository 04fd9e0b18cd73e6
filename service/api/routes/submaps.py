"""Map ingestion: create, upsert, read, list, delete and bulk-load submaps."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Path, Query, Request, Response, UploadFile

from service.api.deps import PipelineDep, ReadAuth, WriteAuth
from service.api.errors import Problem
from service.api.routes.common import parse_near, preprocess_out, run_cpu, submap_out
from service.api.schemas import BulkAnswer, BulkItemResult, IngestAnswer, Submap, SubmapPage
from service.errors import PcanError
from service.ingest import (
    ID_PATTERN,
    MAX_BULK_ITEMS,
    RowResult,
    SubmapMeta,
    archive_limits,
    check_id,
    ingest,
    ingest_run,
    parse_tags,
)

router = APIRouter(prefix="/v1/submaps", tags=["submaps"])

_ERR = {
    400: {"model": Problem, "description": "The multipart body cannot be parsed."},
    401: {"model": Problem, "description": "Missing or unknown API key."},
    403: {"model": Problem, "description": "The key may not change the map."},
    413: {"model": Problem, "description": "Body or point count over the limit."},
    415: {"model": Problem, "description": "Unknown point-cloud format."},
    422: {"model": Problem, "description": "Bad cloud or metadata."},
    408: {"model": Problem, "description": "The body arrived too slowly (connection closed)."},
    503: {
        "model": Problem,
        "description": "Model or index not loaded yet, or the write queue is full "
        "(overloaded: retry after the Retry-After seconds).",
    },
}


def _meta(submap_id, northing, easting, lat, lon, run, timestamp, tags: str | None) -> SubmapMeta:
    """The metadata form fields of one upload, validated."""
    return SubmapMeta(
        id=submap_id,
        northing=northing,
        easting=easting,
        lat=lat,
        lon=lon,
        run=run,
        timestamp=timestamp,
        tags=parse_tags(tags),
    )


async def _create(request, pipeline, file, fmt, prepared, meta, upsert) -> IngestAnswer:
    data = await file.read()
    metrics = request.app.state.metrics
    try:
        done = await run_cpu(
            request,
            ingest,
            pipeline,
            data,
            meta,
            fmt=fmt or None,
            filename=file.filename,
            prepared=prepared,
            upsert=upsert,
            store_cloud=request.app.state.settings.index.store_clouds,
            kind="ingest",
            deadline=False,
        )
    except PcanError:
        metrics.ingests.labels(result="rejected").inc()
        raise
    metrics.ingests.labels(result="stored").inc()
    metrics.observe_stages(done.timings_ms)
    return IngestAnswer(
        submap=submap_out(done.record),
        preprocess=preprocess_out(done.prepared, done.input_points),
        timings_ms={k: round(v, 3) for k, v in done.timings_ms.items()},
    )


FileField = Annotated[UploadFile, File(description="The submap's point cloud.")]
FormatField = Annotated[
    str | None, Form(description="Point-cloud format; optional when the name says it.")
]
PreparedField = Annotated[bool | None, Form(description="true: benchmark submap; false: raw scan.")]


@router.post(
    "",
    operation_id="create_submap",
    status_code=201,
    response_model=IngestAnswer,
    responses={
        **_ERR,
        409: {"model": Problem, "description": "The id exists (use PUT to replace)."},
    },
    dependencies=[WriteAuth],
    summary="Add one submap to the map",
)
async def create_submap(
    request: Request,
    response: Response,
    pipeline: PipelineDep,
    file: FileField,
    id: Annotated[
        str | None, Form(description=f"Submap id ({ID_PATTERN}); generated if absent.")
    ] = None,  # noqa: A002
    format: FormatField = None,  # noqa: A002
    prepared: PreparedField = None,
    northing: Annotated[float | None, Form()] = None,
    easting: Annotated[float | None, Form()] = None,
    lat: Annotated[float | None, Form()] = None,
    lon: Annotated[float | None, Form()] = None,
    run: Annotated[str | None, Form(max_length=256)] = None,
    timestamp: Annotated[str | None, Form(max_length=64)] = None,
    tags: Annotated[str | None, Form(description='JSON object, e.g. {"source": "fleet"}')] = None,
) -> IngestAnswer:
    """Embed the cloud and store it with its metadata; 409 if the id exists."""
    check_id(id)
    meta = _meta(id, northing, easting, lat, lon, run, timestamp, tags)
    answer = await _create(request, pipeline, file, format, prepared, meta, upsert=False)
    response.headers["Location"] = f"/v1/submaps/{answer.submap.id}"
    return answer


@router.put(
    "/{submap_id}",
    operation_id="put_submap",
    response_model=IngestAnswer,
    responses=_ERR,
    dependencies=[WriteAuth],
    summary="Create or replace the submap with this id",
)
async def put_submap(
    request: Request,
    pipeline: PipelineDep,
    submap_id: Annotated[str, Path(pattern=ID_PATTERN)],
    file: FileField,
    format: FormatField = None,  # noqa: A002
    prepared: PreparedField = None,
    northing: Annotated[float | None, Form()] = None,
    easting: Annotated[float | None, Form()] = None,
    lat: Annotated[float | None, Form()] = None,
    lon: Annotated[float | None, Form()] = None,
    run: Annotated[str | None, Form(max_length=256)] = None,
    timestamp: Annotated[str | None, Form(max_length=64)] = None,
    tags: Annotated[str | None, Form()] = None,
) -> IngestAnswer:
    """Upsert: the old descriptor and metadata are replaced."""
    meta = _meta(submap_id, northing, easting, lat, lon, run, timestamp, tags)
    return await _create(request, pipeline, file, format, prepared, meta, upsert=True)


@router.get(
    "/{submap_id}",
    operation_id="get_submap",
    response_model=Submap,
    responses={404: {"model": Problem, "description": "No such submap."}, 401: _ERR[401]},
    dependencies=[ReadAuth],
    summary="One submap's record",
)
def get_submap(
    pipeline: PipelineDep, submap_id: Annotated[str, Path(pattern=ID_PATTERN)]
) -> Submap:
    """The stored record (no descriptor)."""
    return submap_out(pipeline.index.catalog.get(submap_id))


@router.delete(
    "/{submap_id}",
    operation_id="delete_submap",
    status_code=204,
    responses={
        404: {"model": Problem, "description": "No such submap."},
        401: _ERR[401],
        403: _ERR[403],
    },
    dependencies=[WriteAuth],
    summary="Remove a submap from the map",
)
def delete_submap(
    request: Request, pipeline: PipelineDep, submap_id: Annotated[str, Path(pattern=ID_PATTERN)]
) -> Response:
    """Gone from the catalog and the vector index."""
    pipeline.index.delete(submap_id)
    return Response(status_code=204)


@router.get(
    "",
    operation_id="list_submaps",
    response_model=SubmapPage,
    responses={401: _ERR[401], 422: _ERR[422]},
    dependencies=[ReadAuth],
    summary="List submaps, optionally near a position",
)
def list_submaps(
    pipeline: PipelineDep,
    offset: Annotated[int, Query(ge=0, le=10**12)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    run: Annotated[str | None, Query(max_length=256)] = None,
    northing: Annotated[float | None, Query()] = None,
    easting: Annotated[float | None, Query()] = None,
    radius_m: Annotated[float | None, Query(gt=0)] = None,
) -> SubmapPage:
    """Paged, ordered by insertion."""
    near = parse_near(northing, easting, radius_m)
    records, total = pipeline.index.catalog.list(offset=offset, limit=limit, run=run, near=near)
    return SubmapPage(
        items=[submap_out(r) for r in records], total=total, offset=offset, limit=limit
    )


# --- bulk ----------------------------------------------------------------------------------------
MAX_BULK_REPORTED = 100  # failures listed in a bulk answer, and at most as many created ids
_BULK_ERR = {
    **_ERR,
    413: {"model": Problem, "description": "Body, point count or archive expansion over a limit."},
    422: {"model": Problem, "description": "Bad archive, member name, CSV or metadata."},
    429: {
        "model": Problem,
        "description": "A bulk ingest is already running (retry after the Retry-After seconds).",
    },
}


def _clip(text: str | None, n: int) -> str | None:
    return text if text is None or len(text) <= n else text[: n - 3] + "..."


def _item(r: RowResult) -> BulkItemResult:
    return BulkItemResult(
        id=_clip(r.id, 160),
        status=r.status,
        detail=_clip(r.detail, 500),
        member=_clip(r.member, 300),
        line=r.line,
    )


@router.post(
    "/bulk",
    operation_id="bulk_ingest",
    response_model=BulkAnswer,
    responses=_BULK_ERR,
    dependencies=[WriteAuth],
    summary="Ingest a whole run: a tar/zip of a PointNetVLAD-format run folder",
)
async def bulk_ingest(
    request: Request,
    pipeline: PipelineDep,
    file: Annotated[
        UploadFile,
        File(
            description="tar (plain, .gz, .bz2, .xz) or zip: a locations CSV "
            f"(at most {MAX_BULK_ITEMS} rows) + one cloud file per row."
        ),
    ],
    run: Annotated[
        str | None, Form(max_length=200, description="Run name; ids become RUN_TIMESTAMP.")
    ] = None,
    format: Annotated[
        str | None, Form(description="Format of the cloud files (default: from names).")
    ] = None,  # noqa: A002
    prepared: PreparedField = None,
    upsert: Annotated[
        bool, Form(description="Replace existing ids instead of reporting 409.")
    ] = False,
) -> BulkAnswer:
    """Counts of every row, per-row results for the first failures; valid rows stored together.

    The archive is read in pieces with its limits checked while reading (members, expanded
    bytes per member and in total, CSV rows); links, absolute, `..` and duplicate member names
    are refused.
    """
    settings = request.app.state.settings
    done = await run_cpu(
        request,
        ingest_run,
        pipeline,
        file.file,  # the spooled upload, read in pieces (not copied into one bytes object)
        run=run,
        fmt=format or None,
        prepared=prepared,
        upsert=upsert,
        store_cloud=settings.index.store_clouds,
        limits=archive_limits(settings.api.max_body_bytes),
        max_reported=MAX_BULK_REPORTED,
        kind="bulk",
        deadline=False,
    )
    metrics = request.app.state.metrics
    metrics.ingests.labels(result="stored").inc(done.created)
    metrics.ingests.labels(result="rejected").inc(done.failed)
    return BulkAnswer(
        created=done.created,
        failed=done.failed,
        rows=done.rows,
        csv=_clip(done.csv, 300),
        failed_by_status=done.failed_by_status,
        results=[_item(r) for r in done.failures + done.created_rows],
        results_truncated=done.truncated,
    )
