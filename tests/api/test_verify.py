"""Geometric verification through the HTTP API: re-ranking, pose, confidence,
"not in the map", unknown candidates, bad parameters, and the schema-1 catalog migration.

Real data from ../shared/data: KITTI odometry 00 and Oxford RobotCar (DH3D), CC BY-NC-SA.
"""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
from apihelpers import OXFORD, W, make_settings, pnv_bytes
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from service.api.app import create_app
from service.paths import KITTI_ODOMETRY

VELO = KITTI_ODOMETRY / "sequences" / "00" / "velodyne"


def _kitti(frame: str) -> tuple[str, bytes, str]:
    return (f"{frame}.bin", (VELO / f"{frame}.bin").read_bytes(), "application/octet-stream")


def _ingest(client, sid, file, fmt, **extra):
    data = {"id": sid, "format": fmt, **extra}
    r = client.post("/v1/submaps", data=data, files={"file": file}, headers=W)
    assert r.status_code == 201, r.text
    return r


def _query(client, file, fmt, **form):
    return client.post("/v1/query", data={"format": fmt, **form}, files={"file": file})


OX_MAP = ["2015-03-10-14-18-10/104.bin", "2015-03-10-14-18-10/22.bin"]


def _ox(name: str):
    return (name.replace("/", "_"), (OXFORD / name).read_bytes(), "application/octet-stream")


@pytest.fixture
def kitti_map(client: TestClient) -> TestClient:
    """KITTI frames 0-2 and two Oxford submaps (another city) in one map."""
    for f in ("000000", "000001", "000002"):
        _ingest(client, f"kitti-{f}", _kitti(f), "kitti-bin")
    for name in OX_MAP:
        _ingest(client, f"ox-{name.split('/')[1][:-4]}", _ox(name), "xyz32-bin")
    return client


def test_query_verifies_the_right_place_with_a_pose(kitti_map: TestClient) -> None:
    r = _query(kitti_map, _kitti("000003"), "kitti-bin", top_k=5)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["verification"]["status"] == "verified"
    assert body["verification"]["checked"] == 5
    first = body["matches"][0]
    assert first["submap"]["id"].startswith("kitti-") and first["verified"] is True
    assert first["score"] >= 0.45 and first["tight_score"] >= 0.22
    assert body["confidence"] is None  # the tiny test model ships no calibration
    q = body["query_quality"]
    assert q["rank"] == 3 and q["kept_points"] > 3000 and q["outside_crop"] > 0
    # frame 3 is 0.86 / 1.72 / 2.58 m ahead of frames 2 / 1 / 0 along x
    ahead = {"kitti-000002": 0.86, "kitti-000001": 1.72, "kitti-000000": 2.58}
    x = first["pose"]["translation"][0]
    assert abs(x - ahead[first["submap"]["id"]]) < 0.6, first["pose"]
    assert abs(first["pose"]["yaw_deg"]) < 2.0
    m = np.array(first["pose"]["matrix"])
    assert m.shape == (4, 4) and np.allclose(m[3], [0, 0, 0, 1])
    # every KITTI frame verifies, no Oxford submap does; verified ones come first
    by_id = {m["submap"]["id"]: m for m in body["matches"]}
    assert all(by_id[f"kitti-00000{i}"]["verified"] for i in range(3))
    assert not any(v["verified"] for k, v in by_id.items() if k.startswith("ox-"))
    flags = [m["verified"] for m in body["matches"]]
    assert flags == sorted(flags, reverse=True)
    assert sorted(m["descriptor_rank"] for m in body["matches"]) == [1, 2, 3, 4, 5]
    assert "verify" in body["timings_ms"]


def test_a_place_not_in_the_map_says_so(kitti_map: TestClient) -> None:
    # an Oxford place the map does not hold (the map's Oxford submaps are elsewhere)
    r = _query(kitti_map, _ox("2015-11-13-10-28-08/52.bin"), "xyz32-bin", top_k=3)
    body = r.json()
    assert r.status_code == 200, body
    assert body["verification"]["status"] == "not_in_map"
    assert body["confidence"] is None
    assert all(m["verified"] is False for m in body["matches"])


def test_verification_pulls_a_candidate_into_a_short_answer(kitti_map: TestClient) -> None:
    r = _query(kitti_map, _kitti("000003"), "kitti-bin", top_k=1, verify_top=5)
    (m,) = r.json()["matches"]
    assert m["verified"] and m["submap"]["id"].startswith("kitti-")


def test_verify_off_and_raw_route(kitti_map: TestClient) -> None:
    body = _query(kitti_map, _kitti("000003"), "kitti-bin", verify="off").json()
    assert body["verification"]["status"] == "off" and body["confidence"] is None
    assert all(m["verified"] is None and m["pose"] is None for m in body["matches"])
    assert "verify" not in body["timings_ms"]
    raw = kitti_map.post(
        "/v1/query/raw?format=kitti-bin&top_k=2&verify=on&verify_top=3",
        content=(VELO / "000003.bin").read_bytes(),
        headers={"Content-Type": "application/octet-stream"},
    )
    assert raw.status_code == 200, raw.text
    assert raw.json()["matches"][0]["verified"] is True


def test_prepared_query_cannot_be_verified(kitti_map: TestClient) -> None:
    file = ("q.bin", pnv_bytes(3), "application/octet-stream")
    body = _query(kitti_map, file, "pnv-bin").json()
    assert body["verification"]["status"] == "unavailable" and body["confidence"] is None
    r = _query(kitti_map, file, "pnv-bin", verify="on")
    assert r.status_code == 422 and "metric" in r.json()["detail"]


@pytest.mark.parametrize(
    ("form", "field"),
    [
        ({"verify": "maybe"}, "verify"),
        ({"verify_top": 0}, "verify_top"),
        ({"verify_top": 21}, "verify_top"),
        ({"verify_top": "x"}, "verify_top"),
    ],
)
def test_bad_verify_parameters_are_422(kitti_map: TestClient, form, field) -> None:
    before = kitti_map.get("/v1/submaps").json()
    r = _query(kitti_map, _kitti("000003"), "kitti-bin", **form)
    assert r.status_code == 422, r.text
    assert field in r.text
    assert kitti_map.get("/v1/submaps").json() == before


def test_candidates_without_a_metric_cloud_are_unknown(client: TestClient) -> None:
    for i in range(3):
        _ingest(
            client, f"pnv-{i}", (f"p{i}.bin", pnv_bytes(i), "application/octet-stream"), "pnv-bin"
        )
    body = _query(client, _kitti("000003"), "kitti-bin", top_k=3).json()
    assert body["verification"]["status"] == "unknown" and body["confidence"] is None
    assert "no metric cloud" in body["verification"]["detail"]
    assert all(m["verified"] is None for m in body["matches"])


def test_a_schema_1_catalog_is_migrated_and_old_rows_verify_as_unknown(
    tiny_model, tmp_path
) -> None:
    settings = make_settings(tiny_model, tmp_path / "data")
    with TestClient(create_app(settings)) as c:
        _ingest(c, "old", _kitti("000000"), "kitti-bin")
    # make it a catalog written by schema 1: no metric column
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")
    db.execute("ALTER TABLE clouds DROP COLUMN metric")
    db.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    db.commit()
    db.close()
    with TestClient(create_app(settings)) as c:
        body = _query(c, _kitti("000001"), "kitti-bin", top_k=1).json()
        assert body["matches"][0]["submap"]["id"] == "old"
        assert body["verification"]["status"] == "unknown"
        _ingest(c, "new", _kitti("000002"), "kitti-bin")  # written by schema 2: verifiable
        body = _query(c, _kitti("000001"), "kitti-bin", top_k=2).json()
        assert body["matches"][0]["submap"]["id"] == "new" and body["matches"][0]["verified"]
    db = sqlite3.connect(tmp_path / "data" / "catalog.sqlite3")
    from service.index.catalog import SCHEMA_VERSION

    row = db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
    assert row == (str(SCHEMA_VERSION),)
    db.close()


def test_prepared_candidates_are_reused_with_the_same_answer(kitti_map: TestClient) -> None:
    pipeline = kitti_map.app.state.pipeline
    first = _query(kitti_map, _kitti("000003"), "kitti-bin", top_k=5).json()
    assert len(pipeline.candidates) == 5  # every candidate prepared once, kept
    again = _query(kitti_map, _kitti("000003"), "kitti-bin", top_k=5).json()
    assert [(m["submap"]["id"], m["score"], m["pose"]) for m in again["matches"]] == [
        (m["submap"]["id"], m["score"], m["pose"]) for m in first["matches"]
    ]
    # an upsert changes updated_at: the old preparation is not used for the new cloud
    _ingest_put = kitti_map.put(
        "/v1/submaps/kitti-000002", data={"format": "kitti-bin"},
        files={"file": _kitti("000005")}, headers=W,
    )  # fmt: skip
    assert _ingest_put.status_code == 200, _ingest_put.text
    body = _query(kitti_map, _kitti("000003"), "kitti-bin", top_k=5).json()
    m = {x["submap"]["id"]: x for x in body["matches"]}["kitti-000002"]
    assert m["pose"]["translation"][0] < 0  # now frame 5, ahead of the query: negative x
    assert len(pipeline.candidates) == 6


def test_two_far_apart_verified_candidates_are_ambiguous(client: TestClient) -> None:
    """The same place stored twice 500 m apart: both align, so neither can be trusted."""
    for sid, north in (("here", 100.0), ("there", 600.0)):
        _ingest(client, sid, _kitti("000000"), "kitti-bin", northing=north, easting=0.0)
    _ingest(client, "near", _kitti("000002"), "kitti-bin", northing=101.0, easting=0.0)
    body = _query(client, _kitti("000001"), "kitti-bin", top_k=3).json()
    v = body["verification"]
    assert v["status"] == "ambiguous", v
    assert "500 m apart" in v["detail"] and v["verified"] == 0
    assert all(m["verified"] is False for m in body["matches"])
    assert [m["descriptor_rank"] for m in body["matches"]] == [1, 2, 3]  # nothing re-ranked
    # the same places without the far copy: verified
    client.delete("/v1/submaps/there", headers=W)
    body = _query(client, _kitti("000001"), "kitti-bin", top_k=2).json()
    assert body["verification"]["status"] == "verified"


def _al(score: float, verified: bool):
    from service.pointcloud.registration import Alignment

    return Alignment(np.eye(4), score, 0.2, 0.5, verified, tight_score=score / 2)


def test_decide_keeps_the_descriptor_order_unless_a_candidate_verifies() -> None:
    from service.pipeline import decide

    none = [_al(0.4, False), _al(0.44, False), None]
    order, status, answered, detail = decide(none, [None] * 3, 40.0)
    assert order == [0, 1, 2] and status == "unknown" and "1 of 3" in detail
    order, status, _, _ = decide(none[:2], [None] * 2, 40.0)
    assert order == [0, 1] and status == "not_in_map"  # a higher score does not move it
    some = [_al(0.3, False), _al(0.5, True), _al(0.9, True), _al(0.2, False)]
    near = [(0.0, 0.0), (0.0, 5.0), (0.0, 9.0), (0.0, 900.0)]
    order, status, answered, _ = decide(some, near, 40.0)
    assert order == [2, 1, 0, 3] and status == "verified"
    assert [a.score for a in answered] == [0.9, 0.5, 0.3, 0.2]
    far = [(0.0, 0.0), (0.0, 5.0), (0.0, 60.0), (0.0, 1.0)]
    order, status, answered, detail = decide(some, far, 40.0)
    assert status == "ambiguous" and order == [0, 1, 2, 3]
    assert not any(a.verified for a in answered) and "55 m apart" in detail
    # without positions the candidates cannot be compared: verified
    assert decide(some, [None] * 4, 40.0)[1] == "verified"


def test_a_rank_deficient_query_is_unverifiable_through_the_api(kitti_map: TestClient) -> None:
    line = np.zeros((5000, 3), np.float32)
    line[:, 0] = np.linspace(-20, 20, 5000)
    line[:, 2] = 1.0
    four = np.zeros((5000, 4), np.float32)
    four[:, :3] = line
    r = _query(kitti_map, ("line.bin", four.tobytes(), "application/octet-stream"), "kitti-bin")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["verification"]["status"] == "unverifiable"
    assert "rank-deficient" in body["verification"]["detail"]
    assert body["query_quality"]["rank"] == 1
    assert all(m["verified"] is None for m in body["matches"])
    assert "verify" not in body["timings_ms"]  # refused before any alignment


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.none(),
            st.tuples(
                st.floats(0, 1),
                st.booleans(),
                st.one_of(st.none(), st.tuples(st.floats(-500, 500), st.floats(-500, 500))),
            ),
        ),
        max_size=8,
    ),
    st.floats(1, 100),
)
def test_decide_never_reorders_what_did_not_verify(cands, extent) -> None:
    from service.pipeline import decide

    results = [None if c is None else _al(c[0], c[1]) for c in cands]
    positions = [None if c is None else c[2] for c in cands]
    order, status, answered, _ = decide(results, positions, extent)
    assert sorted(order) == list(range(len(cands)))
    verified = [i for i, r in enumerate(results) if r is not None and r.verified]
    if status in ("verified",):
        assert answered[0].verified and order[: len(verified)] != []
        assert set(order[: len(verified)]) == set(verified)
    else:
        assert order == list(range(len(cands)))  # the descriptor's order
        assert not any(a is not None and a.verified for a in answered)
    # what did not verify keeps its relative (descriptor) order
    rest = [i for i in order if i not in verified]
    assert rest == sorted(rest)
