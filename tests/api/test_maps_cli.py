"""Named maps end to end: the client's maps API and its map-scoped routes, `pcan maps`,
`pcan ingest --map` (with its extent and frame guard) and `pcan query --map`, one file or a whole
drive, against a real `pcan serve` (uvicorn on 127.0.0.1, the tiny exported model, real faiss and
SQLite).

Real data: KITTI odometry sequence 00 (CC BY-NC-SA 3.0, A. Geiger et al., CVPR 2012) and Oxford
RobotCar submaps via DH3D (CC BY-NC-SA 4.0, W. Maddern et al., IJRR 2017) from ../shared/data."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import socket
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
from apihelpers import OXFORD, WRITE_KEY, pnv_bytes

from service.client import GlobalPose, MapClient, PcanClient, PcanClientError, Pose
from service.drive import SCAN_COLUMNS
from service.paths import KITTI_ODOMETRY
from support.scripted import Scripted, json_reply

REPO = Path(__file__).resolve().parents[2]
KITTI_SEQ = KITTI_ODOMETRY / "sequences" / "00"
KITTI_IDS = [f"kitti-00_{f:06d}" for f in (0, 1, 2, 3, 5, 15)]
NOV_111 = OXFORD / "2015-11-13-10-28-08" / "111.bin"
needs_kitti = pytest.mark.skipif(not KITTI_SEQ.is_dir(), reason=f"no KITTI sequence at {KITTI_SEQ}")
needs_oxford = pytest.mark.skipif(not NOV_111.is_file(), reason=f"no Oxford submap at {NOV_111}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tiny_model: Path, tmp_path_factory: pytest.TempPathFactory):
    """(base URL, env for `pcan` subprocesses) of a `pcan serve` on a free port."""
    tmp = tmp_path_factory.mktemp("maps_cli_server")
    env = {
        **os.environ,
        "PCAN_MODEL__PATH": str(tiny_model),
        "PCAN_MODEL__THREADS": "1",
        "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
        "PCAN_INDEX__DATA_DIR": str(tmp / "data"),
        "PCAN_AUTH__WRITE_KEYS": json.dumps([WRITE_KEY]),
        "PCAN_VERIFY__MAX_DESCRIPTOR_DISTANCE": "2",  # the tiny model's descriptors lie far apart
        "HOME": str(tmp),  # pcan ingest's state file lives under ~/.cache
        "PCAN_API_KEY": WRITE_KEY,
    }
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    log = tmp / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(port)],
            env=env, cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    try:
        with PcanClient(base, retries=240, backoff_s=0.25, max_backoff_s=0.5) as c:
            try:
                c.info()
            except PcanClientError as exc:
                raise AssertionError(f"no server: {exc}\n{log.read_text()[-3000:]}") from exc
        yield base, env
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _pcan(env: dict, *args: str, input: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args], env=env, capture_output=True, text=True,
        timeout=600, input=input,
    )  # fmt: skip


def _client(base: str) -> PcanClient:
    return PcanClient(base, key=WRITE_KEY)


def _bulk_archive(tmp: Path) -> bytes:
    """A tar.gz of a PointNetVLAD run folder of three prepared submaps (the toy benchmark)."""
    from support.toybench import make_toy_benchmark

    root = make_toy_benchmark(tmp / "b", runs=2, n=3, with_train=False, with_labels=False)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        tf.add(Path(root) / "toy" / "run_00", arcname="run_00")
    return buf.getvalue()


# --- the client ----------------------------------------------------------------------------------
def test_client_maps_api_and_every_route_family_on_a_named_map(server, tmp_path) -> None:
    base, _env = server
    with _client(base) as c:
        made = c.create_map("alpha", description="the alpha map", frame="local")
        assert (made.name, made.description, made.frame, made.count) == (
            "alpha", "the alpha map", "local", 0,
        )  # fmt: skip
        listed = {m.name: m for m in c.maps()}
        assert listed["alpha"].count == 0 and listed["alpha"].frame == "local"
        assert "default" in listed
        assert c.describe_map("alpha").bbox is None  # nothing positioned yet
        m = c.map("alpha")
        assert isinstance(m, MapClient) and m.name == "alpha"
        # create (POST), 409, upsert (PUT), get, list, iter, existing
        first = m.ingest(("a.bin", pnv_bytes(1)), id="al-a", format="pnv-bin", northing=10.0,
                         easting=20.0, run="r1")  # fmt: skip
        assert first.created and first.submap.map == "alpha"
        with pytest.raises(PcanClientError) as exc:
            m.ingest(("a.bin", pnv_bytes(1)), id="al-a", format="pnv-bin")
        assert exc.value.status == 409
        again = m.ingest(("a.bin", pnv_bytes(1)), id="al-a", format="pnv-bin", upsert=True,
                         northing=10.0, easting=20.0, run="r1")  # fmt: skip
        assert not again.created
        m.ingest(("b.bin", pnv_bytes(2)), id="al-b", format="pnv-bin", northing=600, easting=20)
        assert m.get("al-b").northing == 600 and m.get("al-b").map == "alpha"
        page = m.list(limit=10)
        assert page.total == 2 and {s.id for s in page.items} == {"al-a", "al-b"}
        assert [s.id for s in m.list(near=(10, 20, 50)).items] == ["al-a"]
        assert {s.id for s in m.iter_submaps(page=1)} == {"al-a", "al-b"}
        assert m.existing(["al-a", "al-b", "nope"]) == {"al-a", "al-b"}
        # the routes without /v1/maps/{map} serve another map: the submap is not there
        with pytest.raises(PcanClientError) as exc:
            c.get("al-a")
        assert exc.value.status == 404
        assert c.describe_map("alpha").bbox == {"northing": [10.0, 600.0], "easting": [20.0, 20.0]}
        # query: only this map's submaps, typed answer
        res = m.query(("q.bin", pnv_bytes(2)), format="pnv-bin", top_k=5)
        assert [x.submap.id for x in res.matches][0] == "al-b"
        assert {x.submap.map for x in res.matches} == {"alpha"}
        assert res.verification.status == "unavailable"  # a prepared cloud: no metric frame
        assert res.matches[0].verified is None and res.matches[0].pose is None
        assert res.global_pose is None
        # bulk, delete by filter, delete one
        bulk = m.bulk(("run.tar.gz", _bulk_archive(tmp_path)), run="bulk-run")
        assert (bulk.created, bulk.failed) == (3, 0)
        assert m.list(run="bulk-run").total == 3
        assert m.delete_where(run="bulk-run") == 3
        m.delete("al-b")
        with pytest.raises(PcanClientError) as exc:
            m.get("al-b")
        assert exc.value.status == 404
        # a map that does not exist: 404 with field "map", on every route family
        ghost = c.map("ghost")
        for call in (ghost.list, lambda: ghost.get("x"), lambda: ghost.existing(["x"]),
                     lambda: ghost.query(("q.bin", pnv_bytes(2)), format="pnv-bin")):  # fmt: skip
            with pytest.raises(PcanClientError) as exc:
                call()
            assert (exc.value.status, exc.value.field) == (404, "map")
        c.delete_map("alpha")
        with pytest.raises(PcanClientError) as exc:
            c.describe_map("alpha")
        assert exc.value.status == 404
        assert "alpha" not in {x.name for x in c.maps()}


@needs_kitti
def test_typed_verdict_pose_and_match_fields_of_a_real_scan(server) -> None:
    base, _env = server
    scan = KITTI_SEQ / "velodyne" / "000005.bin"
    with _client(base) as c:
        c.create_map("typed", frame="local")
        m = c.map("typed")
        for f in ("000003", "000005"):
            m.ingest(KITTI_SEQ / "velodyne" / f"{f}.bin", id=f"typed-{f}", northing=0, easting=0)
        res = m.query(scan, top_k=2)
        c.delete_map("typed")
    assert res.verification.status == "verified" and res.verification.checked == 2
    best = res.matches[0]
    assert best.submap.id == "typed-000005" and best.verified is True
    assert isinstance(best.pose, Pose) and len(best.pose.matrix) == 4
    assert best.pose.yaw_deg == pytest.approx(0.0, abs=1.0)
    assert best.pose.translation == pytest.approx([0, 0, 0], abs=0.2)
    assert len(best.pose.quaternion) == 4 and 0.4 < best.score <= 1.0
    assert best.raw["score"] == best.score  # the same numbers as the JSON
    assert res.confidence is None  # the tiny model ships no calibration
    assert res.query_quality["rank"] == 3
    # uploaded without a pose: verified, but no global pose, and the service says why
    assert res.global_pose is None and res.raw["global_pose"] is None
    assert "typed-000005" in res.global_pose_reason and "no pose" in res.global_pose_reason


# --- pcan maps -----------------------------------------------------------------------------------
def test_pcan_maps_list_create_describe_delete(server) -> None:
    base, env = server
    made = _pcan(env, "maps", "create", "beta", "--frame", "UTM:30n", "--description", "b map",
                 "--url", base)  # fmt: skip
    assert made.returncode == 0, made.stderr
    assert "created map 'beta' (frame utm:30N)" in made.stdout
    listed = _pcan(env, "maps", "list", "--url", base)
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    assert lines[0].split() == ["name", "count", "frame", "description"]
    assert ["beta", "0", "utm:30N", "b", "map"] in [ln.split() for ln in lines]
    as_json = json.loads(_pcan(env, "maps", "list", "--url", base, "--json").stdout)
    assert {"name": "beta", "frame": "utm:30N", "count": 0}.items() <= next(
        x for x in as_json if x["name"] == "beta"
    ).items()
    described = _pcan(env, "maps", "describe", "beta", "--url", base)
    assert described.returncode == 0, described.stderr
    assert "frame        utm:30N" in described.stdout and "submaps      0" in described.stdout
    assert "no positioned submaps" in described.stdout
    bad = _pcan(env, "maps", "create", "gamma", "--frame", "mercator", "--url", base)
    assert bad.returncode == 2 and "--frame must be" in bad.stderr
    taken = _pcan(env, "maps", "create", "beta", "--url", base)
    assert taken.returncode == 2 and "409" in taken.stderr
    kept = _pcan(env, "maps", "delete", "beta", "--url", base, input="n\n")
    assert kept.returncode == 1 and "delete map 'beta' and its 0 submaps?" in kept.stdout
    gone = _pcan(env, "maps", "delete", "beta", "--yes", "--url", base)
    assert gone.returncode == 0 and "deleted map 'beta'" in gone.stdout
    missing = _pcan(env, "maps", "describe", "beta", "--url", base)
    assert missing.returncode == 2
    assert "map 'beta' does not exist (pcan maps list)" in missing.stderr
    protected = _pcan(env, "maps", "delete", "default", "--yes", "--url", base)
    assert protected.returncode == 2 and "409" in protected.stderr
    nobody = _pcan(env, "maps", "list", "--url", f"http://127.0.0.1:{_free_port()}")
    assert nobody.returncode == 3 and "no answer" in nobody.stderr


# --- pcan ingest --map / pcan query --map, one file and a drive ----------------------------------
@needs_kitti
def test_kitti_into_its_own_local_map_then_one_file_and_the_whole_drive(server, tmp_path) -> None:
    base, env = server
    assert _pcan(env, "maps", "create", "kitti", "--frame", "local", "--url", base).returncode == 0
    ingest = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "kitti", "--url", base)
    assert ingest.returncode == 0, ingest.stderr[-3000:]
    assert "stored 6, already there 0, failed 0" in ingest.stdout
    again = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "kitti", "--url", base)
    assert "stored 0, already there 6, failed 0" in again.stdout
    with _client(base) as c:
        assert {s.id for s in c.map("kitti").iter_submaps()} == set(KITTI_IDS)
        assert c.list().total == 0  # nothing went to the map of the routes without /v1/maps
        assert c.describe_map("kitti").count == 6
    # one file: the verdict first, then per match verified / score / yaw / translation
    scan = KITTI_SEQ / "velodyne" / "000005.bin"
    one = _pcan(env, "query", str(scan), "--map", "kitti", "--top-k", "3", "--url", base)
    assert one.returncode == 0, one.stderr
    lines = one.stdout.splitlines()
    assert lines[0].startswith("verification verified (") and "confidence - " in lines[0]
    head = lines[1].split()
    assert head[:9] == [
        "rank", "id", "distance", "verified", "score", "yaw", "translation", "run", "northing",
    ]  # fmt: skip
    first = dict(zip(head, lines[2].split(), strict=False))
    assert first["id"] == "kitti-00_000005" and first["verified"] == "yes"
    assert abs(float(first["yaw"])) < 1.0
    assert [abs(float(t)) < 0.2 for t in first["translation"].split(",")] == [True] * 3
    assert any(ln.startswith("global pose (local, via kitti-00_000005): x ") for ln in lines)
    with _client(base) as c:
        res = c.map("kitti").query(scan, top_k=1)
    gp = res.global_pose
    assert isinstance(gp, GlobalPose) and (gp.frame, gp.via) == ("local", "kitti-00_000005")
    assert res.global_pose_reason is None and gp.inlier_fraction > 0.5
    assert len(gp.matrix) == 4 and len(gp.quaternion) == 4 and gp.sigma_translation_m is not None
    # the whole drive
    out = tmp_path / "results"
    drive = _pcan(env, "query", str(KITTI_SEQ), "--map", "kitti", "--out", str(out), "--url", base)
    assert drive.returncode == 0, drive.stdout + drive.stderr[-3000:]
    _check_drive_results(out, drive.stdout, base)


def _check_drive_results(out: Path, printed: str, base: str) -> None:
    """The files of a KITTI drive queried against its own map (6 scans, all verified)."""
    (run,) = list(out.iterdir())
    with open(run / "scans.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SCAN_COLUMNS  # every column, global pose ones included
    assert len(rows) == 6 and [r["scan"] for r in rows] == KITTI_IDS
    assert all(r["top_match"] == r["scan"] for r in rows)  # each scan finds itself
    assert {r["verification"] for r in rows} == {"verified"} and not any(r["error"] for r in rows)
    assert all(float(r["latency_ms"]) > 0 and float(r["server_ms"]) > 0 for r in rows)
    assert rows[-1]["timestamp"] == "1.555212" and rows[-1]["file"].endswith("000015.bin")
    # each scan is placed by its own submap's pose (pcan ingest sends KITTI's poses): where the
    # source recorded it
    placed = [r for r in rows if r["pose_x"]]
    assert placed == rows and all(r["global_pose_reason"] == "" for r in placed)
    for r in rows:
        assert float(r["pose_x"]) == pytest.approx(float(r["recorded_easting"]), abs=0.05)
        assert float(r["pose_y"]) == pytest.approx(float(r["recorded_northing"]), abs=0.05)
    tum = (run / "poses_tum.txt").read_text().splitlines()
    kitti = (run / "poses_kitti.txt").read_text().splitlines()
    frames = (run / "poses_kitti_frames.txt").read_text().splitlines()
    assert len(tum) == len(kitti) == len(frames) == len(placed)
    for line, row in zip(tum, placed, strict=True):
        values = [float(v) for v in line.split()]
        assert len(values) == 8 and values[0] == float(row["timestamp"])  # KITTI's times.txt
        assert values[1:3] == pytest.approx([float(row["pose_x"]), float(row["pose_y"])], abs=1e-3)
        assert sum(q * q for q in values[4:]) == pytest.approx(1.0, abs=1e-4)
    for line in kitti:
        assert len([float(v) for v in line.split()]) == 12
    assert [f.split()[1] for f in frames] == [r["scan"] for r in placed]
    config = json.loads((run / "config.json").read_text())
    with _client(base) as c:
        assert config["model_sha"] == c.info().model["sha256"]
    assert config["map"] == "kitti" and config["map_frame"] == "local" and config["url"] == base
    assert config["map_given"] is True and config["source_kind"] == "kitti"
    assert config["cli_version"] and config["options"]["top_k"] == 5
    assert config["summary"]["scans"] == 6 and config["summary"]["verified"]["count"] == 6
    summary = (run / "summary.txt").read_text()
    assert "scans           6" in summary and "verified        6 (100.0 %)" in summary
    assert "latency median" in summary and "latency p95" in summary
    assert "relocalised     6 (100.0 %)" in summary and "not_in_map      0 (0.0 %)" in summary
    assert summary.strip() in printed and str(run) in printed


@needs_kitti
def test_a_drive_with_nothing_verified_exits_1_and_errors_are_rows(server, tmp_path) -> None:
    base, env = server
    with _client(base) as c:
        c.create_map("prepared")
        c.map("prepared").ingest(("p.bin", pnv_bytes(5)), id="prep-1", format="pnv-bin")
    drive = _pcan(env, "query", str(KITTI_SEQ), "--map", "prepared", "--limit", "2",
                  "--out", str(tmp_path), "--url", base, "--json")  # fmt: skip
    assert drive.returncode == 1, drive.stdout + drive.stderr[-2000:]
    summary = json.loads(drive.stdout)
    assert summary["scans"] == 2 and summary["verified"]["count"] == 0
    with open(Path(summary["results"]) / "scans.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["top_match"] for r in rows] == ["prep-1", "prep-1"]
    assert {r["verification"] for r in rows} == {"unknown"}  # no metric cloud to align onto
    assert (Path(summary["results"]) / "poses_tum.txt").read_text() == ""
    # a folder of scans of which one cannot be read: an error row, the drive goes on
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "a.ply").write_bytes(b"ply\nformat nonsense\n")
    (folder / "pos.csv").write_text("file,northing,easting\na.ply,0,0\n")
    broken = _pcan(env, "query", str(folder), "--map", "prepared", "--out", str(tmp_path / "b"),
                   "--url", base, "--json", "--no-progress")  # fmt: skip
    assert broken.returncode == 1, broken.stdout + broken.stderr[-2000:]
    assert json.loads(broken.stdout)["errors"] == 1
    # the map must exist: exit 2 before anything is written
    ghost = _pcan(env, "query", str(KITTI_SEQ), "--map", "ghost", "--out", str(tmp_path / "g"),
                  "--url", base)  # fmt: skip
    assert ghost.returncode == 2 and "map 'ghost' does not exist (pcan maps list)" in ghost.stderr
    assert not (tmp_path / "g").exists()
    one = _pcan(env, "query", str(KITTI_SEQ / "velodyne" / "000000.bin"), "--map", "ghost",
                "--url", base)  # fmt: skip
    assert one.returncode == 2 and "map 'ghost' does not exist (pcan maps list)" in one.stderr
    nobody = _pcan(env, "query", str(KITTI_SEQ), "--url", f"http://127.0.0.1:{_free_port()}",
                   "--out", str(tmp_path / "n"))  # fmt: skip
    assert nobody.returncode == 3 and not (tmp_path / "n").exists()


@needs_kitti
@needs_oxford
def test_ingest_refuses_a_source_outside_the_maps_extent_or_frame(server, tmp_path) -> None:
    base, env = server
    with _client(base) as c:
        c.create_map("utm-place")  # frame unspecified: only the extent is checked
        c.map("utm-place").ingest(NOV_111, id="ox-111", format="xyz32-bin",
                                  northing=5735694.4, easting=620088.3)  # fmt: skip
        c.create_map("utm-frame", frame="utm:30N")  # empty: only the frame is checked
    far = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "utm-place", "--url", base)
    assert far.returncode == 2, far.stdout + far.stderr
    assert "outside map 'utm-place'" in far.stderr and "--force" in far.stderr
    assert "northing 5735694.4..5735694.4, easting 620088.3..620088.3" in far.stderr
    # the source's extent (KITTI frames 0-15 drive 12.9 m forward), and what to do instead
    assert re.search(r"positions \(northing -?0\.\d\.\.12\.\d, easting ", far.stderr), far.stderr
    assert "--map NAME" in far.stderr
    frame = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "utm-frame", "--url", base)
    assert frame.returncode == 2 and "'local' frame" in frame.stderr and "'utm:30N'" in frame.stderr
    with _client(base) as c:
        assert c.describe_map("utm-place").count == 1 and c.describe_map("utm-frame").count == 0
    # within the gap: a folder of scans a few km away is fine; --max-gap-m tightens it
    folder = tmp_path / "near"
    (folder / "scans").mkdir(parents=True)
    (folder / "scans" / "n1.bin").write_bytes(pnv_bytes(7))
    (folder / "pos.csv").write_text("stem,northing,easting\nn1,5737000,621000\n")
    args = ("ingest", str(folder), "--map", "utm-place", "--format", "pnv-bin", "--url", base)
    tight = _pcan(env, *args, "--max-gap-m", "1000")
    assert tight.returncode == 2 and "more than --max-gap-m 1,000" in tight.stderr
    near = _pcan(env, *args)
    assert near.returncode == 0, near.stderr[-2000:]
    assert "stored 1, already there 0, failed 0" in near.stdout
    forced = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "utm-frame", "--force", "--run",
                   "kitti-forced", "--url", base)  # fmt: skip
    assert forced.returncode == 0, forced.stderr[-2000:]
    assert "stored 6, already there 0, failed 0" in forced.stdout
    missing = _pcan(env, "ingest", str(KITTI_SEQ), "--map", "ghost", "--url", base)
    assert missing.returncode == 2
    assert "map 'ghost' does not exist (pcan maps list)" in missing.stderr
    # without --map: checked against the map the routes without /v1/maps/{map} serve, as in the
    # demo (whose 'oxford' map is UTM)
    with _client(base) as c:
        c.ingest(NOV_111, id="ox-default", format="xyz32-bin", northing=5735694.4,
                 easting=620088.3)  # fmt: skip
    unscoped = _pcan(env, "ingest", str(KITTI_SEQ), "--run", "kitti-unscoped", "--url", base)
    assert unscoped.returncode == 2 and "outside map 'default'" in unscoped.stderr
    with _client(base) as c:
        c.delete("ox-default")
        assert c.list().total == 0


# --- the answer's pose, as the drive writes it (a scripted service) ------------------------------
def test_a_drive_writes_the_global_poses_the_service_answers(tmp_path) -> None:
    """The writers of poses_tum.txt / poses_kitti.txt against a scripted answer with a global
    pose: what the real service sends once it places a scan (the quaternion is w, x, y, z)."""
    yaw = 0.5  # rad
    cz, sz = math.cos(yaw), math.sin(yaw)
    matrix = [[cz, -sz, 0, 100.5], [sz, cz, 0, -20.25], [0, 0, 1, 1.5], [0, 0, 0, 1]]
    quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    answer = {
        "matches": [{"rank": 1, "distance": 0.1, "submap": {"id": "s1", "position": {}},
                     "verified": True, "score": 0.9,
                     "pose": {"matrix": matrix, "translation": [100.5, -20.25, 1.5],
                              "yaw_deg": 28.65, "quaternion": quat}}],
        "global_pose": {"frame": "local", "via": "s1", "matrix": matrix,
                        "translation": [100.5, -20.25, 1.5], "yaw_deg": 28.6479,
                        "quaternion": quat, "covariance": None, "sigma_translation_m": 0.05,
                        "sigma_yaw_deg": 0.2, "inlier_fraction": 0.8, "rmse_m": 0.1},
        "global_pose_reason": None, "confidence": 0.93,
        "verification": {"status": "verified", "checked": 1, "verified": 1, "top": 1},
        "model": "m" * 64, "preprocess": {}, "timings_ms": {"model": 5.0},
    }  # fmt: skip
    # every GET gets this: /v1/info, and /v1/maps/default (the map the drive reads first)
    info = {"service": "pcan", "version": "x", "model": {"sha256": "abc"}, "index": {},
            "settings": {"api": {"default_map": "default"}}, "name": "default",
            "frame": "local", "count": 1}  # fmt: skip
    srv = Scripted(by_method={"GET": json_reply(200, info), "POST": json_reply(200, answer)})
    folder = tmp_path / "drive"
    folder.mkdir()
    for i in range(2):
        (folder / f"{i}.bin").write_bytes(pnv_bytes(i))
    (folder / "p.csv").write_text("file,northing,easting,timestamp\n0.bin,0,0,1600000000123456789\n"
                                  "1.bin,1,0,not-a-number\n")  # fmt: skip
    env = {**os.environ, "HOME": str(tmp_path)}
    try:
        one = _pcan(env, "query", str(folder / "0.bin"), "--format", "pnv-bin", "--url", srv.url)
        assert one.returncode == 0, one.stderr
        assert "global pose (local, via s1): x 100.50 y -20.25 z 1.50 m, yaw 28.6 deg" in one.stdout
        assert one.stdout.startswith("verification verified (1 of 1 checked verified); "
                                     "confidence 93 %")  # fmt: skip
        drive = _pcan(env, "query", str(folder), "--format", "pnv-bin", "--url", srv.url,
                      "--out", str(tmp_path / "r"))  # fmt: skip
        assert drive.returncode == 0, drive.stdout + drive.stderr
    finally:
        srv.close()
    (run,) = list((tmp_path / "r").iterdir())
    tum = [
        [float(v) for v in ln.split()] for ln in (run / "poses_tum.txt").read_text().splitlines()
    ]
    assert [t[0] for t in tum] == [pytest.approx(1600000000.123456789), 1.0]  # ns -> s; index
    assert tum[0][1:] == pytest.approx([100.5, -20.25, 1.5, 0.0, 0.0, quat[3], quat[0]])
    kitti = (run / "poses_kitti.txt").read_text().splitlines()
    assert [float(v) for v in kitti[0].split()] == pytest.approx(sum(matrix[:3], []))
    assert (run / "poses_kitti_frames.txt").read_text() == "0 drive_0\n1 drive_1\n"
    with open(run / "scans.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["pose_x"] == "100.500" and rows[0]["pose_yaw_deg"] == "28.648"
    assert rows[0]["confidence"] == "0.93" and rows[0]["top_verified"] == "true"
    assert "relocalised     2 (100.0 %)" in (run / "summary.txt").read_text()
    config = json.loads((run / "config.json").read_text())
    assert (config["map"], config["map_given"], config["map_frame"]) == ("default", False, "local")
    assert config["model_sha"] == "abc"


def test_a_ros2_mcap_drive_into_and_against_its_own_map(server, tmp_path) -> None:
    """A bag is a drive too: every PointCloud2 message a scan (prepared 4096-point clouds here,
    so nothing has a metric frame to verify: exit 1)."""
    from test_sources import BAG_T0, write_bag

    base, env = server
    bag = write_bag(tmp_path / "bagdrive", "mcap", points=4096, scale=1.0, nan=False)
    assert _pcan(env, "maps", "create", "bags", "--url", base).returncode == 0
    done = _pcan(env, "ingest", str(bag), "--map", "bags", "--url", base)
    assert done.returncode == 0 and "stored 3, already there 0, failed 0" in done.stdout
    drive = _pcan(env, "query", str(bag), "--map", "bags", "--top-k", "2", "--out",
                  str(tmp_path / "r"), "--url", base, "--json")  # fmt: skip
    assert drive.returncode == 1, drive.stdout + drive.stderr[-2000:]
    summary = json.loads(drive.stdout)
    with open(Path(summary["results"]) / "scans.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    ids = [f"bagdrive_{BAG_T0 + 250_000_000 + k * 1_000_000_000}" for k in range(3)]
    assert [r["scan"] for r in rows] == ids and [r["top_match"] for r in rows] == ids
    assert [r["timestamp"] for r in rows] == [i.split("_")[1] for i in ids]  # bag time, ns
    assert {r["verification"] for r in rows} == {"unavailable"} and summary["errors"] == 0
    config = json.loads((Path(summary["results"]) / "config.json").read_text())
    assert config["source_kind"] == "bag" and config["options"]["top_k"] == 2
