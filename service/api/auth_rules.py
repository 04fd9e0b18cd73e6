"""Which requests need which API key: one table, built once from the routes' dependencies.

A route that depends on ``require_admin`` (``AdminAuth``) needs an admin key (and no other key
opens it), one on ``require_write`` (``WriteAuth``) a write key, one on
``require_read`` (``ReadAuth``) a read key when read keys are configured; any other route is
open. The auth gate (``AuthGateMiddleware``, before any body is read) and the tests use this
table; the dependencies themselves check the keys again per route (and document them in OpenAPI).

A request that matches no route's method and path, but lies under a protected route's path
(``/v1/submaps/x/y``, ``PATCH /v1/submaps/x``), is judged like its family: a mutating method where
the family has a write route needs a write key, anything else a read key. So a missing key is
answered 401 before 404/405 tells a caller which paths exist.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

Kind = Literal["admin", "write", "read"]
MUTATING = frozenset({"POST", "PUT", "DELETE", "PATCH"})


@dataclass(frozen=True)
class Rule:
    regex: re.Pattern[str]  # the route's own path regex
    methods: frozenset[str]
    kind: Kind
    prefix: str  # the path up to its first parameter: the family of unknown sub-paths
    path: str  # the route's path template


class AuthRules:
    """The key kind each (method, path) needs; built with ``from_routes``."""

    def __init__(self, rules: Iterable[Rule]) -> None:
        self.rules = tuple(rules)

    @classmethod
    def from_routes(cls, routes: Iterable[Any]) -> AuthRules:
        """Rules of every route with a ``require_write`` / ``require_read`` dependency (the routes
        as their routers declare them, full paths: ``service.api.app.route_rules``)."""
        from fastapi.routing import APIRoute

        from service.api.deps import require_admin, require_read, require_write

        rules = []
        for route in routes:
            if not isinstance(route, APIRoute):
                continue
            deps = {d.dependency for d in route.dependencies}
            kind: Kind | None = (
                "admin"
                if require_admin in deps
                else "write"
                if require_write in deps
                else "read"
                if require_read in deps
                else None
            )
            if kind is not None:
                prefix = route.path.split("{")[0].rstrip("/")
                if kind == "admin":  # every path under /v1/admin is the admin family
                    prefix = "/".join(route.path.split("/")[:3])
                rules.append(
                    Rule(route.path_regex, frozenset(route.methods), kind, prefix, route.path)
                )
        return cls(rules)

    def kind(self, method: str, path: str) -> Kind | None:
        """'admin', 'write', 'read' or None (open) for a request."""
        method = method.upper()
        for rule in self.rules:
            if method in rule.methods and rule.regex.match(path):
                return rule.kind
        family = [r for r in self.rules if path == r.prefix or path.startswith(r.prefix + "/")]
        if not family:
            return None
        if all(r.kind == "admin" for r in family):
            return "admin"
        if method in MUTATING and any(r.kind == "write" for r in family):
            return "write"
        return "read"
