"""The HTTP API end to end: real ONNX model, real faiss, real SQLite."""

from __future__ import annotations

import io
import json
import os
import tarfile
from pathlib import Path

import numpy as np
import pytest
from apihelpers import OXFORD, READ_KEY, WRITE_KEY, W, make_settings, pnv_bytes, prepared_cloud
from fastapi.testclient import TestClient
from pydantic import SecretStr

from service.api.app import create_app
from service.pointcloud.formats import to_bytes

HOSTILE = Path(__file__).resolve().parents[1] / "data" / "hostile"

# `pcan reindex` as these tests run it: ONNX Runtime, not the default auto (tests/model)
ONNXRUNTIME_ENV = {**os.environ, "PCAN_MODEL__ENGINE": "onnxruntime"}


def _ingest(client, sid: str, seed: int, northing: float = 0.0, easting: float = 0.0, **extra):
    files = {"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")}
    data = {"id": sid, "format": "pnv-bin", "northing": northing, "easting": easting, **extra}
    return client.post("/v1/submaps", data=data, files=files, headers=W)


def _query(client, seed: int, **form):
    files = {"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")}
    return client.post("/v1/query", data={"format": "pnv-bin", **form}, files=files)


def _problem(r, status: int, type_: str | None = None) -> dict:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) >= {"type", "title", "status", "detail", "field"}
    assert body["status"] == status
    if type_ is not None:
        assert body["type"] == type_, body
    return body


def test_health_ready_info(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok", "detail": None}
    assert client.get("/readyz").status_code == 200
    info = client.get("/v1/info").json()
    assert info["model"]["sha256"] and info["index"]["size"] == 0
    assert info["settings"]["auth"] == {"write_keys": 1, "read_keys": 0, "admin_keys": 0}
    assert WRITE_KEY not in json.dumps(info)


def test_ingest_then_each_query_finds_itself(client: TestClient) -> None:
    for i in range(6):
        r = _ingest(
            client, f"s{i}", seed=i, northing=100.0 * i, easting=5.0, run="r1", tags='{"k": "v"}'
        )
        assert r.status_code == 201, r.text
        body = r.json()
        assert body["submap"]["id"] == f"s{i}" and body["submap"]["tags"] == {"k": "v"}
        assert r.headers["location"] == f"/v1/submaps/s{i}"
    for i in range(6):
        r = _query(client, seed=i, top_k=3)
        assert r.status_code == 200, r.text
        ans = r.json()
        assert [m["rank"] for m in ans["matches"]] == [1, 2, 3]
        assert ans["matches"][0]["submap"]["id"] == f"s{i}"
        assert ans["matches"][0]["distance"] < 1e-3
        assert ans["matches"][1]["distance"] >= ans["matches"][0]["distance"]
        assert set(ans["timings_ms"]) >= {"decode", "preprocess", "grouping", "model", "search"}
        assert ans["preprocess"]["was_prepared"] is True
        assert ans["attention"] is None


def test_conflict_upsert_get_list_delete(client: TestClient) -> None:
    assert _ingest(client, "a", 1).status_code == 201
    _problem(_ingest(client, "a", 2), 409, "already-exists")
    files = {"file": ("a.bin", pnv_bytes(2), "application/octet-stream")}
    r = client.put("/v1/submaps/a", data={"format": "pnv-bin", "run": "r2"}, files=files, headers=W)
    assert r.status_code == 200 and r.json()["submap"]["run"] == "r2"
    assert _query(client, 2, top_k=1).json()["matches"][0]["distance"] < 1e-3
    for i in range(5):
        _ingest(client, f"b{i}", 10 + i)
    page = client.get("/v1/submaps", params={"offset": 2, "limit": 2}).json()
    assert page["total"] == 6 and len(page["items"]) == 2
    assert client.get("/v1/submaps/b0").json()["id"] == "b0"
    assert client.delete("/v1/submaps/b0", headers=W).status_code == 204
    _problem(client.get("/v1/submaps/b0"), 404, "not-found")
    _problem(client.delete("/v1/submaps/b0", headers=W), 404)
    ids = [m["submap"]["id"] for m in _query(client, 10, top_k=10).json()["matches"]]
    assert "b0" not in ids and len(ids) == 5


def test_position_prior_excludes_far_submaps(client: TestClient) -> None:
    for i in range(6):
        _ingest(client, f"p{i}", seed=i, northing=5_735_000 + 100.0 * i, easting=620_000.0)
    r = _query(
        client, seed=0, top_k=10, northing=5_735_000 + 250.0, easting=620_000.0, radius_m=120
    )
    ids = sorted(m["submap"]["id"] for m in r.json()["matches"])
    assert ids == ["p2", "p3"]
    assert all(m["distance_m"] <= 120 for m in r.json()["matches"])
    listed = client.get(
        "/v1/submaps", params={"northing": 5_735_000, "easting": 620_000, "radius_m": 150}
    ).json()
    assert sorted(s["id"] for s in listed["items"]) == ["p0", "p1"]
    _problem(_query(client, 0, northing=1.0), 422)  # a prior needs all three


def test_restart_keeps_everything(settings) -> None:
    with TestClient(create_app(settings)) as c:
        for i in range(4):
            assert _ingest(c, f"k{i}", seed=i).status_code == 201
        c.delete("/v1/submaps/k3", headers=W)
    with TestClient(create_app(settings)) as c:
        assert c.get("/v1/submaps").json()["total"] == 3
        assert c.get("/v1/info").json()["index"]["size"] == 3
        top = _query(c, seed=1, top_k=1).json()["matches"][0]
        assert top["submap"]["id"] == "k1" and top["distance"] < 1e-3


def test_attention_modes(client: TestClient) -> None:
    _ingest(client, "x", 1)
    ans = _query(client, 1, attention="points").json()
    att = ans["attention"]
    assert att["mode"] == "points" and att["count"] == 4096 == len(att["values"]) == len(
        att["points"]
    )
    assert all(0.0 < v < 1.0 for v in att["values"])
    _problem(_query(client, 1, attention="everything"), 422)


@pytest.mark.skipif(not OXFORD.is_dir(), reason="shared Oxford RobotCar data not present")
def test_raw_scan_attention_per_input_point(client: TestClient) -> None:
    raw = (OXFORD / "2015-03-10-14-18-10" / "22.bin").read_bytes()
    n_input = len(raw) // 12
    files = {"file": ("22.bin", raw, "application/octet-stream")}
    r = client.post("/v1/query", data={"format": "xyz32-bin", "attention": "input"}, files=files)
    assert r.status_code == 200, r.text
    ans = r.json()
    assert ans["attention"]["count"] == n_input == ans["preprocess"]["input_points"]
    assert ans["preprocess"]["was_prepared"] is False
    # without a format a .bin is ambiguous: a clear 422, not a guess
    r = client.post("/v1/query", files=files)
    _problem(r, 422, "ambiguous-format")


@pytest.mark.skipif(not OXFORD.is_dir(), reason="shared Oxford RobotCar data not present")
def test_raw_scan_attention_points_index_the_kept_input_points(client: TestClient) -> None:
    """Blind spot: the page and API tests used prepared clouds, where the kept
    index is arange(4096), so an index from the wrong array passed. On a raw metric upload each
    attention point must be its input point, normalised: one affine map of x, y fits
    all 4096 (to a voxel). Mutation killed: input_index built from another index array."""
    xyz = np.fromfile(OXFORD / "2015-03-10-14-18-10" / "22.bin", "<f4").reshape(-1, 3)
    files = {"file": ("22.bin", xyz.tobytes(), "application/octet-stream")}
    r = client.post("/v1/query", data={"format": "xyz32-bin", "attention": "points"}, files=files)
    assert r.status_code == 200, r.text
    att = r.json()["attention"]
    idx = np.asarray(att["input_index"])
    pts = np.asarray(att["points"])
    assert len(idx) == len(pts) == 4096 and idx.max() < len(xyz)
    assert not np.array_equal(idx, np.arange(4096))  # a raw cloud: the kept points are a subset
    # x and y: one affine map of the input (levelling, centring, scaling), up to the voxel
    # a kept point stands for (z is also shifted by each tile's ground height: left out)
    a = np.column_stack([xyz[idx].astype(np.float64), np.ones(len(idx))])
    coef, *_ = np.linalg.lstsq(a, pts[:, :2], rcond=None)
    err = np.abs(a @ coef - pts[:, :2]).max(axis=1)
    assert np.median(err) < 1e-3 and err.max() < 0.03, (np.median(err), err.max())
    shuffled = np.random.default_rng(0).permutation(idx)  # what another index array gives
    a2 = np.column_stack([xyz[shuffled].astype(np.float64), np.ones(len(idx))])
    coef2, *_ = np.linalg.lstsq(a2, pts[:, :2], rcond=None)
    assert np.median(np.abs(a2 @ coef2 - pts[:, :2]).max(axis=1)) > 0.1


def test_raw_body_query(client: TestClient) -> None:
    _ingest(client, "raw", 3)
    r = client.post(
        "/v1/query/raw",
        params={"format": "pnv-bin", "top_k": 1},
        content=pnv_bytes(3),
        headers={"Content-Type": "application/octet-stream"},
    )
    assert r.status_code == 200, r.text
    assert r.json()["matches"][0]["submap"]["id"] == "raw"


def _run_archive(n: int, bad_row: bool = False, yaw: bool = False) -> bytes:
    buf = io.BytesIO()
    lines = ["timestamp,northing,easting" + (",yaw_deg" if yaw else "")]
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        for i in range(n):
            ts = str(1000 + i)
            lines.append(f"{ts},{10.0 * i},{0.0}" + (f",{15.0 * i}" if yaw else ""))
            data = pnv_bytes(100 + i)
            info = tarfile.TarInfo(f"run7/pointcloud_20m/{ts}.bin")
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        if bad_row:
            lines.append("9999,1.0,2.0")  # no file for it
        csv = ("\n".join(lines) + "\n").encode()
        info = tarfile.TarInfo("run7/pointcloud_locations_20m.csv")
        info.size = len(csv)
        tf.addfile(info, io.BytesIO(csv))
    return buf.getvalue()


def test_bulk_ingest_a_run_archive(client: TestClient) -> None:
    files = {"file": ("run7.tar.gz", _run_archive(5, bad_row=True), "application/gzip")}
    r = client.post("/v1/submaps/bulk", data={"run": "run7"}, files=files, headers=W)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["created"] == 5 and body["failed"] == 1
    assert client.get("/v1/submaps/run7_1003").json()["position"]["northing"] == 30.0
    # again: existing ids are reported as 409, nothing duplicated
    files = {"file": ("run7.tar.gz", _run_archive(5), "application/gzip")}
    body = client.post("/v1/submaps/bulk", data={"run": "run7"}, files=files, headers=W).json()
    assert body["created"] == 0 and {x["status"] for x in body["results"]} == {409}
    assert client.get("/v1/submaps").json()["total"] == 5
    files = {"file": ("x.tar", b"not an archive at all", "application/x-tar")}
    _problem(client.post("/v1/submaps/bulk", files=files, headers=W), 422)


def test_a_bulk_row_with_a_heading_stores_a_pose(client: TestClient) -> None:
    files = {"file": ("run7.tar.gz", _run_archive(3, yaw=True), "application/gzip")}
    r = client.post("/v1/submaps/bulk", data={"run": "run7"}, files=files, headers=W)
    assert r.status_code == 200 and r.json()["created"] == 3, r.text
    sub = client.get("/v1/submaps/run7_1002").json()
    assert sub["pose"]["orientation"] is True and sub["pose"]["yaw_deg"] == 30.0
    assert sub["pose"]["translation"] == [0.0, 20.0, 0.0]  # x east, y north, z up
    assert client.get("/v1/submaps/run7_1000").json()["pose"]["yaw_deg"] == 0.0


def test_bulk_upsert_replaces_the_rows_of_a_run_uploaded_again(client: TestClient) -> None:
    """Blind spot: a bulk upsert=true that never replaced survived every test.
    Mutation killed: ingest_run treating upsert as false (409 per row, data unchanged)."""
    files = {"file": ("run7.tar.gz", _run_archive(3), "application/gzip")}
    assert (
        client.post("/v1/submaps/bulk", data={"run": "run7"}, files=files, headers=W).json()[
            "created"
        ]
        == 3
    )
    before = client.get("/v1/submaps/run7_1001").json()
    # the same ids, other clouds and positions
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tf:
        lines = ["timestamp,northing,easting"]
        for i in range(3):
            ts = str(1000 + i)
            lines.append(f"{ts},{500.0 + i},{7.0}")
            data = pnv_bytes(900 + i)
            info = tarfile.TarInfo(f"run7/pointcloud_20m/{ts}.bin")
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        csv = ("\n".join(lines) + "\n").encode()
        info = tarfile.TarInfo("run7/pointcloud_locations_20m.csv")
        info.size = len(csv)
        tf.addfile(info, io.BytesIO(csv))
    files = {"file": ("run7.tar", buf.getvalue(), "application/x-tar")}
    r = client.post("/v1/submaps/bulk", data={"run": "run7", "upsert": "true"}, files=files,
                    headers=W)  # fmt: skip
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["failed"] == 0 and 409 not in {x["status"] for x in body["results"]}, body
    after = client.get("/v1/submaps/run7_1001").json()
    assert after["position"]["northing"] == 501.0 and before["position"]["northing"] == 10.0
    assert after["updated_at"] > before["updated_at"]
    assert client.get("/v1/submaps").json()["total"] == 3  # replaced, not added
    q = {"file": ("q.bin", pnv_bytes(901), "application/octet-stream")}
    top = client.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=q).json()
    assert top["matches"][0]["submap"]["id"] == "run7_1001"  # the new cloud is what matches
    assert top["matches"][0]["distance"] < 1e-3


BAD_UPLOADS = [
    ("unknown format name", "x.bin", b"\0" * 48, {"format": "las9"}, 415, "unsupported-format"),
    ("truncated", "x.bin", b"\0" * 50, {"format": "kitti-bin"}, 422, "corrupt-file"),
    (
        "nan",
        "x.bin",
        np.full((4096, 3), np.nan).tobytes(),
        {"format": "pnv-bin"},
        422,
        "non-finite-values",
    ),
    ("empty", "x.bin", b"", {"format": "xyz32-bin"}, 422, "empty-cloud"),
    (
        "few points",
        "x.bin",
        np.ones((20, 3), np.float32).tobytes(),
        {"format": "xyz32-bin"},
        422,
        "too-few-points",
    ),
    ("bad top_k", "x.bin", pnv_bytes(1), {"format": "pnv-bin", "top_k": "0"}, 422, None),
    ("huge top_k", "x.bin", pnv_bytes(1), {"format": "pnv-bin", "top_k": "100000"}, 422, None),
    ("top_k not int", "x.bin", pnv_bytes(1), {"format": "pnv-bin", "top_k": "abc"}, 422, None),
]


@pytest.mark.parametrize(
    ("name", "fname", "data", "form", "status", "type_"),
    BAD_UPLOADS,
    ids=[b[0] for b in BAD_UPLOADS],
)
def test_bad_query_inputs(client: TestClient, name, fname, data, form, status, type_) -> None:
    r = client.post(
        "/v1/query", data=form, files={"file": (fname, data, "application/octet-stream")}
    )
    _problem(r, status, type_)


def test_bad_ingest_leaves_the_map_untouched(client: TestClient) -> None:
    assert _ingest(client, "keep", 1).status_code == 201
    before = client.get("/v1/submaps").json()
    for name, fname, data, form, status, _t in BAD_UPLOADS[:5]:
        r = client.post(
            "/v1/submaps",
            data={"id": f"bad-{status}", **form},
            files={"file": (fname, data)},
            headers=W,
        )
        assert 400 <= r.status_code < 500, (name, r.text)
    for form in (
        {"id": "bad id with spaces"},
        {"tags": "[1,2]"},
        {"tags": "{"},
        {"northing": "1"},
        {"lat": "91", "lon": "0"},
        {"northing": "nan", "easting": "1"},
    ):
        r = client.post(
            "/v1/submaps",
            data={"format": "pnv-bin", **form},
            files={"file": ("a.bin", pnv_bytes(5))},
            headers=W,
        )
        _problem(r, 422)
    _problem(client.post("/v1/submaps", data={"id": "nofile"}, headers=W), 422)
    assert client.get("/v1/submaps").json() == before


def test_hostile_corpus_through_http(client: TestClient) -> None:
    manifest = json.loads((HOSTILE / "manifest.json").read_text())
    assert len(manifest) >= 10
    for name, entry in manifest.items():
        data = (HOSTILE / name).read_bytes()
        form = {"format": entry["format"]} if entry.get("format") else {}
        r = client.post("/v1/query", data=form, files={"file": (name, data)})
        assert 400 <= r.status_code < 500, (name, r.status_code, r.text)


def test_auth_matrix(tiny_model, tmp_path) -> None:
    s = make_settings(tiny_model, tmp_path / "d")
    s.auth.read_keys = [SecretStr(READ_KEY)]
    with TestClient(create_app(s)) as c:
        files = {"file": ("a.bin", pnv_bytes(1))}
        form = {"format": "pnv-bin", "id": "a"}
        # writes: none -> 401, unknown -> 401, read key -> 403, write key -> 201 (Bearer works too)
        _problem(c.post("/v1/submaps", data=form, files=files), 401)
        _problem(c.post("/v1/submaps", data=form, files=files, headers={"X-API-Key": "nope"}), 401)
        _problem(
            c.post("/v1/submaps", data=form, files=files, headers={"X-API-Key": READ_KEY}), 403
        )
        r = c.post(
            "/v1/submaps", data=form, files=files, headers={"Authorization": f"Bearer {WRITE_KEY}"}
        )
        assert r.status_code == 201
        _problem(c.delete("/v1/submaps/a", headers={"X-API-Key": READ_KEY}), 403)
        _problem(c.delete("/v1/submaps/a"), 401)
        # reads: need a key once read keys are configured; read and write keys both work
        qfiles = {"file": ("q.bin", pnv_bytes(1))}
        _problem(c.post("/v1/query", data={"format": "pnv-bin"}, files=qfiles), 401)
        _problem(c.get("/v1/submaps", headers={"X-API-Key": "nope"}), 401)
        for key in (READ_KEY, WRITE_KEY):
            r = c.post(
                "/v1/query", data={"format": "pnv-bin"}, files=qfiles, headers={"X-API-Key": key}
            )
            assert r.status_code == 200
        assert c.get("/healthz").status_code == 200 and c.get("/metrics").status_code == 200


def test_writes_disabled_without_write_keys(tiny_model, tmp_path) -> None:
    s = make_settings(tiny_model, tmp_path / "d")
    s.auth.write_keys = []
    with TestClient(create_app(s)) as c:
        r = c.post(
            "/v1/submaps",
            data={"format": "pnv-bin"},
            files={"file": ("a.bin", pnv_bytes(1))},
            headers={"X-API-Key": "x"},
        )
        assert _problem(r, 403)["detail"].startswith("map writes are disabled")


def test_body_limit_declared_and_chunked(tiny_model, tmp_path) -> None:
    s = make_settings(tiny_model, tmp_path / "d", max_body_bytes=64 * 1024)
    with TestClient(create_app(s)) as c:
        big = pnv_bytes(1)  # 98 KB > 64 KB
        _problem(
            c.post("/v1/query", data={"format": "pnv-bin"}, files={"file": ("a.bin", big)}), 413
        )

        def chunks():
            for i in range(0, len(big), 8192):
                yield big[i : i + 8192]

        r = c.post("/v1/query/raw", params={"format": "pnv-bin"}, content=chunks())
        _problem(r, 413, "payload-too-large")
        assert c.get("/v1/submaps").json()["total"] == 0


def test_model_index_mismatch_is_refused(tiny_model, tmp_path) -> None:
    from support.tiny import export_tiny_model

    s = make_settings(tiny_model, tmp_path / "d")
    with TestClient(create_app(s)) as c:
        assert _ingest(c, "m", 1).status_code == 201
    other = export_tiny_model(tmp_path / "other", seed=1)
    s2 = make_settings(other, tmp_path / "d")
    with TestClient(create_app(s2)) as c:
        r = c.get("/readyz")
        assert r.status_code == 503 and "pcan reindex" in r.json()["detail"]
        _problem(_query(c, 1), 503, "not-ready")
        assert c.get("/healthz").status_code == 200


def test_metrics_count_requests_and_stages(client: TestClient) -> None:
    _ingest(client, "m1", 1)
    _query(client, 1)
    client.get("/v1/submaps/nope")
    text = client.get("/metrics").text
    assert 'pcan_http_requests_total{method="POST",route="/v1/query",status="200"} 1.0' in text
    assert 'pcan_stage_duration_seconds_count{stage="model"}' in text
    assert "pcan_index_submaps 1.0" in text
    assert 'pcan_http_errors_total{status="404"} 1.0' in text
    assert 'pcan_ingests_total{result="stored"} 1.0' in text


def test_request_id_is_returned(client: TestClient) -> None:
    r = client.get("/healthz", headers={"X-Request-ID": "abc-123"})
    assert r.headers["x-request-id"] == "abc-123"
    body = client.get("/v1/submaps/missing", headers={"X-Request-ID": "r-9"}).json()
    assert body["request_id"] == "r-9"


def test_prepared_float64_and_other_formats_agree(client: TestClient) -> None:
    pts = prepared_cloud(42)
    assert _ingest(client, "f", 42).status_code == 201
    for fmt, name in (("npy", "q.npy"), ("ply", "q.ply"), ("xyz32-bin", "q.bin")):
        data = to_bytes(pts, fmt)
        r = client.post("/v1/query", data={"format": fmt}, files={"file": (name, data)})
        assert r.status_code == 200, (fmt, r.text)
        assert r.json()["matches"][0]["distance"] < 1e-3


def test_reindex_switches_the_map_to_a_new_model(tiny_model, tmp_path) -> None:
    import subprocess
    import sys

    from support.tiny import export_tiny_model

    s = make_settings(tiny_model, tmp_path / "d")
    with TestClient(create_app(s)) as c:
        for i in range(3):
            assert _ingest(c, f"r{i}", i).status_code == 201
    other = export_tiny_model(tmp_path / "other", seed=1)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "service.cli",
            "reindex",
            "--data-dir",
            str(tmp_path / "d"),
            "--model",
            str(other),
        ],
        capture_output=True,
        text=True,
        env=ONNXRUNTIME_ENV,
    )
    assert out.returncode == 0, out.stderr
    assert "reindexed 3 submaps" in out.stdout
    with TestClient(create_app(make_settings(other, tmp_path / "d"))) as c:
        assert c.get("/readyz").status_code == 200
        top = _query(c, 2, top_k=1).json()["matches"][0]
        assert top["submap"]["id"] == "r2" and top["distance"] < 1e-3
        assert top["submap"]["model_sha"] == c.get("/v1/info").json()["model"]["sha256"]


def test_reindex_refuses_a_data_dir_that_a_live_service_holds(tiny_model, tmp_path) -> None:
    import subprocess
    import sys

    s = make_settings(tiny_model, tmp_path / "d")
    with TestClient(create_app(s)) as c:
        assert _ingest(c, "r0", 0).status_code == 201
        cmd = [sys.executable, "-m", "service.cli", "reindex", "--data-dir", str(tmp_path / "d"),
               "--model", str(tiny_model)]  # fmt: skip
        out = subprocess.run(cmd, capture_output=True, text=True, env=ONNXRUNTIME_ENV)
        assert out.returncode == 2 and "in use by pcan serve" in out.stderr, out.stderr
        # a second service on the same directory does not start serving it either
        with TestClient(create_app(s)) as c2:
            r = c2.get("/readyz")
            assert r.status_code == 503 and "data-dir-busy" in r.text
        assert c.get("/v1/submaps/r0").status_code == 200  # the first one is unaffected
    # released at shutdown
    out = subprocess.run(cmd, capture_output=True, text=True, env=ONNXRUNTIME_ENV)
    assert out.returncode == 0, out.stderr


def test_unparseable_multipart_is_a_documented_400(client: TestClient) -> None:
    """Found by the long schemathesis run: a broken multipart body is the client's mistake."""
    body = b"--b0\r\n\xb3\xf0\x9b\x8c\xa4!8--b0--\r\n"  # a part without headers
    headers = {"Content-Type": "multipart/form-data; boundary=b0"}
    size = client.get("/v1/info").json()["index"]["size"]
    for method, path, doc_path, h in (
        ("POST", "/v1/query", "/v1/query", headers),
        ("POST", "/v1/submaps", "/v1/submaps", {**headers, **W}),
        ("PUT", "/v1/submaps/x1", "/v1/submaps/{submap_id}", {**headers, **W}),
        ("POST", "/v1/submaps/bulk", "/v1/submaps/bulk", {**headers, **W}),
    ):
        r = client.request(method, path, content=body, headers=h)
        _problem(r, 400)
        op = client.app.openapi()["paths"][doc_path][method.lower()]
        assert "400" in op["responses"], (method, path)
    assert client.get("/v1/info").json()["index"]["size"] == size


@pytest.mark.skipif(not OXFORD.is_dir(), reason="shared Oxford RobotCar data not present")
def test_a_pcd_with_nan_holes_is_answered_and_says_how_many_were_dropped(client) -> None:
    """Regression: an organised cloud's NaN points were refused outright (422)."""
    xyz = np.fromfile(OXFORD / "2015-03-10-14-18-10" / "22.bin", "<f4").reshape(-1, 3)
    holes = np.full((500, 3), np.nan, "<f4")
    pts = np.concatenate([xyz, holes]).astype("<f4")
    n = len(pts)
    head = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    )
    files = {"file": ("holes.pcd", head.encode() + pts.tobytes(), "application/octet-stream")}
    r = client.post("/v1/query", data={"format": "pcd", "top_k": 1}, files=files)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["preprocess"]["stats"]["dropped_nan_points"] == 500
    assert body["preprocess"]["input_points"] == len(xyz)
