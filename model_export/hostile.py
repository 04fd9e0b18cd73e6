"""Hostile-but-plausible queries: clouds that look like uploads and whose place is not in any map.

Used by ``pcan calibrate`` (the garbage half of the confidence fit, ``seed=1``) and by the tests
(``tests/api/test_hostile_queries.py``, another seed): against the Oxford map no query here may
come back ``verified`` at a wrong place (one made from an Oxford submap, ``source``, has its place
in that map: it may verify only there), and one whose place is not in the map gets a confidence
<= 0.05.

- ``wrong_format``: real scans (KITTI 00, Oxford RobotCar; CC BY-NC-SA) encoded in each format
  and read as each other format;
- ``shape``: a line, a pole, a wall, a sphere, 3 points, one point repeated, uniform noise in a
  box, at random sizes, poses and jitter;
- ``transformed``: real scans mirrored (y -> -y), upside down (z -> -z), scaled by 0.5 and 2;
- ``town``: spinning-LiDAR scans of the synthetic town (``pcan synth``), a place no real map has.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud.formats import to_bytes

FORMATS = ("kitti-bin", "pnv-bin", "xyz32-bin", "npy", "ply", "pcd", "las")
GARBAGE = ("wrong_format", "shape")  # categories whose confidence must be ~0


@dataclass(frozen=True)
class Hostile:
    category: str  # wrong_format | shape | transformed | town
    name: str
    data: bytes
    fmt: str  # the format the query is sent as
    source: str | None = None  # the Oxford submap it was made from (its place is mapped)


def _kitti(frame: str) -> NDArray[np.float32]:
    path = KITTI_ODOMETRY / "sequences" / "00" / "velodyne" / f"{frame}.bin"
    return np.fromfile(path, np.float32).reshape(-1, 4)[:, :3]


def _oxford(name: str) -> NDArray[np.float32]:
    return np.fromfile(OXFORD_DH3D / name, np.float32).reshape(-1, 3)


def oxford_files(run: str) -> list[str]:
    with open(OXFORD_DH3D / "locations.csv", newline="") as fh:
        return [r["file"] for r in csv.DictReader(fh) if r["run"] == run]


def _encode(xyz: NDArray, fmt: str) -> bytes:
    if fmt == "kitti-bin":
        four = np.zeros((len(xyz), 4), np.float32)
        four[:, :3] = xyz
        return four.tobytes()
    return to_bytes(np.asarray(xyz, np.float64 if fmt == "pnv-bin" else np.float32), fmt)


def _shape(kind: str, rng: np.random.Generator) -> NDArray[np.float64]:
    n = int(rng.integers(3000, 20000))
    L = float(rng.uniform(10, 45))
    if kind == "line":
        p = np.zeros((n, 3))
        p[:, 0] = rng.uniform(-L / 2, L / 2, n)
    elif kind == "pole":
        p = np.zeros((n, 3))
        p[:, 2] = rng.uniform(0.5, 0.5 + L / 3, n)
        a = rng.uniform(0, 2 * math.pi, n)
        p[:, 0], p[:, 1] = 0.15 * np.cos(a), 0.15 * np.sin(a)
    elif kind == "wall":
        p = np.zeros((n, 3))
        p[:, 0] = rng.uniform(-L / 2, L / 2, n)
        p[:, 2] = rng.uniform(0.5, 0.5 + L / 4, n)
    elif kind == "sphere":
        v = rng.normal(size=(n, 3))
        p = v / np.linalg.norm(v, axis=1, keepdims=True) * L / 3
        p[:, 2] += L / 3 + 1
    elif kind == "three":
        p = rng.uniform(-10, 10, (3, 3))
    elif kind == "repeated":
        p = np.repeat(rng.uniform(-10, 10, (1, 3)), n, axis=0)
    else:  # noise in a box
        p = rng.uniform([-L / 2, -L / 2, 0.5], [L / 2, L / 2, 0.5 + L / 4], (n, 3))
    yaw = rng.uniform(0, 2 * math.pi)
    c, s = math.cos(yaw), math.sin(yaw)
    p = p @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [*rng.uniform(-5, 5, 2), 0]
    return p + rng.normal(scale=0.01, size=p.shape)


def town_scan(seed: int, run: int, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Spinning 16-beam scan ``k`` of a run of the compact town -> (points (M, 3) in the
    sensor's frame, metres; the sensor's (x, y) in the town's frame)."""
    from model_export.synth.generate import _run_context, _scan, sensor_setup

    _, step = sensor_setup("compact", "spinning")
    trav = _run_context(seed, "compact", run)[0]
    world, _ = _scan(seed, "compact", run, int(k))
    xy, yaw = trav.at(np.array([k * step]))
    c, s = math.cos(-yaw[0]), math.sin(-yaw[0])
    local = world[:, :2].astype(np.float64) - xy[0]
    out = np.empty((len(world), 3))
    out[:, 0] = c * local[:, 0] - s * local[:, 1]
    out[:, 1] = s * local[:, 0] + c * local[:, 1]
    out[:, 2] = world[:, 2] - np.median(world[:, 2])
    return out, xy[0]


def town_steps(seed: int, run: int, count: int, offset: float = 0.0) -> NDArray[np.int64]:
    """``count`` scan numbers spread along a run of the compact town (``offset`` in spacings)."""
    from model_export.synth.generate import _run_context, sensor_setup

    _, step = sensor_setup("compact", "spinning")
    span = _run_context(seed, "compact", run)[0].length / step - 10
    return (5 + (np.arange(count) + offset) * span / count).astype(np.int64)


def _town_scans(seed: int, count: int) -> Iterator[NDArray[np.float64]]:
    """Spinning 16-beam scans of run 0 of the compact town, in the sensor's frame (metres)."""
    for k in town_steps(seed, 0, count):
        yield town_scan(seed, 0, int(k))[0]


def corpus(seed: int = 2, *, town: int = 8, shapes_each: int = 4) -> list[Hostile]:
    """At least 200 hostile queries (with the defaults: 168 wrong-format decodes, 28 shapes,
    24 transformed real scans, 8 town scans); ``seed`` picks the scans, shapes and town."""
    rng = np.random.default_rng(seed)
    nov = oxford_files("2015-11-13-10-28-08")
    mar = oxford_files("2015-03-10-14-18-10")
    kitti_frames = ["000000", "000001", "000002", "000003", "000005", "000015"]
    picks_k = rng.choice(kitti_frames, 2, replace=False)
    picks_o = [nov[i] for i in rng.choice(len(nov), 2, replace=False)]
    real = [(f"kitti{f}", _kitti(f), None) for f in picks_k]
    real += [(f"oxford-{n.replace('/', '_')}", _oxford(n), n) for n in picks_o]
    out: list[Hostile] = []
    for name, xyz, src in real:
        for enc in FORMATS:
            data = _encode(xyz, enc)
            for dec in FORMATS:
                if dec != enc:
                    out.append(Hostile("wrong_format", f"{name}.{enc}-as-{dec}", data, dec, src))
    for kind in ("line", "pole", "wall", "sphere", "three", "repeated", "box"):
        for k in range(shapes_each):
            out.append(Hostile("shape", f"{kind}{k}", _encode(_shape(kind, rng), "ply"), "ply"))
    scans = real + [
        (f"oxford-{n.replace('/', '_')}", _oxford(n), n)
        for n in rng.choice(mar, 2, replace=False).tolist()
    ]
    for name, xyz, src in scans:
        p = np.asarray(xyz, np.float64)
        for label, m in (
            ("mirror-y", p * [1, -1, 1]),
            ("upside-down", p * [1, 1, -1]),
            ("scale0.5", p * 0.5),
            ("scale2", p * 2.0),
        ):
            out.append(Hostile("transformed", f"{name}.{label}", _encode(m, "ply"), "ply", src))
    for k, xyz in enumerate(_town_scans(int(rng.integers(100, 10_000)), town)):
        out.append(Hostile("town", f"town{k}", _encode(xyz, "ply"), "ply"))
    return out
