"""Response bodies of the HTTP API."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field


class Position(BaseModel):
    northing: float | None = None
    easting: float | None = None
    lat: float | None = None
    lon: float | None = None


class Submap(BaseModel):
    id: str
    position: Position
    run: str | None = None
    timestamp: str | None = None
    tags: dict[str, str] = Field(default_factory=dict)
    model_sha: str
    has_cloud: bool
    created_at: float
    updated_at: float


class SubmapPage(BaseModel):
    items: list[Submap]
    total: int
    offset: int
    limit: int


class Match(BaseModel):
    rank: int
    distance: float = Field(description="L2 distance between the unit descriptors, in [0, 2].")
    submap: Submap
    distance_m: float | None = Field(
        None, description="Metres from the position prior, when one was given."
    )


class Attention(BaseModel):
    mode: Literal["points", "input"]
    count: int
    values: list[float]
    points: list[list[float]] | None = Field(
        None, description="mode=points: the kept (normalised) points the values belong to."
    )
    input_index: list[int] | None = Field(
        None, description="mode=points: index of each kept point in the uploaded cloud."
    )


class PreprocessInfo(BaseModel):
    was_prepared: bool
    input_points: int
    stats: dict[str, Any] = Field(default_factory=dict)


class QueryAnswer(BaseModel):
    matches: list[Match]
    model: str = Field(description="sha256 of the ONNX model that made the descriptor.")
    preprocess: PreprocessInfo
    attention: Attention | None = None
    timings_ms: dict[str, float]


class IngestAnswer(BaseModel):
    submap: Submap
    preprocess: PreprocessInfo
    timings_ms: dict[str, float]


class BulkItemResult(BaseModel):
    id: str | None
    status: int
    detail: str | None = None
    member: str | None = Field(None, description="The archive member the CSV row used.")
    line: int | None = Field(None, description="The row's line in the locations CSV.")


class BulkAnswer(BaseModel):
    created: int
    failed: int
    rows: int = Field(0, description="Data rows of the locations CSV.")
    csv: str | None = Field(
        None,
        description="The archive member read as the locations CSV (a `pcan synth` run holds "
        "four CSVs: pointcloud_locations_20m.csv is the one read).",
    )
    failed_by_status: dict[str, int] = Field(
        default_factory=dict, description="Failed rows counted by status code."
    )
    results: list[BulkItemResult] = Field(
        description="Failures first (at most 100), then at most 100 created ids; the counts "
        "above are complete."
    )
    results_truncated: bool = Field(
        False, description="true: some rows are counted above but not listed in results."
    )


class Info(BaseModel):
    service: str
    version: str
    model: dict[str, Any]
    index: dict[str, Any]
    settings: dict[str, Any]


class Health(BaseModel):
    status: str
    detail: str | None = None
