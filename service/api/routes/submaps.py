"""Map ingestion: create, upsert, read, list, delete and bulk-load submaps."""

from __future__ import annotations

import json
import math
import re
from pathlib import PurePosixPath
from typing import Annotated, BinaryIO

import numpy as np
from fastapi import APIRouter, File, Form, Path, Query, Request, Response, UploadFile

from service.api.deps import PipelineDep, ReadAuth, WriteAuth
from service.api.errors import Problem
from service.api.routes.common import parse_near, preprocess_out, run_cpu, submap_out
from service.api.schemas import BulkAnswer, BulkItemResult, IngestAnswer, Submap, SubmapPage
from service.archive import ArchiveContents, ArchiveLimits, read_archive
from service.errors import InvalidInput, NotFound, PcanError
from service.index.catalog import check_tags
from service.pipeline import Pipeline

router = APIRouter(prefix="/v1/submaps", tags=["submaps"])

ID_PATTERN = r"^[A-Za-z0-9._:-]{1,128}$"
_ID_RE = re.compile(ID_PATTERN)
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
MAX_BULK_ITEMS = 5000


MAX_TAGS_JSON_BYTES = 256 * 1024  # 64 tags of 128 + 1024 chars, with room for \u escapes


def _tags(raw: str | None) -> dict[str, str]:
    """The ``tags`` form field: a flat JSON object of strings, checked as the catalog stores it."""
    if raw is None or raw == "":
        return {}
    if len(raw) > MAX_TAGS_JSON_BYTES:
        raise InvalidInput(f"tags must be at most {MAX_TAGS_JSON_BYTES} bytes", field="tags")
    if not raw.lstrip().startswith("{"):
        raise InvalidInput("tags must be a JSON object", field="tags")
    try:
        tags = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"tags must be a JSON object: {exc.msg}", field="tags") from exc
    except (ValueError, RecursionError) as exc:  # 5,000-digit integers, nesting past the stack
        raise InvalidInput("tags must be a flat JSON object of strings", field="tags") from exc
    return check_tags(tags)


def _check_id(submap_id: str | None) -> None:
    if submap_id is not None and not _ID_RE.match(submap_id):
        raise InvalidInput(f"id must match {ID_PATTERN}", field="id")


def _check_position(**values: float | None) -> None:
    for name, v in values.items():
        if v is not None and not math.isfinite(v):
            raise InvalidInput(f"{name} must be finite", field=name)
    lat, lon = values.get("lat"), values.get("lon")
    if lat is not None and not -90 <= lat <= 90:
        raise InvalidInput("lat must be within [-90, 90]", field="lat")
    if lon is not None and not -180 <= lon <= 180:
        raise InvalidInput("lon must be within [-180, 180]", field="lon")
    if (values.get("northing") is None) != (values.get("easting") is None):
        raise InvalidInput("give northing and easting together", field="easting")


def _meta(submap_id, northing, easting, lat, lon, run, timestamp, tags: str | None) -> dict:
    """Validated metadata of one submap upload (the keyword arguments of MapIndex.add)."""
    _check_position(northing=northing, easting=easting, lat=lat, lon=lon)
    return {
        "id": submap_id,
        "northing": northing,
        "easting": easting,
        "lat": lat,
        "lon": lon,
        "run": run,
        "timestamp": timestamp,
        "tags": _tags(tags),
    }


def _ingest_one(
    pipeline: Pipeline,
    data: bytes,
    fmt,
    filename,
    prepared,
    meta: dict,
    upsert: bool,
    store_cloud: bool,
):
    cloud, prep, timings = pipeline.prepare_bytes(data, fmt, filename=filename, prepared=prepared)
    desc, _att, t_model = pipeline.embed_prepared(prep.points[None])
    timings.update(t_model)
    rec = pipeline.index.add(
        descriptor=desc[0],
        model_sha=pipeline.engine.sha,
        cloud=prep.points if store_cloud else None,
        upsert=upsert,
        **meta,
    )
    return rec, prep, cloud, timings


async def _create(request, pipeline, file, fmt, prepared, meta, upsert) -> IngestAnswer:
    data = await file.read()
    store = request.app.state.settings.index.store_clouds
    metrics = request.app.state.metrics
    try:
        rec, prep, cloud, timings = await run_cpu(
            request,
            _ingest_one,
            pipeline,
            data,
            fmt or None,
            file.filename,
            prepared,
            meta,
            upsert,
            store,
            kind="ingest",
            deadline=False,
        )
    except PcanError:
        metrics.ingests.labels(result="rejected").inc()
        raise
    metrics.ingests.labels(result="stored").inc()
    metrics.observe_stages(timings)
    return IngestAnswer(
        submap=submap_out(rec),
        preprocess=preprocess_out(prep, int(cloud.xyz.shape[0])),
        timings_ms={k: round(v, 3) for k, v in timings.items()},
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
    _check_id(id)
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


def _archive_limits(max_body_bytes: int) -> ArchiveLimits:
    """Archive limits of a bulk request: MAX_BULK_ITEMS rows, expansion bounded by the body."""
    return ArchiveLimits.for_body_limit(
        max_body_bytes, max_members=2 * MAX_BULK_ITEMS + 10, max_csv_rows=MAX_BULK_ITEMS
    )


def _archive_members(
    source: bytes | BinaryIO, limits: ArchiveLimits | None = None
) -> ArchiveContents:
    """Regular members and parsed CSVs of a tar (plain/gz/bz2/xz) or zip, read within limits."""
    return read_archive(source, limits or _archive_limits(32 << 20))


def _parse_run_archive(contents: ArchiveContents) -> tuple[list[dict], dict[str, bytes]]:
    """Find the locations CSV (timestamp,northing,easting) and map each row to its cloud file."""
    tables = contents.tables
    csvs = [n for n in tables if "locations" in PurePosixPath(n).name]
    csvs = csvs or list(tables)
    if len(csvs) != 1:
        raise InvalidInput(
            f"the archive must hold exactly one locations CSV (found {len(csvs)})", field="file"
        )
    table = tables[csvs[0]]
    if table.header[:3] != ["timestamp", "northing", "easting"]:
        raise InvalidInput(
            "the CSV header must start with timestamp,northing,easting", field="file"
        )
    by_stem: dict[str, str] = {}
    for name in contents.files:
        if not name.endswith(".npy") or "labels" not in name:
            by_stem.setdefault(PurePosixPath(name).name.split(".")[0], name)
    rows = []
    for fields, line in zip(table.rows, table.lines, strict=True):
        parts = [p.strip() for p in fields]
        if len(parts) < 3:
            raise InvalidInput(
                f"CSV line {line}: expected timestamp,northing,easting", field="file"
            )
        try:
            northing, easting = float(parts[1]), float(parts[2])
        except ValueError as exc:
            raise InvalidInput(
                f"CSV line {line}: northing/easting are not numbers", field="file"
            ) from exc
        rows.append(
            {
                "timestamp": parts[0],
                "northing": northing,
                "easting": easting,
                "file": by_stem.get(parts[0]),
                "line": line,
            }
        )
    return rows, contents.files


def _existing_ids(pipeline: Pipeline, ids: list[str]) -> set[str]:
    found = set()
    for sid in ids:
        try:
            pipeline.index.catalog.get(sid)
        except NotFound:
            continue
        found.add(sid)
    return found


def _clip(text: str | None, n: int) -> str | None:
    return text if text is None or len(text) <= n else text[: n - 3] + "..."


class _BulkReport:
    """Counts of every row; per-row results only for the first MAX_BULK_REPORTED failures."""

    def __init__(self, rows: int) -> None:
        self.rows = rows
        self.failed = 0
        self.by_status: dict[str, int] = {}
        self.failures: list[BulkItemResult] = []

    def fail(self, sid: str, status: int, detail: str, row: dict) -> None:
        self.failed += 1
        self.by_status[str(status)] = self.by_status.get(str(status), 0) + 1
        if len(self.failures) < MAX_BULK_REPORTED:
            self.failures.append(_item(sid, status, detail, row))

    def answer(self, created: list[tuple[str, dict]]) -> BulkAnswer:
        listed = [_item(sid, 201, None, row) for sid, row in created[:MAX_BULK_REPORTED]]
        return BulkAnswer(
            created=len(created),
            failed=self.failed,
            rows=self.rows,
            failed_by_status=self.by_status,
            results=self.failures + listed,
            results_truncated=len(self.failures) + len(listed) < self.failed + len(created),
        )


def _item(sid: str, status: int, detail: str | None, row: dict) -> BulkItemResult:
    return BulkItemResult(
        id=_clip(sid, 160),
        status=status,
        detail=_clip(detail, 500),
        member=_clip(row["file"], 300),
        line=row["line"],
    )


def _bulk_ingest(
    pipeline: Pipeline,
    source: bytes | BinaryIO,
    run: str | None,
    fmt: str | None,
    prepared,
    upsert: bool,
    store_cloud: bool,
    limits: ArchiveLimits | None = None,
) -> BulkAnswer:
    rows, files = _parse_run_archive(_archive_members(source, limits))
    report = _BulkReport(len(rows))
    ready: list[tuple[dict, np.ndarray]] = []
    row_of: dict[str, dict] = {}
    sids = [f"{run}_{row['timestamp']}" if run else row["timestamp"] for row in rows]
    # ids already stored answer 409 before their clouds are decoded and embedded
    stored = set() if upsert else _existing_ids(pipeline, [s for s in sids if _ID_RE.match(s)])
    for sid, row in zip(sids, rows, strict=True):
        if not _ID_RE.match(sid):
            report.fail(sid, 422, f"id must match {ID_PATTERN}", row)
            continue
        if sid in row_of:
            earlier = row_of[sid]["line"]
            report.fail(sid, 422, f"an earlier CSV row (line {earlier}) has this id", row)
            continue
        row_of[sid] = row
        if row["file"] is None:
            report.fail(sid, 422, "no cloud file for this CSV row", row)
            continue
        if sid in stored:
            report.fail(sid, 409, "exists (upsert=true replaces)", row)
            continue
        try:
            _check_position(northing=row["northing"], easting=row["easting"])
            # each member serves one id (same stem, same id): drop its bytes once decoded
            _cloud, prep, _t = pipeline.prepare_bytes(
                files.pop(row["file"], b""), fmt, filename=row["file"], prepared=prepared
            )
        except PcanError as exc:
            report.fail(sid, exc.status, exc.detail, row)
            continue
        meta = dict(
            id=sid,
            northing=row["northing"],
            easting=row["easting"],
            run=run,
            timestamp=row["timestamp"],
            tags={},
        )
        ready.append((meta, prep.points))
    items = []
    if ready:
        clouds = np.stack([p for _, p in ready])
        descs, _att, _t = pipeline.embed_prepared(clouds)
        for (meta, points), desc in zip(ready, descs, strict=True):
            items.append(
                {
                    **meta,
                    "descriptor": desc,
                    "model_sha": pipeline.engine.sha,
                    "cloud": points if store_cloud else None,
                }
            )
    created: list[tuple[str, dict]] = []
    if items:
        # Ids stored meanwhile are 409 too (unless upsert); the rest is one transaction.
        if not upsert:
            existing = _existing_ids(pipeline, [it["id"] for it in items])
            for it in [it for it in items if it["id"] in existing]:
                report.fail(it["id"], 409, "exists (upsert=true replaces)", row_of[it["id"]])
            items = [it for it in items if it["id"] not in existing]
        if items:
            records = pipeline.index.add_many(items, upsert=upsert)
            created = [(r.id, row_of[r.id]) for r in records]
    return report.answer(created)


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
    limits = _archive_limits(settings.api.max_body_bytes)
    answer = await run_cpu(
        request,
        _bulk_ingest,
        pipeline,
        file.file,  # the spooled upload, read in pieces (not copied into one bytes object)
        run,
        format or None,
        prepared,
        upsert,
        settings.index.store_clouds,
        limits,
        kind="bulk",
        deadline=False,
    )
    metrics = request.app.state.metrics
    metrics.ingests.labels(result="stored").inc(answer.created)
    metrics.ingests.labels(result="rejected").inc(answer.failed)
    return answer
