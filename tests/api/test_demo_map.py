"""The demo maps `make serve` builds (service/demo.py) with the shipped demo model: `town` and
`oxford` are two named maps, so a position prior on `oxford` never returns a synthetic submap;
the Oxford submaps carry metric clouds and an Oxford query of the other traversal verifies; a
data dir built the old way (both in `default`, a `map` tag apart) is moved over once; a demo map
built before verification existed gets its metric clouds on the next start.

Oxford RobotCar submaps (DH3D) from ../shared/data, CC BY-NC-SA 4.0."""

from __future__ import annotations

import csv
import sqlite3

import pytest
from apihelpers import OXFORD, make_settings
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.demo import DEMO_DEFAULT_MAP, OXFORD_QUERY_RUN, build_demo_map
from service.settings import DEMO_MODEL

pytestmark = pytest.mark.skipif(not OXFORD.is_dir(), reason="shared Oxford data not present")


def _oxford_queries() -> list[dict[str, str]]:
    with open(OXFORD / "locations.csv", newline="") as fh:
        return [r for r in csv.DictReader(fh) if r["run"] == OXFORD_QUERY_RUN]


def _query(c: TestClient, path: str, row: dict[str, str], **form) -> dict:
    q = OXFORD / row["file"]
    files = {"file": (q.name, q.read_bytes(), "application/octet-stream")}
    r = c.post(path, data={"format": "xyz32-bin", **form}, files=files)
    assert r.status_code == 200, r.text
    return r.json()


def test_demo_is_two_maps_and_a_prior_on_oxford_never_returns_the_town(tmp_path) -> None:
    settings = make_settings(DEMO_MODEL, tmp_path / "data", default_map=DEMO_DEFAULT_MAP)
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        counts = build_demo_map(pipeline)
        assert counts == {"town": 132, "oxford": 35}
        assert build_demo_map(pipeline) == {}  # a no-op once built
        maps = {m["name"]: m for m in c.get("/v1/maps").json()["items"]}
        assert {k: m["count"] for k, m in maps.items()} == {"default": 0, "oxford": 35, "town": 132}
        assert "CC BY-NC-SA 4.0" in maps["oxford"]["description"]
        # the routes without /v1/maps/{map} serve oxford in the demo
        listed = c.get("/v1/submaps", params={"limit": 1000}).json()
        assert listed["total"] == 35 and all(s["map"] == "oxford" for s in listed["items"])
        assert all("map" not in s["tags"] for s in listed["items"])
        rows = _oxford_queries()
        assert len(rows) == 34
        # a 1.5 km prior around each November query covers the whole synthetic town, which lies
        # in the same metric frame; on oxford (and the unscoped routes) it stays in Oxford
        prior = {"radius_m": 1500, "top_k": 10, "verify": "off"}
        for row in rows:
            at = {"northing": row["northing"], "easting": row["easting"], **prior}
            for path in ("/v1/maps/oxford/query", "/v1/query"):
                body = _query(c, path, row, **at)
                got = [m["submap"] for m in body["matches"]]
                assert len(got) == 10, (path, row["file"])
                assert all(s["map"] == "oxford" for s in got), (path, row["file"])
                assert all(s["id"].startswith("oxford_") for s in got), (path, row["file"])
        # the control: the same prior on the town map answers from the town
        at = {"northing": rows[0]["northing"], "easting": rows[0]["easting"], **prior}
        town = _query(c, "/v1/maps/town/query", rows[0], **at)
        assert [m["submap"]["map"] for m in town["matches"]] == ["town"] * 10
        # the demo's map cannot be deleted while the unscoped routes serve it
        r = c.delete("/v1/maps/oxford", headers={"X-API-Key": "test-write-key"})
        assert r.status_code == 409 and "PCAN_API__DEFAULT_MAP" in r.json()["detail"]


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
def test_an_old_one_map_demo_is_moved_once_and_still_verifies(tmp_path) -> None:
    settings = make_settings(DEMO_MODEL, tmp_path / "data", default_map=DEMO_DEFAULT_MAP)
    q111 = next(r for r in _oxford_queries() if r["file"].endswith("/111.bin"))
    with TestClient(create_app(settings)) as c:
        build_demo_map(c.app.state.pipeline)
    # the layout of the one-map demo: everything in `default`, a `map` tag apart
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")
    db.execute(
        "UPDATE submaps SET tags = json_set(tags, '$.map', "
        "CASE map WHEN 'town' THEN 'synthetic' ELSE 'oxford' END), map = 'default'"
    )
    db.execute("DELETE FROM maps WHERE name IN ('town', 'oxford')")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        assert build_demo_map(pipeline) == {"moved_town": 132, "moved_oxford": 35}
        assert build_demo_map(pipeline) == {}  # once
        maps = {m["name"]: m["count"] for m in c.get("/v1/maps").json()["items"]}
        assert maps == {"default": 0, "oxford": 35, "town": 132}
        rec = pipeline.index.get("oxford_2015-03-10-14-18-10_104")
        assert rec.map == "oxford" and rec.tags == {}
        body = _query(c, "/v1/maps/oxford/query", q111, top_k=3)  # 1.38 m from March's 104
        assert body["verification"]["status"] == "verified", body["verification"]
        first = body["matches"][0]
        assert first["submap"]["id"] == "oxford_2015-03-10-14-18-10_104"
        assert first["verified"] and body["confidence"] >= 0.45
        assert pipeline.index.stats()["size"] == 167  # the vectors followed the change log
    # a demo map from before schema 2: no metric clouds
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")
    db.execute("UPDATE clouds SET metric = NULL")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        assert build_demo_map(pipeline) == {"oxford": 35}
        body = _query(c, "/v1/query", q111, top_k=1)
        assert body["matches"][0]["verified"] is True


def test_the_demo_maps_say_their_frames(tmp_path) -> None:
    """The town is placed in Oxford's UTM 30N frame, beside it: an ingest checks a source
    against the map's frame and extent."""
    from service.demo import MAP_FRAMES, OXFORD, TOWN, ensure_demo_maps
    from service.index.map_index import MapIndex

    idx = MapIndex(tmp_path / "data", dim=8, model_sha="a" * 64)
    try:
        ensure_demo_maps(idx)
        assert {m["name"]: m["frame"] for m in idx.maps()} == {
            "default": "unspecified",
            TOWN: "utm:30N",
            OXFORD: "utm:30N",
        }
        assert MAP_FRAMES[OXFORD] == idx.describe_map(OXFORD)["frame"]
    finally:
        idx.close()
