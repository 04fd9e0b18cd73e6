"""The data plane, free of HTTP: bytes -> cloud -> prepared submap -> descriptor -> matches.

Every stage is a plain object built from settings; the API layer only parses requests and
renders answers. Stage timings are measured here so /v1/query and /metrics report the same.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidInput, PcanError
from service.index.catalog import SubmapRecord
from service.index.map_index import MapIndex
from service.model.engine import Engine
from service.pointcloud.formats import Cloud, read_cloud
from service.pointcloud.preprocess import Prepared, PreprocessParams, preprocess

AttentionMode = Literal["none", "points", "input"]
STAGES = ("decode", "preprocess", "grouping", "model", "search")


class Cancelled(PcanError):
    """Work stopped at a stage boundary: its deadline passed or its client went away."""

    type = "timeout"
    title = "Request timed out"
    status = 504

    def __init__(self, detail: str, *, reason: str, stage: str, done: tuple[str, ...]) -> None:
        super().__init__(detail)
        self.reason = reason  # "timeout" or "disconnect"
        self.stage = stage  # the stage that did not start
        self.done = done  # the stages that ran
        if reason == "disconnect":
            self.type, self.title, self.status = "client-closed", "Client closed request", 499


class CancelToken:
    """A deadline (``time.monotonic()``) plus a flag other threads may set; checked between stages.

    The request's event loop cancels it (timeout, client gone); the worker thread only reads it,
    so a plain attribute is enough (one store, one load under the GIL).
    """

    def __init__(self, deadline: float | None = None) -> None:
        self.deadline = deadline
        self.reason: str | None = None
        self.done: list[str] = []  # stages that ran, in order (what a cancel saved is the rest)

    def cancel(self, reason: str) -> None:
        if self.reason is None:
            self.reason = reason

    def remaining(self) -> float:
        return float("inf") if self.deadline is None else self.deadline - time.monotonic()

    @property
    def stopped(self) -> str | None:
        """Why the work should stop now (None: go on)."""
        if self.reason is None and self.remaining() <= 0:
            self.reason = "timeout"
        return self.reason

    def check(self, stage: str) -> None:
        """Raise ``Cancelled`` instead of starting ``stage`` when the work should stop."""
        reason = self.stopped
        if reason is not None:
            what = "the client went away" if reason == "disconnect" else "the deadline passed"
            raise Cancelled(
                f"stopped before {stage}: {what}", reason=reason, stage=stage, done=tuple(self.done)
            )
        self.done.append(stage)


@dataclass
class Embedded:
    cloud: Cloud
    prepared: Prepared
    descriptor: NDArray[np.float32]  # (D,)
    attention: NDArray[np.float32]  # (num_points,)
    timings_ms: dict[str, float] = field(default_factory=dict)


@dataclass
class QueryResult:
    embedded: Embedded
    matches: list[tuple[SubmapRecord, float]]  # (record, L2 descriptor distance), best first
    timings_ms: dict[str, float]


class Pipeline:
    """Decode, preprocess, embed and search, with per-stage timings."""

    def __init__(
        self,
        engine: Engine,
        index: MapIndex,
        preprocess_params: PreprocessParams,
        *,
        max_points: int = 2_000_000,
        seed: int = 0,
    ) -> None:
        self.engine = engine
        self.index = index
        self.preprocess_params = preprocess_params
        self.max_points = max_points
        self.seed = seed

    def embed_bytes(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        cancel: CancelToken | None = None,
    ) -> Embedded:
        """Bytes of one uploaded cloud -> descriptor and attention."""
        # 1-2. decode, preprocess (crop, ground, downsample, normalise) or pass through
        cloud, prep, timings = self.prepare_bytes(
            data, fmt, filename=filename, prepared=prepared, cancel=cancel
        )
        # 3-4. grouping + model
        descs, atts, t_model = self.embed_prepared(prep.points[None], cancel=cancel)
        timings.update(t_model)
        return Embedded(
            cloud=cloud,
            prepared=prep,
            descriptor=descs[0],
            attention=atts[0],
            timings_ms=timings,
        )

    def prepare_bytes(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        cancel: CancelToken | None = None,
    ) -> tuple[Cloud, Prepared, dict[str, float]]:
        """Decode + preprocess one upload (no model)."""
        check = cancel.check if cancel is not None else _go_on
        check("decode")
        t0 = time.perf_counter()
        cloud = read_cloud(data, fmt, filename=filename, max_points=self.max_points)
        t1 = time.perf_counter()
        check("preprocess")
        prep = preprocess(cloud.xyz, self.preprocess_params, seed=self.seed, prepared=prepared)
        t2 = time.perf_counter()
        return cloud, prep, {"decode": (t1 - t0) * 1e3, "preprocess": (t2 - t1) * 1e3}

    def embed_prepared(
        self, clouds: NDArray[np.float32], *, cancel: CancelToken | None = None
    ) -> tuple[NDArray, NDArray, dict]:
        """Prepared submaps (B, N, 3) -> descriptors (B, D), attention (B, N), timings."""
        result = self.engine.embed(clouds, check=None if cancel is None else cancel.check)
        return result.descriptors, result.attention, result.timings_ms

    def query(
        self,
        data: bytes,
        fmt: str | None,
        *,
        filename: str | None = None,
        prepared: bool | None = None,
        top_k: int = 5,
        near: tuple[float, float, float] | None = None,
        cancel: CancelToken | None = None,
    ) -> QueryResult:
        """Embed an uploaded cloud and search the map.

        With ``cancel``, the token is checked before each stage (decode, preprocess, grouping,
        model, search): a query whose deadline passed or whose client left raises ``Cancelled``
        instead of running the rest (a stage already running is not interrupted).
        """
        emb = self.embed_bytes(data, fmt, filename=filename, prepared=prepared, cancel=cancel)
        if cancel is not None:
            cancel.check("search")
        t0 = time.perf_counter()
        # 5. search (optionally restricted to submaps near a position prior)
        matches = self.index.search(emb.descriptor[None], top_k, near=near)[0]
        timings = dict(emb.timings_ms)
        timings["search"] = (time.perf_counter() - t0) * 1e3
        return QueryResult(embedded=emb, matches=matches, timings_ms=timings)


def _go_on(stage: str) -> None:
    """The check of work that cannot be cancelled."""


def attention_for(emb: Embedded, mode: AttentionMode) -> dict | None:
    """The attention payload of an answer: per kept point (with coordinates) or per input point."""
    if mode == "none":
        return None
    if mode == "points":
        return {
            "mode": "points",
            "count": int(emb.attention.shape[0]),
            "values": np.round(emb.attention, 5).tolist(),
            "points": np.round(emb.prepared.points, 5).tolist(),
            "input_index": emb.prepared.kept_index.tolist(),
        }
    if mode == "input":
        per_input = emb.attention[emb.prepared.input_to_kept]
        return {
            "mode": "input",
            "count": int(per_input.shape[0]),
            "values": np.round(per_input, 5).tolist(),
        }
    raise InvalidInput(f"attention must be none, points or input, not {mode!r}", field="attention")
