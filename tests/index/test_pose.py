"""Submap poses and map frames (service/index/pose.py): what a writer may send, what is refused,
and how a pose meets northing / easting (SubmapIn)."""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from service.errors import InvalidInput
from service.index.catalog import SCHEMA_VERSION, Catalog, SubmapIn
from service.index.pose import SubmapPose, check_frame, parse_pose


def test_every_form_of_a_pose_gives_the_same_transform() -> None:
    T = parse_pose({"translation": [1, 2, 3], "yaw_deg": 90})
    assert T.orientation and T.yaw_deg() == pytest.approx(90.0)
    np.testing.assert_allclose(T.array[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    q = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))  # w, x, y, z: 90 deg about z
    for same in (
        {"translation": [1, 2, 3], "quaternion": list(q)},
        {"translation": [1, 2, 3], "quaternion": [2 * v for v in q]},  # normalised
        {"matrix": T.array.tolist()},
        {"matrix": T.array[:3].tolist()},  # 3x4, as KITTI writes it
        json.dumps({"matrix": T.array.tolist()}),  # a form field
    ):
        np.testing.assert_allclose(parse_pose(same).array, T.array, atol=1e-9)
    assert parse_pose(None) is None and parse_pose("  ") is None
    assert SubmapPose.from_json(T.to_json()) == T


def test_a_position_alone_has_no_orientation() -> None:
    p = parse_pose({"translation": [5.0, 6.0, 0.0]})
    assert not p.orientation and p.yaw_deg() is None and p.quaternion() is None
    np.testing.assert_array_equal(p.array[:3, :3], np.eye(3))
    off = parse_pose({"matrix": np.eye(4).tolist(), "orientation": False})
    assert not off.orientation


@pytest.mark.parametrize(
    "bad",
    [
        {"matrix": [[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},  # a scale
        {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]},  # a reflection
        {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]},  # last row
        {"matrix": [[float("nan")] * 4] * 4},
        {"matrix": [[1, 0], [0, 1]]},
        {"translation": [1, 2]},
        {"translation": [1, 2, float("inf")]},
        {"translation": [2e7, 0, 0]},
        {"translation": [0, 0, 0], "yaw_deg": "north"},
        {"translation": [0, 0, 0], "quaternion": [0, 0, 0, 0]},
        {"translation": [0, 0, 0], "yaw_deg": 1, "quaternion": [1, 0, 0, 0]},
        {"matrix": np.eye(4).tolist(), "translation": [0, 0, 0]},
        {"yaw_deg": 10},
        {"translation": [0, 0, 0], "heading": 3},
        [1, 2, 3],
        "{not json",
    ],
)
def test_bad_poses_are_refused_naming_the_field(bad) -> None:
    with pytest.raises(InvalidInput) as exc:
        parse_pose(bad)
    assert exc.value.field == "pose"


def test_frames() -> None:
    assert check_frame("UTM:30n") == "utm:30N" and check_frame(" local ") == "local"
    assert check_frame("EPSG:32630") == "epsg:32630"
    for bad in ("utm:61N", "utm:30X", "wgs84", "", None, 5):
        with pytest.raises(InvalidInput):
            check_frame(bad)


def test_a_pose_fills_or_must_agree_with_northing_easting() -> None:
    m = SubmapIn(pose={"translation": [100.0, 200.0, 1.0], "yaw_deg": 0})
    assert (m.northing, m.easting) == (200.0, 100.0)
    assert SubmapIn(northing=200.01, easting=100.0, pose=m.pose).northing == 200.01
    with pytest.raises(InvalidInput, match="disagree"):
        SubmapIn(northing=0.0, easting=0.0, pose=m.pose)


def test_a_schema_3_catalog_migrates_with_poses_unknown_and_frames_unspecified(
    tmp_path: Path,
) -> None:
    path = tmp_path / "c.sqlite3"
    Catalog(path, descriptor_dim=4).close()
    with sqlite3.connect(path) as conn:  # back to schema 3: no pose, no frame
        conn.execute("ALTER TABLE submaps DROP COLUMN pose")
        conn.execute("ALTER TABLE maps DROP COLUMN frame")
        conn.execute("UPDATE meta SET value = '3' WHERE key = 'schema_version'")
        conn.execute(
            "INSERT INTO submaps (id, northing, easting, model_sha, created_at, updated_at,"
            " descriptor) VALUES ('old', 1, 2, 'sha', 0, 0, ?)",
            (np.ones(4, np.float32).tobytes(),),
        )
    cat = Catalog(path, descriptor_dim=4)
    try:
        assert cat.get_meta("schema_version") == str(SCHEMA_VERSION)
        old = cat.get("old")
        assert old.pose is None and (old.northing, old.easting) == (1.0, 2.0)
        assert cat.map_frame("default") == "unspecified"
        new = cat.put(
            id="new", descriptor=np.ones(4, np.float32), model_sha="a" * 64,
            pose={"translation": [3, 4, 0], "yaw_deg": 45},
        )  # fmt: skip
        assert cat.get("new").pose == new.pose and new.northing == 4.0
    finally:
        cat.close()
