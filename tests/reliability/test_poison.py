"""Map poisoning: no accepted write may make a later read fail.

The red team stored ``tags={"a": "\\ud800"}`` (a lone surrogate, valid JSON): the POST answered 500
but the record was written, and every later read that rendered it failed. Each hostile metadata
value below must be refused with 422 and leave the map as it was; a property test then writes
arbitrary tags and checks that whatever was accepted can be read back by every read route.
"""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from relhelpers import COUNTS, HOSTILE_TAGS, TAGS, TEXT, W, fuzz_examples, make_settings, pnv_bytes

from service.api.app import create_app


@pytest.fixture(scope="module")
def client(tiny_model, tmp_path_factory):
    app = create_app(make_settings(tiny_model, tmp_path_factory.mktemp("poison")))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def _post(client: TestClient, sid: str, **form):
    files = {"file": (f"{sid}.bin", pnv_bytes(7), "application/octet-stream")}
    return client.post(
        "/v1/submaps", data={"id": sid, "format": "pnv-bin", **form}, files=files, headers=W
    )


def _snapshot(client: TestClient) -> tuple:
    page = client.get("/v1/submaps", params={"limit": 1000})
    assert page.status_code == 200, page.text
    return page.json()["total"], [s["id"] for s in page.json()["items"]]


def _reads_work(client: TestClient) -> None:
    """Every read that renders records: list, get each, a query whose top-k holds them all."""
    page = client.get("/v1/submaps", params={"limit": 1000})
    assert page.status_code == 200, page.text
    for item in page.json()["items"]:
        r = client.get(f"/v1/submaps/{item['id']}")
        assert r.status_code == 200, r.text
    files = {"file": ("q.bin", pnv_bytes(7), "application/octet-stream")}
    q = client.post("/v1/query", data={"format": "pnv-bin", "top_k": 100}, files=files)
    assert q.status_code == 200, q.text
    assert len(q.json()["matches"]) == page.json()["total"]


@pytest.mark.parametrize("name", list(HOSTILE_TAGS))
def test_hostile_tags_are_refused_and_store_nothing(client: TestClient, name: str) -> None:
    before = _snapshot(client)
    for method in ("post", "put"):
        if method == "post":
            r = _post(client, "poison-1", tags=HOSTILE_TAGS[name])
        else:
            files = {"file": ("p.bin", pnv_bytes(7), "application/octet-stream")}
            r = client.put(
                "/v1/submaps/poison-1",
                data={"format": "pnv-bin", "tags": HOSTILE_TAGS[name]},
                files=files,
                headers=W,
            )
        assert r.status_code == 422, (name, method, r.status_code, r.text[:300])
        assert r.json()["field"] == "tags"
    assert _snapshot(client) == before
    assert client.get("/v1/submaps/poison-1").status_code == 404
    _reads_work(client)


@pytest.mark.parametrize(
    ("field", "value"),
    [("run", "r\x00un"), ("run", "a\x1bb"), ("timestamp", "1\n2"), ("timestamp", "\x7f")],
)
def test_control_characters_in_text_fields_are_refused(client, field: str, value: str) -> None:
    before = _snapshot(client)
    r = _post(client, "poison-2", **{field: value})
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
    assert _snapshot(client) == before


def test_a_legacy_poisoned_row_is_still_readable(client: TestClient) -> None:
    """Rows written before validation existed render with U+FFFD instead of failing reads."""
    r = _post(client, "legacy-1", tags='{"k": "ok"}', run="legacy")
    assert r.status_code == 201, r.text
    catalog = client.app.state.pipeline.index.catalog
    with catalog._write() as cur:  # what an older build let through
        cur.execute(
            "UPDATE submaps SET tags = ? WHERE id = 'legacy-1'", (json.dumps({"\udfff": "\ud800"}),)
        )
    got = client.get("/v1/submaps/legacy-1")
    assert got.status_code == 200, got.text
    assert got.json()["tags"] == {"\ufffd": "\ufffd"}
    _reads_work(client)
    assert client.delete("/v1/submaps/legacy-1", headers=W).status_code == 204


@settings(
    max_examples=fuzz_examples(40),
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(tags=TAGS, run=st.none() | TEXT)
def test_no_accepted_write_makes_a_later_read_fail(client: TestClient, tags, run) -> None:
    COUNTS["poison writes"] += 1
    form = {"tags": json.dumps(tags)}  # ensure_ascii: surrogates travel as \ud800 escapes
    if run is not None:
        try:
            run.encode("utf-8")
        except UnicodeEncodeError:
            run = run.encode("utf-8", "surrogatepass").decode("latin-1")  # what bytes can carry
        form["run"] = run
    before = _snapshot(client)
    r = _post(client, "prop-1", **form)
    assert r.status_code in (201, 422), (r.status_code, r.text[:300])
    if r.status_code == 422:
        assert _snapshot(client) == before
    else:
        assert r.json()["submap"]["tags"] == tags
    _reads_work(client)
    if r.status_code == 201:
        assert client.delete("/v1/submaps/prop-1", headers=W).status_code == 204
