"""The demo map `make serve` builds (service/demo.py) with the shipped demo model: both maps are
there, the Oxford submaps carry metric clouds, an Oxford query of the other traversal verifies,
and a demo map built before verification existed gets its metric clouds on the next start.

Oxford RobotCar submaps (DH3D) from ../shared/data, CC BY-NC-SA 4.0."""

from __future__ import annotations

import sqlite3

from apihelpers import OXFORD, make_settings
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.demo import build_demo_map
from service.settings import DEMO_MODEL


def test_demo_map_verifies_an_oxford_query_and_migrates(tmp_path) -> None:
    settings = make_settings(DEMO_MODEL, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        counts = build_demo_map(pipeline)
        assert counts["oxford"] == 35 and counts["synthetic"] > 0
        assert build_demo_map(pipeline) == {}  # a no-op once built
        q = OXFORD / "2015-11-13-10-28-08" / "111.bin"  # 1.38 m from March's 104.bin
        files = {"file": ("111.bin", q.read_bytes(), "application/octet-stream")}
        body = c.post("/v1/query", data={"format": "xyz32-bin", "top_k": 3}, files=files).json()
        assert body["verification"]["status"] == "verified", body["verification"]
        first = body["matches"][0]
        assert first["submap"]["id"] == "oxford_2015-03-10-14-18-10_104"
        assert first["verified"] and body["confidence"] >= 0.45
    # a demo map from before schema 2: no metric clouds
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")
    db.execute("UPDATE clouds SET metric = NULL")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        pipeline = c.app.state.pipeline
        assert build_demo_map(pipeline) == {"oxford": 35}
        body = c.post("/v1/query", data={"format": "xyz32-bin", "top_k": 1}, files=files).json()
        assert body["matches"][0]["verified"] is True
