"""What every catalog backend shares: the submap record, the one validator of a submap's
metadata (``SubmapIn``), the limits and checks of stored text, and ``CatalogBase`` (validation,
records, and the calls built on others). ``sqlite.Catalog`` and ``postgres.PgCatalog`` implement
the storage calls."""

from __future__ import annotations

import contextlib
import json
import logging
import math
import re
import secrets
import time
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, model_validator

from service.errors import (
    AlreadyExists,
    CorruptCloud,
    InvalidInput,
    ModelMismatch,
    NotFound,
)
from service.index.catalog.clouds import decode_cloud, decode_metric, encode_cloud, encode_metric
from service.index.catalog.clouds import is_current as cloud_is_current
from service.index.filters import Filters, has_nul, page_filters
from service.index.pose import UNSPECIFIED, SubmapPose, check_frame, parse_pose

log = logging.getLogger(__name__)


DEFAULT_MAP = "default"


# meta key: the model whose descriptors a shared catalog takes (set by an online rollout across
# replicas, service/rollout.py); a write of another model's descriptors is refused in its own
# transaction, so a replica that has not switched yet cannot store the old model's after the switch
SERVING_MODEL_KEY = "serving_model_sha"


MAP_NAME_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,63}$"


_MAP_NAME = re.compile(MAP_NAME_PATTERN)


# One set of limits for every write path (the HTTP routes check the same ones).
MAX_ID_LEN = 128


MAX_TAGS = 64


MAX_TAG_KEY_LEN = 128


MAX_TAG_LEN = 1024


MAX_TEXT_LEN = 256  # run and timestamp


# the columns of a record, in SELECT order; rows are read by these names (``_named``)
RECORD_COLUMNS = (
    "int_id",
    "id",
    "northing",
    "easting",
    "lat",
    "lon",
    "run",
    "timestamp",
    "tags",
    "model_sha",
    "created_at",
    "updated_at",
    "has_cloud",
    "map",
    "pose",
)
RECORD_COLS = ", ".join(RECORD_COLUMNS)
MAP_COLUMNS = ("name", "description", "created_at", "frame")
_EXTENT_COLUMNS = ("count", "min_northing", "max_northing", "min_easting", "max_easting")


def _named(columns: Sequence[str], row: Sequence[Any]) -> dict[str, Any]:
    """A row as {column: value}, ``columns`` in SELECT order (a trailing extra column, such as a
    record's descriptor, is named by the caller's longer ``columns``)."""
    if len(row) != len(columns):
        raise ValueError(f"a row of {len(row)} values read as {len(columns)} columns")
    return dict(zip(columns, row, strict=True))


INSERT_SUBMAP = (  # "?" placeholders: PostgreSQL's put_many writes them as "%s"
    "INSERT INTO submaps (id, northing, easting, lat, lon, run, timestamp, tags,"
    " model_sha, created_at, updated_at, has_cloud, descriptor, map, pose)"
    " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
)


@dataclass(frozen=True)
class SubmapRecord:
    """One catalogued submap; ``descriptor`` (D,) is filled only when asked for."""

    id: str
    int_id: int
    northing: float | None
    easting: float | None
    lat: float | None
    lon: float | None
    run: str | None
    timestamp: str | None
    tags: dict[str, str]
    model_sha: str
    created_at: float
    updated_at: float
    has_cloud: bool
    descriptor: NDArray[np.float32] | None = field(default=None, compare=False, repr=False)
    map: str = DEFAULT_MAP
    pose: SubmapPose | None = None  # in the map's frame (service/index/pose.py)


def new_submap_id() -> str:
    """A ULID-like id: 48-bit milliseconds + 80 random bits, Crockford base32, sorts by time."""
    alphabet = "0123456789ABCDEFGHJKMNPQRSTVWXYZ"
    value = (int(time.time() * 1000) << 80) | secrets.randbits(80)
    return "".join(alphabet[(value >> (5 * i)) & 31] for i in reversed(range(26)))


META_FIELDS = ("id", "northing", "easting", "lat", "lon", "run", "timestamp", "tags", "map", "pose")
# what a dict item of put / put_many may hold: the metadata, and what the catalog checks itself
_PUT_KEYS = frozenset({*META_FIELDS, "descriptor", "model_sha", "cloud", "metric_cloud"})
POSE_AGREE_M = 0.05  # a pose's translation and the northing / easting given beside it


class SubmapIn(BaseModel):
    """A submap's metadata, as every writer sends it: the upload form, bulk rows, the demo, the
    benchmarks and the catalog's own ``add`` (which takes these fields beside the descriptor and
    clouds). This is the one validator of those fields; every refusal is an ``InvalidInput``
    naming its field, raised before anything is decoded or embedded."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str | None = None  # None: the catalog generates one
    northing: float | None = None
    easting: float | None = None
    lat: float | None = None
    lon: float | None = None
    run: str | None = None
    timestamp: str | None = None
    tags: dict[str, str] = {}
    map: str = DEFAULT_MAP
    pose: SubmapPose | None = None  # fills northing / easting when they are not given

    @model_validator(mode="before")
    @classmethod
    def _check(cls, data: Any) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise InvalidInput("submap metadata must be an object", field="item")
        unknown = set(data) - set(META_FIELDS)
        if unknown:
            raise InvalidInput(f"unknown submap fields {sorted(unknown)}", field="item")
        r: dict[str, Any] = {}
        r["id"] = None if data.get("id") is None else check_submap_id(data["id"])
        for key in ("northing", "easting", "lat", "lon"):
            r[key] = _check_float(data.get(key), key)
        if (r["northing"] is None) != (r["easting"] is None):
            raise InvalidInput("give northing and easting together", field="easting")
        if (r["lat"] is None) != (r["lon"] is None):
            raise InvalidInput("give lat and lon together", field="lon")
        if r["lat"] is not None and not -90 <= r["lat"] <= 90:
            raise InvalidInput("lat must be within [-90, 90]", field="lat")
        if r["lon"] is not None and not -180 <= r["lon"] <= 180:
            raise InvalidInput("lon must be within [-180, 180]", field="lon")
        for key in ("run", "timestamp"):
            value = data.get(key)
            r[key] = None if value is None else check_text(value, key, MAX_TEXT_LEN)
        r["tags"] = check_tags(data.get("tags"))
        r["map"] = check_map_name(data.get("map", DEFAULT_MAP))
        r["pose"] = _pose_beside(parse_pose(data.get("pose")), r)
        return r


def _pose_beside(pose: SubmapPose | None, r: dict[str, Any]) -> SubmapPose | None:
    """``pose``, its translation (x east, y north) filling a missing northing / easting in
    ``r``; refused when both are given and disagree."""
    if pose is None:
        return None
    east, north = (float(v) for v in pose.translation[:2])
    if r["northing"] is None:
        r["northing"], r["easting"] = north, east
    elif abs(r["northing"] - north) > POSE_AGREE_M or abs(r["easting"] - east) > POSE_AGREE_M:
        raise InvalidInput(
            f"pose translation (x east {east:.3f}, y north {north:.3f}) and easting / northing "
            f"({r['easting']:.3f}, {r['northing']:.3f}) disagree",
            field="pose",
        )
    return pose


@dataclass(frozen=True)
class SubmapWrite:
    """One submap to store, as it crosses into the index: validated metadata, its descriptor
    (D,) float32, the model sha that computed it (None: the index's), the prepared cloud (N, 3)
    float32 and the metric cloud (N, 3) float32 (the same points in metres, for verification),
    both optional. The catalog checks the arrays; the metadata was checked once, by ``SubmapIn``.
    A data-plane writer builds it without a descriptor and the pipeline adds one (``embedded``).
    """

    meta: SubmapIn
    descriptor: ArrayLike | None = None
    model_sha: str | None = None
    cloud: ArrayLike | None = None
    metric_cloud: ArrayLike | None = None

    @classmethod
    def from_item(cls, item: SubmapWrite | dict[str, Any], *, index: int = 0) -> SubmapWrite:
        """``item`` as a write: a ``SubmapWrite`` as it is; a dict of ``SubmapIn`` fields plus
        descriptor, model_sha, cloud and metric_cloud (the catalog's and the index's public
        ``add``/``put``) validated here, refusing unknown keys."""
        if isinstance(item, SubmapWrite):
            return item
        if not isinstance(item, dict):
            raise InvalidInput(f"item {index}: a submap must be an object", field="item")
        unknown = set(item) - _PUT_KEYS
        if unknown:
            raise InvalidInput(f"item {index}: unknown fields {sorted(unknown)}", field="item")
        return cls(
            meta=SubmapIn.model_validate({k: item[k] for k in META_FIELDS if k in item}),
            descriptor=item.get("descriptor"),
            model_sha=item.get("model_sha"),
            cloud=item.get("cloud"),
            metric_cloud=item.get("metric_cloud"),
        )

    def embedded(self, descriptor: ArrayLike, model_sha: str) -> SubmapWrite:
        """This write with the descriptor ``model_sha`` computed for it."""
        return SubmapWrite(self.meta, descriptor, model_sha, self.cloud, self.metric_cloud)

    def of_model(self, model_sha: str) -> SubmapWrite:
        """This write stamped with ``model_sha`` (the index's model, when none was given)."""
        return SubmapWrite(self.meta, self.descriptor, model_sha, self.cloud, self.metric_cloud)


class CatalogBase:
    """What every catalog backend shares: validation, records, and the calls built on others.

    A backend (``Catalog`` on SQLite, ``service.index.catalog.postgres.PgCatalog`` on PostgreSQL)
    implements the storage calls with the same semantics and the same ``service.errors`` types.
    """

    dim: int
    write_error: str | None = None  # why the last write failed for a storage reason
    write_error_at = 0.0  # time.monotonic() of that failure
    shared = False  # True when other processes write the same catalog (replicas tail its log)

    def close(self) -> None:
        raise NotImplementedError

    dialect = "sqlite"  # of Filters.sql and of the shared queries below (written with "?")

    def _x(self, cur: Any, sql: str, params: Sequence[Any] = ()) -> Any:
        """Run one of the shared queries on this backend's cursor; returns the cursor."""
        if self.dialect == "postgres":
            sql = sql.replace("?", "%s")  # no shared query holds a literal "?" or "%"
        return cur.execute(sql, params)

    def _read(self) -> Any:
        raise NotImplementedError

    def _write(self) -> Any:
        raise NotImplementedError

    def _tags_param(self, tags: dict[str, str]) -> Any:
        """The tags column's parameter for this backend (put_many)."""
        raise NotImplementedError

    def _insert_submap(self, cur: Any, params: tuple) -> int:
        """INSERT one submaps row (``INSERT_SUBMAP``'s columns); its new int_id (put_many)."""
        raise NotImplementedError

    # --- shared queries (the same SQL on every backend) ----------------------------------------
    def delete(self, id: str, *, map: str | None = None) -> SubmapRecord:
        """Delete one submap by id (in ``map`` when given); NotFound when absent."""
        with self._write() as cur:
            rec = self._get(cur, id, with_descriptor=False, map=map)
            self._delete_row(cur, rec.int_id)
        return rec

    def put_many(
        self, items: Sequence[SubmapWrite | dict[str, Any]], *, upsert: bool = False
    ) -> list[SubmapRecord]:
        """Insert many submaps in one transaction: all are stored or none is. ``items``:
        ``SubmapWrite``s, or dicts of their fields (``SubmapWrite.from_item``)."""
        rows = self._validated_rows(items)
        now = time.time()
        out: list[SubmapRecord] = []
        with self._write() as cur:
            serving = self._meta(cur, SERVING_MODEL_KEY)
            stale = [r["model_sha"] for r in rows if r["model_sha"] != serving]
            if serving is not None and stale:
                raise ModelMismatch(
                    f"descriptor computed with model {stale[0][:12]}, the catalog serves model "
                    f"{serving[:12]} (an online rollout switched it)",
                    field="model_sha",
                )
            for m in sorted({r["map"] for r in rows}):
                self._require_map(cur, m)
            for r in rows:
                created = now
                old = self._x(
                    cur, "SELECT int_id, created_at, map FROM submaps WHERE id = ?", (r["id"],)
                ).fetchone()
                if old is not None:
                    self._check_replace(r, old_map=old[2], upsert=upsert)
                    created = old[1]
                    self._delete_row(cur, old[0])
                int_id = self._insert_submap(
                    cur,
                    (
                        r["id"],
                        r["northing"],
                        r["easting"],
                        r["lat"],
                        r["lon"],
                        r["run"],
                        r["timestamp"],
                        self._tags_param(r["tags"]),
                        r["model_sha"],
                        created,
                        now,
                        r["cloud"] is not None,
                        r["descriptor"].tobytes(),
                        r["map"],
                        None if r["pose"] is None else r["pose"].to_json(),
                    ),
                )
                if r["cloud"] is not None:
                    self._x(
                        cur,
                        "INSERT INTO clouds (int_id, n_points, cloud, metric) VALUES (?, ?, ?, ?)",
                        (int_id, r["cloud"].shape[0], r["cloud_blob"], r["metric_blob"]),
                    )
                self._x(cur, "INSERT INTO changes (op, int_id) VALUES ('add', ?)", (int_id,))
                out.append(self._new_record(r, int_id, created, now))
        return out

    def _require_map(self, cur: Any, name: str) -> None:
        if self._x(cur, "SELECT 1 FROM maps WHERE name = ?", (name,)).fetchone() is None:
            raise NotFound(
                f"map {name!r} does not exist (create it with POST /v1/maps)", field="map"
            )

    def create_map(
        self, name: str, description: str = "", frame: str = UNSPECIFIED
    ) -> dict[str, Any]:
        """A new, empty map in ``frame`` (``service.index.pose.check_frame``); AlreadyExists
        when the name is taken."""
        name, description = self._check_new_map(name, description)
        frame = check_frame(frame)
        with self._write() as cur:
            if self._x(cur, "SELECT 1 FROM maps WHERE name = ?", (name,)).fetchone():
                raise AlreadyExists(f"map {name!r} already exists", field="map")
            self._x(
                cur,
                "INSERT INTO maps (name, description, created_at, frame) VALUES (?, ?, ?, ?)",
                (name, description, time.time(), frame),
            )
        return self.describe_map(name)

    def map_frame(self, name: str) -> str:
        """The frame of map ``name`` ('unspecified' for a map that does not exist)."""
        with self._read() as cur:
            row = self._x(cur, "SELECT frame FROM maps WHERE name = ?", (name,)).fetchone()
        return UNSPECIFIED if row is None else str(row[0])

    def has_map(self, name: str) -> bool:
        """Whether map ``name`` exists."""
        with self._read() as cur:
            return self._x(cur, "SELECT 1 FROM maps WHERE name = ?", (name,)).fetchone() is not None

    def maps(self) -> list[dict[str, Any]]:
        """Every map with its submap count, by name."""
        with self._read() as cur:
            rows = self._x(
                cur,
                "SELECT m.name, m.description, m.created_at, m.frame, COUNT(s.int_id) FROM maps m"
                " LEFT JOIN submaps s ON s.map = m.name GROUP BY m.name ORDER BY m.name",
            ).fetchall()
        named = (_named((*MAP_COLUMNS, "count"), r) for r in rows)
        return [{**m, "description": renderable(m["description"])} for m in named]

    def describe_map(self, name: str) -> dict[str, Any]:
        """Count, bounding box, runs (with counts) and model shas of one map."""
        with self._read() as cur:
            row = self._x(
                cur, f"SELECT {', '.join(MAP_COLUMNS)} FROM maps WHERE name = ?", (name,)
            ).fetchone()
            if row is None:
                raise NotFound(f"map {name!r} does not exist", field="map")
            agg = self._x(
                cur,
                "SELECT COUNT(*), MIN(northing), MAX(northing), MIN(easting), MAX(easting)"
                " FROM submaps WHERE map = ?",
                (name,),
            ).fetchone()
            runs = self._x(
                cur,
                "SELECT run, COUNT(*) FROM submaps WHERE map = ? GROUP BY run"
                " ORDER BY run NULLS FIRST",
                (name,),
            ).fetchall()
            shas = self._x(
                cur,
                "SELECT DISTINCT model_sha FROM submaps WHERE map = ? ORDER BY model_sha",
                (name,),
            ).fetchall()
        return self._map_info(row, agg, runs, shas)

    def set_descriptors(
        self, int_ids: Sequence[int], descriptors: NDArray[np.float32], *, model_sha: str
    ) -> int:
        """Replace descriptors (N, D) of existing submaps in one transaction (used by reindex)."""
        desc = self._validate_descriptors(descriptors, n=len(int_ids))
        _check_model_sha(model_sha)
        now = time.time()
        with self._write() as cur:
            for int_id, vec in zip(int_ids, desc, strict=True):
                self._x(
                    cur,
                    "UPDATE submaps SET descriptor = ?, model_sha = ?, updated_at = ?"
                    " WHERE int_id = ?",
                    (vec.tobytes(), model_sha, now, int(int_id)),
                )
                if cur.rowcount != 1:
                    raise NotFound(f"submap with int_id {int_id} does not exist")
                self._x(
                    cur,
                    "INSERT INTO changes (op, int_id) VALUES ('remove', ?), ('add', ?)",
                    (int(int_id), int(int_id)),
                )
        return len(desc)

    def _delete_row(self, cur: Any, int_id: int) -> None:
        self._x(cur, "DELETE FROM clouds WHERE int_id = ?", (int_id,))
        self._x(cur, "DELETE FROM submaps WHERE int_id = ?", (int_id,))
        self._x(cur, "INSERT INTO changes (op, int_id) VALUES ('remove', ?)", (int_id,))

    def get(
        self, id: str, *, with_descriptor: bool = False, map: str | None = None
    ) -> SubmapRecord:
        """One submap by id (in ``map`` when given); NotFound when absent."""
        with self._read() as cur:
            return self._get(cur, id, with_descriptor=with_descriptor, map=map)

    def _get(
        self, cur: Any, id: str, *, with_descriptor: bool, map: str | None = None
    ) -> SubmapRecord:
        cols = RECORD_COLS + (", descriptor" if with_descriptor else "")
        row = None  # no stored id holds a NUL, and PostgreSQL cannot take one (see Filters.sql)
        if not has_nul(id):
            row = self._x(cur, f"SELECT {cols} FROM submaps WHERE id = ?", (id,)).fetchone()
        return self._found(row, id, map)

    def list(
        self,
        *,
        offset: int = 0,
        limit: int = 100,
        run: str | None = None,
        near: tuple[float, float, float] | None = None,
        where: Filters | None = None,
    ) -> tuple[list[SubmapRecord], int]:
        """A page of records ordered by int id, and the total matching the filters
        (``where``, or the ``run`` / ``near`` shorthands over every map)."""
        where, params = page_filters(offset, limit, run, near, where).sql(self.dialect)
        with self._read() as cur:
            total = self._x(cur, f"SELECT COUNT(*) FROM submaps{where}", params).fetchone()[0]
            rows = self._x(
                cur,
                f"SELECT {RECORD_COLS} FROM submaps{where} ORDER BY int_id LIMIT ? OFFSET ?",
                [*params, int(limit), int(offset)],
            ).fetchall()
        return [self._record(r) for r in rows], int(total)

    def int_ids_where(self, where: Filters) -> NDArray[np.int64]:
        """Int ids (n,) of the submaps matching ``where``, ascending."""
        sql, params = where.sql(self.dialect)
        with self._read() as cur:
            rows = self._x(
                cur, f"SELECT int_id FROM submaps{sql} ORDER BY int_id", params
            ).fetchall()
        return np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))

    def other_maps_used(self, name: str) -> bool:
        """Whether any submap lies outside map ``name`` (uses the (map, run) index)."""
        with self._read() as cur:
            row = self._x(
                cur, "SELECT 1 FROM submaps WHERE map < ? OR map > ? LIMIT 1", (name, name)
            ).fetchone()
        return row is not None

    def count_where(self, where: Filters) -> int:
        """How many submaps match ``where``."""
        sql, params = where.sql(self.dialect)
        with self._read() as cur:
            return int(self._x(cur, f"SELECT COUNT(*) FROM submaps{sql}", params).fetchone()[0])

    def get_cloud(self, id: str) -> NDArray[np.float32] | None:
        """The stored prepared cloud (N, 3) of a submap, or None; NotFound when absent."""
        row = None  # no stored id holds a NUL (see _get)
        with self._read() as cur:
            if not has_nul(id):
                row = self._x(
                    cur,
                    "SELECT s.int_id, c.n_points, c.cloud FROM submaps s"
                    " LEFT JOIN clouds c ON c.int_id = s.int_id WHERE s.id = ?",
                    (id,),
                ).fetchone()
        if row is None:
            raise NotFound(f"submap {id!r} does not exist", field="id")
        _, n_points, blob = row
        if blob is None:
            return None
        try:
            return decode_cloud(blob, int(n_points), what=f"cloud of submap {id!r}")
        except CorruptCloud as exc:
            raise CorruptCloud(
                f"{exc.detail}; delete the submap or ingest it again", field="id"
            ) from None

    def get_metric_cloud(self, id: str) -> NDArray[np.float32] | None:
        """The stored metric cloud (N, 3) of a submap, or None when it has none; NotFound when
        absent, ``CorruptCloud`` (naming the submap) when its blob cannot be decoded (unlike
        ``metric_clouds_for``, which leaves such a cloud out)."""
        row = None  # no stored id holds a NUL (see _get)
        with self._read() as cur:
            if not has_nul(id):
                row = self._x(
                    cur,
                    "SELECT s.int_id, s.map, c.n_points, c.metric, c.cloud FROM submaps s"
                    " LEFT JOIN clouds c ON c.int_id = s.int_id WHERE s.id = ?",
                    (id,),
                ).fetchone()
        if row is None:
            raise NotFound(f"submap {id!r} does not exist", field="id")
        _, map_name, n_points, metric, cloud = row
        if metric is None or cloud is None:
            return None
        what = f"metric cloud of submap {id!r} (map {map_name!r})"
        try:
            return decode_metric(metric, int(n_points), cloud, what=what)
        except CorruptCloud as exc:
            raise CorruptCloud(
                f"{exc.detail}; delete the submap or ingest it again", field="id"
            ) from None

    def _submap_named(self, int_id: int) -> str:
        """``submap 'id' (map 'name')`` for an error message (the public id, which the API's
        DELETE takes); the int id when the row is gone."""
        with self._read() as cur:
            row = self._x(
                cur, "SELECT id, map FROM submaps WHERE int_id = ?", (int(int_id),)
            ).fetchone()
        return f"int_id {int_id}" if row is None else f"submap {row[0]!r} (map {row[1]!r})"

    def _decoded_clouds(self, rows: Sequence[Any]) -> dict[int, NDArray[np.float32]]:
        """(int_id, n_points, cloud blob) rows decoded, keyed by int id; a blob that cannot be
        decoded raises ``CorruptCloud`` naming the submap (a reindex cannot skip it silently)."""
        out: dict[int, NDArray[np.float32]] = {}
        for int_id, n, blob in rows:
            try:
                out[int(int_id)] = decode_cloud(blob, int(n))
            except CorruptCloud as exc:
                detail = exc.detail
                try:  # again, naming the submap (only on failure: the lookup is a query)
                    decode_cloud(blob, int(n), what=f"cloud of {self._submap_named(int_id)}")
                except CorruptCloud as named:
                    detail = named.detail
                raise CorruptCloud(
                    f"{detail}; delete that submap or ingest it again", field="cloud"
                ) from None
        return out

    def _decoded_metric(
        self, rows: Sequence[Any], damaged: list[int] | None = None
    ) -> dict[int, NDArray[np.float32]]:
        """(int_id, n_points, metric blob, cloud blob) rows decoded, keyed by int id. A blob that
        cannot be decoded is left out and logged (and its int id appended to ``damaged``):
        verification then counts that candidate as unknown, as one without a metric cloud (a
        read never fails on it)."""
        out: dict[int, NDArray[np.float32]] = {}
        for int_id, n, metric, cloud in rows:
            try:
                out[int(int_id)] = decode_metric(metric, int(n), cloud)
            except CorruptCloud as exc:
                detail = exc.detail
                try:  # again, naming the submap
                    what = f"metric cloud of {self._submap_named(int_id)}"
                    decode_metric(metric, int(n), cloud, what=what)
                except CorruptCloud as named:
                    detail = named.detail
                log.warning("%s: left out", detail)
                if damaged is not None:
                    damaged.append(int(int_id))
        return out

    def recode_clouds(self, *, batch: int = 200) -> int:
        """Rewrite the clouds stored as raw float32 (rows written before the cloud format, see
        ``service.index.catalog.clouds``) in the current format, ``batch`` rows per transaction;
        how many were rewritten. Descriptors, records and the change log are left as they are;
        a blob that cannot be decoded is left as it is (and logged). Safe to interrupt and rerun.
        """
        done, after = 0, -1
        while True:
            with self._read() as cur:
                rows = self._x(
                    cur,
                    "SELECT int_id, n_points, cloud, metric FROM clouds WHERE int_id > ?"
                    " ORDER BY int_id LIMIT ?",
                    (after, int(batch)),
                ).fetchall()
            if not rows:
                return done
            after = int(rows[-1][0])
            todo = []
            for int_id, n, cloud, metric in rows:
                cloud, metric = bytes(cloud), None if metric is None else bytes(metric)
                if cloud_is_current(cloud, int(n)) and (
                    metric is None or cloud_is_current(metric, int(n), metric=True)
                ):
                    continue
                try:
                    c = decode_cloud(cloud, int(n))
                    m = None if metric is None else decode_metric(metric, int(n), cloud)
                except CorruptCloud as exc:
                    log.warning("%s (%s): not recoded", exc.detail, self._submap_named(int_id))
                    continue
                blob_c = encode_cloud(c)
                todo.append((blob_c, None if m is None else encode_metric(m, c), int(int_id)))
            if todo:
                with self._write() as cur:
                    for params in todo:  # a row deleted meanwhile matches nothing
                        self._x(
                            cur, "UPDATE clouds SET cloud = ?, metric = ? WHERE int_id = ?", params
                        )
                done += len(todo)

    def int_ids_not_of_model(self, model_sha: str) -> tuple[list[int], list[str]]:
        """Submaps not embedded by ``model_sha``: (int ids with a cloud, ids without one)."""
        with self._read() as cur:
            rows = self._x(
                cur,
                "SELECT int_id, id, has_cloud FROM submaps WHERE model_sha != ? ORDER BY int_id",
                (model_sha,),
            ).fetchall()
        with_cloud = [int(int_id) for int_id, _, has_cloud in rows if has_cloud]
        without = [str(id) for _, id, has_cloud in rows if not has_cloud]
        return with_cloud, without

    def count(self) -> int:
        """Number of submaps."""
        with self._read() as cur:
            return int(self._x(cur, "SELECT COUNT(*) FROM submaps").fetchone()[0])

    def changes_since(self, generation: int) -> list[tuple[int, str, int]]:
        """Change-log entries (seq, 'add' | 'remove', int_id) with seq > generation, in order."""
        with self._read() as cur:
            rows = self._x(
                cur,
                "SELECT seq, op, int_id FROM changes WHERE seq > ? ORDER BY seq",
                (int(generation),),
            ).fetchall()
        return [(int(s), str(op), int(i)) for s, op, i in rows]

    def model_shas(self) -> dict[str, int]:
        """How many descriptors each model sha computed."""
        with self._read() as cur:
            rows = self._x(
                cur, "SELECT model_sha, COUNT(*) FROM submaps GROUP BY model_sha"
            ).fetchall()
        return {str(s): int(n) for s, n in rows}

    def _meta(self, cur: Any, key: str) -> str | None:
        row = self._x(cur, "SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else str(row[0])

    def __enter__(self) -> CatalogBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def uuid(self) -> str:
        """Random identity of this catalog file, written once at creation."""
        value = self.get_meta("catalog_uuid")
        assert value is not None  # written by _init_meta
        return value

    def put(
        self,
        *,
        descriptor: ArrayLike,
        model_sha: str,
        cloud: ArrayLike | None = None,
        metric_cloud: ArrayLike | None = None,
        upsert: bool = False,
        **meta: Any,
    ) -> SubmapRecord:
        """Insert one submap (or replace it when ``upsert``); committed when this returns.

        ``meta``: the fields of ``service.index.catalog.SubmapIn`` (id, northing, easting, lat, lon,
        run, timestamp, tags).
        """
        item = {**meta, "descriptor": descriptor, "model_sha": model_sha, "cloud": cloud}
        if metric_cloud is not None:
            item["metric_cloud"] = metric_cloud
        return self.put_many([item], upsert=upsert)[0]

    def pruned_through(self) -> int:
        """Highest change seq that may have been pruned from the log (0 when none)."""
        return int(self.get_meta("changes_pruned_through") or 0)

    def int_ids_near(self, northing: float, easting: float, radius_m: float) -> NDArray[np.int64]:
        """Int ids (n,) of submaps within ``radius_m`` of (northing, easting), ascending."""
        return self.int_ids_where(Filters(near=(northing, easting, radius_m)))

    def all_descriptors(self) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """All int ids (n,) ascending and their descriptors (n, D)."""
        _, ids, desc = self.snapshot()
        return ids, desc

    def descriptors_for(
        self, int_ids: Sequence[int] | NDArray[np.int64]
    ) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """Int ids (n,) that exist among ``int_ids``, ascending, and their descriptors (n, D)."""
        recs = self.get_by_int_ids(int_ids, with_descriptor=True)
        ids = np.array(sorted(recs), dtype=np.int64)
        if not len(ids):
            return ids, np.zeros((0, self.dim), dtype=np.float32)
        desc = np.stack([recs[int(i)].descriptor for i in ids]).astype(np.float32, copy=False)
        return ids, desc

    def get_meta(self, key: str, default: str | None = None) -> str | None:
        """One string setting from the meta table, or ``default``."""
        with self._read() as cur:
            value = self._meta(cur, key)
        return default if value is None else value

    def _record(self, row: Sequence[Any]) -> SubmapRecord:
        """The record of a row selected as ``RECORD_COLS`` (then, optionally, ``descriptor``)."""
        with_desc = len(row) == len(RECORD_COLUMNS) + 1
        r = _named((*RECORD_COLUMNS, "descriptor") if with_desc else RECORD_COLUMNS, row)
        desc = np.frombuffer(r["descriptor"], dtype=np.float32).copy() if with_desc else None
        tags = json.loads(r["tags"]) if isinstance(r["tags"], str) else r["tags"]  # pg: jsonb
        return SubmapRecord(
            id=renderable(r["id"]),
            int_id=int(r["int_id"]),
            northing=r["northing"],
            easting=r["easting"],
            lat=r["lat"],
            lon=r["lon"],
            run=None if r["run"] is None else renderable(r["run"]),
            timestamp=None if r["timestamp"] is None else renderable(r["timestamp"]),
            tags={renderable(str(k)): renderable(str(v)) for k, v in tags.items()}
            if isinstance(tags, dict)
            else {},
            model_sha=r["model_sha"],
            created_at=float(r["created_at"]),
            updated_at=float(r["updated_at"]),
            has_cloud=bool(r["has_cloud"]),
            descriptor=desc,
            map=renderable(r["map"]),
            pose=SubmapPose.from_json(r["pose"]),
        )

    def _found(self, row: Sequence[Any] | None, id: str, map: str | None) -> SubmapRecord:
        """The record of a row looked up by id, or NotFound (also when it is in another map)."""
        if row is None or (map is not None and row[RECORD_COLUMNS.index("map")] != map):
            where = "" if map is None else f" in map {map!r}"
            raise NotFound(f"submap {id!r} does not exist{where}", field="id")
        return self._record(row)

    def _validated_rows(
        self, items: Sequence[SubmapWrite | dict[str, Any]]
    ) -> list[dict[str, Any]]:
        """Every item validated (``_validate_item``), refusing an id given twice."""
        rows = [self._validate_item(item, index=i) for i, item in enumerate(items)]
        seen: set[str] = set()
        for r in rows:
            if r["id"] in seen:
                raise InvalidInput(
                    f"submap id {r['id']!r} appears twice in one request", field="id"
                )
            seen.add(r["id"])
        return rows

    @staticmethod
    def _check_replace(r: dict[str, Any], *, old_map: str, upsert: bool) -> None:
        """May row ``r`` replace the stored submap of the same id (which lives in ``old_map``)?"""
        if old_map != r["map"]:
            raise AlreadyExists(
                f"submap id {r['id']!r} is taken by map {renderable(old_map)!r} "
                "(ids are unique across maps)",
                field="id",
            )
        if not upsert:
            raise AlreadyExists(f"submap {r['id']!r} already exists", field="id")

    @staticmethod
    def _new_record(r: dict[str, Any], int_id: int, created: float, now: float) -> SubmapRecord:
        """The record of validated row ``r`` as just written."""
        return SubmapRecord(
            id=r["id"],
            int_id=int_id,
            northing=r["northing"],
            easting=r["easting"],
            lat=r["lat"],
            lon=r["lon"],
            run=r["run"],
            timestamp=r["timestamp"],
            tags=dict(r["tags"]),
            model_sha=r["model_sha"],
            created_at=created,
            updated_at=now,
            has_cloud=r["cloud"] is not None,
            descriptor=r["descriptor"],
            map=r["map"],
            pose=r["pose"],
        )

    @staticmethod
    def _check_new_map(name: Any, description: Any) -> tuple[str, str]:
        return check_map_name(name), check_text(description or "", "description", MAX_TEXT_LEN)

    @staticmethod
    def _check_deletable_map(name: str) -> None:
        if name == DEFAULT_MAP:
            raise AlreadyExists(
                "the default map cannot be deleted (delete its submaps by filter instead)",
                field="map",
            )

    @staticmethod
    def _map_info(
        row: Sequence[Any], agg: Sequence[Any], runs: Sequence[Any], shas: Sequence[Any]
    ) -> dict[str, Any]:
        """describe_map's answer from (name, description, created_at), (count, min/max northing,
        min/max easting), (run, count) rows and (model_sha,) rows."""
        m, ext = _named(MAP_COLUMNS, row), _named(_EXTENT_COLUMNS, agg)
        bbox = None
        if ext["min_northing"] is not None:
            bbox = {
                "northing": [ext["min_northing"], ext["max_northing"]],
                "easting": [ext["min_easting"], ext["max_easting"]],
            }
        return {
            "name": m["name"],
            "description": renderable(m["description"]),
            "created_at": m["created_at"],
            "frame": m["frame"],
            "count": int(ext["count"]),
            "bbox": bbox,
            "runs": {("" if r is None else renderable(r)): int(n) for r, n in runs},
            "model_shas": [r[0] for r in shas],
        }

    def _validate_descriptors(self, value: Any, *, n: int) -> NDArray[np.float32]:
        """Descriptors as a contiguous float32 (n, D) array of finite, non-zero rows."""
        try:
            arr = np.asarray(value, dtype=np.float32)
        except (TypeError, ValueError):
            raise InvalidInput("descriptor must be numeric", field="descriptor") from None
        if arr.shape != (n, self.dim):
            raise InvalidInput(
                f"descriptors must have shape ({n}, {self.dim}), got {arr.shape}",
                field="descriptor",
            )
        if not np.isfinite(arr).all():
            raise InvalidInput("descriptor contains NaN or infinite values", field="descriptor")
        if (np.linalg.norm(arr, axis=1) == 0).any():
            raise InvalidInput("descriptor must not be all zeros", field="descriptor")
        return np.ascontiguousarray(arr)

    def _validate_item(self, item: SubmapWrite | dict[str, Any], *, index: int) -> dict[str, Any]:
        """The catalog row of one write: its metadata (validated once, by ``SubmapIn``), a new id
        when it has none, and its descriptor, model sha and clouds checked here."""
        w = SubmapWrite.from_item(item, index=index)
        r: dict[str, Any] = {**w.meta.model_dump(), "pose": w.meta.pose}  # pose: kept typed
        if r["id"] is None:
            r["id"] = new_submap_id()
        desc = w.descriptor
        if desc is None:
            raise InvalidInput(f"item {index}: descriptor is required", field="descriptor")
        try:
            arr = np.asarray(desc, dtype=np.float32)
        except (TypeError, ValueError):
            raise InvalidInput("descriptor must be numeric", field="descriptor") from None
        if arr.ndim == 2 and arr.shape[0] == 1:
            arr = arr[0]
        if arr.ndim != 1:
            raise InvalidInput(
                f"descriptor must have shape ({self.dim},), got {arr.shape}", field="descriptor"
            )
        r["descriptor"] = self._validate_descriptors(arr[None], n=1)[0]
        r["model_sha"] = _check_model_sha(w.model_sha)
        r["cloud"] = _check_cloud(w.cloud)
        r["metric_cloud"] = _check_cloud(w.metric_cloud, "metric_cloud", max_abs=1e7)
        if r["metric_cloud"] is not None and (
            r["cloud"] is None or r["metric_cloud"].shape != r["cloud"].shape
        ):
            raise InvalidInput("metric_cloud needs a cloud of the same shape", field="metric_cloud")
        # the stored blobs (service/index/catalog/clouds.py), made before the transaction
        r["cloud_blob"] = None if r["cloud"] is None else encode_cloud(r["cloud"])
        r["metric_blob"] = (
            None if r["metric_cloud"] is None else encode_metric(r["metric_cloud"], r["cloud"])
        )
        return r


def check_map_name(value: Any) -> str:
    """A map name: 1-64 of a-z 0-9 _ -, starting with a letter or digit."""
    if not isinstance(value, str) or not _MAP_NAME.fullmatch(value):
        raise InvalidInput(
            f"map name must match {MAP_NAME_PATTERN} (1-64 lower-case letters, digits, _ -)",
            field="map",
        )
    return value


RENAMED_SUFFIX = "-renamed"


def valid_map_name(name: str) -> str:
    """A name ``check_map_name`` takes, made from one it refuses, with ``RENAMED_SUFFIX``."""
    base = re.sub(r"[^a-z0-9_-]+", "-", name.strip().lower()).strip("-_") or "map"
    return base[: 64 - len(RENAMED_SUFFIX)] + RENAMED_SUFFIX


def repair_map_names(catalog: Any) -> dict[str, str]:
    """Give every stored map whose name today's check refuses a valid one; old -> new.

    The check once used ``re.match`` with ``$``, which matches before a final newline,
    so ``"x\n"`` was stored, and then could be neither read nor deleted. Each such map moves, by
    the logged writes every index replays (create, move, delete), into ``valid_map_name(old)``.
    An interrupted repair resumes into the same map at the next start."""
    renamed: dict[str, str] = {}
    for m in catalog.maps():
        old = m["name"]
        if _MAP_NAME.fullmatch(old):
            continue
        new = valid_map_name(old)
        with contextlib.suppress(AlreadyExists):  # an interrupted repair, or another replica
            catalog.create_map(new, m.get("description") or "")
        moved = catalog.move_to_map(Filters(map=old), new)
        catalog.delete_map(old)
        renamed[old] = new
        log.warning("map %r had a name the service refuses: renamed %r (%d submaps)", old, new,
                    moved)  # fmt: skip
    return renamed


def _check_model_sha(value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise InvalidInput("model_sha must be a non-empty string", field="model_sha")
    return check_text(value, "model_sha", MAX_TEXT_LEN, min_len=1)


ID_PATTERN = rf"^[A-Za-z0-9._:-]{{1,{MAX_ID_LEN}}}$"


_ID_RE = re.compile(ID_PATTERN)


def valid_submap_id(value: str) -> bool:
    """Whether ``value`` is a submap id in the API's grammar."""
    return bool(_ID_RE.fullmatch(value))


def check_submap_id(value: Any) -> str:
    """A submap id: 1..MAX_ID_LEN of A-Z a-z 0-9 . _ : - (the API's grammar, on every path)."""
    if not isinstance(value, str) or not _ID_RE.fullmatch(value):
        raise InvalidInput(f"id must match {ID_PATTERN}", field="id")
    return value


def check_text(value: Any, name: str, max_len: int, *, min_len: int = 0) -> str:
    """A string the API can always render: Unicode scalar values only, no control characters.

    A lone surrogate (valid in JSON, ``"\\ud800"``) cannot be encoded as UTF-8; stored, it would
    make every later read of the record fail, so it is refused here, before anything is written.
    """
    if not isinstance(value, str):
        raise InvalidInput(f"{name} must be a string", field=name)
    if not min_len <= len(value) <= max_len:
        raise InvalidInput(f"{name} must be {min_len}..{max_len} characters", field=name)
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise InvalidInput(
            f"{name} must be valid Unicode (no lone surrogates)", field=name
        ) from None
    if any(unicodedata.category(c) == "Cc" for c in value):
        raise InvalidInput(f"{name} must not contain control characters", field=name)
    return value


def renderable(value: str) -> str:
    """Lone surrogates of rows written before validation existed -> U+FFFD, so reads never fail."""
    try:
        value.encode("utf-8")
        return value
    except UnicodeEncodeError:
        return value.encode("utf-16", "surrogatepass").decode("utf-16", "replace")


def _check_float(value: Any, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool):
        raise InvalidInput(f"{name} must be a number", field=name)
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number", field=name) from None
    if not math.isfinite(out):
        raise InvalidInput(f"{name} must be finite", field=name)
    return out


def check_tags(value: Any) -> dict[str, str]:
    """A flat string -> string map within the limits, every string renderable."""
    if value is None:
        return {}
    if not isinstance(value, dict) or len(value) > MAX_TAGS:
        raise InvalidInput(f"tags must be an object of at most {MAX_TAGS} entries", field="tags")
    for k, v in value.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise InvalidInput("tags must map strings to strings", field="tags")
        check_text(k, "tags", MAX_TAG_KEY_LEN, min_len=1)
        check_text(v, "tags", MAX_TAG_LEN)
        if ":" in k:  # a filter is key:value split at the first colon: such a key is unreachable
            raise InvalidInput(
                f"tag key {k[:80]!r} contains ':', which tag filters (key:value) cannot express",
                field="tags",
            )
    return dict(value)


def _check_cloud(
    value: Any, field: str = "cloud", max_abs: float | None = None
) -> NDArray[np.float32] | None:
    if value is None:
        return None
    try:
        arr = np.ascontiguousarray(value, dtype=np.float32)
    except (TypeError, ValueError):
        raise InvalidInput(f"{field} must be a numeric (N, 3) array", field=field) from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise InvalidInput(f"{field} must have shape (N, 3), got {arr.shape}", field=field)
    if not np.isfinite(arr).all():
        raise InvalidInput(f"{field} contains NaN or infinite values", field=field)
    if max_abs is not None and float(np.abs(arr).max()) > max_abs:
        raise InvalidInput(f"{field} has coordinates beyond {max_abs:g}", field=field)
    return arr
