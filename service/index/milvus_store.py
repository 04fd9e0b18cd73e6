"""Milvus vector store: one collection per map, filters and the position prior run inside Milvus.

Derived state like the faiss store: the catalog is the truth, this store mirrors its change log,
and the generation of the log it reflects is kept in Milvus itself (``<prefix>_meta``), so a
restart replays only the changes after it (``service/index/milvus_index.py``).

Collections: ``<prefix>_map_<map>`` per map (``-`` and ``_`` in a map name are escaped as ``_1``
and ``_0``, so distinct maps never share a collection) with fields

- ``int_id`` (INT64 primary key, the catalog's int id), ``vector`` (FLOAT_VECTOR, unit length,
  metric IP: distances are ``sqrt(2 - 2 ip)`` as with faiss);
- ``has_position`` (BOOL), ``northing`` / ``easting`` (DOUBLE, 0.0 without a position);
- ``run``, ``timestamp`` (VARCHAR): ``""`` for none, else ``"x"`` + the hex of the UTF-8 bytes.
  Hex keeps expressions free of quoting (Milvus string literals have no portable escape for
  every character) and keeps byte order, so a time range compares exactly as SQLite's does;
- ``tags`` (ARRAY of VARCHAR): the hex of ``json.dumps([key, value])`` per tag, for equality;
- ``model_sha`` (VARCHAR).

A query's filters become one boolean expression; the position prior is a bounding box in the
expression, and the exact circle (the catalog's test, in float64) is applied to the hits, asking
Milvus for more until k hits lie inside or none are left: Milvus has no expression over two
fields. Every call carries ``timeout_s`` (pymilvus otherwise retries some errors for minutes).
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import re
import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput, VectorStoreUnavailable
from service.index.catalog import Filters, SubmapRecord
from service.index.store import l2_from_ip
from service.redaction import redact_url

log = logging.getLogger(__name__)

STATE_KEY = "state"
MAX_TOPK = 16384  # Milvus's limit on one search's k
_TEXT_LEN = 2 * 4 * 256 + 1  # "x" + hex of up to 256 characters of UTF-8
_TAG_LEN = 16384  # hex of json.dumps([key (128 chars), value (1024 chars)])
_INSERT_BATCH = 2000


def collection_suffix(map_name: str) -> str:
    """The collection-name form of a map name (injective: ``_`` -> ``_0``, ``-`` -> ``_1``)."""
    return map_name.replace("_", "_0").replace("-", "_1")


def map_from_suffix(suffix: str) -> str:
    """Inverse of ``collection_suffix``."""
    out, i = [], 0
    while i < len(suffix):
        if suffix[i] == "_" and i + 1 < len(suffix):
            out.append("_" if suffix[i + 1] == "0" else "-")
            i += 2
        else:
            out.append(suffix[i])
            i += 1
    return "".join(out)


def encode_text(value: str | None) -> str:
    """``""`` for None, else ``"x"`` + hex of the UTF-8 bytes (order-preserving)."""
    return "" if value is None else "x" + value.encode("utf-8", "surrogatepass").hex()


def encode_tag(key: str, value: str) -> str:
    """One tag as an array element: hex of ``json.dumps([key, value])``."""
    return json.dumps([key, value], ensure_ascii=False).encode("utf-8", "surrogatepass").hex()


def _num(x: float) -> str:
    """A float literal Milvus parses as a double (repr always has a '.' or an exponent)."""
    return repr(float(x))


def expression(where: Filters | None) -> str:
    """The boolean expression of ``where`` (its map picks the collection, not the expression)."""
    if where is None:
        return ""
    where.sql()  # the catalog's validation of ``near``: the same InvalidInput for bad values
    parts: list[str] = []
    if where.run is not None:
        parts.append(f'run == "{encode_text(where.run)}"')
    for key, value in sorted((where.tags or {}).items()):
        parts.append(f'array_contains(tags, "{encode_tag(key, value)}")')
    if where.time_from is not None:
        parts.append(f'timestamp >= "{encode_text(where.time_from)}"')
    if where.time_to is not None:
        # "" (no timestamp) sorts first: keep it out as SQL's NULL comparison does
        parts.append(f'timestamp >= "x" and timestamp <= "{encode_text(where.time_to)}"')
    if where.near is not None:
        n, e, r = (float(v) for v in where.near)
        parts.append(
            f"has_position == true and northing >= {_num(n - r)} and northing <= {_num(n + r)}"
            f" and easting >= {_num(e - r)} and easting <= {_num(e + r)}"
        )
    return " and ".join(parts)


# Session: the guarantee timestamp is this process's last write to the collection (pymilvus
# keeps it per endpoint and collection), so a search sees what this replica wrote without the
# time-tick wait of Strong
SEARCH_CONSISTENCY = ("Strong", "Session", "Bounded", "Eventually")
COUNT_RETRY_S = 5.0  # after a failed lazy count, the last count is returned this long
# Milvus 2.3.5 answers a delete without a timestamp, so a Session read cannot wait for it: reads
# are Strong this long after this process's last delete (a time tick is 200 ms by default)
DELETE_STRONG_S = 1.0


class MilvusStore:
    """Id-keyed Milvus collections of unit vectors (one per map) with scalar fields."""

    backend = "milvus"
    n_tombstones = 0
    ivf_lists = None

    def __init__(
        self,
        uri: str,
        *,
        dim: int = 256,
        token: str = "",
        prefix: str = "pcan",
        index_type: str = "FLAT",
        index_params: dict[str, Any] | None = None,
        search_params: dict[str, Any] | None = None,
        timeout_s: float = 10.0,
        search_consistency: str = "Session",
    ) -> None:
        from pymilvus import MilvusClient
        from pymilvus.exceptions import MilvusException

        if dim <= 0:
            raise ValueError("dim must be positive")
        self.uri = uri
        self.dim = int(dim)
        self.prefix = prefix
        self.kind = index_type
        self.index_params = dict(index_params or {})
        self.search_params = dict(search_params or {})
        self.timeout_s = float(timeout_s)
        if search_consistency not in SEARCH_CONSISTENCY:
            raise ValueError(f"search_consistency must be one of {', '.join(SEARCH_CONSISTENCY)}")
        self.search_consistency = search_consistency
        self._errors: tuple[type[BaseException], ...] = (MilvusException, OSError)
        self._known: set[str] = set()  # collections known to exist and be loaded
        self._ntotal = 0
        # the lazy count: writes made (an epoch), the epoch the stored count covers, and when a
        # count last failed (a metrics scrape must not wait for a Milvus that is down each time)
        self._count_lock = threading.Lock()
        self._writes = self._counted = 0
        self._count_failed_at = -math.inf
        self._deleted_at = -math.inf
        self._client = None
        try:
            extra: dict[str, Any] = {}
            if "://" not in uri:
                # Milvus Lite's gRPC server (C++ defaults) answers a keepalive ping on an idle
                # channel more often than every 5 min with GOAWAY too_many_pings, and the channel
                # is then lost; pymilvus pings every 10 s even without calls. A local socket
                # needs no keepalive (a server, Go, permits pymilvus's pings).
                extra["grpc_options"] = {
                    "grpc.keepalive_time_ms": 2**31 - 1,
                    "grpc.keepalive_permit_without_calls": 0,
                }
            self._client = MilvusClient(uri=uri, token=token, timeout=self.timeout_s, **extra)
            self._ensure_meta()
            self.refresh_count()
        except (*self._errors, VectorStoreUnavailable) as exc:
            if self._client is not None:
                self.close()
            if isinstance(exc, VectorStoreUnavailable):
                raise
            raise VectorStoreUnavailable(
                f"Milvus at {redact(uri)} cannot be used: {_reason(exc)}"
            ) from exc

    # --- names ------------------------------------------------------------------------------------
    @property
    def meta_collection(self) -> str:
        return f"{self.prefix}_meta"

    def collection(self, map_name: str) -> str:
        """The collection of one map."""
        return f"{self.prefix}_map_{collection_suffix(map_name)}"

    def maps(self) -> list[str]:
        """Maps that have a collection here, sorted."""
        head = f"{self.prefix}_map_"
        names = self._call(self._client.list_collections)
        # a collection another replica dropped (its map deleted) is no longer known here
        self._known.intersection_update({*names, self.meta_collection})
        return sorted(map_from_suffix(n[len(head) :]) for n in names if n.startswith(head))

    def _has_map(self, map_name: str) -> bool:
        """Whether a map has a collection (cached once seen)."""
        name = self.collection(map_name)
        if name in self._known:
            return True
        if not self._call(self._client.has_collection, name):
            return False
        self.ensure_map(map_name)
        return True

    # --- calls ------------------------------------------------------------------------------------
    def _call(self, fn, *args: Any, **kwargs: Any) -> Any:
        """One client call with the deadline; Milvus failures become VectorStoreUnavailable."""
        try:
            return fn(*args, timeout=self.timeout_s, **kwargs)
        except self._errors as exc:
            # Milvus's own text names its source paths and internals: the log has it, an answer
            # says only what failed
            name = getattr(fn, "__name__", "call")
            log.warning("Milvus %s failed: %s", name, _reason(exc))
            raise VectorStoreUnavailable(
                f"a Milvus {name} call failed: {_public_reason(exc)}"
            ) from exc

    def _ensure_meta(self) -> None:
        from pymilvus import DataType

        name = self.meta_collection
        if self._client.has_collection(name, timeout=self.timeout_s):
            self._client.load_collection(name, timeout=self.timeout_s)
            return
        schema = self._client.create_schema(auto_id=False, enable_dynamic_field=False)
        schema.add_field("key", DataType.VARCHAR, is_primary=True, max_length=64)
        schema.add_field("value", DataType.VARCHAR, max_length=65535)
        schema.add_field("vector", DataType.FLOAT_VECTOR, dim=2)  # Milvus wants a vector field
        index = self._client.prepare_index_params()
        index.add_index("vector", index_type="FLAT", metric_type="L2")
        self._client.create_collection(
            name,
            schema=schema,
            index_params=index,
            consistency_level="Strong",
            timeout=self.timeout_s,
        )

    def ensure_map(self, map_name: str) -> str:
        """The collection of a map, created (and loaded) when missing."""
        from pymilvus import DataType

        name = self.collection(map_name)
        if name in self._known:
            return name
        if not self._call(self._client.has_collection, name):
            schema = self._client.create_schema(auto_id=False, enable_dynamic_field=False)
            schema.add_field("int_id", DataType.INT64, is_primary=True)
            schema.add_field("vector", DataType.FLOAT_VECTOR, dim=self.dim)
            schema.add_field("has_position", DataType.BOOL)
            schema.add_field("northing", DataType.DOUBLE)
            schema.add_field("easting", DataType.DOUBLE)
            schema.add_field("run", DataType.VARCHAR, max_length=_TEXT_LEN)
            schema.add_field("timestamp", DataType.VARCHAR, max_length=_TEXT_LEN)
            schema.add_field(
                "tags",
                DataType.ARRAY,
                element_type=DataType.VARCHAR,
                max_capacity=64,
                max_length=_TAG_LEN,
            )
            schema.add_field("model_sha", DataType.VARCHAR, max_length=128)
            index = self._client.prepare_index_params()
            index.add_index(
                "vector", index_type=self.kind, metric_type="IP", params=self.index_params
            )
            # a replica sharing this Milvus may create it at the same moment: Milvus takes a
            # second identical create as a success (2.3.5 measured)
            self._call(
                self._client.create_collection,
                name,
                schema=schema,
                index_params=index,
                consistency_level="Strong",
            )
            log.info("created Milvus collection %s (%s, %s)", name, self.kind, self.index_params)
        else:
            self._call(self._client.load_collection, name)
        self._known.add(name)
        return name

    # --- state (the change-log generation this store reflects) ----------------------------------
    def state(self) -> dict[str, Any] | None:
        """The state row written by ``set_state``, or None."""
        rows = self._call(
            self._client.get, self.meta_collection, ids=[STATE_KEY], output_fields=["value"]
        )
        if not rows:
            return None
        try:
            value = json.loads(rows[0]["value"])
        except (KeyError, TypeError, ValueError):
            return None
        return value if isinstance(value, dict) else None

    def set_state(self, **state: Any) -> None:
        """Replace the state row (generation, catalog uuid, model sha, dim, index)."""
        row = {"key": STATE_KEY, "value": json.dumps(state), "vector": [0.0, 0.0]}
        self._call(self._client.upsert, self.meta_collection, [row])

    @property
    def signature(self) -> dict[str, Any]:
        """What the collections were built as; a different one means rebuild."""
        return {"dim": self.dim, "index": self.kind, "index_params": self.index_params}

    def reset(self) -> None:
        """Drop every map collection and the state row (before a rebuild)."""
        for map_name in self.maps():
            self._call(self._client.drop_collection, self.collection(map_name))
        self._known.clear()
        self._call(self._client.delete, self.meta_collection, ids=[STATE_KEY])
        with self._count_lock:
            self._ntotal, self._counted = 0, self._writes

    def drop_maps(self, names: Iterable[str]) -> None:
        """Drop the collections of these maps (deleted from the catalog)."""
        for map_name in names:
            name = self.collection(map_name)
            self._call(self._client.drop_collection, name)
            self._known.discard(name)
            log.info("dropped Milvus collection %s (map %s deleted)", name, map_name)

    # --- other collection sets of this server (generations, service/index/milvus_generations.py) --
    def list_collections(self) -> list[str]:
        """Every collection name on the server (of every prefix)."""
        return list(self._call(self._client.list_collections))

    def state_of(self, prefix: str) -> dict[str, Any] | None:
        """The state row of another prefix's collection set, or None (no meta collection)."""
        meta = f"{prefix}_meta"
        if not self._call(self._client.has_collection, meta):
            return None
        self._call(self._client.load_collection, meta)
        rows = self._call(self._client.get, meta, ids=[STATE_KEY], output_fields=["value"])
        try:
            value = json.loads(rows[0]["value"]) if rows else None
        except (KeyError, TypeError, ValueError):
            return None
        return value if isinstance(value, dict) else None

    def drop_prefix(self, prefix: str) -> list[str]:
        """Drop every collection of the set ``prefix`` (its maps and its meta); their names."""
        names = [
            n
            for n in self.list_collections()
            if n == f"{prefix}_meta" or n.startswith(f"{prefix}_map_")
        ]
        for name in names:
            self._call(self._client.drop_collection, name)
            self._known.discard(name)
        return names

    # --- mutations --------------------------------------------------------------------------------
    def upsert(self, records: Iterable[SubmapRecord]) -> int:
        """Insert or replace records (descriptor filled) by int id; how many rows were sent."""
        by_map: dict[str, list[dict[str, Any]]] = {}
        for rec in records:
            by_map.setdefault(rec.map, []).append(self._row(rec))
        n = 0
        for map_name, rows in sorted(by_map.items()):
            name = self.ensure_map(map_name)
            for start in range(0, len(rows), _INSERT_BATCH):
                self._call(self._client.upsert, name, rows[start : start + _INSERT_BATCH])
            n += len(rows)
        return n

    def _row(self, rec: SubmapRecord) -> dict[str, Any]:
        if rec.descriptor is None:
            raise ValueError(f"record {rec.id!r} carries no descriptor")
        vec = np.asarray(rec.descriptor, dtype=np.float32).reshape(-1)
        if vec.shape != (self.dim,) or not np.isfinite(vec).all():
            raise InvalidInput(
                f"descriptor must have shape ({self.dim},), got {vec.shape}", field="descriptor"
            )
        norm = float(np.linalg.norm(vec))
        if norm == 0:
            raise InvalidInput("descriptor must not be all zeros", field="descriptor")
        has_pos = rec.northing is not None and rec.easting is not None
        return {
            "int_id": int(rec.int_id),
            "vector": (vec / norm).astype(np.float32),
            "has_position": has_pos,
            "northing": float(rec.northing) if has_pos else 0.0,
            "easting": float(rec.easting) if has_pos else 0.0,
            "run": encode_text(rec.run),
            "timestamp": encode_text(rec.timestamp),
            "tags": [encode_tag(k, v) for k, v in sorted(rec.tags.items())],
            "model_sha": rec.model_sha,
        }

    def remove(self, int_ids: Sequence[int] | NDArray[np.int64]) -> None:
        """Delete ids from every map's collection (the change log does not say which map)."""
        ids = [int(i) for i in np.asarray(int_ids, dtype=np.int64).reshape(-1)]
        if not ids:
            return
        for map_name in self.maps():
            name = self.ensure_map(map_name)
            for start in range(0, len(ids), _INSERT_BATCH):
                self._call(self._client.delete, name, ids=ids[start : start + _INSERT_BATCH])
        self._deleted_at = time.monotonic()

    def flush(self) -> None:
        """Seal what was written (a checkpoint: before the catalog prunes its log)."""
        for map_name in self.maps():
            self._call(self._client.flush, self.collection(map_name))
        self._call(self._client.flush, self.meta_collection)

    # --- reads ------------------------------------------------------------------------------------
    def refresh_count(self, *, after_own_write: bool = False) -> int:
        """Count the rows of every map (I/O; Strong: what every replica wrote); ``ntotal``
        returns it. ``after_own_write``: only mark the count stale, so a write does not wait
        for a count (a read after a write waits for the server's time tick, ~50-100 ms on a
        2.3 server); the next ``ntotal`` counts at Session (or Strong) consistency."""
        if after_own_write:
            with self._count_lock:
                self._writes += 1
            return self._ntotal
        return self._count("Strong")

    def read_consistency(self) -> str:
        """The level of a search or a lazy count now: ``search_consistency``, Strong where it
        is Session within ``DELETE_STRONG_S`` of this process's last delete (no timestamp)."""
        level = self.search_consistency
        if level == "Session" and time.monotonic() - self._deleted_at < DELETE_STRONG_S:
            return "Strong"
        return level

    def _count(self, level: str) -> int:
        with self._count_lock:
            epoch = self._writes  # writes after this are not covered by this count
        total = 0
        try:
            for map_name in self.maps():
                name = self.ensure_map(map_name)
                rows = self._call(
                    self._client.query,
                    name,
                    filter="",
                    output_fields=["count(*)"],
                    consistency_level=level,
                )
                total += int(rows[0]["count(*)"]) if rows else 0
        except VectorStoreUnavailable:
            self._count_failed_at = time.monotonic()
            raise
        with self._count_lock:
            if epoch >= self._counted:  # never replace a count that covers more writes
                self._ntotal, self._counted = total, epoch
        return total

    def int_ids(self, map_name: str | None = None) -> NDArray[np.int64]:
        """Every int id stored (of one map, or of all), ascending (I/O: a full scan of the ids,
        for reconciling with the catalog)."""
        names = [map_name] if map_name is not None else self.maps()
        out: list[int] = []
        for m in names:
            if not self._has_map(m):
                continue
            it = self._call(
                self._client.query_iterator,
                self.collection(m),
                batch_size=_INSERT_BATCH * 4,
                filter="",
                output_fields=["int_id"],
            )
            try:
                while batch := it.next():
                    out.extend(int(row["int_id"]) for row in batch)
            except self._errors as exc:
                raise VectorStoreUnavailable(
                    f"a Milvus query_iterator call failed: {_public_reason(exc)}"
                ) from exc
            finally:
                it.close()
        return np.unique(np.asarray(out, dtype=np.int64))

    @property
    def ntotal(self) -> int:
        """Rows stored: the last count, counted again first when this process wrote since (one
        query at Session consistency, Strong when searches are: it covers this process's own
        writes, which Bounded or Eventually may not). When Milvus fails, the last count, and no
        new try for ``COUNT_RETRY_S``: safe for metrics."""
        stale = self._counted != self._writes
        if stale and time.monotonic() - self._count_failed_at >= COUNT_RETRY_S:
            level = "Strong" if self.read_consistency() == "Strong" else "Session"
            with contextlib.suppress(VectorStoreUnavailable):
                self._count(level)
        return self._ntotal

    def reconstruct(
        self, int_ids: Sequence[int] | NDArray[np.int64], *, map_name: str | None = None
    ) -> dict[int, NDArray[np.float32]]:
        """Stored vectors (D,) by int id (absent ids are left out)."""
        ids = [int(i) for i in np.asarray(int_ids, dtype=np.int64).reshape(-1)]
        out: dict[int, NDArray[np.float32]] = {}
        names = [map_name] if map_name is not None else self.maps()
        for m in names:
            if not self._has_map(m):
                continue
            name = self.ensure_map(m)
            for start in range(0, len(ids), _INSERT_BATCH):
                rows = self._call(
                    self._client.get,
                    name,
                    ids=ids[start : start + _INSERT_BATCH],
                    output_fields=["vector"],
                )
                for row in rows:
                    out[int(row["int_id"])] = np.asarray(row["vector"], dtype=np.float32)
        return out

    def search(
        self, queries: NDArray[np.float32], k: int, where: Filters | None = None
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
        """Top-k: L2 distances (Q, k) ascending and ids (Q, k), -1 (distance inf) where missing,
        among the submaps matching ``where`` (all maps when its map is None)."""
        if not isinstance(k, int | np.integer) or k <= 0:
            raise InvalidInput(f"k must be a positive integer, got {k!r}", field="top_k")
        k = int(k)
        if k > MAX_TOPK:
            raise InvalidInput(f"k must be at most {MAX_TOPK} with Milvus", field="top_k")
        q = np.asarray(queries, dtype=np.float32)
        if q.ndim == 1:
            q = q[None]
        if q.ndim != 2 or q.shape[1] != self.dim or not np.isfinite(q).all():
            raise InvalidInput(
                f"queries must be finite with shape (Q, {self.dim}), got {q.shape}",
                field="descriptor",
            )
        norms = np.linalg.norm(q, axis=1, keepdims=True)
        if (norms == 0).any():
            raise InvalidInput("query descriptors must not be all zeros", field="descriptor")
        q = np.ascontiguousarray(q / norms, dtype=np.float32)
        expr = expression(where)
        if where is not None and where.map is not None:
            maps = [where.map] if self._has_map(where.map) else []
        else:
            maps = self.maps()
        ip = np.full((len(q), k), -np.inf, np.float32)
        ids = np.full((len(q), k), -1, np.int64)
        for map_name in maps:
            name = self.ensure_map(map_name)
            if where is not None and where.near is not None:
                got = [self._search_near(name, row, k, expr, where.near) for row in q]
            else:
                got = self._search(name, q, k, expr, with_position=False)
            for i, (row_ip, row_ids, _) in enumerate(got):
                ip[i], ids[i] = _merge(ip[i], ids[i], row_ip, row_ids, k)
        dist = l2_from_ip(ip)
        dist[ids < 0] = np.inf
        return dist, ids

    def _search(
        self, name: str, q: NDArray[np.float32], limit: int, expr: str, *, with_position: bool
    ) -> list[tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.float64]]]:
        """Raw hits per query row: (ip (n,), ids (n,), positions (n, 2) or empty)."""
        params: dict[str, Any] = {"metric_type": "IP", "params": self.search_params}
        res = self._call(
            self._client.search,
            name,
            data=list(q),
            limit=limit,
            filter=expr,
            search_params=params,
            consistency_level=self.read_consistency(),
            output_fields=["northing", "easting"] if with_position else [],
        )
        out = []
        for hits in res:
            row_ip = np.array([h["distance"] for h in hits], dtype=np.float32)
            row_ids = np.array([h["id"] for h in hits], dtype=np.int64)
            pos = np.array(
                [[h["entity"]["northing"], h["entity"]["easting"]] for h in hits]
                if with_position
                else np.zeros((0, 2)),
                dtype=np.float64,
            ).reshape(-1, 2)
            out.append((row_ip, row_ids, pos))
        return out

    def _search_near(
        self,
        name: str,
        q: NDArray[np.float32],
        k: int,
        expr: str,
        near: tuple[float, float, float],
    ) -> tuple[NDArray[np.float32], NDArray[np.int64], None]:
        """One query inside the prior's circle: the box in Milvus, the circle here."""
        n, e, r = (float(v) for v in near)
        limit = min(MAX_TOPK, max(2 * k, k + 16))
        while True:
            row_ip, row_ids, pos = self._search(name, q[None], limit, expr, with_position=True)[0]
            # the catalog's exact test, in float64 (Filters.sql)
            inside = (pos[:, 0] - n) * (pos[:, 0] - n) + (pos[:, 1] - e) * (pos[:, 1] - e) <= r * r
            if inside.sum() >= k or len(row_ids) < limit or limit == MAX_TOPK:
                if inside.sum() < k and len(row_ids) == limit == MAX_TOPK:
                    log.warning("position prior: more than %d candidates in the box", MAX_TOPK)
                return row_ip[inside][:k], row_ids[inside][:k], None
            limit = min(MAX_TOPK, limit * 4)

    def close(self) -> None:
        """Close the client (Milvus Lite stops with the last client of its file)."""
        try:
            self._client.close()
        except self._errors as exc:  # already gone: nothing to release
            log.debug("closing the Milvus client: %s", exc)


def _merge(
    ip_a: NDArray[np.float32],
    ids_a: NDArray[np.int64],
    ip_b: NDArray[np.float32],
    ids_b: NDArray[np.int64],
    k: int,
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """The k best (largest ip) of two hit lists, padded with -inf / -1."""
    ip = np.concatenate([ip_a, ip_b])
    ids = np.concatenate([ids_a, ids_b])
    order = np.argsort(-ip, kind="stable")[:k]
    out_ip = np.full(k, -np.inf, np.float32)
    out_ids = np.full(k, -1, np.int64)
    out_ip[: len(order)] = ip[order]
    out_ids[: len(order)] = ids[order]
    return out_ip, out_ids


def redact(uri: str) -> str:
    """A URI without its password or token (for logs and answers)."""
    return redact_url(uri)


_SOURCE_PATH = re.compile(
    r"(?:[\w.-]*/)+[\w.-]+(?::\d+)*:?|\b[\w.-]+\.(?:go|cc|cpp|h|py)(?::\d+)*:?"
)


def _public_reason(exc: BaseException) -> str:
    """The reason without Milvus's source paths and line numbers (what an answer may say)."""
    text = " ".join(_SOURCE_PATH.sub(" ", _reason(exc)).split())
    return text or type(exc).__name__


def _reason(exc: BaseException) -> str:
    """A one-line reason from a pymilvus exception."""
    msg = getattr(exc, "message", None) or str(exc) or type(exc).__name__
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= 300 else msg[:297] + "..."
