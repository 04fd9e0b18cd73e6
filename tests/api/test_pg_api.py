"""The HTTP API on a PostgreSQL catalog: same answers as on SQLite; a database outage answers
503 storage-unavailable (never 500), readiness fails meanwhile, and all recovers after it; a
replica started while the database is down becomes ready once it is back."""

from __future__ import annotations

import time
from pathlib import Path

from apihelpers import W, make_settings, pnv_bytes
from fastapi.testclient import TestClient

from pghelpers import outage
from service.api.app import create_app


def post(c: TestClient, sid: str, seed: int):
    files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
    return c.post("/v1/submaps", data={"id": sid, "format": "pnv-bin"}, files=files, headers=W)


def test_api_on_postgres_outage_and_recovery(tiny_model: Path, tmp_path: Path, pg_url: str):
    s = make_settings(tiny_model, tmp_path / "data")
    s.catalog.url, s.catalog.timeout_s, s.catalog.poll_s = pg_url, 1.0, 0.2
    with TestClient(create_app(s)) as c:
        assert post(c, "a", 1).status_code == 201
        assert post(c, "a", 1).status_code == 409
        info = c.get("/v1/info").json()
        assert info["index"]["catalog"] == "postgresql" and info["index"]["size"] == 1
        assert info["index"]["applied_generation"] == info["index"]["generation"] > 0
        with outage(pg_url):
            r = post(c, "b", 2)
            assert r.status_code == 503 and r.json()["type"] == "storage-unavailable", r.text
            r = c.get("/v1/submaps/a")
            assert r.status_code == 503 and r.json()["type"] == "storage-unavailable", r.text
            # regression: no data route can work, so readiness fails (it said degraded)
            ready = c.get("/readyz")
            assert ready.status_code == 503 and ready.json()["status"] == "not-ready", ready.text
            assert "catalog cannot be read" in ready.json()["detail"]
        assert post(c, "b", 2).status_code == 201
        assert c.get("/v1/submaps/a").status_code == 200
        body = c.get("/v1/submaps").json()
        assert body["total"] == 2 and {i["id"] for i in body["items"]} == {"a", "b"}
        files = {"file": ("q.bin", pnv_bytes(2), "application/octet-stream")}
        top = c.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files).json()
        assert top["matches"][0]["submap"]["id"] == "b" and top["matches"][0]["distance"] < 1e-3
        # the change-log poll recovers by itself too (its next poll after the outage)
        deadline = time.monotonic() + 15
        while (ready := c.get("/readyz").json())["status"] != "ready":
            assert time.monotonic() < deadline, ready
            time.sleep(0.1)


def test_a_replica_started_while_postgres_is_down_becomes_ready_when_it_is_back(
    tiny_model: Path, tmp_path: Path, pg_url: str
) -> None:
    """Regression: started during an outage, the replica stayed not-ready for good."""
    import service.api.app as app_module

    s = make_settings(tiny_model, tmp_path / "data")
    s.catalog.url, s.catalog.timeout_s, s.catalog.poll_s = pg_url, 1.0, 0.2
    saved = app_module.OPEN_RETRY_S
    app_module.OPEN_RETRY_S = (0.2, 0.5)
    try:
        with outage(pg_url):
            client = TestClient(create_app(s))
            client.__enter__()
            try:
                r = client.get("/readyz")
                assert r.status_code == 503 and "storage-unavailable" in r.json()["detail"]
                assert client.get("/healthz").status_code == 200
            except BaseException:
                client.__exit__(None, None, None)
                raise
        try:
            deadline = time.monotonic() + 30
            while client.get("/readyz").status_code != 200:
                assert time.monotonic() < deadline, client.get("/readyz").json()
                time.sleep(0.2)
            assert post(client, "a", 1).status_code == 201
        finally:
            client.__exit__(None, None, None)
    finally:
        app_module.OPEN_RETRY_S = saved
