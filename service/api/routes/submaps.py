"""Map ingestion: create, upsert, read, list, delete and bulk-load submaps."""

from __future__ import annotations

import io
import json
import math
import re
import tarfile
import zipfile
from pathlib import PurePosixPath
from typing import Annotated

import numpy as np
from fastapi import APIRouter, File, Form, Path, Query, Request, Response, UploadFile

from service.api.deps import PipelineDep, ReadAuth, WriteAuth
from service.api.errors import Problem
from service.api.routes.common import parse_near, preprocess_out, run_cpu, submap_out
from service.api.schemas import BulkAnswer, BulkItemResult, IngestAnswer, Submap, SubmapPage
from service.errors import InvalidInput, NotFound, PcanError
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
    503: {"model": Problem, "description": "Model or index not loaded yet."},
}
MAX_BULK_ITEMS = 5000


def _tags(raw: str | None) -> dict[str, str]:
    if raw is None or raw == "":
        return {}
    try:
        tags = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"tags must be a JSON object: {exc.msg}", field="tags") from exc
    if not isinstance(tags, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in tags.items()
    ):
        raise InvalidInput("tags must be a JSON object of string values", field="tags")
    if len(tags) > 64 or any(len(k) > 128 or len(v) > 1024 for k, v in tags.items()):
        raise InvalidInput("at most 64 tags, keys <= 128 and values <= 1024 chars", field="tags")
    return tags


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
            deadline=False,
        )
    except PcanError:
        metrics.ingests.labels(result="rejected").inc()
        raise
    metrics.ingests.labels(result="stored").inc()
    metrics.observe_stages(timings)
    metrics.index_size.set(pipeline.index.stats()["size"])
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
    request.app.state.metrics.index_size.set(pipeline.index.stats()["size"])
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
def _archive_members(data: bytes) -> dict[str, bytes]:
    """Regular files of a tar(.gz) or zip archive, by POSIX path; no links, no absolute paths."""
    files: dict[str, bytes] = {}
    if data[:4] == b"PK\x03\x04":
        try:
            zf = zipfile.ZipFile(io.BytesIO(data))
            infos = [i for i in zf.infolist() if not i.is_dir()]
            if len(infos) > 2 * MAX_BULK_ITEMS + 10:
                raise InvalidInput(
                    f"archive holds more than {MAX_BULK_ITEMS} submaps", field="file"
                )
            total = sum(i.file_size for i in infos)
            if total > 8 * len(data) + (64 << 20):
                raise InvalidInput("archive expands too much (zip bomb?)", field="file")
            for info in infos:
                files[info.filename] = zf.read(info)
        except (zipfile.BadZipFile, OSError, EOFError, RuntimeError) as exc:
            raise InvalidInput(f"not a readable zip archive: {exc}", field="file") from exc
        return files
    try:
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:*") as tf:
            total = 0
            for member in tf:
                if not member.isfile():
                    continue
                total += member.size
                if len(files) > 2 * MAX_BULK_ITEMS + 10 or total > 8 * len(data) + (64 << 20):
                    raise InvalidInput("archive too large when expanded", field="file")
                fh = tf.extractfile(member)
                if fh is not None:
                    files[member.name] = fh.read()
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise InvalidInput(f"not a readable tar or zip archive: {exc}", field="file") from exc
    return files


def _parse_run_archive(files: dict[str, bytes]) -> tuple[list[dict], dict[str, bytes]]:
    """Find the locations CSV (timestamp,northing,easting) and map each row to its cloud file."""
    csvs = [n for n in files if n.endswith(".csv") and "locations" in PurePosixPath(n).name]
    csvs = csvs or [n for n in files if n.endswith(".csv")]
    if len(csvs) != 1:
        raise InvalidInput(
            f"the archive must hold exactly one locations CSV (found {len(csvs)})", field="file"
        )
    try:
        lines = files[csvs[0]].decode("utf-8").strip().splitlines()
    except UnicodeDecodeError as exc:
        raise InvalidInput("the locations CSV is not UTF-8 text", field="file") from exc
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    if header[:3] != ["timestamp", "northing", "easting"]:
        raise InvalidInput(
            "the CSV header must start with timestamp,northing,easting", field="file"
        )
    by_stem: dict[str, str] = {}
    for name in files:
        if name != csvs[0]:
            stem = PurePosixPath(name).name.split(".")[0]
            if not name.endswith(".npy") or "labels" not in name:
                by_stem.setdefault(stem, name)
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        parts = [p.strip() for p in line.split(",")]
        if len(parts) < 3:
            raise InvalidInput(f"CSV line {i}: expected timestamp,northing,easting", field="file")
        try:
            northing, easting = float(parts[1]), float(parts[2])
        except ValueError as exc:
            raise InvalidInput(
                f"CSV line {i}: northing/easting are not numbers", field="file"
            ) from exc
        rows.append(
            {
                "timestamp": parts[0],
                "northing": northing,
                "easting": easting,
                "file": by_stem.get(parts[0]),
            }
        )
    if len(rows) > MAX_BULK_ITEMS:
        raise InvalidInput(f"at most {MAX_BULK_ITEMS} submaps per bulk request", field="file")
    return rows, files


def _existing_ids(pipeline: Pipeline, ids: list[str]) -> set[str]:
    found = set()
    for sid in ids:
        try:
            pipeline.index.catalog.get(sid)
        except NotFound:
            continue
        found.add(sid)
    return found


def _bulk_ingest(
    pipeline: Pipeline,
    data: bytes,
    run: str | None,
    fmt: str | None,
    prepared,
    upsert: bool,
    store_cloud: bool,
):
    rows, files = _parse_run_archive(_archive_members(data))
    results: list[BulkItemResult] = []
    ready: list[tuple[dict, np.ndarray]] = []
    for row in rows:
        sid = f"{run}_{row['timestamp']}" if run else row["timestamp"]
        if not _ID_RE.match(sid):
            results.append(BulkItemResult(id=sid, status=422, detail=f"id must match {ID_PATTERN}"))
            continue
        if row["file"] is None:
            results.append(
                BulkItemResult(id=sid, status=422, detail="no cloud file for this CSV row")
            )
            continue
        try:
            _check_position(northing=row["northing"], easting=row["easting"])
            _cloud, prep, _t = pipeline.prepare_bytes(
                files[row["file"]], fmt, filename=row["file"], prepared=prepared
            )
        except PcanError as exc:
            results.append(BulkItemResult(id=sid, status=exc.status, detail=exc.detail))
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
    created = 0
    if items:
        # Existing ids are reported as 409 (unless upsert) and the rest stored in one transaction.
        if not upsert:
            existing = _existing_ids(pipeline, [it["id"] for it in items])
            for it in [it for it in items if it["id"] in existing]:
                results.append(
                    BulkItemResult(id=it["id"], status=409, detail="exists (upsert=true replaces)")
                )
            items = [it for it in items if it["id"] not in existing]
        if items:
            records = pipeline.index.add_many(items, upsert=upsert)
            created = len(records)
            results.extend(BulkItemResult(id=r.id, status=201) for r in records)
    return BulkAnswer(
        created=created, failed=sum(r.status >= 400 for r in results), results=results
    )


@router.post(
    "/bulk",
    operation_id="bulk_ingest",
    response_model=BulkAnswer,
    responses=_ERR,
    dependencies=[WriteAuth],
    summary="Ingest a whole run: a tar/zip of a PointNetVLAD-format run folder",
)
async def bulk_ingest(
    request: Request,
    pipeline: PipelineDep,
    file: Annotated[
        UploadFile, File(description="tar, tar.gz or zip: locations CSV + one file per row.")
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
    """Per-row results; valid rows are stored together, bad rows reported and skipped."""
    data = await file.read()
    store = request.app.state.settings.index.store_clouds
    answer = await run_cpu(
        request,
        _bulk_ingest,
        pipeline,
        data,
        run,
        format or None,
        prepared,
        upsert,
        store,
        deadline=False,
    )
    metrics = request.app.state.metrics
    metrics.ingests.labels(result="stored").inc(answer.created)
    metrics.ingests.labels(result="rejected").inc(answer.failed)
    metrics.index_size.set(pipeline.index.stats()["size"])
    return answer
