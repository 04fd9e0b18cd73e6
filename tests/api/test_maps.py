"""Named maps: create / list / describe / delete, map-scoped ingest, get, list, query
and delete by filter, ids unique across maps, the default map behind the old routes.

Oxford RobotCar submaps (DH3D) from ../shared/data, CC BY-NC-SA 4.0."""

from __future__ import annotations

import pytest
from apihelpers import OXFORD, W, pnv_bytes
from fastapi.testclient import TestClient

MARCH, NOV = "2015-03-10-14-18-10", "2015-11-13-10-28-08"


def _ox_file(name: str):
    return (name.split("/")[-1], (OXFORD / name).read_bytes(), "application/octet-stream")


def _put(client, map_name, sid, file, fmt, **form):
    data = {"id": sid, "format": fmt, **form}
    return client.post(f"/v1/maps/{map_name}/submaps", data=data, files={"file": file}, headers=W)


@pytest.fixture
def two_maps(client: TestClient) -> TestClient:
    for name in ("oxford", "town"):
        r = client.post("/v1/maps", json={"name": name, "description": f"the {name}"}, headers=W)
        assert r.status_code == 201, r.text
    for i, idx in enumerate(("104", "22", "51")):
        r = _put(client, "oxford", f"ox-{idx}", _ox_file(f"{MARCH}/{idx}.bin"), "xyz32-bin",
                 run=MARCH, northing=100.0 * i, easting=0.0, timestamp=f"2015-03-10T14:{i:02d}",
                 tags=f'{{"source": "robotcar", "n": "{i}"}}')  # fmt: skip
        assert r.status_code == 201, r.text
    for i in range(3):
        file = (f"t{i}.bin", pnv_bytes(i), "application/octet-stream")
        r = _put(client, "town", f"town-{i}", file, "pnv-bin", run="run_00" if i < 2 else "run_01")
        assert r.status_code == 201, r.text
    return client


def test_maps_are_created_listed_described(two_maps: TestClient) -> None:
    c = two_maps
    items = {m["name"]: m for m in c.get("/v1/maps").json()["items"]}
    assert {k: v["count"] for k, v in items.items()} == {"default": 0, "oxford": 3, "town": 3}
    d = c.get("/v1/maps/oxford").json()
    assert d["count"] == 3 and d["runs"] == {MARCH: 3} and d["description"] == "the oxford"
    assert d["bbox"] == {"northing": [0.0, 200.0], "easting": [0.0, 0.0]}
    assert len(d["model_shas"]) == 1
    assert c.post("/v1/maps", json={"name": "town"}, headers=W).status_code == 409
    for bad in ("Town", "a b", "", "x" * 65, "-x"):
        assert c.post("/v1/maps", json={"name": bad}, headers=W).status_code == 422, bad
    assert c.get("/v1/maps/nowhere").status_code == 404
    assert c.post("/v1/maps", json={"name": "x"}).status_code == 401  # writes need a key


def test_routes_are_scoped_to_their_map(two_maps: TestClient) -> None:
    c = two_maps
    assert c.get("/v1/maps/oxford/submaps/ox-104").json()["map"] == "oxford"
    assert c.get("/v1/maps/town/submaps/ox-104").status_code == 404
    assert c.get("/v1/submaps").json()["total"] == 0  # the old routes: the default map
    assert c.get("/v1/maps/nowhere/submaps").status_code == 404
    # ids are unique across maps
    r = _put(c, "town", "ox-104", ("t.bin", pnv_bytes(9), "application/octet-stream"), "pnv-bin")
    assert r.status_code == 409 and "oxford" in r.json()["detail"]
    # a query of one map only ever answers that map's submaps
    q = {"file": _ox_file(f"{NOV}/111.bin")}
    body = c.post("/v1/maps/oxford/query", data={"format": "xyz32-bin", "top_k": 5}, files=q)
    ids = [m["submap"]["id"] for m in body.json()["matches"]]
    assert ids[0] == "ox-104" and set(ids) <= {"ox-104", "ox-22", "ox-51"}
    assert body.json()["matches"][0]["verified"] is True
    q = {"file": _ox_file(f"{NOV}/111.bin")}
    town = c.post("/v1/maps/town/query", data={"format": "xyz32-bin", "top_k": 5}, files=q).json()
    assert {m["submap"]["map"] for m in town["matches"]} == {"town"}
    q = {"file": _ox_file(f"{NOV}/111.bin")}
    assert c.post("/v1/query", data={"format": "xyz32-bin"}, files=q).json()["matches"] == []
    raw = c.post(
        "/v1/maps/town/query/raw?format=pnv-bin&top_k=2", content=pnv_bytes(1),
        headers={"Content-Type": "application/octet-stream"},
    )  # fmt: skip
    assert raw.status_code == 200 and raw.json()["matches"][0]["submap"]["id"] == "town-1"


def test_filters_on_list_and_query(two_maps: TestClient) -> None:
    c = two_maps
    assert c.get("/v1/maps/town/submaps?run=run_00").json()["total"] == 2
    assert c.get("/v1/maps/oxford/submaps?tag=n:1").json()["items"][0]["id"] == "ox-22"
    assert c.get("/v1/maps/oxford/submaps?tag=n:1&tag=source:robotcar").json()["total"] == 1
    assert c.get("/v1/maps/oxford/submaps?tag=n:1&tag=source:x").json()["total"] == 0
    assert c.get("/v1/maps/oxford/submaps?tag=nocolon").status_code == 422
    page = c.get("/v1/maps/oxford/submaps?time_from=2015-03-10T14:01&time_to=2015-03-10T14:02")
    assert [s["id"] for s in page.json()["items"]] == ["ox-22", "ox-51"]
    q = {"file": _ox_file(f"{NOV}/111.bin")}
    body = c.post(
        "/v1/maps/oxford/query", data={"format": "xyz32-bin", "tag": ["n:2"]}, files=q
    ).json()
    assert [m["submap"]["id"] for m in body["matches"]] == ["ox-51"]
    q = {"file": ("t.bin", pnv_bytes(0), "application/octet-stream")}
    body = c.post("/v1/maps/town/query", data={"format": "pnv-bin", "run": "run_01"}, files=q)
    assert [m["submap"]["id"] for m in body.json()["matches"]] == ["town-2"]


def test_delete_by_filter_and_delete_map(two_maps: TestClient) -> None:
    c = two_maps
    assert c.delete("/v1/maps/town/submaps", headers=W).status_code == 422  # no filter
    r = c.delete("/v1/maps/town/submaps?run=run_00", headers=W)
    assert r.status_code == 200 and r.json() == {"deleted": 2}
    assert [s["id"] for s in c.get("/v1/maps/town/submaps").json()["items"]] == ["town-2"]
    assert c.get("/v1/maps/oxford").json()["count"] == 3  # other maps untouched
    q = {"file": ("t.bin", pnv_bytes(0), "application/octet-stream")}
    body = c.post("/v1/maps/town/query", data={"format": "pnv-bin"}, files=q).json()
    assert [m["submap"]["id"] for m in body["matches"]] == ["town-2"]  # gone from the index too
    assert c.delete("/v1/maps/town/submaps?all=true", headers=W).json() == {"deleted": 1}
    assert c.delete("/v1/maps/oxford", headers=W).status_code == 204
    assert c.get("/v1/maps/oxford").status_code == 404
    assert c.get("/v1/maps/oxford/submaps").status_code == 404
    assert c.delete("/v1/maps/default", headers=W).status_code == 409
    names = [m["name"] for m in c.get("/v1/maps").json()["items"]]
    assert names == ["default", "town"]
    # the freed id can be used again, in another map
    r = _put(c, "town", "ox-104", ("t.bin", pnv_bytes(9), "application/octet-stream"), "pnv-bin")
    assert r.status_code == 201


def test_a_schema_2_catalog_is_migrated_into_the_default_map(tiny_model, tmp_path) -> None:
    import sqlite3

    from apihelpers import make_settings

    from service.api.app import create_app

    settings = make_settings(tiny_model, tmp_path / "data")
    file = ("a.bin", pnv_bytes(1), "application/octet-stream")
    with TestClient(create_app(settings)) as c:
        assert _put(c, "default", "a", file, "pnv-bin").status_code == 201
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")  # as schema 2 wrote it
    db.execute("DROP INDEX submaps_map_run")
    db.execute("ALTER TABLE submaps DROP COLUMN map")
    db.execute("DROP TABLE maps")
    db.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        assert c.get("/v1/submaps/a").json()["map"] == "default"
        assert [m["name"] for m in c.get("/v1/maps").json()["items"]] == ["default"]
        q = {"file": ("q.bin", pnv_bytes(1), "application/octet-stream")}
        body = c.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=q).json()
        assert body["matches"][0]["submap"]["id"] == "a"


def test_a_map_name_with_a_final_newline_is_refused_and_nothing_is_stored(client) -> None:
    """Regression: ``re.match`` with ``$`` took "x\\n"; the map was committed, then the
    response died on the newline in Location, and the map could be neither read nor deleted."""
    for name in ("x\n", "x\r\n", "x\t", " x", "x "):
        r = client.post("/v1/maps", json={"name": name}, headers=W)
        assert r.status_code == 422, (name, r.text)
    assert "x\n" not in [m["name"] for m in client.get("/v1/maps").json()["items"]]
    r = _put(client, "default", "s\n", ("a.bin", pnv_bytes(1), "application/octet-stream"),
             "pnv-bin")  # fmt: skip
    assert r.status_code == 422  # a submap id, the same rule
    r = client.get("/v1/submaps", headers={"X-Request-ID": "abc"})
    assert r.status_code == 200


def test_a_stored_map_name_the_service_refuses_is_renamed_at_start(tiny_model, tmp_path) -> None:
    """A catalog written before the fix holds "x\\n": the next start moves it, with its submaps,
    to "x-renamed", where it can be read and deleted."""
    import sqlite3

    from apihelpers import make_settings

    from service.api.app import create_app

    settings = make_settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        assert c.post("/v1/maps", json={"name": "x", "description": "d"}, headers=W).status_code
        file = ("a.bin", pnv_bytes(1), "application/octet-stream")
        assert _put(c, "x", "a", file, "pnv-bin").status_code == 201
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")  # as the old check let it be
    db.execute("INSERT INTO maps (name, description, created_at) VALUES ('x' || char(10), 'd', 0)")
    db.execute("UPDATE submaps SET map = 'x' || char(10)")
    db.execute("DELETE FROM maps WHERE name = 'x'")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        names = [m["name"] for m in c.get("/v1/maps").json()["items"]]
        assert "x-renamed" in names and not any("\n" in n for n in names)
        assert c.get("/v1/maps/x-renamed/submaps/a").json()["map"] == "x-renamed"
        q = {"file": ("q.bin", pnv_bytes(1), "application/octet-stream")}
        body = c.post("/v1/maps/x-renamed/query", data={"format": "pnv-bin", "top_k": 1}, files=q)
        assert body.json()["matches"][0]["submap"]["id"] == "a"  # the vector index followed
        assert c.delete("/v1/maps/x-renamed", headers=W).status_code in (200, 204)


def test_empty_or_unbounded_filters_never_pass_the_delete_all_guard(two_maps) -> None:
    """Regression: ``time_from=`` (empty) deleted 4 of 5 submaps without all=true, and
    ``radius_m=1e308`` did the same."""
    c = two_maps
    for q in ("time_from=", "time_to=", "run=", "time_from=&time_to="):
        r = c.delete(f"/v1/maps/oxford/submaps?{q}", headers=W)
        assert r.status_code == 422 and "all" in r.text, (q, r.text)
    for q in ("northing=0&easting=0&radius_m=1e308", "northing=1e308&easting=0&radius_m=5"):
        r = c.delete(f"/v1/maps/oxford/submaps?{q}", headers=W)
        assert r.status_code == 422, (q, r.text)
        assert c.get(f"/v1/maps/oxford/submaps?{q}").status_code == 422
    assert c.get("/v1/maps/oxford").json()["count"] == 3  # nothing went
    # an empty value lists as if not given
    assert len(c.get("/v1/maps/oxford/submaps?time_from=").json()["items"]) == 3
    # a query's position prior is bounded alike
    q = {"file": ("t.bin", pnv_bytes(0), "application/octet-stream")}
    data = {"format": "pnv-bin", "northing": "1e308", "easting": "0", "radius_m": "10"}
    assert c.post("/v1/maps/town/query", data=data, files=q).status_code == 422


def test_tag_filters_are_capped_alike_on_every_route(two_maps) -> None:
    """Regression: 1000 tag filters answered 500 on SQLite ("Expression tree is too
    large") where PostgreSQL answered 200; now a documented cap, 422 everywhere."""
    from service.index.catalog import MAX_TAG_FILTERS

    c = two_maps
    many = "&".join(f"tag=k{i}:v" for i in range(1000))
    at_cap = "&".join(f"tag=k{i}:v" for i in range(MAX_TAG_FILTERS))
    r = c.get(f"/v1/maps/oxford/submaps?{many}")
    assert r.status_code == 422 and str(MAX_TAG_FILTERS) in r.text
    assert c.delete(f"/v1/maps/oxford/submaps?{many}", headers=W).status_code == 422
    q = {"file": ("t.bin", pnv_bytes(0), "application/octet-stream")}
    tags = [f"k{i}:v" for i in range(100)]
    r = c.post("/v1/maps/town/query", data={"format": "pnv-bin", "tag": tags}, files=q)
    assert r.status_code == 422 and str(MAX_TAG_FILTERS) in r.text
    tags = [f"k{i}:v" for i in range(1000)]  # the form parser's own limit: 1000 fields
    r = c.post("/v1/maps/town/query", data={"format": "pnv-bin", "tag": tags}, files=q)
    assert r.status_code in (400, 422)
    r = c.get(f"/v1/maps/oxford/submaps?{at_cap}")
    assert r.status_code == 200 and r.json()["items"] == []  # no submap has all 32 tags
    assert c.get("/v1/maps/oxford").json()["count"] == 3


def test_a_tag_key_with_a_colon_is_refused(client) -> None:
    """Regression: a key with ':' could never be filtered (filters split key:value at
    the first colon), so it is refused at the write; a colon in a value still filters."""
    file = ("a.bin", pnv_bytes(1), "application/octet-stream")
    r = _put(client, "default", "a", file, "pnv-bin", tags='{"ns:key": "v"}')
    assert r.status_code == 422 and "':'" in r.text
    assert client.get("/v1/submaps/a").status_code == 404
    r = _put(client, "default", "b", file, "pnv-bin", tags='{"key": "v:w"}')
    assert r.status_code == 201
    items = client.get("/v1/submaps?tag=key:v:w").json()["items"]
    assert [s["id"] for s in items] == ["b"]


def test_the_map_list_pages(two_maps) -> None:
    """Regression: 1000 maps made one 378 kB answer; the list now pages."""
    c = two_maps
    for i in range(5):
        assert c.post("/v1/maps", json={"name": f"m{i}"}, headers=W).status_code == 201
    full = c.get("/v1/maps").json()
    assert full["total"] == 8 and len(full["items"]) == 8  # default, oxford, town, m0-m4
    names = [m["name"] for m in full["items"]]
    page = c.get("/v1/maps?limit=3&offset=2").json()
    assert [m["name"] for m in page["items"]] == names[2:5] and page["total"] == 8
    assert c.get("/v1/maps?limit=1001").status_code == 422
    assert c.get("/v1/maps?offset=-1").status_code == 422
