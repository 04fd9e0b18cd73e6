"""A damaged stored cloud through the commands that read every cloud: `pcan reindex` stops with
the reason (exit 1, the submap named, no traceback); `pcan recode-clouds` leaves it as it is."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys

from apihelpers import OXFORD, W, make_settings, pnv_bytes
from fastapi.testclient import TestClient

from service.api.app import create_app

ENV = {**os.environ, "PCAN_MODEL__ENGINE": "onnxruntime"}


def test_reindex_over_a_damaged_cloud_stops_with_the_reason(tiny_model, tmp_path) -> None:
    from support.tiny import export_tiny_model

    with TestClient(create_app(make_settings(tiny_model, tmp_path / "d"))) as c:
        for i in range(2):
            files = {"file": (f"{i}.bin", pnv_bytes(i), "application/octet-stream")}
            r = c.post("/v1/submaps", data={"id": f"r{i}", "format": "pnv-bin"}, files=files,
                       headers=W)  # fmt: skip
            assert r.status_code == 201, r.text
    db = sqlite3.connect(tmp_path / "d" / "catalog.sqlite3")
    with db:
        db.execute(
            "UPDATE clouds SET cloud = substr(cloud, 1, 60) WHERE int_id ="
            " (SELECT int_id FROM submaps WHERE id = 'r1')"
        )
    db.close()
    other = export_tiny_model(tmp_path / "other", seed=1)
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "reindex", "--data-dir", str(tmp_path / "d"),
         "--model", str(other)],
        capture_output=True, text=True, env=ENV,
    )  # fmt: skip
    assert out.returncode == 1, out.stderr
    assert "pcan reindex:" in out.stderr and "corrupt" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "recode-clouds", "--data-dir", str(tmp_path / "d")],
        capture_output=True, text=True, env=ENV,
    )  # fmt: skip
    assert out.returncode == 0 and "recoded the clouds of 0 submaps" in out.stdout, out.stderr


def test_a_damaged_metric_cloud_answers_409_not_404_or_the_normalised_one(
    tiny_model, tmp_path
) -> None:
    with TestClient(create_app(make_settings(tiny_model, tmp_path / "d"))) as c:
        raw_scans = sorted((OXFORD / "2015-03-10-14-18-10").glob("*.bin"))[:2]  # metric clouds
        for i, path in enumerate(raw_scans):
            files = {"file": (path.name, path.read_bytes(), "application/octet-stream")}
            r = c.post("/v1/submaps", data={"id": f"r{i}", "format": "xyz32-bin"}, files=files,
                       headers=W)  # fmt: skip
            assert r.status_code == 201, r.text
        r = c.get("/v1/submaps/r1/cloud", params={"frame": "metric"})
        assert r.status_code == 200 and r.json()["frame"] == "metric", r.text
        db = sqlite3.connect(tmp_path / "d" / "catalog.sqlite3")
        with db:
            db.execute(
                "UPDATE clouds SET metric = substr(metric, 1, 90) WHERE int_id ="
                " (SELECT int_id FROM submaps WHERE id = 'r1')"
            )
        db.close()
        for frame in ("metric", "auto"):
            r = c.get("/v1/submaps/r1/cloud", params={"frame": frame})
            assert r.status_code == 409, (frame, r.text)
            assert r.json()["type"].endswith("corrupt-cloud") and "'r1'" in r.json()["detail"]
        r = c.get("/v1/submaps/r1/cloud", params={"frame": "normalised"})
        assert r.status_code == 200, r.text
        r = c.get("/v1/submaps/r0/cloud", params={"frame": "auto"})
        assert r.status_code == 200 and r.json()["frame"] == "metric", r.text
