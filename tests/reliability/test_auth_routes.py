"""Every route of the OpenAPI document answers the right auth status, whatever the body.

With read and write keys configured:

- write routes (POST / PUT / DELETE under /v1/submaps, /v1/maps): no key 401, unknown key 401,
  read key 403, write key anything but 401/403;
- read routes (/v1/query*, GET /v1/submaps*, /v1/info): no key 401, unknown key 401, read or
  write key: anything but 401/403;
- admin routes (/v1/admin/...): no key or an unknown key 401, read or write key 403, admin key
  anything but 401/403; an admin key on any other protected route: 403;
- open routes (/healthz, /readyz, /metrics): no key needed.

Authorised calls send a minimal (usually invalid) body: only the auth outcome is asserted. The
unauthenticated calls are repeated with bad bodies, because auth must win over body validation.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from relhelpers import (
    ADMIN_KEY,
    COUNTS,
    READ_KEY,
    WRITE_KEY,
    WRONG_KEY,
    make_settings,
    route_kind,
)

from service.api.app import create_app
from service.settings import Settings

OPEN = {"/healthz", "/readyz", "/metrics"}
ROUTES = [
    (m.upper(), p) for p, ops in create_app(Settings()).openapi()["paths"].items() for m in ops
]
# bodies an unauthenticated caller may send; the answer must still be 401
BAD_BODIES = {
    "empty": {},
    "json": {"content": b'{"id": 1', "headers": {"content-type": "application/json"}},
    "form without file": {"data": {"id": "x", "top_k": "-3"}},
    "wrong field types": {
        "data": {"top_k": "many", "northing": "north", "prepared": "maybe"},
        "files": {"file": ("a.bin", b"\x00" * 13, "application/octet-stream")},
    },
    "octet garbage": {"content": b"\xff" * 100, "headers": {"content-type": "application/x-foo"}},
}
# a malformed multipart body: FastAPI parses it before dependencies; the auth gate answers first
MALFORMED_MULTIPART = {
    "content": b"garbage",
    "headers": {"content-type": "multipart/form-data; boundary=x"},
}


def url(path: str) -> str:
    return path.replace("{submap_id}", "some-id").replace("{map_name}", "default")


@pytest.fixture(scope="module")
def client(tiny_model: Path, tmp_path_factory) -> Iterator[TestClient]:
    cfg = make_settings(tiny_model, tmp_path_factory.mktemp("auth") / "data", read_keys=True)
    with TestClient(create_app(cfg)) as c:
        yield c


def call(client: TestClient, method: str, path: str, key: str | None, bearer=False, **kw):
    headers = dict(kw.pop("headers", {}))
    if key is not None:
        headers["Authorization" if bearer else "X-API-Key"] = f"Bearer {key}" if bearer else key
    COUNTS["auth requests"] += 1
    return client.request(method, url(path), headers=headers, **kw)


def test_every_route_is_classified() -> None:
    for method, path in ROUTES:
        assert (route_kind(method, path) == "open") == (path in OPEN), (method, path)
    assert {route_kind(m, p) for m, p in ROUTES} == {"open", "read", "write", "admin"}
    admins = {(m, p) for m, p in ROUTES if route_kind(m, p) == "admin"}
    assert admins == {(m, "/v1/admin/reindex") for m in ("POST", "GET", "DELETE")}
    assert route_kind("DELETE", "/v1/admin/reindex") == "admin"
    assert route_kind("GET", "/v1/admin/other") == "admin"
    # the table comes from the routes' dependencies; what it must say, written out once here
    writes = {(m, p) for m, p in ROUTES if route_kind(m, p) == "write"}
    submap_writes = {
        ("POST", ""),
        ("POST", "/bulk"),
        ("PUT", "/{submap_id}"),
        ("DELETE", "/{submap_id}"),
        ("DELETE", ""),  # delete by filter
    }
    assert writes == {
        (m, base + tail)
        for m, tail in submap_writes
        for base in ("/v1/submaps", "/v1/maps/{map_name}/submaps")
    } | {("POST", "/v1/maps"), ("DELETE", "/v1/maps/{map_name}")}
    # requests no route matches, under a protected path: judged by their family, not open
    assert route_kind("PATCH", "/v1/submaps/x") == "write"
    assert route_kind("POST", "/v1/submaps/x/y") == "write"
    assert route_kind("GET", "/v1/submaps/x/y") == "read"
    assert route_kind("POST", "/v1/query/nope") == "read"
    assert route_kind("POST", "/v1/info") == "read"
    assert route_kind("GET", "/nope") == "open" and route_kind("GET", "/docs") == "open"


@pytest.mark.parametrize(("method", "path"), ROUTES)
def test_route_auth(client: TestClient, method: str, path: str) -> None:
    kind = route_kind(method, path)
    if kind == "open":
        r = call(client, method, path, None)
        assert r.status_code not in (401, 403), r.text
        assert r.status_code < 500, r.text
        return
    for bearer in (False, True):
        assert call(client, method, path, None).status_code == 401
        r = call(client, method, path, WRONG_KEY, bearer=bearer)
        assert r.status_code == 401, r.text
        assert r.headers["www-authenticate"].startswith("Bearer")
        r = call(client, method, path, READ_KEY, bearer=bearer)
        if kind in ("write", "admin"):
            assert r.status_code == 403, r.text
            assert r.json()["status"] == 403
        else:
            assert r.status_code not in (401, 403), r.text
        r = call(client, method, path, WRITE_KEY, bearer=bearer)
        if kind == "admin":
            assert r.status_code == 403, r.text
        else:
            assert r.status_code not in (401, 403), r.text
            assert r.status_code < 500, r.text
        r = call(client, method, path, ADMIN_KEY, bearer=bearer)
        if kind == "admin":
            assert r.status_code not in (401, 403), r.text
            assert r.status_code < 500, r.text
        else:
            assert r.status_code == 403, r.text


@pytest.mark.parametrize("body", sorted(BAD_BODIES))
@pytest.mark.parametrize(("method", "path"), [r for r in ROUTES if r[1] not in OPEN])
def test_unauthenticated_bad_body_is_401(client: TestClient, method, path, body) -> None:
    for key in (None, WRONG_KEY):
        r = call(client, method, path, key, **BAD_BODIES[body])
        assert r.status_code == 401, f"{method} {path} key={key} body={body}: {r.text}"


@pytest.mark.parametrize(
    ("method", "path"), [("POST", "/v1/submaps"), ("PUT", "/v1/submaps/{submap_id}")]
)
def test_unauthenticated_malformed_multipart_is_401(client: TestClient, method, path) -> None:
    r = call(client, method, path, None, **MALFORMED_MULTIPART)
    assert r.status_code == 401, f"{method} {path}: {r.status_code} {r.text}"
