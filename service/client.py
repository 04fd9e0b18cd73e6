"""A synchronous HTTP client of the service (httpx): ``PcanClient(url, key=...)``.

Every call answers a typed result or raises ``PcanClientError`` (the problem-JSON body of a
4xx / 5xx answer, or ``status=None`` when no answer came). Unknown response fields stay
available: each result keeps the whole JSON body in ``raw`` (``result.raw["new_field"]``), so a
server newer than the client loses nothing. Extra keyword arguments of ``query`` / ``ingest`` are
sent as form fields as they are (``verify="on"``; booleans as ``true`` / ``false``). A cloud
given as a path gets its format inferred here (magic bytes, extension, a ``velodyne/`` or
``pointcloud_*/`` folder) unless ``format`` is given.

Retries: a 503 or 429 answer is retried after its ``Retry-After`` seconds (capped by
``max_retry_after_s``), a connection error after an exponential backoff, ``retries`` times.
Reads, queries and PUT / DELETE retry on both. Creates (POST /v1/submaps, bulk, a rollout) are
sent again only when the request cannot have been processed: a connect error, or a 503 / 429
that says so (``X-Pcan-Unprocessed: true``, sent by admission before the body is read). A 503
after the body was read (a lost COMMIT answers ``storage-unavailable``) or a timeout is raised,
so a create is never stored twice. A 3xx is raised as a ``PcanClientError`` (never followed).

Named maps: ``client.maps()``, ``create_map(name, description=, frame=)``, ``describe_map``,
``delete_map``; ``client.map("kitti")`` is a ``MapClient`` with the same submap and query
methods (``query``, ``ingest``, ``get``, ``list``, ``iter_submaps``, ``existing``, ``delete``,
``delete_where``, ``bulk``) on ``/v1/maps/kitti/...``; those of ``PcanClient`` itself work on the
map the routes without ``/v1/maps/{map}`` serve.

The answer's verdict is typed: ``QueryResult.verification`` (status, checked, verified),
``confidence``, ``query_quality``, ``global_pose`` (``GlobalPose``: the sensor's pose in the map
frame, None with ``global_pose_reason`` when not known); each ``Match`` has ``verified``,
``score`` and ``pose`` (the query in the matched submap's frame).

    with PcanClient("http://127.0.0.1:8000", key=KEY) as client:
        result = client.map("oxford").query("scan.pcd", top_k=3, near=(5735675, 620090, 100))
        best = result.matches[0]
        print(best.submap.id, best.distance, best.verified, result.confidence)
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

log = logging.getLogger(__name__)

CloudInput = str | os.PathLike[str] | bytes | tuple[str, bytes]
RETRY_STATUSES = (429, 503)
UNPROCESSED_HEADER = "x-pcan-unprocessed"  # the service never read the body (admission)


class PcanClientError(Exception):
    """An error answer (problem JSON) or no answer at all (``status`` None)."""

    def __init__(
        self,
        status: int | None,
        type: str,
        title: str,
        detail: str,
        *,
        field: str | None = None,
        request_id: str | None = None,
        body: Any = None,
        retry_after_s: float | None = None,
    ) -> None:
        super().__init__(f"{status or 'no answer'} {type}: {detail}")
        self.status = status
        self.type = type
        self.title = title
        self.detail = detail
        self.field = field
        self.request_id = request_id
        self.body = body
        self.retry_after_s = retry_after_s


# --- results -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Pose:
    """A rigid transform as the service sends it: ``matrix`` (4x4, row-major), ``translation``
    (x, y, z metres), ``yaw_deg`` (about z), ``quaternion`` (w, x, y, z). A match's pose maps the
    query into the matched submap's frame; a submap's pose maps the submap into its map's frame
    (``orientation`` False: only its position is known, yaw and quaternion are None)."""

    matrix: list[list[float]]
    translation: list[float]
    yaw_deg: float | None
    quaternion: list[float] | None
    orientation: bool = True

    @classmethod
    def from_json(cls, body: Mapping[str, Any] | None) -> Pose | None:
        if not body:
            return None
        return cls(
            matrix=[list(map(float, row)) for row in body["matrix"]],
            translation=list(map(float, body["translation"])),
            yaw_deg=_float_or_none(body.get("yaw_deg")),
            quaternion=list(map(float, body["quaternion"])) if body.get("quaternion") else None,
            orientation=bool(body.get("orientation", True)),
        )


@dataclass(frozen=True)
class GlobalPose:
    """Where the query sensor is in the map frame (``p_map = matrix @ p_query``): the first
    match's submap pose times the verified alignment (``service/api/schemas.py`` GlobalPose)."""

    frame: str
    via: str
    matrix: list[list[float]]
    translation: list[float]
    yaw_deg: float
    quaternion: list[float]  # w, x, y, z
    covariance: list[list[float]] | None
    sigma_translation_m: float | None
    sigma_yaw_deg: float | None
    inlier_fraction: float | None
    rmse_m: float | None
    raw: dict[str, Any] = field(repr=False)

    @classmethod
    def from_json(cls, body: Mapping[str, Any] | None) -> GlobalPose | None:
        if not body:
            return None
        cov = body.get("covariance")
        return cls(
            frame=str(body.get("frame", "unspecified")),
            via=str(body.get("via", "")),
            matrix=[list(map(float, row)) for row in body["matrix"]],
            translation=list(map(float, body["translation"])),
            yaw_deg=float(body["yaw_deg"]),
            quaternion=list(map(float, body["quaternion"])),
            covariance=[list(map(float, row)) for row in cov] if cov else None,
            sigma_translation_m=_float_or_none(body.get("sigma_translation_m")),
            sigma_yaw_deg=_float_or_none(body.get("sigma_yaw_deg")),
            inlier_fraction=_float_or_none(body.get("inlier_fraction")),
            rmse_m=_float_or_none(body.get("rmse_m")),
            raw=dict(body),
        )


@dataclass(frozen=True)
class Submap:
    id: str
    northing: float | None
    easting: float | None
    lat: float | None
    lon: float | None
    run: str | None
    timestamp: str | None
    tags: dict[str, str]
    model_sha: str | None
    has_cloud: bool
    created_at: float | None
    updated_at: float | None
    raw: dict[str, Any] = field(repr=False)
    map: str | None = None  # the named map it belongs to
    pose: Pose | None = None  # its pose in the map frame, where its source gave one

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Submap:
        pos = body.get("position") or {}
        return cls(
            id=body["id"],
            northing=pos.get("northing"),
            easting=pos.get("easting"),
            lat=pos.get("lat"),
            lon=pos.get("lon"),
            run=body.get("run"),
            timestamp=body.get("timestamp"),
            tags=dict(body.get("tags") or {}),
            model_sha=body.get("model_sha"),
            has_cloud=bool(body.get("has_cloud")),
            created_at=body.get("created_at"),
            updated_at=body.get("updated_at"),
            raw=dict(body),
            map=body.get("map"),
            pose=Pose.from_json(body.get("pose")),
        )


@dataclass(frozen=True)
class Match:
    rank: int
    distance: float
    submap: Submap
    distance_m: float | None
    raw: dict[str, Any] = field(repr=False)  # the whole match, fields the client does not know
    # geometric verification (None: not checked, or the submap has no metric cloud)
    verified: bool | None = None
    score: float | None = None  # share of query points within the inlier distance
    tight_score: float | None = None
    rmse_m: float | None = None
    descriptor_rank: int | None = None  # rank by descriptor alone, before verification
    pose: Pose | None = None  # the query in the matched submap's frame

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> Match:
        rank = body.get("descriptor_rank")
        return cls(
            rank=int(body["rank"]),
            distance=float(body["distance"]),
            submap=Submap.from_json(body["submap"]),
            distance_m=body.get("distance_m"),
            raw=dict(body),
            verified=body.get("verified"),
            score=_float_or_none(body.get("score")),
            tight_score=_float_or_none(body.get("tight_score")),
            rmse_m=_float_or_none(body.get("rmse_m")),
            descriptor_rank=int(rank) if rank is not None else None,
            pose=Pose.from_json(body.get("pose")),
        )


@dataclass(frozen=True)
class Attention:
    mode: str
    values: list[float]
    points: list[list[float]] | None
    input_index: list[int] | None


@dataclass(frozen=True)
class Verification:
    """How geometric verification judged the answer (``status``: verified, not_in_map, unknown,
    ambiguous, unverifiable, off or unavailable; ``detail`` says why when it refused)."""

    status: str
    checked: int
    verified: int
    top: int
    detail: str | None

    @classmethod
    def from_json(cls, body: Mapping[str, Any] | None) -> Verification:
        body = body or {}
        return cls(
            status=body.get("status", "off"),
            checked=int(body.get("checked") or 0),
            verified=int(body.get("verified") or 0),
            top=int(body.get("top") or 0),
            detail=body.get("detail"),
        )


@dataclass(frozen=True)
class QueryResult:
    matches: list[Match]
    model: str
    attention: Attention | None
    preprocess: dict[str, Any]
    timings_ms: dict[str, float]
    raw: dict[str, Any] = field(repr=False)
    # P(the first match is the right place), calibrated; None without a calibration
    confidence: float | None = None
    verification: Verification = field(default_factory=lambda: Verification.from_json(None))
    # kept points, filler share, voxel size, principal extents, rank, scatter, outside crop
    query_quality: dict[str, Any] | None = None
    # where the vehicle is in the map frame (a verified first match whose submap has a pose)
    global_pose: GlobalPose | None = None
    global_pose_reason: str | None = None  # why global_pose is None, when the service says

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> QueryResult:
        att = body.get("attention")
        return cls(
            matches=[Match.from_json(m) for m in body.get("matches", [])],
            model=body.get("model", ""),
            attention=Attention(
                mode=att["mode"],
                values=list(att["values"]),
                points=att.get("points"),
                input_index=att.get("input_index"),
            )
            if att
            else None,
            preprocess=dict(body.get("preprocess") or {}),
            timings_ms=dict(body.get("timings_ms") or {}),
            raw=dict(body),
            confidence=body.get("confidence"),
            verification=Verification.from_json(body.get("verification")),
            query_quality=body.get("query_quality"),
            global_pose=GlobalPose.from_json(body.get("global_pose")),
            global_pose_reason=body.get("global_pose_reason"),
        )


@dataclass(frozen=True)
class IngestResult:
    submap: Submap
    preprocess: dict[str, Any]
    timings_ms: dict[str, float]
    created: bool  # False: an upsert replaced an existing submap (or may have)
    raw: dict[str, Any] = field(repr=False)


@dataclass(frozen=True)
class SubmapPage:
    items: list[Submap]
    total: int
    offset: int
    limit: int
    raw: dict[str, Any] = field(repr=False)


@dataclass(frozen=True)
class BulkResult:
    created: int
    failed: int
    rows: int
    csv: str | None
    failed_by_status: dict[str, int]
    results: list[dict[str, Any]]
    results_truncated: bool
    raw: dict[str, Any] = field(repr=False)


@dataclass(frozen=True)
class MapInfo:
    """A named map: its frame ('local', 'utm:<zone><N|S>', 'epsg:<code>' or 'unspecified'),
    submap count and, from ``describe_map``, its bounding box ({"northing": [min, max],
    "easting": [min, max]} of the positioned submaps, None without any), runs and model shas."""

    name: str
    description: str
    frame: str
    created_at: float | None
    count: int
    bbox: dict[str, list[float]] | None
    runs: dict[str, int] | None
    model_shas: list[str] | None
    raw: dict[str, Any] = field(repr=False)

    @classmethod
    def from_json(cls, body: Mapping[str, Any]) -> MapInfo:
        return cls(
            name=body["name"],
            description=body.get("description") or "",
            frame=body.get("frame") or "unspecified",
            created_at=body.get("created_at"),
            count=int(body.get("count") or 0),
            bbox=body.get("bbox"),
            runs=body.get("runs"),
            model_shas=body.get("model_shas"),
            raw=dict(body),
        )


@dataclass(frozen=True)
class Info:
    service: str
    version: str
    model: dict[str, Any]
    index: dict[str, Any]
    settings: dict[str, Any]
    raw: dict[str, Any] = field(repr=False)


# --- the client ----------------------------------------------------------------------------------
class _MapRoutes:
    """The submap and query methods, written once for every map: ``{prefix}`` is ``/v1`` on
    ``PcanClient`` (the map the routes without /v1/maps/{map} serve: ``PCAN_API__DEFAULT_MAP``)
    and ``/v1/maps/<name>`` on the ``MapClient`` of ``client.map(name)``. A map that does not
    exist answers ``PcanClientError(status=404, field="map")``."""

    _prefix = "/v1"

    def _path(self, suffix: str) -> str:
        return f"{self._prefix}{suffix}"

    def _send(self, method: str, path: str, **kw: Any) -> Any:  # the transport of the subclass
        raise NotImplementedError

    def query(
        self,
        cloud: CloudInput,
        *,
        format: str | None = None,
        top_k: int = 5,
        near: tuple[float, float, float] | None = None,
        attention: str = "none",
        prepared: bool | None = None,
        filename: str | None = None,
        **extra: Any,
    ) -> QueryResult:
        """POST {prefix}/query: the ranked matches of a cloud (a path, bytes or (name, bytes)).

        ``near`` = (northing, easting, radius_m); ``extra`` form fields go as they are.
        """
        form: dict[str, Any] = {"format": format, "top_k": top_k, "attention": attention}
        form["prepared"] = prepared
        if near is not None:
            form["northing"], form["easting"], form["radius_m"] = near
        body = self._send(
            "POST",
            self._path("/query"),
            form={**form, **extra},
            cloud=(cloud, filename),
            idempotent=True,
        )
        return QueryResult.from_json(body)

    def ingest(
        self,
        cloud: CloudInput,
        *,
        id: str | None = None,
        format: str | None = None,
        northing: float | None = None,
        easting: float | None = None,
        lat: float | None = None,
        lon: float | None = None,
        run: str | None = None,
        timestamp: str | None = None,
        tags: Mapping[str, str] | None = None,
        pose: Mapping[str, Any] | None = None,
        prepared: bool | None = None,
        upsert: bool = False,
        filename: str | None = None,
        **extra: Any,
    ) -> IngestResult:
        """POST {prefix}/submaps (409 if ``id`` exists), or PUT .../submaps/{id} with ``upsert``.

        ``pose``: the submap's pose in the map frame, as the service takes it (``{"matrix":
        4x4}``, ``{"translation": [x, y, z], "yaw_deg": d}``, ...), sent as JSON."""
        form = {
            "format": format, "northing": northing, "easting": easting, "lat": lat, "lon": lon,
            "run": run, "timestamp": timestamp, "prepared": prepared,
            "tags": json.dumps(dict(tags)) if tags is not None else None,
            "pose": json.dumps(dict(pose)) if pose is not None else None, **extra,
        }  # fmt: skip
        if upsert:
            if not id:
                raise ValueError("upsert needs an id")
            path, method = self._path(f"/submaps/{_quote(id)}"), "PUT"
        else:
            path, method, form["id"] = self._path("/submaps"), "POST", id
        body, status = self._send(
            method,
            path,
            form=form,
            cloud=(cloud, filename),
            idempotent=upsert,
            with_status=True,
        )
        return IngestResult(
            submap=Submap.from_json(body["submap"]),
            preprocess=dict(body.get("preprocess") or {}),
            timings_ms=dict(body.get("timings_ms") or {}),
            created=status == 201,
            raw=dict(body),
        )

    def get(self, submap_id: str) -> Submap:
        """GET {prefix}/submaps/{id}."""
        return Submap.from_json(self._send("GET", self._path(f"/submaps/{_quote(submap_id)}")))

    def list(
        self,
        *,
        offset: int = 0,
        limit: int = 100,
        run: str | None = None,
        near: tuple[float, float, float] | None = None,
    ) -> SubmapPage:
        """GET {prefix}/submaps: one page, optionally one run or near a position."""
        params: dict[str, Any] = {"offset": offset, "limit": limit, "run": run}
        if near is not None:
            params["northing"], params["easting"], params["radius_m"] = near
        body = self._send("GET", self._path("/submaps"), params=params)
        return SubmapPage(
            items=[Submap.from_json(x) for x in body.get("items", [])],
            total=int(body.get("total", 0)),
            offset=int(body.get("offset", offset)),
            limit=int(body.get("limit", limit)),
            raw=dict(body),
        )

    def iter_submaps(self, *, page: int = 500, run: str | None = None) -> Iterator[Submap]:
        """Every submap, page by page."""
        offset = 0
        while True:
            got = self.list(offset=offset, limit=page, run=run)
            yield from got.items
            offset += len(got.items)
            if not got.items or offset >= got.total:
                return

    def existing(self, ids: Sequence[str]) -> set[str]:
        """POST {prefix}/submaps/existing: which of ``ids`` are stored (batches of 1000)."""
        ids = list(ids)
        out: set[str] = set()
        path = self._path("/submaps/existing")
        for i in range(0, len(ids), 1000):
            body = {"ids": ids[i : i + 1000]}
            answer = self._send("POST", path, json_body=body, idempotent=True)
            out.update(answer["existing"])
        return out

    def delete(self, submap_id: str) -> None:
        """DELETE {prefix}/submaps/{id} (404 raises)."""
        self._send("DELETE", self._path(f"/submaps/{_quote(submap_id)}"), idempotent=True)

    def bulk(
        self,
        archive: str | os.PathLike[str] | bytes | tuple[str, bytes],
        *,
        run: str | None = None,
        **extra: Any,
    ) -> BulkResult:
        """POST {prefix}/submaps/bulk: a tar/tar.gz/tar.xz/zip of a run folder."""
        body = self._send(
            "POST",
            self._path("/submaps/bulk"),
            form={"run": run, **extra},
            cloud=(archive, None),
            content_type="application/octet-stream",
        )
        return BulkResult(
            created=int(body.get("created", 0)),
            failed=int(body.get("failed", 0)),
            rows=int(body.get("rows", 0)),
            csv=body.get("csv"),
            failed_by_status=dict(body.get("failed_by_status") or {}),
            results=list(body.get("results") or []),
            results_truncated=bool(body.get("results_truncated")),
            raw=dict(body),
        )

    def delete_where(
        self,
        *,
        run: str | None = None,
        tags: Mapping[str, str] | None = None,
        time_from: str | None = None,
        time_to: str | None = None,
        near: tuple[float, float, float] | None = None,
        all: bool = False,
    ) -> int:
        """DELETE {prefix}/submaps?filters: every submap matching them, in one transaction; how
        many. No filter needs ``all=True``."""
        params: dict[str, Any] = {"run": run, "time_from": time_from, "time_to": time_to}
        params["tag"] = [f"{k}:{v}" for k, v in (tags or {}).items()] or None
        if near is not None:
            params["northing"], params["easting"], params["radius_m"] = near
        params["all"] = "true" if all else None
        body = self._send("DELETE", self._path("/submaps"), params=params, idempotent=True)
        return int(body["deleted"])


class MapClient(_MapRoutes):
    """The submap and query methods of one named map (``/v1/maps/<name>/...``), over the
    connection of the ``PcanClient`` that made it (``client.map("kitti")``): closing that client
    closes this one."""

    def __init__(self, client: PcanClient, name: str) -> None:
        self.client = client
        self.name = name
        self._prefix = f"/v1/maps/{_quote(name)}"

    def __repr__(self) -> str:
        return f"MapClient({self.client.url!r}, map={self.name!r})"

    def _send(self, method: str, path: str, **kw: Any) -> Any:
        return self.client._send(method, path, **kw)

    def describe(self) -> MapInfo:
        """GET /v1/maps/<name>: count, frame, bounding box, runs, model shas."""
        return self.client.describe_map(self.name)


class PcanClient(_MapRoutes):
    """Sync client of one service; use as a context manager or call ``close()``.

    Its ``query`` / ``ingest`` / ``get`` / ``list`` / ... work on the map the routes without
    /v1/maps/{map} serve; ``map(name)`` gives the same methods on a named map."""

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        *,
        key: str | None = None,
        timeout: float | httpx.Timeout = 60.0,
        retries: int = 3,
        backoff_s: float = 0.5,
        max_backoff_s: float = 10.0,
        max_retry_after_s: float = 30.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        headers = {"X-API-Key": key} if key else {}
        self._http = httpx.Client(
            base_url=url.rstrip("/"), headers=headers, timeout=timeout, transport=transport
        )
        self.url = url.rstrip("/")
        self.retries = retries
        self.backoff_s = backoff_s
        self.max_backoff_s = max_backoff_s
        self.max_retry_after_s = max_retry_after_s

    def __enter__(self) -> PcanClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    # --- maps ------------------------------------------------------------------------------------
    def map(self, name: str) -> MapClient:
        """The submap and query methods on map ``name`` (``/v1/maps/<name>/...``); no request."""
        return MapClient(self, name)

    def maps(self) -> list[MapInfo]:
        """GET /v1/maps, every page: each map with its count and frame, by name."""
        out: list[MapInfo] = []
        while True:
            body = self._send("GET", "/v1/maps", params={"limit": 1000, "offset": len(out)})
            items = [MapInfo.from_json(m) for m in body.get("items", [])]
            out += items
            if not items or len(out) >= int(body.get("total", len(out))):
                return out

    def create_map(self, name: str, *, description: str = "", frame: str | None = None) -> MapInfo:
        """POST /v1/maps: a new, empty map (409 when the name is taken). ``frame``: 'local',
        'utm:<zone><N|S>', 'epsg:<code>' or 'unspecified' (None: the service's default)."""
        body: dict[str, Any] = {"name": name, "description": description}
        if frame is not None:
            body["frame"] = frame
        return MapInfo.from_json(self._send("POST", "/v1/maps", json_body=body, idempotent=False))

    def describe_map(self, name: str) -> MapInfo:
        """GET /v1/maps/<name>: count, frame, bounding box, runs, model shas (404: no map)."""
        return MapInfo.from_json(self._send("GET", f"/v1/maps/{_quote(name)}"))

    def delete_map(self, name: str) -> None:
        """DELETE /v1/maps/<name>: the map and all its submaps (409 for the default map and the
        map of the routes without /v1/maps/{map})."""
        self._send("DELETE", f"/v1/maps/{_quote(name)}", idempotent=True)

    # --- the service ------------------------------------------------------------------------------
    def info(self) -> Info:
        """GET /v1/info: the model, the index and the effective settings."""
        body = self._send("GET", "/v1/info")
        return Info(
            service=body.get("service", ""),
            version=body.get("version", ""),
            model=dict(body.get("model") or {}),
            index=dict(body.get("index") or {}),
            settings=dict(body.get("settings") or {}),
            raw=dict(body),
        )

    def start_reindex(self, model_path: str, *, sha256: str | None = None) -> dict[str, Any]:
        """POST /v1/admin/reindex (an admin key): roll out the model file at ``model_path`` on
        the server online; the rollout's status (202)."""
        body = {"model_path": str(model_path), "sha256": sha256}
        return self._send("POST", "/v1/admin/reindex", json_body=body, idempotent=False)

    def reindex_status(self) -> dict[str, Any]:
        """GET /v1/admin/reindex: state, done/total, from/to sha of the current or last rollout."""
        return self._send("GET", "/v1/admin/reindex")

    def abort_reindex(self) -> dict[str, Any]:
        """DELETE /v1/admin/reindex: abort the running rollout (across replicas: the one pending
        on the shared catalog); the old model keeps serving. Its status."""
        return self._send("DELETE", "/v1/admin/reindex", idempotent=False)

    def ready(self) -> bool:
        """GET /readyz answered 200 (no retries)."""
        try:
            return self._http.get("/readyz").status_code == 200
        except httpx.TransportError:
            return False

    # --- transport -------------------------------------------------------------------------------
    def _send(
        self,
        method: str,
        path: str,
        *,
        params: Mapping[str, Any] | None = None,
        form: Mapping[str, Any] | None = None,
        cloud: tuple[CloudInput, str | None] | None = None,
        idempotent: bool | None = None,
        content_type: str = "application/octet-stream",
        with_status: bool = False,
        json_body: Any = None,
    ) -> Any:
        """One request with the retry rules of the module docstring; the JSON body (or None)."""
        safe = method in ("GET", "PUT", "DELETE") if idempotent is None else idempotent
        files = None
        form = dict(form or {})
        if cloud is not None:
            name, blob = _load(*cloud)
            files = {"file": (name, blob, content_type)}
            if "format" in form and form["format"] is None and not isinstance(cloud[0], bytes):
                form["format"] = _path_format(cloud[0], blob)
        data = _form(form) if form else None
        query = {k: v for k, v in (params or {}).items() if v is not None}
        attempt = 0
        while True:
            try:
                r = self._http.request(
                    method, path, params=query, data=data, files=files, json=json_body
                )
            except httpx.TransportError as exc:
                sent_nothing = isinstance(exc, httpx.ConnectError | httpx.ConnectTimeout)
                if attempt >= self.retries or not (safe or sent_nothing):
                    raise PcanClientError(
                        None, "connection-error", "No answer", f"{self.url}{path}: {exc!r}"
                    ) from exc
                wait = min(self.backoff_s * 2**attempt, self.max_backoff_s)
            else:
                if 300 <= r.status_code < 400:  # never followed: a redirect is not an answer
                    raise PcanClientError(
                        r.status_code,
                        "redirect",
                        r.reason_phrase or "Redirect",
                        f"{method} {self.url}{path} answered {r.status_code} to "
                        f"{r.headers.get('location', '(no location)')}; redirects are not "
                        "followed (point the client at the service itself)",
                    )
                if r.status_code < 300:
                    body = r.json() if r.content else None
                    return (body, r.status_code) if with_status else body
                error = _problem(r)
                # a create is sent again only when the service says it never read the body
                unread = r.headers.get(UNPROCESSED_HEADER, "").lower() == "true"
                if r.status_code not in RETRY_STATUSES or attempt >= self.retries:
                    raise error
                if not (safe or unread):
                    raise error
                wait = error.retry_after_s
                if wait is None:
                    wait = min(self.backoff_s * 2**attempt, self.max_backoff_s)
                wait = min(wait, self.max_retry_after_s)
            attempt += 1
            log.info("%s %s: retry %d in %.1f s", method, path, attempt, wait)
            time.sleep(wait)


def _quote(submap_id: str) -> str:
    """A submap id (or a map name) as one path segment."""
    from urllib.parse import quote

    return quote(submap_id, safe="")


def _float_or_none(v: Any) -> float | None:
    return None if v is None else float(v)


def _form(form: Mapping[str, Any]) -> dict[str, str]:
    """Form fields as strings; None dropped, booleans as true/false."""
    out = {}
    for k, v in form.items():
        if v is None:
            continue
        out[k] = ("true" if v else "false") if isinstance(v, bool) else str(v)
    return out


def _load(cloud: CloudInput, filename: str | None) -> tuple[str, bytes]:
    """(upload name, bytes) of a path, bytes or (name, bytes)."""
    if isinstance(cloud, tuple):
        return filename or cloud[0], cloud[1]
    if isinstance(cloud, bytes | bytearray | memoryview):
        return filename or "cloud", bytes(cloud)
    path = Path(cloud)
    return filename or path.name, path.read_bytes()


def _path_format(cloud: CloudInput, blob: bytes) -> str | None:
    """The format of a file given by path (its magic bytes, name and folder, e.g. velodyne/), so
    the upload does not depend on the name reaching the service; None leaves it to the service."""
    if isinstance(cloud, tuple):
        return None
    from service.errors import PcanError
    from service.pointcloud.formats import infer_format

    try:
        return infer_format(blob[:128], os.fspath(cloud))
    except PcanError:
        return None  # the service answers why, with the format= to send


def _problem(r: httpx.Response) -> PcanClientError:
    """The error answer as a PcanClientError (problem JSON, or the status and a text excerpt)."""
    retry_after = _retry_after(r.headers.get("retry-after"))
    try:
        body = r.json()
    except ValueError:
        body = None
    if isinstance(body, dict) and "detail" in body:
        detail = body.get("detail")
        return PcanClientError(
            int(body.get("status") or r.status_code),
            str(body.get("type") or "http-error"),
            str(body.get("title") or r.reason_phrase),
            detail if isinstance(detail, str) else json.dumps(detail),
            field=body.get("field"),
            request_id=body.get("request_id") or r.headers.get("x-request-id"),
            body=body,
            retry_after_s=retry_after,
        )
    return PcanClientError(
        r.status_code,
        "http-error",
        r.reason_phrase,
        r.text[:500],
        request_id=r.headers.get("x-request-id"),
        body=body,
        retry_after_s=retry_after,
    )


def _retry_after(value: str | None) -> float | None:
    """Retry-After seconds (the delta form; an HTTP date counts from now)."""
    if not value:
        return None
    try:
        seconds = float(value)
    except ValueError:
        from email.utils import parsedate_to_datetime

        try:
            seconds = parsedate_to_datetime(value).timestamp() - time.time()
        except (TypeError, ValueError):
            return None
    return max(0.0, seconds) if math.isfinite(seconds) else None
