"""The routes behind the web page: a submap's stored cloud, the page and its settings,
the example clouds, and /docs + /redoc from local assets. The page itself runs in Chromium in
tests/ui/.

Oxford RobotCar submaps (DH3D) from ../shared/data, CC BY-NC-SA 4.0."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from apihelpers import OXFORD, READ_KEY, W, make_settings, pnv_bytes, prepared_cloud
from fastapi.testclient import TestClient
from pydantic import SecretStr
from scipy.spatial import cKDTree

from service.api.app import create_app
from service.demo import query_examples
from service.index.catalog.clouds import METRIC_STEP_M, PREPARED_STEP
from service.pointcloud.formats import FORMATS, read_path


def _ingest(client, sid: str, name: str, data: bytes, fmt: str) -> None:
    files = {"file": (name, data, "application/octet-stream")}
    r = client.post("/v1/submaps", data={"id": sid, "format": fmt}, files=files, headers=W)
    assert r.status_code == 201, r.text


def test_cloud_of_a_prepared_submap_is_the_stored_cloud(client: TestClient) -> None:
    _ingest(client, "p1", "p1.bin", pnv_bytes(3), "pnv-bin")
    want = prepared_cloud(3)
    body = client.get("/v1/submaps/p1/cloud").json()
    assert body["id"] == "p1" and body["frame"] == "normalised" and body["count"] == len(want)
    # stored on the format's grid (service/index/catalog/clouds.py), point by point
    np.testing.assert_allclose(np.asarray(body["points"]), want, rtol=0, atol=PREPARED_STEP / 2)
    r = client.get("/v1/submaps/p1/cloud", params={"format": "npy"})
    assert r.status_code == 200 and r.headers["content-type"] == "application/x-npy"
    got = np.load(io.BytesIO(r.content), allow_pickle=False)
    assert got.dtype == np.float32 and got.shape == (4096, 3)
    np.testing.assert_array_equal(got, np.asarray(body["points"], np.float32))
    # a pass-through prepared cloud has no metric frame: auto falls back, metric is a 404
    assert client.get("/v1/submaps/p1/cloud?frame=auto").json()["frame"] == "normalised"
    r = client.get("/v1/submaps/p1/cloud?frame=metric")
    assert r.status_code == 404 and r.json()["field"] == "frame", r.text


def test_cloud_of_a_raw_scan_in_metres(client: TestClient) -> None:
    path = OXFORD / "2015-03-10-14-18-10" / "104.bin"
    _ingest(client, "ox104", "104.bin", path.read_bytes(), "xyz32-bin")
    metric = client.get("/v1/submaps/ox104/cloud?frame=metric").json()
    assert metric["frame"] == "metric" and metric["count"] > 0
    pts = np.asarray(metric["points"], np.float32)
    # the kept points of the upload, in its own frame: every one is a point of the file, on the
    # stored 2 mm grid
    raw = read_path(path, "xyz32-bin").xyz.astype(np.float64)
    nearest, _ = cKDTree(raw).query(pts, k=1)
    assert nearest.max() <= METRIC_STEP_M / 2 * np.sqrt(3) + 1e-5
    assert np.abs(pts).max() > 5  # metres, not the normalised [-1, 1] cloud
    assert client.get("/v1/submaps/ox104/cloud?frame=auto").json()["frame"] == "metric"
    normalised = client.get("/v1/submaps/ox104/cloud").json()
    assert normalised["frame"] == "normalised" and np.abs(normalised["points"]).max() <= 1.0


def test_a_damaged_stored_cloud_is_a_clear_409_never_a_500(client: TestClient, settings) -> None:
    import sqlite3

    path = OXFORD / "2015-03-10-14-18-10" / "104.bin"
    _ingest(client, "ox104", "104.bin", path.read_bytes(), "xyz32-bin")
    db = sqlite3.connect(settings.index.data_dir / "catalog.sqlite3")
    with db:  # damage both blobs on disk, as a bad sector would
        db.execute("UPDATE clouds SET cloud = substr(cloud, 1, 100), metric = x'00'")
    db.close()
    for frame in ("normalised", "metric", "auto"):
        r = client.get(f"/v1/submaps/ox104/cloud?frame={frame}")
        assert r.status_code in (404, 409), r.text
        if frame != "metric":  # metric: verification's read leaves it out, so none is found
            assert r.status_code == 409 and r.json()["type"] == "corrupt-cloud", r.text
            assert "ox104" in r.json()["detail"]
    r = client.post(  # verification reads the damaged metric cloud: answered, not a 500
        "/v1/query", files={"file": ("104.bin", path.read_bytes(), "application/octet-stream")},
        data={"format": "xyz32-bin", "verify": "on"},
    )  # fmt: skip
    assert r.status_code == 200, r.text


def test_cloud_errors(tiny_model, tmp_path) -> None:
    settings = make_settings(tiny_model, tmp_path / "data")
    settings.index.store_clouds = False
    settings.auth.read_keys = [SecretStr(READ_KEY)]
    with TestClient(create_app(settings)) as c:
        _ingest(c, "bare", "b.bin", pnv_bytes(1), "pnv-bin")
        assert c.get("/v1/submaps/bare/cloud").status_code == 401  # reads need the read key
        r = c.get("/v1/submaps/bare/cloud", headers={"X-API-Key": READ_KEY})
        assert r.status_code == 404 and "no stored normalised cloud" in r.json()["detail"]
        r = c.get("/v1/submaps/nope/cloud", headers={"X-API-Key": READ_KEY})
        assert r.status_code == 404 and r.json()["type"] == "not-found"
        r = c.get("/v1/submaps/bare/cloud?frame=polar", headers={"X-API-Key": READ_KEY})
        assert r.status_code == 422
        r = c.get("/v1/submaps/bare/cloud?format=csv", headers={"X-API-Key": READ_KEY})
        assert r.status_code == 422


@pytest.mark.parametrize("path", ["/", "/ui"])
def test_page_is_served_with_a_strict_policy(client: TestClient, path: str) -> None:
    r = client.get(path)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    csp = r.headers["content-security-policy"]
    assert "default-src 'self'" in csp and "connect-src 'self'" in csp
    # every asset the page names is local and served
    for url in re.findall(r'(?:src|href)="([^"]+)"', r.text):
        if url.startswith("data:"):
            continue
        assert url.startswith("/"), url
        if url.startswith("/ui/static/"):
            assert client.get(url).status_code == 200, url
    js_type = client.get("/ui/static/app.js").headers["content-type"]
    assert js_type.startswith(("text/javascript", "application/javascript"))


def test_page_routes_stay_out_of_the_api_document(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    assert "/v1/submaps/{submap_id}/cloud" in paths
    assert not [p for p in paths if p == "/" or p.startswith(("/ui", "/docs", "/redoc"))]


def test_config_lists_the_examples_and_serves_only_those(tiny_model, tmp_path) -> None:
    settings = make_settings(tiny_model, tmp_path / "data")
    settings.auth.read_keys = [SecretStr(READ_KEY)]
    with TestClient(create_app(settings)) as c:
        config = c.get("/ui/config.json").json()  # open: the page needs it before any key
        assert config["read_key_required"] is True
        assert config["formats"] == list(FORMATS)
        names = [e["name"] for e in config["examples"]]
        assert names == [e.name for e in query_examples()]
        assert "synthetic/run_04_1600345768178411.bin" in names
        assert "oxford/2015-11-13-10-28-08/111.bin" in names
        # the page scopes queries to a map: the unscoped routes' map and each example's
        assert config["default_map"] == c.app.state.settings.api.default_map
        maps = {e["name"].split("/")[0]: e["map"] for e in config["examples"]}
        assert maps == {"synthetic": "town", "oxford": "oxford"}
        first = config["examples"][0]
        got = c.get(first["url"])
        assert got.status_code == 200
        assert got.content == (query_examples()[0].path).read_bytes()
        for bad in ("nope.bin", "synthetic/../model.onnx", "..%2Fmodel.onnx", "/etc/passwd"):
            assert c.get(f"/ui/examples/{bad}").status_code == 404, bad


def test_docs_load_only_local_assets(client: TestClient) -> None:
    for page, assets in (
        ("/docs", ("swagger-ui-bundle.js", "swagger-ui.css")),
        ("/redoc", ("redoc.offline.js",)),
    ):
        html = client.get(page).text
        assert not re.findall(r"https?://", html), (page, re.findall(r"https?://\S+", html))
        for asset in assets:
            assert f"/docs-static/{asset}" in html
            assert client.get(f"/docs-static/{asset}").status_code == 200
    assert '"validatorUrl": null' in client.get("/docs").text
    redoc = client.get("/docs-static/redoc.offline.js")
    assert redoc.headers["content-type"].startswith("text/javascript")
    assert b"cdn.redoc.ly" not in redoc.content and len(redoc.content) > 500_000
    assert client.get("/docs/oauth2-redirect").status_code == 200
