"""Geometric verification (service/pointcloud/registration.py) on real clouds.

Oxford RobotCar (DH3D) and KITTI odometry data from ../shared/data, CC BY-NC-SA.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud.preprocess import PreprocessParams, preprocess
from service.pointcloud.registration import QueryFrame, VerifyParams

KITTI = KITTI_ODOMETRY / "sequences" / "00"


def _kept(xyz: np.ndarray) -> np.ndarray:
    """What the service stores and aligns: the kept points, in metres."""
    return xyz[preprocess(xyz, PreprocessParams(), seed=0).kept_index]


def _oxford(name: str) -> np.ndarray:
    return _kept(np.fromfile(OXFORD_DH3D / name, np.float32).reshape(-1, 3))


def _kitti(frame: str) -> np.ndarray:
    return _kept(np.fromfile(KITTI / "velodyne" / f"{frame}.bin", np.float32).reshape(-1, 4)[:, :3])


def _yaw_matrix(deg: float, t: tuple[float, float, float]) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


def _errors(est: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    e = np.linalg.inv(gt) @ est
    return float(np.linalg.norm(e[:3, 3])), abs(math.degrees(math.atan2(e[1, 0], e[0, 0])))


@pytest.fixture(scope="module")
def place() -> np.ndarray:
    return _oxford("2015-03-10-14-18-10/104.bin")


@pytest.mark.parametrize(
    ("yaw", "t"), [(37.0, (3.2, -5.1, 0.4)), (-150.0, (-8.0, 2.5, -0.3)), (0.0, (0.0, 0.0, 0.0))]
)
def test_a_known_rigid_motion_is_recovered(place: np.ndarray, yaw, t) -> None:
    # query = the submap moved by M: p_query = M p_map, so p_map = M^-1 p_query
    M = _yaw_matrix(yaw, t)
    query = (place @ M[:3, :3].T + M[:3, 3]).astype(np.float32)
    a = QueryFrame(query, VerifyParams()).verify(place)
    t_err, yaw_err = _errors(a.transform, np.linalg.inv(M))
    assert a.verified and a.score > 0.95 and a.rmse_m < 0.1
    assert t_err < 0.05 and yaw_err < 0.2, (t_err, yaw_err)
    w, x, y, z = a.quaternion()
    assert abs(w * w + x * x + y * y + z * z - 1) < 1e-6


def test_same_place_other_traversal_verifies_and_another_place_does_not(place) -> None:
    # same_place_pairs.csv: 104.bin of March and 111.bin of November are 1.38 m apart
    other_run = _oxford("2015-11-13-10-28-08/111.bin")
    frame = QueryFrame(place, VerifyParams())
    same = frame.verify(other_run)
    assert same.verified, same.score
    far = frame.verify(_oxford("2015-03-10-14-18-10/22.bin"))
    assert not far.verified and far.score < same.score - 0.2


def _kitti_gt(query: str, ref: str) -> np.ndarray:
    poses = {}
    for line in (KITTI / "poses_subset.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            v = line.split()
            P = np.eye(4)
            P[:3, :] = np.array(v[2:], float).reshape(3, 4)
            poses[v[0]] = P
    tr = np.eye(4)
    tr[:3, :] = np.array((KITTI / "calib_Tr.txt").read_text().split()[1:], float).reshape(3, 4)
    return np.linalg.inv(poses[ref] @ tr) @ poses[query] @ tr


@pytest.mark.parametrize(("query", "ref"), [("000001", "000000"), ("000005", "000003")])
def test_kitti_pose_against_ground_truth(query: str, ref: str) -> None:
    a = QueryFrame(_kitti(query), VerifyParams()).verify(_kitti(ref))
    t_err, yaw_err = _errors(a.transform, _kitti_gt(query, ref))
    assert a.verified
    # yaw meets the 1 degree target; translation is 0.14-0.2 m here, and along the drive the
    # alignment settles ~17 % short of the stated ground truth from any start (bench/RESULTS.md)
    assert yaw_err < 1.0 and t_err < 0.3, (t_err, yaw_err)


def test_deterministic(place) -> None:
    q = _oxford("2015-11-13-10-28-08/111.bin")
    a = QueryFrame(q, VerifyParams()).verify(place)
    b = QueryFrame(q, VerifyParams()).verify(place)
    assert np.array_equal(a.transform, b.transform) and a.score == b.score


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((0, 3), np.float32),
        np.full((500, 3), np.nan, np.float32),
        np.ones((4096, 3), np.float32),  # one point after downsampling
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
        np.full((100, 3), 1e9, np.float32),  # beyond any real map
        np.zeros((10, 2), np.float32),  # wrong shape
    ],
    ids=["empty", "nan", "one-point", "three-points", "huge", "2d"],
)
def test_pathological_clouds_do_not_verify_and_do_not_raise(place, bad) -> None:
    assert not QueryFrame(place, VerifyParams()).verify(bad).verified
    assert not QueryFrame(bad, VerifyParams()).verify(place).verified


def test_params_are_checked() -> None:
    with pytest.raises(ValueError):
        VerifyParams(yaw_step_deg=0)
    with pytest.raises(ValueError):
        VerifyParams(min_score=1.5)


def test_a_verified_alignment_also_puts_points_within_the_tight_radius(place) -> None:
    """A November scan of another place shrunk to half size verified (0.47) on March's submap 89
    before the tight requirement: dense vegetation brings points near candidate points, not
    onto them."""
    nov59 = _oxford("2015-11-13-10-28-08/59.bin")
    half = (nov59 * 0.5).astype(np.float32)
    params = VerifyParams()
    a = QueryFrame(half, params).verify(_oxford("2015-03-10-14-18-10/89.bin"))
    assert a.tight_score < params.min_tight_score and not a.verified, a
    loose = QueryFrame(half, replace(params, min_tight_score=0.0)).verify(
        _oxford("2015-03-10-14-18-10/89.bin")
    )
    assert loose.score == a.score  # the same alignment: only the tight rule refuses it
    same = QueryFrame(_oxford("2015-11-13-10-28-08/111.bin"), params).verify(place)
    assert same.verified and same.tight_score > 0.3 and same.tight_score <= same.score


def test_overlap_is_measured_on_the_candidates_footprint(place) -> None:
    """A query cut to its half with x > 0 still lies entirely on the full submap's footprint;
    the full query aligned onto that half has only about half of itself there."""
    params = VerifyParams()
    half = place[place[:, 0] > np.median(place[:, 0])]
    a = QueryFrame(half, params).verify(place)
    assert a.verified and a.overlap_fraction > 0.95 and a.overlap_score > 0.9
    b = QueryFrame(place, params).verify(half)
    assert 0.3 < b.overlap_fraction < 0.75, b.overlap_fraction
    assert b.overlap_score > b.score + 0.2  # the inliers counted where the clouds overlap
    # either way the overlap is the half: about the same area
    assert abs(b.overlap_m2 - a.overlap_m2) < 0.25 * a.overlap_m2, (a.overlap_m2, b.overlap_m2)


def test_the_score_is_the_share_of_points_within_the_inlier_radius(place: np.ndarray) -> None:
    """Blind spot: with the inlier radius doubled the tests still passed (they
    checked verified / not verified). A quarter of the query moved 0.7 m: the score must be the
    share of query points with a map point within inlier_m (0.5 m), counted here by a k-d tree
    of its own, and the RMSE of the inliers <= inlier_m. Mutation killed: inlier_m * 2."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    tree = cKDTree(place)
    query = place.copy()
    # move points by about 0.7 m where that leaves them 0.55-0.95 m from every map point: out
    # of the 0.5 m radius, inside a doubled one; until a quarter of the query has moved
    todo = rng.permutation(len(query))[: int(0.6 * len(query))]
    moved = np.zeros(len(query), bool)
    for _ in range(30):
        step = rng.normal(size=(len(todo), 3))
        step *= 0.7 / np.linalg.norm(step, axis=1, keepdims=True)
        d, _ = tree.query(place[todo] + step, k=1)
        ok = (d > 0.55) & (d < 0.95) & (moved.sum() + np.cumsum((d > 0.55) & (d < 0.95))
                                         <= len(query) // 4)  # fmt: skip
        query[todo[ok]] = place[todo[ok]] + step[ok]
        moved[todo[ok]] = True
        todo = todo[~ok]
    assert moved.sum() == len(query) // 4
    params = VerifyParams()
    frame = QueryFrame(query, params)
    a = frame.verify(place)
    t_err, yaw_err = _errors(a.transform, np.eye(4))
    assert t_err < 0.3 and yaw_err < 1.0, (t_err, yaw_err)  # the unmoved 75 % hold the pose
    # the points the frame scores (its thinned copy of the query), moved by its pose
    aligned = frame.points @ a.transform[:3, :3].T + a.transform[:3, 3]
    d, _ = tree.query(aligned, k=1)
    expected = float(np.mean(d <= params.inlier_m))
    assert a.score == pytest.approx(expected, abs=0.01)
    doubled = float(np.mean(d <= 2 * params.inlier_m))
    assert doubled - expected > 0.1  # so a doubled radius would show
    assert 0.65 < a.score < 0.85 and a.rmse_m <= params.inlier_m
