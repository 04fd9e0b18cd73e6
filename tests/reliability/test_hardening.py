"""Smaller hardening findings: metrics cardinality, telemetry, reason codes, a lying manifest,
client disconnects and wrong-key rate limiting. Each reproduces what the red team did."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import uvicorn
from fastapi.testclient import TestClient
from relhelpers import WRITE_KEY, WRONG_KEY, W, make_settings, pnv_bytes

from service.api.app import create_app
from service.errors import ManifestError
from service.model.engine import Engine

REPO = Path(__file__).resolve().parents[2]


def _metrics_text(client: TestClient) -> str:
    r = client.get("/metrics")
    assert r.status_code == 200
    return r.text


def test_client_chosen_methods_and_paths_do_not_grow_metrics(tiny_model, tmp_path) -> None:
    """2,000 distinct 2,000-byte methods grew /metrics by 43 MB; now they are one 'other'."""
    app = create_app(make_settings(tiny_model, tmp_path / "data"))
    with TestClient(app, raise_server_exceptions=False) as client:
        client.get("/healthz")
        baseline = len(_metrics_text(client))
        for i in range(200):
            method = f"M{i:04d}" + "X" * 2000
            r = client.request(method, "/v1/submaps")
            assert r.status_code in (400, 405), r.status_code
            client.get(f"/no/such/path/{i}" + "y" * 500)
        text = _metrics_text(client)
        assert "XXXX" not in text and "yyyy" not in text
        assert 'method="other"' in text
        assert len(text) < baseline + 8_000, (baseline, len(text))


def test_onnxruntime_writes_no_telemetry_outside_the_data_dir(tiny_model, tmp_path) -> None:
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "ORT_DISABLE_TELEMETRY"}
    env["HOME"] = str(home)
    code = (
        "from service.model.engine import Engine; import sys; Engine(sys.argv[1], threads=1).embed"
    )
    subprocess.run([sys.executable, "-c", code, str(tiny_model)], env=env, check=True, cwd=REPO)
    written = [str(p.relative_to(home)) for p in home.rglob("*")]
    assert not any("onnxruntime" in p or "Microsoft" in p for p in written), written


def test_readyz_and_503_bodies_carry_a_reason_code_not_paths(tmp_path) -> None:
    bad_model = tmp_path / "secret-place" / "model.onnx"
    bad_model.parent.mkdir()
    bad_model.write_bytes(b"not an onnx file")
    (bad_model.parent / "manifest.json").write_text("{}")
    app = create_app(make_settings(bad_model, tmp_path / "data"))
    with TestClient(app, raise_server_exceptions=False) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 503
        detail = ready.json()["detail"]
        assert detail.startswith("model-invalid:"), detail
        q = client.post(
            "/v1/query",
            data={"format": "pnv-bin"},
            files={"file": ("q.bin", pnv_bytes(0), "application/octet-stream")},
        )
        assert q.status_code == 503
        for body in (ready.text, q.text):
            assert "secret-place" not in body and str(tmp_path) not in body
            assert "0x" not in body and "Error:" not in body


def test_a_manifest_that_lies_about_the_descriptor_size_is_refused_at_start(
    tiny_model, tmp_path
) -> None:
    model = tmp_path / "m" / "model.onnx"
    model.parent.mkdir()
    model.write_bytes(tiny_model.read_bytes())
    manifest = json.loads((tiny_model.parent / "manifest.json").read_text())
    manifest["descriptor_dim"] = int(manifest["descriptor_dim"]) * 2
    (model.parent / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ManifestError, match="descriptor_dim"):
        Engine(model, threads=1)
    app = create_app(make_settings(model, tmp_path / "data"))
    with TestClient(app, raise_server_exceptions=False) as client:
        assert client.get("/readyz").status_code == 503


class _LiveServer:
    """uvicorn on a free loopback port in a thread, around an app we can inspect."""

    def __init__(self, app) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_config=None)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> _LiveServer:
        self.thread.start()
        deadline = time.monotonic() + 60
        while not self.server.started:
            assert time.monotonic() < deadline, "server did not start"
            time.sleep(0.05)
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)


def _hang_up_mid_body(port: int, path: str, headers: str, body: bytes) -> None:
    """Declare 1,000 body bytes, send the first ``len(body)``, hang up."""
    head = f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n{headers}Content-Length: 1000\r\n\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(head.encode() + body)
        time.sleep(0.3)


def test_a_client_hanging_up_mid_body_is_a_disconnect_not_a_500(tiny_model, tmp_path) -> None:
    app = create_app(make_settings(tiny_model, tmp_path / "data"))
    with _LiveServer(app) as live:
        _hang_up_mid_body(live.port, "/v1/query/raw?format=pnv-bin", "", b"x" * 100)
        part = b'--b\r\nContent-Disposition: form-data; name="file"; filename="a.bin"\r\n\r\n'
        _hang_up_mid_body(
            live.port,
            "/v1/submaps",
            f"X-API-Key: {WRITE_KEY}\r\nContent-Type: multipart/form-data; boundary=b\r\n",
            part + b"x" * 100,
        )
        deadline = time.monotonic() + 20
        metrics = app.state.metrics
        while time.monotonic() < deadline:
            closed = sum(
                s.value
                for m in metrics.requests.collect()
                for s in m.samples
                if s.name.endswith("_total") and s.labels["status"] == "499"
            )
            if closed >= 2:
                break
            time.sleep(0.1)
        samples = [s for m in metrics.requests.collect() for s in m.samples]
        statuses = {s.labels["status"] for s in samples if s.name.endswith("_total")}
        assert "500" not in statuses, statuses
        assert closed == 2, statuses


def test_wrong_keys_are_rate_limited_per_client_address(tiny_model, tmp_path) -> None:
    s = make_settings(tiny_model, tmp_path / "data")
    s.auth.max_failures = 5
    s.auth.failure_window_s = 60
    app = create_app(s)
    with TestClient(app, raise_server_exceptions=False) as client:
        wrong = {"X-API-Key": WRONG_KEY}
        codes = [client.delete("/v1/submaps/x", headers=wrong).status_code for _ in range(5)]
        assert codes == [401] * 5
        blocked = client.delete("/v1/submaps/x", headers=wrong)
        assert blocked.status_code == 429 and int(blocked.headers["retry-after"]) >= 1
        assert blocked.json()["type"] == "too-many-requests"
        # the block is per address and stops wrong keys only: a right key from the same
        # address still passes (no lock-out of another client's key) ...
        assert client.delete("/v1/submaps/x", headers=W).status_code == 404
        # ... while open routes and other addresses are unaffected
        assert client.get("/healthz").status_code == 200
        other = TestClient(app, client=("10.9.9.9", 1234), raise_server_exceptions=False)
        assert other.delete("/v1/submaps/x", headers=W).status_code == 404


def test_a_ply_with_a_million_list_rows_before_the_vertices_is_refused_fast(
    tiny_model, tmp_path
) -> None:
    """plyfile's row-by-row slow path ran past the request timeout on this file."""
    header = (
        "ply\nformat binary_little_endian 1.0\nelement face 1000000\n"
        "property list uchar int idx\nelement vertex 4096\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n"
    )
    body = b"\x00" * 1_000_000 + pnv_bytes(0)[: 4096 * 12]
    with TestClient(create_app(make_settings(tiny_model, tmp_path / "data"))) as client:
        r = client.post(
            "/v1/query", files={"file": ("list.ply", header.encode() + body, "text/plain")}
        )
    assert r.status_code == 422, r.text
    assert r.json()["type"] == "corrupt-file" and "vertex element first" in r.json()["detail"]
