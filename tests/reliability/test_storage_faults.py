"""Storage faults: writes answer 503 storage-unavailable and store nothing, reads keep working.

Root ignores file permissions, so ``chmod -R a-w`` cannot stand in for a read-only disk here (and
SQLite keeps writing through descriptors it already holds). The faults are injected into the
service's real SQLite writer connection instead:

- read-only: ``PRAGMA query_only=ON`` makes every write fail with SQLITE_READONLY, as a read-only
  filesystem does;
- disk full: ``PRAGMA max_page_count`` at the current size makes any write that needs a new page
  fail with SQLITE_FULL, as a full disk does.

A failing checkpoint is a real OSError: a non-empty directory sits where the checkpoint goes. A
write whose catalog transaction committed must still answer success; the checkpoint retries.
"""

from __future__ import annotations

import io
import sqlite3
import tarfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from relhelpers import W, make_settings, pnv_bytes

import service.index.map_index as map_index_module
from service.api.app import create_app
from service.errors import StorageUnavailable
from service.index.catalog import Catalog
from service.index.map_index import CHECKPOINT_FILE, MapIndex


def _post(client: TestClient, sid: str, seed: int):
    return client.post(
        "/v1/submaps",
        headers=W,
        data={"id": sid, "format": "pnv-bin", "prepared": "true"},
        files={"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")},
    )


def _put(client: TestClient, sid: str, seed: int):
    return client.put(
        f"/v1/submaps/{sid}",
        headers=W,
        data={"format": "pnv-bin", "prepared": "true", "northing": "5", "easting": "5"},
        files={"file": (f"{sid}.bin", pnv_bytes(seed), "application/octet-stream")},
    )


def _bulk(client: TestClient, seeds: list[int]):
    buf = io.BytesIO()
    lines = ["timestamp,northing,easting"]
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        for seed in seeds:
            lines.append(f"{seed},{float(seed)},0.0")
            data = pnv_bytes(seed)
            info = tarfile.TarInfo(f"run/pointcloud_20m/{seed}.bin")
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        csv = ("\n".join(lines) + "\n").encode()
        info = tarfile.TarInfo("run/pointcloud_locations_20m.csv")
        info.size = len(csv)
        tf.addfile(info, io.BytesIO(csv))
    files = {"file": ("run.tar.gz", buf.getvalue(), "application/gzip")}
    return client.post("/v1/submaps/bulk", headers=W, data={"run": "bulk"}, files=files)


def _query_top(client: TestClient, seed: int) -> str:
    r = client.post(
        "/v1/query",
        data={"format": "pnv-bin", "prepared": "true", "top_k": "1"},
        files={"file": ("q.bin", pnv_bytes(seed), "application/octet-stream")},
    )
    assert r.status_code == 200, r.text
    return r.json()["matches"][0]["submap"]["id"]


def _map_state(client: TestClient) -> dict[str, dict]:
    r = client.get("/v1/submaps", params={"limit": 1000})
    assert r.status_code == 200, r.text
    return {item["id"]: item for item in r.json()["items"]}


def _assert_storage_unavailable(r, tmp_path: Path) -> None:
    assert r.status_code == 503, r.text
    body = r.json()
    assert body["type"] == "storage-unavailable", body
    assert str(tmp_path) not in r.text and "sqlite3" not in r.text  # no paths, no file names


def _read_only(conn: sqlite3.Connection) -> Callable[[], None]:
    conn.execute("PRAGMA query_only=ON")
    return lambda: conn.execute("PRAGMA query_only=OFF")


def _disk_full(conn: sqlite3.Connection) -> Callable[[], None]:
    old = conn.execute("PRAGMA max_page_count").fetchone()[0]
    pages = conn.execute("PRAGMA page_count").fetchone()[0]
    conn.execute(f"PRAGMA max_page_count={pages}")
    return lambda: conn.execute(f"PRAGMA max_page_count={old}")


FAULTS = {"read-only": _read_only, "disk full": _disk_full}


@pytest.mark.parametrize("fault", FAULTS)
def test_writes_answer_503_and_store_nothing_while_reads_work(
    tiny_model, tmp_path: Path, fault: str
) -> None:
    settings = make_settings(tiny_model, tmp_path / "data")
    settings.index.checkpoint_every = 2
    with TestClient(create_app(settings)) as client:
        for i in range(3):
            assert _post(client, f"s{i}", seed=i).status_code == 201
        index = client.app.state.pipeline.index
        index.write_probe_interval_s = 3600.0  # only writes move the health flag while faulted
        before = _map_state(client)
        assert client.get("/readyz").json()["status"] == "ready"

        remove_fault = FAULTS[fault](index.catalog._conn)
        _assert_storage_unavailable(_post(client, "new", seed=10), tmp_path)
        _assert_storage_unavailable(_put(client, "p-new", seed=12), tmp_path)
        _assert_storage_unavailable(_bulk(client, [20, 21]), tmp_path)
        if fault == "read-only":  # on a full disk these reuse the pages they free and may work
            _assert_storage_unavailable(_put(client, "s0", seed=11), tmp_path)
            _assert_storage_unavailable(client.delete("/v1/submaps/s1", headers=W), tmp_path)

        # reads keep working and the map is exactly what it was
        assert _map_state(client) == before
        assert client.get("/v1/submaps/s0").json() == before["s0"]
        assert client.get("/v1/submaps/new").status_code == 404
        assert client.get("/v1/submaps/p-new").status_code == 404
        assert _query_top(client, seed=2) == "s2"
        info = client.get("/v1/info").json()["index"]
        assert info["count"] == info["size"] == 3
        ready = client.get("/readyz")
        assert ready.status_code == 200  # reads are still served: keep routing them
        assert ready.json()["status"] == "degraded"
        assert ready.json()["detail"].startswith("storage-unavailable: writes are failing")
        assert str(tmp_path) not in ready.text

        # the fault goes away: the next write succeeds, no restart
        remove_fault()
        assert _post(client, "new", seed=10).status_code == 201
        assert client.get("/readyz").json() == {"status": "ready", "detail": None}
        assert _put(client, "s0", seed=11).status_code == 200
        assert _put(client, "p-new", seed=12).status_code == 200
        bulk = _bulk(client, [20, 21])
        assert bulk.status_code == 200 and bulk.json()["created"] == 2
        assert client.delete("/v1/submaps/s1", headers=W).status_code == 204
        assert _query_top(client, seed=10) == "new"
        info = client.get("/v1/info").json()["index"]
        assert info["count"] == info["size"] == 6
        assert client.get("/v1/submaps/s0").json()["position"]["northing"] == 5.0
        after = set(_map_state(client))
    assert after == {"s0", "s2", "new", "p-new", "bulk_20", "bulk_21"}

    # after a restart the same map, catalog and index in agreement
    with TestClient(create_app(settings)) as client:
        assert set(_map_state(client)) == after
        info = client.get("/v1/info").json()["index"]
        assert info["count"] == info["size"] == 6


def test_readyz_recovers_without_a_write(tiny_model, tmp_path: Path) -> None:
    settings = make_settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as client:
        assert _post(client, "s0", seed=0).status_code == 201
        index = client.app.state.pipeline.index
        index.write_probe_interval_s = 0.0
        remove_fault = _read_only(index.catalog._conn)
        _assert_storage_unavailable(_post(client, "s1", seed=1), tmp_path)
        assert client.get("/readyz").json()["status"] == "degraded"  # the probe fails too
        remove_fault()
        assert client.get("/readyz").json()["status"] == "ready"  # the probe write succeeded
        assert set(_map_state(client)) == {"s0"}


def test_a_failing_checkpoint_never_fails_a_committed_write(
    tiny_model, tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setattr(map_index_module, "CHECKPOINT_RETRY_S", 0.0, raising=False)
    settings = make_settings(tiny_model, tmp_path / "data")
    settings.index.checkpoint_every = 1
    ckpt = tmp_path / "data" / CHECKPOINT_FILE
    with TestClient(create_app(settings)) as client:
        assert _post(client, "s0", seed=0).status_code == 201
        assert ckpt.is_file()
        ckpt.unlink()
        ckpt.mkdir()  # a non-empty directory: the checkpoint's rename fails with an OSError
        (ckpt / "blocker").write_bytes(b"x")

        assert _post(client, "s1", seed=1).status_code == 201  # committed: success
        assert client.delete("/v1/submaps/s0", headers=W).status_code == 204
        assert _post(client, "s2", seed=2).status_code == 201
        ready = client.get("/readyz").json()
        assert ready["status"] == "degraded", ready
        assert ready["detail"].startswith("checkpoint-failing"), ready
        assert str(tmp_path) not in ready["detail"]
        assert _query_top(client, seed=1) == "s1"
        info = client.get("/v1/info").json()["index"]
        assert info["count"] == info["size"] == 2

        (ckpt / "blocker").unlink()
        ckpt.rmdir()
        assert _post(client, "s3", seed=3).status_code == 201  # the checkpoint retries, works
        assert ckpt.is_file()
        assert client.get("/readyz").json()["status"] == "ready"

    with TestClient(create_app(settings)) as client:
        assert set(_map_state(client)) == {"s1", "s2", "s3"}
        assert client.app.state.pipeline.index.opened_from.startswith("checkpoint")


# --- the catalog and MapIndex directly -----------------------------------------------------------
def _desc(seed: int, dim: int = 16) -> np.ndarray:
    x = np.random.default_rng(seed).normal(size=dim).astype(np.float32)
    return x / np.linalg.norm(x)


def test_disk_full_in_a_statement_is_storage_unavailable(tmp_path: Path) -> None:
    cat = Catalog(tmp_path / "c.sqlite3", descriptor_dim=16)
    cat.put(id="a", descriptor=_desc(0), model_sha="m")
    remove_fault = _disk_full(cat._conn)
    # needs new pages: random points (stored clouds are compressed, zeros would take a few bytes)
    cloud = np.random.default_rng(0).uniform(-1, 1, (20_000, 3)).astype(np.float32)
    with pytest.raises(StorageUnavailable, match="disk is full"):
        cat.put(id="b", descriptor=_desc(1), model_sha="m", cloud=cloud)
    assert cat.write_error == "the disk is full" and not cat._conn.in_transaction
    remove_fault()
    cat.put(id="b", descriptor=_desc(1), model_sha="m", cloud=cloud)
    assert cat.write_error is None and cat.count() == 2
    cat.close()


def test_a_failed_commit_is_rolled_back_and_the_catalog_stays_writable(tmp_path: Path) -> None:
    cat = Catalog(tmp_path / "c.sqlite3", descriptor_dim=16)
    cat.put(id="a", descriptor=_desc(0), model_sha="m")
    # a deferred foreign-key violation makes COMMIT itself fail, with the transaction still open
    with pytest.raises(sqlite3.IntegrityError), cat._write() as cur:
        cur.execute("PRAGMA defer_foreign_keys=ON")
        cur.execute(
            "INSERT INTO submaps (id, model_sha, created_at, updated_at, descriptor)"
            " VALUES ('orphan-owner', 'm', 0, 0, x'00')"
        )
        cur.execute("INSERT INTO clouds (int_id, n_points, cloud) VALUES (999999, 1, x'00')")
    assert not cat._conn.in_transaction
    cat.put(id="b", descriptor=_desc(1), model_sha="m")  # no "transaction within a transaction"
    assert {r.id for r in cat.list()[0]} == {"a", "b"}  # nothing of the failed commit stored
    cat.close()


def test_checkpoint_oserror_is_storage_unavailable(tmp_path: Path) -> None:
    idx = MapIndex(tmp_path, model_sha="m" * 8, dim=16)
    idx.open()
    idx.add(id="a", descriptor=_desc(0))
    (tmp_path / CHECKPOINT_FILE).mkdir()
    (tmp_path / CHECKPOINT_FILE / "x").write_bytes(b"x")
    with pytest.raises(StorageUnavailable, match="checkpoint cannot be written") as info:
        idx.checkpoint()
    assert str(tmp_path) not in info.value.detail
    assert idx.write_health()[0] is False
    assert not list(tmp_path.glob(f"{CHECKPOINT_FILE}.tmp-*"))  # no temp file left behind
    idx.close()  # logs the failed final checkpoint, does not raise
