"""The HTTP API with its vectors in Milvus Lite (PCAN_INDEX__BACKEND=milvus): the same answers as
on faiss for ingest, query (with a position prior and a run filter) and delete by filter, and a
Milvus that cannot be reached leaves the service unready with a clear reason (never a 500)."""

from __future__ import annotations

from pathlib import Path

from apihelpers import W, make_settings, pnv_bytes
from fastapi.testclient import TestClient

from service.api.app import create_app


def post(c: TestClient, sid: str, seed: int, **meta):
    files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
    data = {"id": sid, "format": "pnv-bin", **meta}
    return c.post("/v1/submaps", data=data, files=files, headers=W)


def query(c: TestClient, seed: int, **form) -> list[tuple[str, float]]:
    files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
    r = c.post("/v1/query", data={"format": "pnv-bin", "top_k": 5, **form}, files=files)
    assert r.status_code == 200, r.text
    return [(m["submap"]["id"], m["distance"]) for m in r.json()["matches"]]


def test_api_answers_the_same_on_milvus_as_on_faiss(tiny_model: Path, tmp_path: Path) -> None:
    answers = {}
    for backend in ("faiss", "milvus"):
        s = make_settings(tiny_model, tmp_path / backend)
        s.index.backend = backend
        with TestClient(create_app(s)) as c:
            for i in range(6):
                meta = {"northing": str(10.0 * i), "easting": "0", "run": f"r{i % 2}"}
                assert post(c, f"s{i}", i, **meta).status_code == 201
            info = c.get("/v1/info").json()["index"]
            assert info["backend"] == backend and info["size"] == info["count"] == 6
            got = [
                query(c, 3),
                query(c, 3, northing="0", easting="0", radius_m="25"),
                query(c, 3, run="r0"),
            ]
            r = c.delete("/v1/maps/default/submaps", params={"run": "r1"}, headers=W)
            assert r.status_code == 200, r.text
            got.append(query(c, 3))
            assert c.get("/v1/info").json()["index"]["size"] == 3
            answers[backend] = got
    for a, b in zip(answers["faiss"], answers["milvus"], strict=True):
        assert [i for i, _ in a] == [i for i, _ in b]
        # inner products agree to 1e-5; the L2 distance sqrt(2 - 2 ip) of a near-duplicate
        # amplifies float32 rounding of ip ~ 1 (1e-7 -> 4e-4), so compare d^2 / 2 = 1 - ip
        assert all(abs(x * x - y * y) / 2 < 1e-5 for (_, x), (_, y) in zip(a, b, strict=True))
    first, prior, run, after = answers["milvus"]
    assert first[0][0] == "s3" and first[0][1] < 1e-3
    assert {i for i, _ in prior} == {"s0", "s1", "s2"}
    assert {i for i, _ in run} == {"s0", "s2", "s4"}
    assert {i for i, _ in after} == {"s0", "s2", "s4"}


def test_unreachable_milvus_is_not_ready_with_a_reason(tiny_model: Path, tmp_path: Path) -> None:
    s = make_settings(tiny_model, tmp_path / "data")
    s.index.backend, s.index.milvus_uri, s.index.milvus_timeout_s = (
        "milvus",
        "http://127.0.0.1:1",
        2,
    )
    with TestClient(create_app(s)) as c:
        r = c.get("/readyz")
        assert r.status_code == 503
        assert r.json()["detail"].startswith("vector-store-unavailable:"), r.json()
        assert c.get("/healthz").status_code == 200
        files = {"file": ("q.bin", pnv_bytes(1), "application/octet-stream")}
        q = c.post("/v1/query", data={"format": "pnv-bin"}, files=files)
        assert q.status_code == 503 and q.json()["type"] == "not-ready", q.text
