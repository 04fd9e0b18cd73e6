"""PreprocessParams.height_std_min: a floor on the prepared cloud's height spread (off by default).

A real HDL-64 sweep (KITTI 00, field of view -24.9..+2 degrees) prepares into a flat band; the
option stretches its z and nothing else. Push-broom submaps (real Oxford) keep their bytes.
"""

from __future__ import annotations

import numpy as np
import pytest

from service.paths import SHARED_DATA
from service.pointcloud.preprocess import PreprocessParams, preprocess, stretch_height

KITTI = SHARED_DATA / "kitti_odometry" / "sequences" / "00" / "velodyne" / "000000.bin"
OXFORD = SHARED_DATA / "oxford_robotcar_dh3d"


def test_height_floor_stretches_only_z_of_a_real_64_beam_sweep() -> None:
    if not KITTI.exists():
        pytest.skip(f"KITTI scan not found at {KITTI}")
    raw = np.fromfile(KITTI, dtype=np.float32).reshape(-1, 4)
    plain = preprocess(raw, seed=0)
    tall = preprocess(raw, PreprocessParams(height_std_min=0.06), seed=0)
    assert plain.z_gain == 1.0 and "z_gain" not in plain.stats
    # the sweep is flat: z spread a fraction of x, y
    assert plain.points[:, 2].std() < 0.03 < 0.3 < plain.points[:, 0].std()
    assert 2.0 < tall.z_gain == tall.stats["z_gain"] < 4.0
    assert tall.points[:, 2].std() == pytest.approx(0.06, rel=1e-3)
    assert np.abs(tall.points).max() <= 1.0
    np.testing.assert_array_equal(tall.kept_index, plain.kept_index)
    np.testing.assert_array_equal(tall.points[:, :2], plain.points[:, :2])
    np.testing.assert_allclose(tall.points[:, 2], plain.points[:, 2] * tall.z_gain, rtol=1e-6)
    # back in metres, both land on the same kept points
    np.testing.assert_allclose(
        tall.to_input_frame(tall.points), plain.to_input_frame(plain.points), atol=1e-4
    )
    # the stored prepared submap given the step afterwards equals the sweep prepared with it
    again, gain = stretch_height(plain.points, 0.06)
    assert gain == pytest.approx(tall.z_gain, rel=1e-6)
    np.testing.assert_allclose(again, tall.points, atol=1e-6)


def test_height_floor_leaves_real_oxford_submaps_alone() -> None:
    files = sorted(OXFORD.glob("20*/*.bin"))
    if not files:
        pytest.skip(f"DH3D Oxford submaps not found under {OXFORD}")
    for f in files[:: max(1, len(files) // 4)][:4]:
        xyz = np.fromfile(f, dtype=np.float32).reshape(-1, 3)
        plain = preprocess(xyz, seed=0)
        tall = preprocess(xyz, PreprocessParams(height_std_min=0.06), seed=0)
        assert tall.z_gain == 1.0
        np.testing.assert_array_equal(tall.points, plain.points)


def test_height_floor_caps_the_gain_and_refuses_bad_values() -> None:
    p = np.column_stack([np.linspace(-1, 1, 101), np.zeros(101), np.zeros(101)])
    p[0, 2] = 0.5  # one high point: the stretch stops where it reaches 1
    out, gain = stretch_height(p, 0.9)
    assert gain == pytest.approx(2.0) and np.abs(out[:, 2]).max() == pytest.approx(1.0)
    flat = np.column_stack([p[:, 0], p[:, 1], np.zeros(101)])
    assert stretch_height(flat, 0.06)[1] == 1.0  # one height: nothing to stretch
    for bad in (0.0, 1.0, -0.1):
        with pytest.raises(ValueError, match="height_std_min"):
            PreprocessParams(height_std_min=bad)
