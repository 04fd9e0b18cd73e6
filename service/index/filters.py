"""Which submaps a list, search or delete covers (``Filters``), with the bounds every backend
applies alike, and the SQL of them for SQLite and PostgreSQL."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from service.errors import (
    InvalidInput,
)

MAX_TAG_FILTERS = 32  # tag equalities in one filter (list, delete, query), on every backend


MAX_RADIUS_M = 1e7  # a position filter or prior covers at most this (a quarter of the Earth)


MAX_COORDINATE_M = 1e8  # |northing|, |easting| of a filter or prior (UTM northings are < 1e7)


def check_near(northing: float, easting: float, radius_m: float) -> tuple[float, float, float]:
    """A position filter or prior, bounded: an unbounded one narrows nothing, and Milvus took
    +-1e308 for an outage."""
    if not all(math.isfinite(v) for v in (northing, easting, radius_m)):
        raise InvalidInput("northing, easting and radius_m must be finite", field="radius_m")
    if not 0 < radius_m <= MAX_RADIUS_M:
        raise InvalidInput(f"radius_m must be > 0 and <= {MAX_RADIUS_M:g}", field="radius_m")
    if max(abs(northing), abs(easting)) > MAX_COORDINATE_M:
        raise InvalidInput(
            f"|northing| and |easting| must be <= {MAX_COORDINATE_M:g}", field="northing"
        )
    return (float(northing), float(easting), float(radius_m))


@dataclass(frozen=True)
class Filters:
    """Which submaps a list, search or delete covers; every given field must match.

    ``tags``: equality of each key; ``time_from`` / ``time_to``: the submap's timestamp, compared
    as text, both inclusive (use one fixed-width format in a map: ISO 8601 or fixed-digit epoch).
    """

    map: str | None = None
    run: str | None = None
    near: tuple[float, float, float] | None = None
    tags: dict[str, str] | None = None
    time_from: str | None = None
    time_to: str | None = None

    def __post_init__(self) -> None:
        # every backend alike: SQLite's expression tree overflows near 1000 tag clauses, and
        # Milvus's filter near 50, where PostgreSQL took any number
        if self.tags is not None and len(self.tags) > MAX_TAG_FILTERS:
            raise InvalidInput(
                f"at most {MAX_TAG_FILTERS} tag filters, got {len(self.tags)}", field="tag"
            )
        if self.near is not None:
            check_near(*self.near)

    def beyond_map(self) -> bool:
        """Whether anything narrows the set below one whole map."""
        return any(
            v is not None and v != {}
            for v in (self.run, self.near, self.tags, self.time_from, self.time_to)
        )

    def sql(self, dialect: str = "sqlite") -> tuple[str, list[Any]]:
        """(" WHERE ..." or "", parameters) for ``dialect`` "sqlite" (``?`` placeholders) or
        "postgres" (``%s`` placeholders, tags in a jsonb column).

        No stored text holds a NUL (writes refuse control characters, ``check_text``), and
        PostgreSQL cannot take one as a parameter, so a value with a NUL is rewritten, alike on
        both: an equality with it matches nothing, and a time bound ``p + NUL + ...`` is the
        bound at ``p`` (``t >= v`` is ``t > p``, ``t <= v`` is ``t <= p`` for NUL-free ``t``)."""
        clauses: list[str] = []
        params: list[Any] = []
        tags = sorted((self.tags or {}).items())
        equal = [("map", self.map), ("run", self.run)]
        if any(has_nul(v) for v in (self.map, self.run, *tags)):
            clauses.append("1 = 0")  # an equality with a NUL-holding value: nothing matches
            equal, tags = [], []  # nor need the other equalities be asked
        for column, value in equal:
            if value is not None:
                clauses.append(f"{column} = ?")
                params.append(value)
        for key, value in tags:
            if dialect == "postgres":
                clauses.append("(tags ->> ?) = ?")
            else:
                clauses.append(
                    "EXISTS (SELECT 1 FROM json_each(submaps.tags) WHERE key = ? AND value = ?)"
                )
            params += [key, value]
        if self.time_from is not None:
            head, nul, _ = str(self.time_from).partition("\x00")
            clauses.append("timestamp > ?" if nul else "timestamp >= ?")
            params.append(head if nul else self.time_from)
        if self.time_to is not None:
            head, nul, _ = str(self.time_to).partition("\x00")
            clauses.append("timestamp <= ?")
            params.append(head if nul else self.time_to)
        if self.near is not None:
            try:
                n, e, r = (float(v) for v in self.near)
            except (TypeError, ValueError):
                raise InvalidInput(
                    "near must be (northing, easting, radius_m)", field="near"
                ) from None
            if not (math.isfinite(n) and math.isfinite(e) and math.isfinite(r)) or r < 0:
                raise InvalidInput("near needs finite coordinates and a radius >= 0", field="near")
            # bounding box first (uses the (northing, easting) index), then the exact circle
            clauses.append(
                "northing BETWEEN ? AND ? AND easting BETWEEN ? AND ?"
                " AND (northing - ?) * (northing - ?) + (easting - ?) * (easting - ?) <= ?"
            )
            params += [n - r, n + r, e - r, e + r, n, n, e, e, r * r]
        sql = (" WHERE " + " AND ".join(clauses)) if clauses else ""
        if dialect == "postgres":  # no clause above holds a literal "?" or "%"
            sql = sql.replace("?", "%s")
        return sql, params


def has_nul(value: Any) -> bool:
    """Whether a filter value (a string, or a tag's (key, value)) holds a NUL."""
    if isinstance(value, tuple):
        return any(has_nul(v) for v in value)
    return isinstance(value, str) and "\x00" in value


def page_filters(
    offset: int,
    limit: int,
    run: str | None,
    near: tuple[float, float, float] | None,
    where: Filters | None,
) -> Filters:
    """The filters of a ``list`` call (``where``, or the run / near shorthands)."""
    if offset < 0 or limit < 0:
        raise InvalidInput("offset and limit must be >= 0", field="offset")
    return Filters(run=run, near=near) if where is None else where
