"""Helpers shared by the routes: running CPU work off the event loop with a deadline."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TypeVar

import anyio
from fastapi import HTTPException, Request

from service.api.schemas import Position, PreprocessInfo, Submap
from service.errors import InvalidInput
from service.index.catalog import SubmapRecord
from service.pointcloud.preprocess import Prepared

T = TypeVar("T")


async def run_cpu(
    request: Request, fn: Callable[..., T], *args, deadline: bool = True, **kwargs
) -> T:
    """Run ``fn`` in the worker pool; 504 when it outlives the request timeout.

    Writes pass ``deadline=False``: an abandoned thread would still store the submap after the
    client was told 504, so map changes always run to completion.
    """
    settings = request.app.state.settings
    limiter = request.app.state.cpu_limiter
    if not deadline:
        return await anyio.to_thread.run_sync(
            functools.partial(fn, *args, **kwargs), limiter=limiter
        )
    try:
        with anyio.fail_after(settings.api.request_timeout_s):
            return await anyio.to_thread.run_sync(
                functools.partial(fn, *args, **kwargs), limiter=limiter, abandon_on_cancel=True
            )
    except TimeoutError as exc:
        raise HTTPException(
            504, f"request took longer than {settings.api.request_timeout_s:g} s"
        ) from exc


def submap_out(rec: SubmapRecord) -> Submap:
    """Catalog record -> API body."""
    return Submap(
        id=rec.id,
        position=Position(northing=rec.northing, easting=rec.easting, lat=rec.lat, lon=rec.lon),
        run=rec.run,
        timestamp=rec.timestamp,
        tags=rec.tags,
        model_sha=rec.model_sha,
        has_cloud=rec.has_cloud,
        created_at=rec.created_at,
        updated_at=rec.updated_at,
    )


def preprocess_out(prep: Prepared, n_input: int) -> PreprocessInfo:
    """Preprocessing summary for an answer (JSON-safe stats only)."""
    stats = {}
    for k, v in prep.stats.items():
        if isinstance(v, int | float | str | bool) or v is None:
            stats[k] = v
        elif hasattr(v, "tolist"):
            stats[k] = v.tolist()
    return PreprocessInfo(was_prepared=prep.was_prepared, input_points=n_input, stats=stats)


def parse_near(
    northing: float | None, easting: float | None, radius_m: float | None
) -> tuple[float, float, float] | None:
    """A position prior / filter: all three of northing, easting, radius_m, or none."""
    given = [v is not None for v in (northing, easting, radius_m)]
    if not any(given):
        return None
    if not all(given):
        raise InvalidInput(
            "a position prior needs northing, easting and radius_m together", field="radius_m"
        )
    if not all(math.isfinite(v) for v in (northing, easting, radius_m)) or radius_m <= 0:
        raise InvalidInput("northing/easting must be finite and radius_m > 0", field="radius_m")
    return (northing, easting, radius_m)
