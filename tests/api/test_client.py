"""service/client.py, `pcan query` and `pcan ingest` against a real `pcan serve` (uvicorn on
127.0.0.1, the tiny exported model, real faiss and SQLite)."""

from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import tarfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from apihelpers import WRITE_KEY, pnv_bytes

from service.client import PcanClient, PcanClientError, QueryResult
from service.paths import KITTI_ODOMETRY
from service.pointcloud.formats import read_path, to_bytes
from support.scripted import Scripted as _Scripted

REPO = Path(__file__).resolve().parents[2]
KITTI_SEQ = KITTI_ODOMETRY / "sequences" / "00"
FAILURE_WINDOW_S = 2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tiny_model: Path, tmp_path_factory: pytest.TempPathFactory):
    """(base URL, env, what a client that called before the server listened got)."""
    tmp = tmp_path_factory.mktemp("client_server")
    env = {
        **os.environ,
        "PCAN_MODEL__PATH": str(tiny_model),
        "PCAN_MODEL__THREADS": "1",
        "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
        "PCAN_INDEX__DATA_DIR": str(tmp / "data"),
        "PCAN_AUTH__WRITE_KEYS": json.dumps([WRITE_KEY]),
        "PCAN_AUTH__MAX_FAILURES": "3",
        "PCAN_AUTH__FAILURE_WINDOW_S": str(FAILURE_WINDOW_S),
        "PCAN_VERIFY__MAX_DESCRIPTOR_DISTANCE": "2",  # the tiny model's descriptors lie far apart
        "HOME": str(tmp),  # pcan ingest's state file lives under ~/.cache
    }
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    # a client asking before the server listens: connection errors, retried with backoff
    early: dict = {}

    def ask_early() -> None:
        with PcanClient(base, retries=150, backoff_s=0.25, max_backoff_s=1.0) as c:
            try:
                early["info"] = c.info()
            except PcanClientError as exc:
                early["error"] = exc

    asker = threading.Thread(target=ask_early)
    asker.start()
    time.sleep(0.6)  # at least two refused connections first
    log = tmp / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(port)],
            env=env, cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    asker.join(timeout=120)
    try:
        if "info" not in early:
            raise AssertionError(f"no early answer ({early}):\n{log.read_text()[-3000:]}")
        yield base, env, early
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _client(base: str, **kw) -> PcanClient:
    return PcanClient(base, key=WRITE_KEY, **kw)


def test_a_client_started_before_the_server_retries_until_it_answers(server) -> None:
    _base, _env, early = server
    info = early["info"]
    assert info.service and info.model["sha256"] and "size" in info.index
    assert info.raw["settings"] == info.settings


def test_client_covers_every_route(server) -> None:
    base, _env, _early = server
    with _client(base) as c:
        made = c.ingest(
            ("a.bin", pnv_bytes(1)), id="cl-a", format="pnv-bin", northing=10.0, easting=20.0,
            run="r1", timestamp="1000", tags={"k": "v"},
        )  # fmt: skip
        assert made.created and made.submap.id == "cl-a" and made.submap.tags == {"k": "v"}
        assert made.submap.northing == 10.0 and made.submap.run == "r1"
        assert made.preprocess["was_prepared"] is True and "model" in made.timings_ms
        with pytest.raises(PcanClientError) as exc:
            c.ingest(("a.bin", pnv_bytes(2)), id="cl-a", format="pnv-bin")
        err = exc.value
        assert (err.status, err.type) == (409, "already-exists")
        assert err.title == "Already exists" and "cl-a" in err.detail and err.request_id
        replaced = c.ingest(
            ("a.bin", pnv_bytes(2)), id="cl-a", format="pnv-bin", upsert=True, northing=10,
            easting=20,
        )  # fmt: skip
        assert not replaced.created and replaced.submap.run is None  # metadata replaced too
        c.ingest(("b.bin", pnv_bytes(3)), id="cl-b", format="pnv-bin", northing=500, easting=20)
        # get / list
        got = c.get("cl-b")
        assert got.id == "cl-b" and got.has_cloud and got.raw["id"] == "cl-b"
        page = c.list(limit=10)
        assert page.total >= 2 and {s.id for s in page.items} >= {"cl-a", "cl-b"}
        assert [s.id for s in c.list(near=(10, 20, 50)).items] == ["cl-a"]
        assert {s.id for s in c.iter_submaps(page=1)} >= {"cl-a", "cl-b"}
        # query: typed result, the whole answer in raw, attention per kept point
        res = c.query(("q.bin", pnv_bytes(2)), format="pnv-bin", top_k=2, attention="points")
        assert isinstance(res, QueryResult)
        assert res.matches[0].submap.id == "cl-a" and res.matches[0].distance < 1e-3
        assert res.matches[0].raw["submap"]["id"] == "cl-a"
        assert res.attention is not None and res.attention.mode == "points"
        assert len(res.attention.values) == len(res.attention.points) == 4096
        assert res.raw["model"] == res.model == made.submap.model_sha
        near = c.query(("q.bin", pnv_bytes(3)), format="pnv-bin", near=(500, 20, 30))
        assert [m.submap.id for m in near.matches] == ["cl-b"]
        assert near.matches[0].distance_m == pytest.approx(0.0)
        # delete, then get answers 404 as one error type
        c.delete("cl-b")
        with pytest.raises(PcanClientError) as exc:
            c.get("cl-b")
        assert exc.value.status == 404 and exc.value.type == "not-found"
        # a bad cloud: the service's problem body, unchanged
        with pytest.raises(PcanClientError) as exc:
            c.query(("x.bin", b"\0" * 36))
        assert exc.value.status == 422 and exc.value.type == "ambiguous-format"
        assert "format=xyz32-bin" in exc.value.detail and exc.value.field == "format"


def test_client_bulk_and_info(server, tmp_path: Path) -> None:
    from support.toybench import make_toy_benchmark

    base, _env, _early = server
    root = make_toy_benchmark(tmp_path / "b", runs=2, n=4, with_train=False, with_labels=False)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        tf.add(Path(root) / "toy" / "run_00", arcname="run_00")
    with _client(base) as c:
        before = c.info().index["size"]
        bulk = c.bulk(("run_00.tar.gz", buf.getvalue()), run="bulkrun")
        assert (bulk.created, bulk.failed, bulk.rows) == (4, 0, 4)
        assert bulk.csv and not bulk.results_truncated and bulk.raw["created"] == 4
        assert c.info().index["size"] == before + 4
        assert c.list(run="bulkrun").total == 4


def test_extra_form_fields_pass_through_and_unknown_answer_fields_stay(server) -> None:
    base, _env, _early = server
    sent: list[bytes] = []
    with _client(base) as c:
        c._http.event_hooks["request"] = [lambda req: sent.append(req.read())]
        c.ingest(("v.bin", pnv_bytes(9)), id="cl-v", format="pnv-bin")
        # fields of the query route's verification: sent as they are
        res = c.query(("q.bin", pnv_bytes(9)), format="pnv-bin", verify="off", verify_top=3)
        c.query(("q.bin", pnv_bytes(9)), format="pnv-bin", flag=True)
    assert b'name="flag"\r\n\r\ntrue' in sent[-1]  # booleans as true/false
    body = sent[-2]
    assert b'name="verify"\r\n\r\noff' in body and b'name="verify_top"\r\n\r\n3' in body
    assert res.matches[0].submap.id == "cl-v"
    # a newer service's fields (per match and top level) are kept in raw
    answer = dict(res.raw, verified_top=1)
    answer["matches"] = [dict(res.raw["matches"][0], verified=True, novel=[[1.0]])]
    newer = QueryResult.from_json(answer)
    assert newer.raw["verified_top"] == 1 and newer.matches[0].raw["novel"] == [[1.0]]
    assert newer.matches[0].verified is True  # a known field is typed as well


def test_429_with_retry_after_is_waited_out(server) -> None:
    base, _env, _early = server
    # wrong keys beyond PCAN_AUTH__MAX_FAILURES: this address answers 429 + Retry-After a while
    for _ in range(4):
        httpx.delete(f"{base}/v1/submaps/nope", headers={"X-API-Key": "wrong"})
    r = httpx.delete(f"{base}/v1/submaps/nope", headers={"X-API-Key": "wrong"})
    assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1
    # regression: the right key is never locked out by someone else's wrong ones
    right = httpx.delete(f"{base}/v1/submaps/nope", headers={"X-API-Key": WRITE_KEY})
    assert right.status_code == 404
    wrong = PcanClient(base, key="wrong", retries=0)
    with wrong, pytest.raises(PcanClientError) as exc:
        wrong.delete("nope")
    assert exc.value.status == 429 and exc.value.retry_after_s >= 1
    start = time.monotonic()
    wrong = PcanClient(base, key="wrong", retries=5)
    with wrong, pytest.raises(PcanClientError) as exc:
        wrong.delete("nope")  # waits out Retry-After, then the key itself is refused
    assert exc.value.status == 401
    assert time.monotonic() - start >= 0.9
    time.sleep(FAILURE_WINDOW_S + 0.2)  # leave the address unblocked for the other tests


def test_forwarded_addresses_are_not_trusted_unless_configured(server) -> None:
    """Regression: 40 wrong keys with rotating X-Forwarded-For never got a 429, because
    uvicorn trusted the header from any loopback peer."""
    base, _env, _early = server
    codes = []
    for i in range(8):
        headers = {"X-API-Key": "wrong", "X-Forwarded-For": f"10.0.0.{i}"}
        codes.append(httpx.delete(f"{base}/v1/submaps/nope", headers=headers).status_code)
    assert codes[:3] == [401, 401, 401] and set(codes[3:]) == {429}, codes
    right = httpx.delete(f"{base}/v1/submaps/nope", headers={"X-API-Key": WRITE_KEY})
    assert right.status_code == 404
    time.sleep(FAILURE_WINDOW_S + 0.2)


def test_no_answer_is_one_error_type() -> None:
    client = PcanClient(f"http://127.0.0.1:{_free_port()}", retries=1, backoff_s=0.01)
    with client, pytest.raises(PcanClientError) as exc:
        client.info()
    assert exc.value.status is None and exc.value.type == "connection-error"


def _pcan(env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args], env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip


@pytest.mark.skipif(not KITTI_SEQ.is_dir(), reason=f"shared KITTI sequence not at {KITTI_SEQ}")
def test_pcan_ingest_kitti_sequence_then_pcan_query(server, tmp_path: Path) -> None:
    base, env, _early = server
    first = _pcan(env, "ingest", str(KITTI_SEQ), "--url", base, "--key", WRITE_KEY)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "stored 6, already there 0, failed 0" in first.stdout
    again = _pcan(env, "ingest", str(KITTI_SEQ), "--url", base, "--key", WRITE_KEY)
    assert "stored 0, already there 6, failed 0" in again.stdout
    # regression: the resume state is checked against the service; a submap deleted
    # there is sent again (it said "already there 6" and exited 0), and a wrong key shows
    with _client(base) as c:
        c.delete("kitti-00_000003")
        assert c.existing(["kitti-00_000003", "kitti-00_000005", "nope"]) == {"kitti-00_000005"}
    wrong = _pcan(env, "ingest", str(KITTI_SEQ), "--url", base, "--key", "wrong")
    assert wrong.returncode == 2 and "401" in wrong.stderr, wrong.stdout + wrong.stderr
    resumed = _pcan(env, "ingest", str(KITTI_SEQ), "--url", base, "--key", WRITE_KEY)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "stored 1, already there 5, failed 0" in resumed.stdout
    assert "1 of 6 submaps recorded as stored are not on the service" in resumed.stdout
    with _client(base) as c:
        rec = c.get("kitti-00_000015")
        assert rec.run == "kitti-00" and rec.timestamp == "1.555212"
        assert rec.northing == pytest.approx(12.576, abs=2e-3)  # velodyne_positions.csv, z
        assert rec.easting == pytest.approx(-0.705, abs=2e-3)  # and x
    scan = KITTI_SEQ / "velodyne" / "000005.bin"
    table = _pcan(env, "query", str(scan), "--url", base, "--top-k", "3", "--near", "4", "0", "5")
    assert table.returncode == 0, table.stderr
    lines = table.stdout.splitlines()
    # the verdict first (the tiny model has no calibration: no confidence)
    assert lines[0].startswith("verification verified (") and "confidence - " in lines[0]
    head = ["rank", "id", "distance", "metres", "verified", "score", "yaw", "translation", "run",
            "northing", "easting"]  # fmt: skip
    assert lines[1].split()[:11] == head  # then any scalar match fields the service adds
    assert lines[2].split()[:2] == ["1", "kitti-00_000005"]
    within_5m = {f"kitti-00_00000{i}" for i in (1, 2, 3, 5)}  # of (4, 0): frames 1-5
    assert {ln.split()[1] for ln in lines[2:5]} <= within_5m
    assert all(float(ln.split()[3]) <= 5 for ln in lines[2:5])
    assert lines[2].split()[4] == "yes"  # the scan itself verifies, with yaw and translation
    assert float(lines[2].split()[6]) == pytest.approx(0.0, abs=1.0)
    assert len(lines[2].split()[7].split(",")) == 3
    quality = next(ln for ln in lines if ln.startswith("query: "))
    assert "kept points" in quality and "rank 3" in quality and "outside the crop" in quality
    assert "tight_score" in lines[1] and "overlap_score" in lines[1]
    assert any(ln.startswith("global pose") for ln in lines)
    with _client(base) as c:
        res = c.query(scan, format="kitti-bin", top_k=2)
    assert res.verification.status == "verified" and res.verification.checked == 5
    assert res.confidence is None and res.query_quality["rank"] == 3
    out = tmp_path / "attention.ply"
    js = _pcan(env, "query", str(scan), "--url", base, "--json", "--attention-ply", str(out))
    assert js.returncode == 0, js.stderr
    answer = json.loads(js.stdout)
    assert answer["matches"][0]["submap"]["id"] == "kitti-00_000005"
    cloud, original = read_path(out), read_path(scan)
    np.testing.assert_array_equal(cloud.xyz, original.xyz)
    assert list(cloud.fields) == ["intensity", "attention"]
    np.testing.assert_array_equal(cloud.fields["attention"], answer["attention"]["values"])
    assert cloud.fields["attention"].dtype == np.float32
    bad = _pcan(env, "query", str(tmp_path / "missing.pcd"), "--url", base)
    assert bad.returncode == 2 and "missing.pcd" in bad.stderr


def test_pcan_ingest_a_folder_of_pcd_scans_with_a_positions_csv(server, tmp_path: Path) -> None:
    base, env, _early = server
    folder = tmp_path / "drive"
    (folder / "scans").mkdir(parents=True)
    for i in range(3):
        (folder / "scans" / f"{i:04d}.pcd").write_bytes(to_bytes(pnv_cloud(20 + i), "pcd"))
    (folder / "poses.csv").write_text("easting,stem,northing\n1,0000,100\n2,0001,200\n3,0002,300\n")
    done = _pcan(env, "ingest", str(folder), "--url", base, "--key", WRITE_KEY, "--every-m", "150")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "stored 2, already there 0, failed 0" in done.stdout  # 0000 and 0002
    with _client(base) as c:
        assert c.get("drive_0002").northing == 300.0
        res = c.query(folder / "scans" / "0002.pcd", top_k=1)  # the format from the name
        assert res.matches[0].submap.id == "drive_0002"


def pnv_cloud(seed: int) -> np.ndarray:
    from helpers import prepared_cloud

    return prepared_cloud(seed)


def test_pcan_ingest_a_ros2_mcap_bag(server, tmp_path: Path) -> None:
    from test_sources import BAG_T0, write_bag

    base, env, _early = server
    bag = write_bag(tmp_path / "bagrun", "mcap", points=4096, scale=1.0, nan=False)  # prepared
    done = _pcan(env, "ingest", str(bag), "--url", base, "--key", WRITE_KEY)
    assert done.returncode == 0, done.stdout[-3000:]
    assert "stored 3, already there 0, failed 0" in done.stdout
    with _client(base) as c:
        rec = c.get(f"bagrun_{BAG_T0 + 1_250_000_000}")
        assert rec.run == "bagrun" and rec.easting == pytest.approx(2.5)
        assert rec.northing == pytest.approx(1.25)


def _problem_body(status: int, type_: str) -> bytes:
    return json.dumps({"type": type_, "title": "t", "status": status, "detail": "d"}).encode()


@pytest.mark.parametrize("status", [301, 302, 307, 308])
def test_a_redirect_is_a_client_error_never_followed(status: int) -> None:
    """Regression: a 3xx became a raw AttributeError, TypeError or JSONDecodeError."""
    srv = _Scripted(status, {"location": "http://127.0.0.1:9/elsewhere"}, b"<html>moved</html>")
    try:
        with PcanClient(srv.url, retries=2, backoff_s=0.01) as c:
            for call in (c.info, c.list, lambda: c.ingest(pnv_bytes(1), format="pnv-bin")):
                with pytest.raises(PcanClientError) as exc:
                    call()
                assert exc.value.status == status and exc.value.type == "redirect"
                assert "elsewhere" in exc.value.detail
        assert srv.count == {"GET": 2, "POST": 1}  # not followed, not retried
    finally:
        srv.close()


def test_a_create_is_sent_once_after_a_503_that_read_the_body() -> None:
    """Regression: one ingest() against a 503 made 4 POSTs. A lost COMMIT answers 503
    storage-unavailable, so the retry stored the submap twice. Now: once."""
    srv = _Scripted(503, {"content-type": "application/problem+json", "retry-after": "1"},
                    _problem_body(503, "storage-unavailable"))  # fmt: skip
    try:
        with PcanClient(srv.url, retries=3, backoff_s=0.01, max_retry_after_s=0.01) as c:
            with pytest.raises(PcanClientError) as exc:
                c.ingest(pnv_bytes(1), format="pnv-bin")
            assert exc.value.status == 503
            assert srv.count == {"POST": 1}
            with pytest.raises(PcanClientError):
                c.list()  # a read is retried as before
            assert srv.count == {"POST": 1, "GET": 4}
    finally:
        srv.close()


def test_a_create_the_service_never_read_is_retried() -> None:
    srv = _Scripted(
        503,
        {"content-type": "application/problem+json", "retry-after": "1",
         "x-pcan-unprocessed": "true"},
        _problem_body(503, "overloaded"),
    )  # fmt: skip
    try:
        client = PcanClient(srv.url, retries=2, backoff_s=0.01, max_retry_after_s=0.01)
        with client, pytest.raises(PcanClientError):
            client.ingest(pnv_bytes(1), format="pnv-bin")
        assert srv.count == {"POST": 3}  # the first try and 2 retries
    finally:
        srv.close()


def test_reindex_online_exits_1_when_the_service_forgets_the_rollout(monkeypatch) -> None:
    """Regression: after a restart mid-rollout the service answers ``idle``, and
    ``pcan reindex --online`` polled for ever. Now exit 1 after a short grace."""
    from typer.testing import CliRunner

    import service.commands.reindex as reindex
    from service.cli import app
    from support.scripted import json_reply

    status = {"state": "idle", "total": 0, "done": 0, "replayed": 0, "error": None,
              "from_sha": None, "to_sha": None}  # fmt: skip
    started = {**status, "state": "embedding", "from_sha": "a" * 64, "to_sha": "b" * 64}
    srv = _Scripted(by_method={"POST": json_reply(202, started), "GET": json_reply(200, status)})
    monkeypatch.setattr(reindex, "POLL_S", 0.05)
    monkeypatch.setattr(reindex, "IDLE_GRACE_S", 0.3)
    try:
        res = CliRunner().invoke(
            app, ["reindex", "--online", "--model", "m.onnx", "--url", srv.url, "--key", "k"]
        )
        assert res.exit_code == 1, res.output
        assert "idle" in res.output and "lost" in res.output
        assert 2 <= srv.count["GET"] < 100  # bounded
    finally:
        srv.close()
