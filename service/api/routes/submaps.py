"""Map ingestion: create, upsert, read, list, delete and bulk-load submaps."""

# Each route is written once (``routes``) and mounted twice: here for the default map, in
# maps.py for the map in the path; MapName resolves which.

from __future__ import annotations

import io
from typing import Annotated, Literal

import numpy as np
from fastapi import File, Form, Path, Query, Request, Response, UploadFile
from pydantic import BaseModel, Field

from service.api.deps import PipelineDep, ReadAuth, WriteAuth
from service.api.errors import Problem
from service.api.routes.common import (
    MAP_404,
    FiltersDep,
    MapName,
    RouteTable,
    preprocess_out,
    run_cpu,
    submap_out,
)
from service.api.schemas import (
    BulkAnswer,
    BulkItemResult,
    DeletedAnswer,
    ExistingAnswer,
    ExistingQuery,
    IngestAnswer,
    Submap,
    SubmapCloud,
    SubmapPage,
)
from service.errors import InvalidInput, NotFound, PcanError
from service.ingest import (
    ID_PATTERN,
    MAX_BULK_ITEMS,
    RowResult,
    SubmapIn,
    archive_limits,
    check_id,
    ingest,
    ingest_run,
    parse_tags,
)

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


FORMAT_HELP = "Point-cloud format; optional when the name says it."
PREPARED_HELP = "true: benchmark submap; false: raw scan."


class SubmapFields(BaseModel):
    """The form fields of an upload beside its file (PUT: the id is in the path)."""

    format: str | None = Field(None, description=FORMAT_HELP)
    prepared: bool | None = Field(None, description=PREPARED_HELP)
    northing: float | None = None
    easting: float | None = None
    lat: float | None = None
    lon: float | None = None
    run: str | None = Field(None, max_length=256)
    timestamp: str | None = Field(None, max_length=64)
    tags: str | None = Field(None, description='JSON object, e.g. {"source": "fleet"}')
    pose: str | None = Field(
        None,
        description="The submap's pose in the map frame (x east, y north, z up), JSON: "
        '{"matrix": 4x4}, {"translation": [x, y, z], "yaw_deg": d}, {"translation": [...], '
        '"quaternion": [w, x, y, z]} or {"translation": [...]} (a position, no orientation). '
        "Fills northing / easting when they are absent; p_map = matrix @ p_submap.",
    )

    def meta(self, submap_id: str | None, map_name: str) -> SubmapIn:
        """The submap's metadata, validated (``SubmapIn``)."""
        return SubmapIn(
            map=map_name,
            id=submap_id,
            northing=self.northing,
            easting=self.easting,
            lat=self.lat,
            lon=self.lon,
            run=self.run,
            timestamp=self.timestamp,
            tags=parse_tags(self.tags),
            pose=self.pose,
        )


class SubmapForm(SubmapFields):
    """The form fields of a new submap: the upload's, and its id."""

    id: str | None = Field(None, description=f"Submap id ({ID_PATTERN}); generated if absent.")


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
    return IngestAnswer(
        submap=submap_out(done.record),
        preprocess=preprocess_out(done.prepared, done.input_points),
        timings_ms={k: round(v, 3) for k, v in done.timings_ms.items()},
    )


FileField = Annotated[UploadFile, File(description="The submap's point cloud.")]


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


def row_status(outcome: str, error: type[PcanError] | None) -> int:
    """A bulk row's HTTP code: 201 stored, 409 exists, else its refusing error's."""
    if outcome == "stored":
        return 201
    if outcome == "exists":
        return 409
    return error.status if error is not None else 422


def _item(r: RowResult) -> BulkItemResult:
    return BulkItemResult(
        id=_clip(r.id, 160),
        status=row_status(r.outcome, r.error),
        detail=_clip(r.detail, 500),
        member=_clip(r.member, 300),
        line=r.line,
    )


routes = RouteTable()  # mounted twice: the default map here, the path's map in maps.py


@routes.post(
    "",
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
    map_name: MapName,
    file: FileField,
    form: Annotated[SubmapForm, Form()],
) -> IngestAnswer:
    """Embed the cloud and store it with its metadata; 409 if the id exists."""
    check_id(form.id)
    meta = form.meta(form.id, map_name)
    answer = await _create(request, pipeline, file, form.format, form.prepared, meta, upsert=False)
    response.headers["Location"] = f"{request.url.path.rstrip('/')}/{answer.submap.id}"
    return answer


@routes.put(
    "/{submap_id}",
    response_model=IngestAnswer,
    responses=_ERR,
    dependencies=[WriteAuth],
    summary="Create or replace the submap with this id",
)
async def put_submap(
    request: Request,
    pipeline: PipelineDep,
    map_name: MapName,
    submap_id: Annotated[str, Path(pattern=ID_PATTERN)],
    file: FileField,
    form: Annotated[SubmapFields, Form()],
) -> IngestAnswer:
    """Upsert: the old descriptor and metadata are replaced."""
    meta = form.meta(submap_id, map_name)
    return await _create(request, pipeline, file, form.format, form.prepared, meta, upsert=True)


@routes.get(
    "/{submap_id}",
    response_model=Submap,
    responses={404: {"model": Problem, "description": "No such submap."}, 401: _ERR[401]},
    dependencies=[ReadAuth],
    summary="One submap's record",
)
def get_submap(
    pipeline: PipelineDep,
    map_name: MapName,
    submap_id: Annotated[str, Path(pattern=ID_PATTERN)],
) -> Submap:
    """The stored record (no descriptor)."""
    return submap_out(pipeline.index.get(submap_id, map=map_name))


@routes.post(
    "/existing",
    response_model=ExistingAnswer,
    responses={
        400: {"model": Problem, "description": "The JSON body cannot be parsed."},
        401: _ERR[401],
        404: {"model": Problem, "description": "No such map."},
        422: _ERR[422],
    },
    dependencies=[ReadAuth],
    summary="Which of these ids are stored",
)
def existing_submaps(
    pipeline: PipelineDep, map_name: MapName, body: ExistingQuery
) -> ExistingAnswer:
    """One query for up to 1000 ids: those stored (a resumed ingest checks its state so)."""
    del map_name  # the map must exist (404 otherwise); ids are unique across maps
    return ExistingAnswer(existing=sorted(pipeline.index.existing(body.ids)))


NPY_MEDIA_TYPE = "application/x-npy"


@routes.get(
    "/{submap_id}/cloud",
    response_model=SubmapCloud,
    responses={
        200: {
            "content": {NPY_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}},
            "description": "The points as JSON, or a float32 (N, 3) .npy with format=npy.",
        },
        404: {
            "model": Problem,
            "description": "No such submap, or no cloud of that frame is stored for it.",
        },
        409: {
            "model": Problem,
            "description": "The stored cloud cannot be decoded (corrupt-cloud): delete the submap "
            "or ingest it again.",
        },
        401: _ERR[401],
        422: _ERR[422],
    },
    dependencies=[ReadAuth],
    summary="One submap's stored point cloud",
)
def get_submap_cloud(
    pipeline: PipelineDep,
    map_name: MapName,
    submap_id: Annotated[str, Path(pattern=ID_PATTERN)],
    frame: Annotated[
        Literal["normalised", "metric", "auto"],
        Query(
            description="normalised: the prepared cloud the descriptor was made from (about "
            "[-1, 1]^3); metric: its kept points in metres in the submap's own frame (what "
            "verification aligns onto, and the frame of a match's pose); auto: metric when "
            "stored, else normalised (the answer's `frame` says which)."
        ),
    ] = "normalised",
    format: Annotated[
        Literal["json", "npy"], Query(description="json (default) or npy (float32, exact).")
    ] = "json",
) -> SubmapCloud | Response:
    """The stored cloud (N, 3); 404 when the submap has none of that frame (stored with
    store_clouds off; no metric cloud for a pass-through prepared cloud or a submap stored
    before schema 2); 409 corrupt-cloud when the stored cloud (of either frame) is damaged."""
    record = pipeline.index.get(submap_id, map=map_name)
    points = None
    if frame in ("metric", "auto"):
        points = pipeline.index.get_metric_cloud(record.id)  # a damaged one: 409, not skipped
        if points is not None:
            frame = "metric"
    if points is None and frame in ("normalised", "auto"):
        points = pipeline.index.get_cloud(submap_id)
        frame = "normalised"
    if points is None:
        raise NotFound(f"submap {submap_id!r} has no stored {frame} cloud", field="frame")
    points = np.ascontiguousarray(points, dtype=np.float32)
    if format == "npy":
        buf = io.BytesIO()
        np.save(buf, points, allow_pickle=False)
        return Response(buf.getvalue(), media_type=NPY_MEDIA_TYPE)
    return SubmapCloud(id=record.id, frame=frame, count=len(points), points=points.tolist())


@routes.delete(
    "/{submap_id}",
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
    request: Request,
    pipeline: PipelineDep,
    map_name: MapName,
    submap_id: Annotated[str, Path(pattern=ID_PATTERN)],
) -> Response:
    """Gone from the catalog and the vector index."""
    pipeline.index.delete(submap_id, map=map_name)
    return Response(status_code=204)


@routes.get(
    "",
    response_model=SubmapPage,
    responses={401: _ERR[401], 422: _ERR[422]},
    dependencies=[ReadAuth],
    summary="List submaps, optionally near a position",
)
def list_submaps(
    pipeline: PipelineDep,
    where: FiltersDep,
    offset: Annotated[int, Query(ge=0, le=10**12)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> SubmapPage:
    """Paged, ordered by insertion; filters: run, tag=key:value (repeatable), time range,
    position."""
    records, total = pipeline.index.list(offset=offset, limit=limit, where=where)
    return SubmapPage(
        items=[submap_out(r) for r in records], total=total, offset=offset, limit=limit
    )


@routes.post(
    "/bulk",
    response_model=BulkAnswer,
    responses=_BULK_ERR,
    dependencies=[WriteAuth],
    summary="Ingest a whole run: a tar/zip of a PointNetVLAD-format run folder",
)
async def bulk_ingest(
    request: Request,
    pipeline: PipelineDep,
    map_name: MapName,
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
    ] = None,
    prepared: Annotated[bool | None, Form(description=PREPARED_HELP)] = None,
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
    pipeline.index.describe_map(map_name)  # 404 before the upload is read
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
        map=map_name,
        kind="bulk",
        deadline=False,
    )
    failed_by_status: dict[str, int] = {}
    for (outcome, error), n in done.failed_by.items():
        code = str(row_status(outcome, error))
        failed_by_status[code] = failed_by_status.get(code, 0) + n
    metrics = request.app.state.metrics
    metrics.ingests.labels(result="stored").inc(done.created)
    metrics.ingests.labels(result="rejected").inc(done.failed)
    return BulkAnswer(
        created=done.created,
        failed=done.failed,
        rows=done.rows,
        csv=_clip(done.csv, 300),
        failed_by_status=failed_by_status,
        results=[_item(r) for r in done.failures + done.created_rows],
        results_truncated=done.truncated,
    )


@routes.delete(
    "",
    response_model=DeletedAnswer,
    responses={401: _ERR[401], 403: _ERR[403], 404: MAP_404, 422: _ERR[422]},
    dependencies=[WriteAuth],
    summary="Delete every submap matching the filters, in one transaction",
)
def delete_submaps_where(
    pipeline: PipelineDep,
    where: FiltersDep,
    all: Annotated[
        bool, Query(description="Needed to delete a whole map's submaps with no filter.")
    ] = False,
) -> DeletedAnswer:
    """Atomic in the catalog: every matching submap goes, or none (on an error)."""
    if not where.beyond_map() and not all:
        raise InvalidInput(
            "give a filter (run, tag, time_from, time_to, northing/easting/radius_m) "
            "or all=true to delete every submap of the map",
            field="all",
        )
    return DeletedAnswer(deleted=pipeline.index.delete_where(where))


router = routes.router("/v1/submaps", tags=["submaps"])
