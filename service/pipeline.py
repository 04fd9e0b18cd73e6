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

from service.errors import InvalidInput
from service.index.catalog import SubmapRecord
from service.index.map_index import MapIndex
from service.model.engine import Engine
from service.pointcloud.formats import Cloud, read_cloud
from service.pointcloud.preprocess import Prepared, PreprocessParams, preprocess

AttentionMode = Literal["none", "points", "input"]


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
    ) -> Embedded:
        """Bytes of one uploaded cloud -> descriptor and attention."""
        # 1-2. decode, preprocess (crop, ground, downsample, normalise) or pass through
        cloud, prep, timings = self.prepare_bytes(data, fmt, filename=filename, prepared=prepared)
        # 3-4. grouping + model
        descs, atts, t_model = self.embed_prepared(prep.points[None])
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
    ) -> tuple[Cloud, Prepared, dict[str, float]]:
        """Decode + preprocess one upload (no model)."""
        t0 = time.perf_counter()
        cloud = read_cloud(data, fmt, filename=filename, max_points=self.max_points)
        t1 = time.perf_counter()
        prep = preprocess(cloud.xyz, self.preprocess_params, seed=self.seed, prepared=prepared)
        t2 = time.perf_counter()
        return cloud, prep, {"decode": (t1 - t0) * 1e3, "preprocess": (t2 - t1) * 1e3}

    def embed_prepared(self, clouds: NDArray[np.float32]) -> tuple[NDArray, NDArray, dict]:
        """Prepared submaps (B, N, 3) -> descriptors (B, D), attention (B, N), timings."""
        result = self.engine.embed(clouds)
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
    ) -> QueryResult:
        """Embed an uploaded cloud and search the map."""
        emb = self.embed_bytes(data, fmt, filename=filename, prepared=prepared)
        t0 = time.perf_counter()
        # 5. search (optionally restricted to submaps near a position prior)
        matches = self.index.search(emb.descriptor[None], top_k, near=near)[0]
        timings = dict(emb.timings_ms)
        timings["search"] = (time.perf_counter() - t0) * 1e3
        return QueryResult(embedded=emb, matches=matches, timings_ms=timings)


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
