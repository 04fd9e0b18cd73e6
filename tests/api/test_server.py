"""The real server (uvicorn on 127.0.0.1, hit with httpx); OpenAPI and Docker artefacts."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from apihelpers import WRITE_KEY, W, pnv_bytes

REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _server_env(model: Path, tmp_path: Path) -> dict[str, str]:
    return {
        **os.environ,
        "PCAN_MODEL__PATH": str(model),
        "PCAN_MODEL__THREADS": "1",
        "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
        "PCAN_INDEX__DATA_DIR": str(tmp_path / "data"),
        "PCAN_AUTH__WRITE_KEYS": json.dumps([WRITE_KEY]),
        "HOME": str(tmp_path),  # the ingest state file lives under ~/.cache
    }


def _start_server(env: dict[str, str], log: Path) -> tuple[subprocess.Popen, str]:
    """`pcan serve` on a free loopback port, logging to ``log``; returns once /readyz is 200."""
    port = _free_port()
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(port)],
            env=env,
            cwd=REPO,
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while True:
        try:
            if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                return proc, base
        except httpx.TransportError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"server did not become ready:\n{log.read_text()}")
        time.sleep(0.3)


def test_uvicorn_server_answers_over_http(tiny_model: Path, tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    proc, base = _start_server(_server_env(tiny_model, tmp_path), log)
    try:
        with httpx.Client(base_url=base, timeout=60) as c:
            files = {"file": ("a.bin", pnv_bytes(7), "application/octet-stream")}
            r = c.post(
                "/v1/submaps", data={"id": "live", "format": "pnv-bin"}, files=files, headers=W
            )
            assert r.status_code == 201, r.text
            files = {"file": ("q.bin", pnv_bytes(7), "application/octet-stream")}
            r = c.post("/v1/query", data={"format": "pnv-bin", "top_k": 1}, files=files)
            assert r.status_code == 200 and r.json()["matches"][0]["submap"]["id"] == "live"
            assert r.headers["x-request-id"]
            assert "pcan_queries_total 1.0" in c.get("/metrics").text
            rid = r.headers["x-request-id"]
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    # structured logs: one JSON object per line; the query's line carries its request id
    lines = [json.loads(x) for x in log.read_text().splitlines() if x.startswith("{")]
    access = [x for x in lines if x.get("request_id") == rid]
    assert access and access[0]["route"] == "/v1/query" and access[0]["status"] == 200


def test_pcan_ingest_loads_a_run_over_http_and_resumes(tiny_model: Path, tmp_path: Path) -> None:
    from support.toybench import make_toy_benchmark

    root = make_toy_benchmark(tmp_path / "bench", runs=2, n=6, with_train=False, with_labels=False)
    run_dir = Path(root) / "toy" / "run_00"
    env = _server_env(tiny_model, tmp_path)
    proc, base = _start_server(env, tmp_path / "server.log")
    try:
        cmd = [sys.executable, "-m", "service.cli", "ingest", str(run_dir), "--url", base]
        first = subprocess.run(
            [*cmd, "--key", WRITE_KEY, "--limit", "2"], env=env, capture_output=True, text=True
        )
        assert first.returncode == 0, first.stderr
        assert "stored 2" in first.stdout
        again = subprocess.run([*cmd, "--key", WRITE_KEY], env=env, capture_output=True, text=True)
        assert again.returncode == 0, again.stderr
        assert "stored 4, already there 2, failed 0" in again.stdout
        total = httpx.get(f"{base}/v1/submaps").json()["total"]
        assert total == 6
        bad = subprocess.run(
            [*cmd, "--key", "wrong", "--upsert"], env=env, capture_output=True, text=True
        )
        assert bad.returncode == 2 and "401" in bad.stderr
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_pcan_reindex_online_rolls_a_model_out_on_a_live_server(
    tiny_model: Path, tmp_path: Path
) -> None:
    from support.tiny import export_tiny_model

    new_model = export_tiny_model(tmp_path / "model_b", seed=1)
    env = {**_server_env(tiny_model, tmp_path), "PCAN_AUTH__ADMIN_KEYS": '["adm"]'}
    proc, base = _start_server(env, tmp_path / "server.log")
    try:
        with httpx.Client(base_url=base, timeout=60) as c:
            for i in range(6):
                files = {"file": (f"{i}.bin", pnv_bytes(i), "application/octet-stream")}
                data = {"id": f"s{i}", "format": "pnv-bin"}
                assert c.post("/v1/submaps", data=data, files=files, headers=W).is_success
            old_sha = c.get("/v1/info").json()["model"]["sha256"]
        # the offline reindex refuses the live data dir
        offline = subprocess.run(
            [sys.executable, "-m", "service.cli", "reindex", "--model", str(new_model)],
            env=env, cwd=REPO, capture_output=True, text=True,
        )  # fmt: skip
        assert offline.returncode == 2 and "pcan serve" in offline.stderr, offline.stderr
        cmd = [sys.executable, "-m", "service.cli", "reindex", "--online", "--url", base]
        cmd += ["--model", str(new_model)]
        wrong = subprocess.run([*cmd, "--key", WRITE_KEY], env=env, capture_output=True, text=True)
        assert wrong.returncode == 2 and "403" in wrong.stderr, wrong.stderr
        done = subprocess.run([*cmd, "--key", "adm"], env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert "rollout done" in done.stdout
        info = httpx.get(f"{base}/v1/info", timeout=30).json()
        new_sha = info["model"]["sha256"]
        assert new_sha != old_sha and info["index"]["model_shas"] == {new_sha: 6}
        assert info["rollout"]["state"] == "done" and info["rollout"]["done"] == 6
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_openapi_document_is_current() -> None:
    from service.api.app import create_app

    committed = (REPO / "openapi" / "openapi.json").read_text()
    current = json.dumps(create_app().openapi(), indent=2, sort_keys=True) + "\n"
    assert committed == current, "openapi/openapi.json is stale: run `pcan openapi`"


def test_openapi_has_stable_operation_ids_and_problem_bodies() -> None:
    doc = json.loads((REPO / "openapi" / "openapi.json").read_text())
    ops = {
        op["operationId"]: (path, method)
        for path, item in doc["paths"].items()
        for method, op in item.items()
    }
    assert set(ops) >= {
        "query",
        "query_raw",
        "create_submap",
        "put_submap",
        "get_submap",
        "delete_submap",
        "list_submaps",
        "bulk_ingest",
        "healthz",
        "readyz",
        "metrics",
        "info",
    }
    query = doc["paths"]["/v1/query"]["post"]["responses"]
    for code in ("413", "415", "422"):
        assert query[code]["content"]["application/json"]["schema"]["$ref"].endswith("/Problem")


def test_dockerfile_copies_existing_paths_and_entry_runs() -> None:
    text = (REPO / "docker" / "Dockerfile").read_text()
    copies = re.findall(r"^COPY\s+(?:--\S+\s+)*(.+?)\s+\S+$", text, flags=re.M)
    assert copies
    sources = [src for line in copies for src in line.split()]
    for src in sources:
        assert (REPO / src).exists(), f"Dockerfile copies missing path {src}"
    # the runtime image holds the serving half only (tests/test_halves.py: it needs no other)
    assert sorted(sources) == ["README.md", "pyproject.toml", "service"], sources
    assert "USER pcan" in text and "/readyz" in text
    assert "torch" not in text.split("dependencies")[0] or "No torch" in text
    cmd = json.loads(re.search(r"^CMD\s+(\[.*\])$", text, flags=re.M).group(1))
    assert cmd[:2] == ["pcan", "serve"]
    # the entry command exists and parses its options in the local venv
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", *cmd[1:], "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0 and "--port" in out.stdout
    compose = (REPO / "docker" / "compose.yaml").read_text()
    assert "dockerfile: docker/Dockerfile" in compose and "/data" in compose
