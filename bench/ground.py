"""What the ground step removes on the real data: ``python -m bench.ground``.

Runs the default preprocessing on every shared Oxford RobotCar submap (69) and the KITTI scans,
and prints the fraction of (cropped) points removed as ground, and the time per call.
"""

from __future__ import annotations

import time

import numpy as np

from service.paths import SHARED_DATA
from service.pointcloud.formats import read_path
from service.pointcloud.preprocess import PreprocessParams, preprocess

DATA = SHARED_DATA


def main() -> None:
    params = PreprocessParams()
    for name, files, fmt in (
        ("oxford", sorted((DATA / "oxford_robotcar_dh3d").glob("2015-*/*.bin")), "xyz32-bin"),
        (
            "kitti",
            sorted((DATA / "kitti_odometry").glob("sequences/00/velodyne/*.bin")),
            "kitti-bin",
        ),
    ):
        fractions, times = [], []
        for f in files:
            xyz = read_path(f, fmt).xyz
            t0 = time.perf_counter()
            prep = preprocess(xyz, params)
            times.append(time.perf_counter() - t0)
            fractions.append(prep.stats["ground_fraction"])
        fr = np.array(fractions)
        print(
            f"{name:7s} {len(files):3d} clouds  ground fraction mean {fr.mean():.3f} "
            f"min {fr.min():.3f} max {fr.max():.3f}  median {1e3 * np.median(times):.0f} ms/call"
        )


if __name__ == "__main__":
    main()
