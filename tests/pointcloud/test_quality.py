"""Query quality (service/pointcloud/quality.py): what a query cloud is, and why one cannot be
verified. Real scans: Oxford RobotCar (DH3D) and KITTI odometry 00 from ../shared/data,
CC BY-NC-SA."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from service.errors import InvalidInput
from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud.preprocess import PreprocessParams, preprocess
from service.pointcloud.quality import gate, measure, principal_extent, surface_variation
from service.pointcloud.registration import VerifyParams

GATE = VerifyParams(max_descriptor_distance=1.0)  # the defaults


def _quality(xyz: np.ndarray, params: PreprocessParams = PreprocessParams()):
    prep = preprocess(xyz, params, seed=0)
    return measure(prep, xyz[prep.kept_index])


def test_a_real_scan_is_a_place() -> None:
    ox = np.fromfile(OXFORD_DH3D / "2015-11-13-10-28-08/111.bin", np.float32).reshape(-1, 3)
    q = _quality(ox)
    assert q.input_points == len(ox) and q.kept_points > 3000 and q.filler_share < 0.3
    assert q.rank == 3 and q.extent_m[0] >= q.extent_m[1] >= q.extent_m[2] > 1.0
    assert q.extent_m[0] < 60 and 0 < q.scatter < 0.125 and q.voxel_m > 0
    assert gate(q, 0.3, GATE) is None
    kitti = np.fromfile(KITTI_ODOMETRY / "sequences/00/velodyne/000000.bin", np.float32)
    q = _quality(kitti.reshape(-1, 4)[:, :3])
    assert q.outside_crop > 10_000  # a 120 m spinning scan, cropped to +-25 m
    assert q.rank == 3 and q.scatter < 0.125 and gate(q, 0.3, GATE) is None


def _line(n: int = 5000) -> np.ndarray:
    p = np.zeros((n, 3))
    p[:, 0] = np.linspace(-20, 20, n)
    p[:, 2] = 1.0
    return p


@pytest.mark.parametrize(
    ("name", "rank", "words"),
    [("line", 1, "a line or a pole"), ("pole", 1, "a line or a pole"), ("wall", 2, "a plane")],
)
def test_rank_deficient_clouds_are_refused_with_their_extents(name, rank, words) -> None:
    rng = np.random.default_rng(3)
    if name == "line":
        p = _line()
    elif name == "pole":
        p = np.zeros((5000, 3))
        p[:, 2] = np.linspace(0.5, 10, 5000)
        p[:, :2] = rng.normal(scale=0.05, size=(5000, 2))
    else:
        p = np.c_[rng.uniform(-20, 20, 8000), np.zeros(8000), rng.uniform(0.5, 8, 8000)]
    q = _quality(p, PreprocessParams(ground="none"))
    assert q.rank == rank, q
    reason = gate(q, 0.3, GATE)
    assert reason and "rank-deficient" in reason and words in reason, reason


def test_noise_in_a_box_is_refused_as_volumetric() -> None:
    p = np.random.default_rng(0).uniform([-20, -20, 0.5], [20, 20, 10], (20000, 3))
    q = _quality(p, PreprocessParams(ground="none"))
    assert q.rank == 3 and q.scatter > 0.15, q  # voxel means of dense noise
    assert "do not lie on surfaces" in gate(q, 0.3, GATE)
    sparse = np.random.default_rng(0).uniform([-20, -20, 0.5], [20, 20, 10], (2500, 3))
    q = _quality(sparse, PreprocessParams(ground="none"))
    assert q.voxel_m == 0 and q.scatter > 0.14, q  # kept whole: the sparser noise
    assert "do not lie on surfaces" in gate(q, 0.3, GATE)


def test_filler_and_the_descriptor_gate() -> None:
    rng = np.random.default_rng(1)
    # 1500 points on three walls: kept whole, 2596 of the 4096 model points are filler
    walls = np.concatenate(
        [np.c_[rng.uniform(-10, 10, 500), np.full(500, y), rng.uniform(0.5, 6, 500)]
         for y in (-8.0, 0.0, 8.0)]
    )  # fmt: skip
    walls[:500, 1] += walls[:500, 0] * 0.5  # not all parallel: rank 3
    q = _quality(walls, PreprocessParams(ground="none", min_points=1000))
    assert q.kept_points == 1500 and math.isclose(q.filler_share, 1 - 1500 / 4096)
    reason = gate(q, 0.3, GATE)
    assert reason and "filler" in reason and "1500 distinct points" in reason
    ok = replace(GATE, max_filler_share=0.7)
    assert gate(q, 0.3, ok) is None
    far = gate(q, 1.2, ok)
    assert far and "nearest map descriptor is 1.200 away" in far
    assert gate(q, None, ok) is None  # an empty map: nothing to compare


def test_pass_through_clouds_have_no_metric_quality() -> None:
    pts = np.random.default_rng(0).uniform(-0.9, 0.9, (4096, 3)).astype(np.float32)
    prep = preprocess(pts, PreprocessParams(), prepared=True)
    q = measure(prep, None)
    assert q.extent_m is None and q.rank is None and q.scatter is None
    assert gate(q, 0.3, GATE) is None
    assert q.as_dict()["extent_m"] is None


def test_principal_extent_and_surface_variation() -> None:
    rng = np.random.default_rng(2)
    box = rng.uniform(0, 1, (20000, 3)) * [40, 10, 2]
    ext = principal_extent(box)
    assert np.allclose(ext, [38, 9.5, 1.9], rtol=0.02)  # the 2.5-97.5 % range of each side
    plane = np.c_[rng.uniform(0, 10, (4000, 2)), np.zeros(4000)]
    assert surface_variation(plane) < 1e-6
    assert 0.14 < surface_variation(rng.uniform(0, 10, (4000, 3))) < 1 / 3
    assert principal_extent(np.zeros((1, 3))) == (0.0, 0.0, 0.0)


def test_points_that_merge_into_one_voxel_say_so() -> None:
    tiny = np.random.default_rng(0).uniform(0, 0.01, (5000, 3))
    with pytest.raises(InvalidInput, match=r"span 0\.01 m, less than one voxel"):
        preprocess(tiny, PreprocessParams(ground="none"))
    with pytest.raises(InvalidInput, match="all 5000 kept input points coincide"):
        preprocess(np.full((5000, 3), 3.0), PreprocessParams(ground="none"))


def test_a_cloud_a_few_metres_across_is_refused() -> None:
    """A float64 file read as float32: the high words of the doubles land in a 6 m box."""
    kitti = np.fromfile(KITTI_ODOMETRY / "sequences/00/velodyne/000000.bin", np.float32)
    doubles = kitti.reshape(-1, 4)[:, :3].astype(np.float64).tobytes()
    garbage = np.frombuffer(doubles, np.float32).reshape(-1, 3)
    q = _quality(garbage[np.isfinite(garbage).all(axis=1)])
    assert q.rank == 3 and q.extent_m[0] < 10, q
    reason = gate(q, 0.3, GATE)
    assert reason and "spans only" in reason and "longest axis" in reason
