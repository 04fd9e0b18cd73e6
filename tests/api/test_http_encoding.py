"""Cheaper answers: gzip for clients that accept it, attention as a .npy or PLY body with the JSON
answer in the X-PCAN-Answer header. Real tiny model, faiss and SQLite."""

from __future__ import annotations

import base64
import io
import json

import numpy as np
import pytest
from apihelpers import W, make_settings, pnv_bytes
from fastapi.testclient import TestClient
from plyfile import PlyData

from service.api.app import create_app
from service.pointcloud.formats import to_bytes

PLAIN = {"Accept-Encoding": "identity"}
GZIP = {"Accept-Encoding": "gzip"}


def _ingest(client, sid: str, seed: int) -> None:
    files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
    r = client.post("/v1/submaps", data={"id": sid, "format": "pnv-bin"}, files=files, headers=W)
    assert r.status_code == 201, r.text


def _query(client, seed: int, headers=None, **form):
    files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
    return client.post(
        "/v1/query", data={"format": "pnv-bin", **form}, files=files, headers=headers or PLAIN
    )


def _raw_scan(seed: int = 0, n: int = 9000) -> np.ndarray:
    """A raw scan in metres: a road, two facades and boxes (not a prepared submap)."""
    rng = np.random.default_rng(seed)
    road = np.column_stack(
        [rng.uniform(-20, 20, n // 3), rng.uniform(-20, 20, n // 3), np.full(n // 3, -1.7)]
    )
    walls = np.column_stack(
        [rng.uniform(-20, 20, n // 3), rng.choice([-8.0, 8.0], n // 3), rng.uniform(-1, 6, n // 3)]
    )
    boxes = rng.uniform([-15, -6, -1.2], [15, 6, 1.5], size=(n - 2 * (n // 3), 3))
    return np.concatenate([road, walls, boxes]).astype(np.float32)


def _answer_header(r) -> dict:
    return json.loads(base64.b64decode(r.headers["x-pcan-answer"]).decode("utf-8"))


@pytest.fixture
def mapped(client: TestClient) -> TestClient:
    for i in range(3):
        _ingest(client, f"m{i}", i)
    return client


# --- gzip -----------------------------------------------------------------------------------------
def test_json_answers_are_gzipped_only_for_clients_that_accept_it(mapped: TestClient) -> None:
    plain = _query(mapped, 1, attention="points")
    assert plain.status_code == 200 and "content-encoding" not in plain.headers
    zipped = _query(mapped, 1, headers=GZIP, attention="points")
    assert zipped.status_code == 200, zipped.text
    assert zipped.headers["content-encoding"] == "gzip"
    assert "accept-encoding" in zipped.headers["vary"].lower()
    # httpx has already inflated it: the same answer, in less than half the bytes on the wire
    assert zipped.json()["attention"] == plain.json()["attention"]
    assert zipped.json()["matches"] == plain.json()["matches"]
    assert 0 < zipped.num_bytes_downloaded < len(plain.content) / 2
    assert zipped.headers["x-request-id"]


def test_small_answers_and_problems_are_not_gzipped(mapped: TestClient) -> None:
    r = mapped.get("/healthz", headers=GZIP)
    assert r.status_code == 200 and "content-encoding" not in r.headers
    bad = _query(mapped, 1, headers=GZIP, top_k=1000)
    assert bad.status_code == 422 and "content-encoding" not in bad.headers
    assert bad.headers["content-type"].startswith("application/problem+json")


def test_gzip_keeps_the_body_limit_and_the_auth_gate(tiny_model, tmp_path) -> None:
    settings = make_settings(tiny_model, tmp_path / "d", max_body_bytes=64 * 1024)
    with TestClient(create_app(settings)) as c:
        big = {"file": ("q.bin", b"\0" * (200 * 1024), "application/octet-stream")}
        r = c.post("/v1/query", data={"format": "pnv-bin"}, files=big, headers=GZIP)
        assert r.status_code == 413 and r.json()["type"] == "payload-too-large"

        def chunks():
            for _ in range(40):
                yield b"\0" * 4096

        r = c.post("/v1/query/raw?format=pnv-bin", content=chunks(), headers=GZIP)
        assert r.status_code == 413, r.text  # chunked: counted while it arrives
        files = {"file": ("a.bin", pnv_bytes(0), "application/octet-stream")}
        r = c.post("/v1/submaps", data={"id": "a", "format": "pnv-bin"}, files=files, headers=GZIP)
        assert r.status_code == 401
        assert c.get("/metrics", headers=GZIP).headers.get("content-encoding") == "gzip"


def test_gzip_can_be_turned_off(tiny_model, tmp_path) -> None:
    settings = make_settings(tiny_model, tmp_path / "d", gzip_level=0)
    with TestClient(create_app(settings)) as c:
        r = c.get("/metrics", headers=GZIP)
        assert r.status_code == 200 and "content-encoding" not in r.headers


# --- binary attention -----------------------------------------------------------------------------
def test_npy_attention_and_the_answer_header(mapped: TestClient) -> None:
    js = _query(mapped, 1, attention="points").json()
    r = _query(mapped, 1, headers=GZIP, attention="points", attention_format="npy")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/octet-stream"
    assert "content-encoding" not in r.headers  # binary floats are not gzipped
    assert r.headers["content-disposition"] == 'attachment; filename="attention.npy"'
    values = np.load(io.BytesIO(r.content), allow_pickle=False)
    assert values.dtype == np.float32 and values.shape == (4096,)
    np.testing.assert_allclose(values, js["attention"]["values"], atol=5e-6)
    answer = _answer_header(r)
    assert answer["attention"] == {
        "mode": "points",
        "count": 4096,
        "format": "npy",
        "values": None,
        "points": None,
        "input_index": None,
    }
    # everything else is the JSON answer: matches with their verification fields, model, ...
    for key in ("matches", "confidence", "verification", "model", "preprocess"):
        assert answer[key] == js[key], key
    assert set(answer["matches"][0]) >= {
        "rank",
        "distance",
        "submap",
        "verified",
        "descriptor_rank",
    }
    assert set(answer["timings_ms"]) == set(js["timings_ms"])


def test_ply_attention_of_the_kept_points(mapped: TestClient) -> None:
    js = _query(mapped, 2, attention="points").json()
    r = _query(mapped, 2, attention="points", attention_format="ply")
    assert r.status_code == 200, r.text
    v = PlyData.read(io.BytesIO(r.content))["vertex"]
    np.testing.assert_allclose(
        np.column_stack([v["x"], v["y"], v["z"]]), js["attention"]["points"], atol=5e-6
    )
    np.testing.assert_allclose(v["attention"], js["attention"]["values"], atol=5e-6)
    np.testing.assert_array_equal(v["input_index"], js["attention"]["input_index"])
    assert _answer_header(r)["attention"]["format"] == "ply"


def test_ply_attention_per_input_point_of_a_raw_scan(mapped: TestClient) -> None:
    scan = _raw_scan()
    body = to_bytes(scan, "npy")
    files = {"file": ("scan.npy", body, "application/octet-stream")}
    js = mapped.post("/v1/query", data={"attention": "input"}, files=files, headers=PLAIN)
    assert js.status_code == 200, js.text
    r = mapped.post(
        "/v1/query",
        data={"attention": "input", "attention_format": "ply", "verify": "off"},
        files=files,
        headers=PLAIN,
    )
    assert r.status_code == 200, r.text
    v = PlyData.read(io.BytesIO(r.content))["vertex"]
    np.testing.assert_array_equal(np.column_stack([v["x"], v["y"], v["z"]]), scan)  # metres
    np.testing.assert_allclose(v["attention"], js.json()["attention"]["values"], atol=5e-6)
    answer = _answer_header(r)
    assert answer["attention"]["count"] == len(scan) == answer["preprocess"]["input_points"]
    assert answer["verification"]["status"] == "off"


def test_raw_route_and_the_accept_header(mapped: TestClient) -> None:
    js = _query(mapped, 1, attention="points").json()
    r = mapped.post(
        "/v1/query/raw?format=pnv-bin&attention=points",
        content=pnv_bytes(1),
        headers={"Accept": "application/x-npy", **PLAIN},
    )
    assert r.status_code == 200, r.text
    values = np.load(io.BytesIO(r.content), allow_pickle=False)
    np.testing.assert_allclose(values, js["attention"]["values"], atol=5e-6)
    r = mapped.post(
        "/v1/query/raw?format=pnv-bin&attention=points&attention_format=json",
        content=pnv_bytes(1),
        headers={"Accept": "application/x-npy", **PLAIN},
    )
    assert r.headers["content-type"] == "application/json"  # the parameter wins
    r = mapped.post(
        "/v1/query/raw?format=pnv-bin&attention=input&attention_format=ply",
        content=pnv_bytes(1),
        headers=PLAIN,
    )
    assert r.status_code == 200 and PlyData.read(io.BytesIO(r.content))["vertex"].count == 4096


def test_binary_attention_needs_an_attention_mode(mapped: TestClient) -> None:
    r = _query(mapped, 1, attention_format="npy")
    assert r.status_code == 422 and r.json()["field"] == "attention_format"
    r = _query(mapped, 1, attention="points", attention_format="csv")
    assert r.status_code == 422
    # Accept asks for npy but there is no attention: a plain JSON answer
    r = _query(mapped, 1, headers={"Accept": "application/x-npy", **PLAIN})
    assert r.status_code == 422 and r.json()["field"] == "attention_format"
