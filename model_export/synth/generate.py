"""Write a synthetic multi-traversal benchmark in the PointNetVLAD layout (model_export/layout.py).

Every run drives the same route through the same town; what differs between runs is listed in
``world.build_scene`` (vegetation, cars, pedestrians, construction) and ``traversal`` (direction,
lane, GPS error). Scans every few metres are accumulated over a 20 m window of trajectory in the
world frame, cropped around the submap centre and prepared by the project's own ``preprocess``.
All randomness is seeded by (seed, run, item), so output bytes do not depend on the worker count.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from model_export.layout import (
    CSV_HEADER,
    DATASET_JSON,
    EVAL_CSV,
    EVAL_FOLDER,
    LABELS_SUFFIX,
    TRAIN_CSV,
    TRAIN_FOLDER,
    DatasetInfo,
)
from model_export.synth.lidar import FAULT_LIMITS, FAULTS, Lidar, LidarParams, pushbroom_params
from model_export.synth.traversal import Traversal, make_traversal, submap_centres
from model_export.synth.world import Scene, Town, TownParams, build_scene, build_town

logger = logging.getLogger(__name__)

ORIGIN_NORTHING = 5_735_000.0  # a UTM-like frame, so nothing assumes small coordinates
ORIGIN_EASTING = 620_000.0
RUN_EPOCH_US = 1_600_000_000_000_000  # run r starts r days later
SPEED_MPS = 8.0
TRUE_CSV = {EVAL_FOLDER: "true_locations_20m.csv", TRAIN_FOLDER: "true_locations_20m_10overlap.csv"}
FOLDERS = ((EVAL_FOLDER, EVAL_CSV, 20.0), (TRAIN_FOLDER, TRAIN_CSV, 10.0))


@dataclass(frozen=True)
class SizeSpec:
    """Everything a size preset fixes."""

    town: TownParams
    lidar: LidarParams = field(default_factory=LidarParams)
    scan_step_m: float = 3.0
    window_m: float = 20.0  # trajectory accumulated per submap
    crop_radius_m: float = 25.0
    gps_sigma_m: float = 2.0  # per submap, on top of the run's bias
    test_half_width_m: float = 60.0
    test_fraction: float = 0.25
    chunk_m: float = 150.0  # route length per worker task
    pushbroom_step_m: float = 0.25  # pushbroom: one fan line every 0.25 m (LMS-151 at 50 Hz)


SENSORS = ("spinning", "spinning32", "spinning64", "spinning128", "pushbroom")
# Spinning units by beam count: vertical field of view (degrees), range (m), and the motion skew
# of a 10 Hz sweep at the town's 8 m/s. "spinning" stays the 16-beam still sweep of every town
# generated so far (same bytes); the others are VLP-16-like to OS1-128-like fleet sensors.
SPINNING = {
    "spinning32": {"beams": 32, "vfov_deg": (-30.67, 10.67), "max_range_m": 80.0},
    "spinning64": {"beams": 64, "vfov_deg": (-24.9, 2.0), "max_range_m": 100.0},
    "spinning128": {"beams": 128, "vfov_deg": (-22.5, 22.5), "max_range_m": 100.0},
}
SWEEP_MOTION_M = 0.8
SINGLE_SCAN_MIN_POINTS = 1024  # the demo manifest's preprocess.min_points


def run_sensors(sensor: str, runs: int) -> list[str]:
    """The sensor of each run: ``sensor`` is one name, or a comma list cycled over the runs
    (``pushbroom,spinning64``: runs 0, 2, 4 push-broom, 1, 3, 5 spinning64), so one town is seen
    by several sensor kinds along the same routes."""
    names = [s.strip() for s in sensor.split(",")]
    for name in names:
        if name not in SENSORS:
            raise ValueError(f"sensor must be one of {SENSORS} (or a comma list), got {name!r}")
    return [names[r % len(names)] for r in range(runs)]


def sensor_setup(size: str, sensor: str, faults: Overrides = ()) -> tuple[LidarParams, float]:
    """(lidar parameters, metres between scans) of ``sensor`` in a ``size`` town, with the
    sensor faults ``faults`` ((LidarParams field, value) pairs of ``lidar.FAULTS``)."""
    spec = SIZES[size]
    if sensor == "spinning":
        params, step = spec.lidar, spec.scan_step_m
    elif sensor in SPINNING:
        params = replace(spec.lidar, sweep_motion_m=SWEEP_MOTION_M, **SPINNING[sensor])
        step = spec.scan_step_m
    elif sensor == "pushbroom":
        params, step = pushbroom_params(), spec.pushbroom_step_m
    else:
        raise ValueError(f"sensor must be one of {SENSORS}, got {sensor!r}")
    return (replace(params, **dict(faults)) if faults else params), step


def sensor_faults(beam_dropout: float, range_cut: float, dropout_spread: float) -> Overrides:
    """The faults that are on, as ``Task.faults``; ValueError outside ``lidar.FAULT_LIMITS``."""
    given = {"beam_dropout": beam_dropout, "range_cut": range_cut, "dropout_spread": dropout_spread}
    for k, v in given.items():
        if not 0.0 <= v <= FAULT_LIMITS[k]:
            raise ValueError(f"{k} must be within 0..{FAULT_LIMITS[k]}, got {v}")
    return tuple((k, float(given[k])) for k in FAULTS if given[k])


SIZES: dict[str, SizeSpec] = {
    "small": SizeSpec(
        town=TownParams(
            width_m=200.0,
            height_m=170.0,
            block_min_m=60.0,
            block_max_m=75.0,
            n_prototypes=4,
            diagonal=False,
        ),
        lidar=LidarParams(azimuth_step_deg=1.0),
        scan_step_m=4.0,
        test_half_width_m=35.0,
    ),
    # About 5.4 km of route: ~270 evaluation submaps per run, so top-1% is the top 3 (as on
    # Oxford's ~10 km runs, where top-1% is several submaps), and ~540 training submaps per run.
    "medium": SizeSpec(town=TownParams(width_m=760.0, height_m=640.0, n_prototypes=12)),
    # The 2.6 km town the shipped demo model was trained on (its manifest names this size).
    "compact": SizeSpec(town=TownParams()),
    "large": SizeSpec(
        town=TownParams(width_m=1000.0, height_m=900.0, n_prototypes=12),
        test_half_width_m=100.0,
    ),
}


# ------------------------------------------------------------------------------------------------
# Per-process context: each worker builds the town and its runs from the seed itself
# ------------------------------------------------------------------------------------------------
_TOWNS: dict[tuple[int, str], Town] = {}
_RUN: dict[str, object] = {}


Overrides = tuple[tuple[str, float], ...]  # TownParams fields changed from the size's preset


def get_town(seed: int, size: str, town: Overrides = ()) -> Town:
    """The town of (seed, size, overrides), built once per process."""
    key = (seed, size, town)
    if key not in _TOWNS:
        _TOWNS.clear()
        _TOWNS[key] = build_town(seed, replace(SIZES[size].town, **dict(town)))
    return _TOWNS[key]


def _run_context(
    seed: int,
    size: str,
    run: int,
    sensor: str = "spinning",
    town: Overrides = (),
    faults: Overrides = (),
) -> tuple[Traversal, Scene, Lidar, dict]:
    """(traversal, scene, lidar, scan cache) of one run, built once per process and run."""
    key = (seed, size, run, sensor, town, faults)
    if _RUN.get("key") != key:
        built = get_town(seed, size, town)
        trav = make_traversal(built, seed, run)
        scene = build_scene(built, seed, run, trav.xy, trav.yaw)
        _RUN.clear()
        params, _ = sensor_setup(size, sensor, faults)
        _RUN.update(key=key, ctx=(trav, scene, Lidar(scene, params), {}))
    return _RUN["ctx"]  # type: ignore[return-value]


def _scan(
    seed: int,
    size: str,
    run: int,
    k: int,
    sensor: str = "spinning",
    town: Overrides = (),
    faults: Overrides = (),
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """Scan number ``k`` of a run -> (world points (M, 3) float32, classes (M,))."""
    trav, _, lidar, cache = _run_context(seed, size, run, sensor, town, faults)
    if k not in cache:
        params, step = sensor_setup(size, sensor, faults)
        # the spinning streams keep their old seeds, so existing towns keep their bytes
        stream = [seed, 8, run, k] if sensor == "pushbroom" else [seed, 2, run, k]
        rng = np.random.default_rng(stream)
        xy, yaw = trav.at(np.array([k * step]))
        z = (
            float(get_town(seed, size, town).ground.height(xy[0, 0], xy[0, 1]))
            + params.mount_height_m
        )
        cache[k] = lidar.scan(np.array([xy[0, 0], xy[0, 1], z]), float(yaw[0]), rng)
    return cache[k]


# ------------------------------------------------------------------------------------------------
# Submaps
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Task:
    """Submaps of one run whose centres lie in one stretch of the route."""

    seed: int
    size: str
    run: int
    run_name: str
    out: str  # <root>/<dataset>
    items: tuple[tuple[int, int, float], ...]  # (folder index, submap index, centre arc length)
    sensor: str = "spinning"
    town: Overrides = ()
    single_scan: bool = False  # each submap is the one sweep nearest its centre
    faults: Overrides = ()  # sensor faults (sensor_faults)


def _thin(xyz: NDArray[np.float32], cell_m: float) -> NDArray[np.int64]:
    """(M, 3) -> sorted indices of the first point in each ``cell_m`` voxel (near-duplicates go)."""
    ijk = np.floor(xyz / cell_m).astype(np.int64)
    ijk -= ijk.min(axis=0)
    dims = ijk.max(axis=0) + 1
    keys = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    return np.sort(np.unique(keys, return_index=True)[1]).astype(np.int64)


def _prepare(
    xyz: NDArray[np.float32], seed: int, crop_radius_m: float, min_points: int = 4096
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Adapter to the project's preprocessing: (M, 3) metres around the centre -> (points
    (4096, 3) normalised, index (4096,) into ``xyz`` of each kept point)."""
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    # Dense returns near the sensor are thinned first (speed only: the voxel leaf searched by
    # preprocess is several times larger than the 0.1 m cell).
    sub = _thin(xyz, 0.1)
    params = PreprocessParams(
        crop_radius_m=crop_radius_m, min_points=min_points, ransac_iterations=150
    )
    prep = preprocess(xyz[sub], params, seed=seed, prepared=False)
    return prep.points, sub[prep.kept_index]


def _submap(
    task: Task, folder: int, idx: int, s_c: float
) -> tuple[NDArray[np.float32], NDArray[np.uint8], NDArray[np.float64]] | None:
    """One submap -> (points (4096, 3), labels (4096,), true centre (2,)), None if rejected."""
    from service.errors import TooFewPoints

    spec = SIZES[task.size]
    trav, _, _, cache = _run_context(*_run_key(task))
    _, step = sensor_setup(task.size, task.sensor, task.faults)
    # 1. accumulate the scans of the trajectory window in the world frame
    k0 = int(np.ceil((s_c - spec.window_m / 2) / step - 1e-9))
    k1 = int(np.floor((s_c + spec.window_m / 2) / step + 1e-9))
    if task.single_scan:  # what a fleet vehicle uploads: one sweep, not an accumulated submap
        k0 = k1 = round(s_c / step)
    for k in [k for k in cache if k < k0 - 1]:  # forget scans behind the window
        del cache[k]
    scans = [
        _scan(task.seed, task.size, task.run, k, task.sensor, task.town, task.faults)
        for k in range(max(k0, 0), k1 + 1)
    ]
    xyz = np.concatenate([s[0] for s in scans])
    lab = np.concatenate([s[1] for s in scans])
    # 2. centre on the submap's true position (ground height at the centre as z = 0)
    c, _ = trav.at(np.array([s_c]))
    town = get_town(task.seed, task.size, task.town)
    z0 = float(town.ground.height(c[0, 0], c[0, 1]))
    local = (xyz - np.array([c[0, 0], c[0, 1], z0], np.float32)).astype(np.float32)
    # 3. the project's preprocessing; labels follow the kept points
    pseed = int(np.random.SeedSequence([task.seed, 5, task.run, folder, idx]).generate_state(1)[0])
    try:
        # a single sweep is sparse: keep it when the service would (its manifest's 1024 points)
        min_points = SINGLE_SCAN_MIN_POINTS if task.single_scan else 4096
        points, kept = _prepare(local, pseed, spec.crop_radius_m, min_points)
    except TooFewPoints as exc:
        logger.debug("run %d submap %d/%d rejected: %s", task.run, folder, idx, exc)
        return None
    return points, lab[kept], c[0]


def _run_key(task: Task) -> tuple[int, str, int, str, Overrides, Overrides]:
    """``_run_context``'s arguments for a task."""
    return task.seed, task.size, task.run, task.sensor, task.town, task.faults


def _work(task: Task) -> list[tuple[int, int, int, float, float, float, float]]:
    """Write a task's submaps -> rows (folder, index, timestamp, north, east, true n, true e)."""
    spec = SIZES[task.size]
    trav, _, _, _ = _run_context(*_run_key(task))
    out = Path(task.out) / task.run_name
    rows = []
    for folder, idx, s_c in task.items:
        res = _submap(task, folder, idx, s_c)
        if res is None:
            continue
        pts, lab, true_xy = res
        ts = RUN_EPOCH_US + task.run * 86_400_000_000 + int(round(s_c / SPEED_MPS * 1e6))
        name = FOLDERS[folder][0]
        np.ascontiguousarray(pts, dtype=np.float64).tofile(out / name / f"{ts}.bin")
        np.save(out / name / f"{ts}{LABELS_SUFFIX}", np.ascontiguousarray(lab, dtype=np.uint8))
        # recorded position: true + the run's GPS bias + per-submap noise
        noise = np.random.default_rng([task.seed, 3, task.run, folder, idx]).normal(
            0.0, spec.gps_sigma_m, 2
        )
        rec = true_xy + trav.gps_bias_m + noise
        rows.append(
            (
                folder,
                idx,
                ts,
                ORIGIN_NORTHING + rec[1],
                ORIGIN_EASTING + rec[0],
                ORIGIN_NORTHING + true_xy[1],
                ORIGIN_EASTING + true_xy[0],
            )
        )
    return rows


# ------------------------------------------------------------------------------------------------
# Test regions, CSVs, orchestration
# ------------------------------------------------------------------------------------------------
def choose_test_regions(
    route_xy: NDArray[np.float64], half_width: float, target: float, rng: np.random.Generator
) -> list[tuple[float, float]]:
    """Square test regions centred on the route covering about ``target`` of it -> local (x, y)."""
    seg = np.linalg.norm(np.diff(route_xy, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    t = np.arange(0.0, s[-1], 5.0)
    pts = np.stack([np.interp(t, s, route_xy[:, 0]), np.interp(t, s, route_xy[:, 1])], 1)
    inside = np.zeros(len(pts), bool)
    centres: list[tuple[float, float]] = []
    for _ in range(400):
        if inside.mean() >= target - 0.03:
            break
        c = pts[rng.integers(len(pts))]
        if any(max(abs(c[0] - x), abs(c[1] - y)) < 2 * half_width + 20 for x, y in centres):
            continue
        new = inside | (np.abs(pts - c) <= half_width).all(axis=1)
        if new.mean() <= target + 0.06:
            centres.append((float(c[0]), float(c[1])))
            inside = new
    return centres


def _write_csv(path: Path, rows: list[tuple[int, float, float]]) -> None:
    """timestamp,northing,easting with fixed float formatting."""
    lines = [",".join(CSV_HEADER)] + [f"{ts},{n:.3f},{e:.3f}" for ts, n, e in rows]
    path.write_text("\n".join(lines) + "\n")


def run_names(runs: int) -> list[str]:
    """Run folder names."""
    return [f"run_{r:02d}" for r in range(runs)]


def generate(
    root: Path,
    dataset: str = "town",
    runs: int = 2,
    seed: int = 0,
    size: str = "small",
    workers: int = 2,
    plot: bool = True,
    command: str = "",
    progress: Callable[[int, int], object] | None = None,
    sensor: str = "spinning",
    greenery: float = 1.0,
    max_floors: int = 7,
    seasons: float = 0.0,
    single_scan: bool = False,
    beam_dropout: float = 0.0,
    range_cut: float = 0.0,
    dropout_spread: float = 0.0,
) -> DatasetInfo:
    """Generate the benchmark under ``root/dataset``; ``progress(done, total)`` reports submaps.
    ``single_scan`` (spinning sensors): each submap is the one sweep nearest its centre instead
    of the scans of a 20 m window. ``sensor``: one name or a comma list (``run_sensors``); in a
    mixed town ``single_scan`` applies to the spinning runs. ``beam_dropout``, ``range_cut``,
    ``dropout_spread``: sensor faults drawn per scan (``LidarParams``; 0 = off)."""
    if runs < 2:
        raise ValueError("need at least 2 runs (queries and database come from different runs)")
    per_run = run_sensors(sensor, runs)
    if single_scan and all(s == "pushbroom" for s in per_run):
        raise ValueError("single_scan needs a spinning sensor (a push-broom line is no scan)")
    if size not in SIZES:
        raise ValueError(f"size must be one of {sorted(SIZES)}, got {size!r}")
    faults = sensor_faults(beam_dropout, range_cut, dropout_spread)
    lidar_params, scan_step = sensor_setup(size, per_run[0], faults)
    t0 = time.perf_counter()
    spec = SIZES[size]
    out = Path(root) / dataset
    names = run_names(runs)

    # 1. the town, every run's path, and the test regions (on the route, same for all runs)
    if not 0.1 <= greenery <= 10.0:
        raise ValueError(f"greenery must be within 0.1..10, got {greenery}")
    if not 2 <= max_floors <= 20:
        raise ValueError(f"max_floors must be within 2..20, got {max_floors}")
    if not 0.0 <= seasons <= 1.0:
        raise ValueError(f"seasons must be within 0..1, got {seasons}")
    # only what differs from the preset, so default towns keep their bytes and dataset.json
    changes: Overrides = tuple(
        (k, v)
        for k, v, d in (
            ("greenery", greenery, 1.0),
            ("max_floors", max_floors, 7),
            ("seasons", seasons, 0.0),
        )
        if v != d
    )
    town = get_town(seed, size, changes)
    travs = [make_traversal(town, seed, r) for r in range(runs)]
    regions = choose_test_regions(
        town.route, spec.test_half_width_m, spec.test_fraction, np.random.default_rng([seed, 6])
    )

    # 2. tasks: contiguous stretches of each run, eval and training submaps together
    tasks = []
    for r, trav in enumerate(travs):
        items = []
        for fi, (_, _, spacing) in enumerate(FOLDERS):
            phase = np.random.default_rng([seed, 7, r, fi]).uniform(0.0, spacing)
            for i, s_c in enumerate(submap_centres(trav, spacing, spec.window_m, phase)):
                items.append((fi, i, float(s_c)))
        items.sort(key=lambda it: (it[2], it[0]))
        for c in range(int(trav.length // spec.chunk_m) + 1):
            part = tuple(it for it in items if c * spec.chunk_m <= it[2] < (c + 1) * spec.chunk_m)
            if part:
                one = single_scan and per_run[r] != "pushbroom"
                task = Task(
                    seed, size, r, names[r], str(out), part, per_run[r], changes, one, faults
                )
                tasks.append(task)
        for name, _, _ in FOLDERS:
            d = out / names[r] / name
            d.mkdir(parents=True, exist_ok=True)
            for old in [*d.glob("*.bin"), *d.glob(f"*{LABELS_SUFFIX}")]:  # a previous generation
                old.unlink()

    # 3. ray cast, accumulate, preprocess and write the submaps
    results: list[list] = []
    total = sum(len(t.items) for t in tasks)
    if progress:
        progress(0, total)
    if workers <= 1:
        for task in tasks:
            results.append(_work(task))
            if progress:
                progress(len(task.items), total)
    else:
        ctx = multiprocessing.get_context("fork")
        with ctx.Pool(workers) as pool:
            for task, res in zip(tasks, pool.imap(_work, tasks), strict=True):
                results.append(res)
                if progress:
                    progress(len(task.items), total)

    # 4. CSVs (recorded positions) and the true-position sidecars
    rows = sorted((row for res in results for row in res), key=lambda r: (r[0], r[1]))
    counts: dict[str, dict[str, int]] = {}
    for r, name in enumerate(names):
        for fi, (folder, csv, _) in enumerate(FOLDERS):
            mine = [row for row in rows if row[0] == fi and _run_of(row, r)]
            _write_csv(out / name / csv, [(t, n, e) for _, _, t, n, e, _, _ in mine])
            _write_csv(out / name / TRUE_CSV[folder], [(t, n, e) for _, _, t, _, _, n, e in mine])
            counts.setdefault(name, {})[folder] = len(mine)

    # 5. dataset.json and the overview figure
    info = DatasetInfo(
        name=dataset,
        runs=names,
        test_regions=[(ORIGIN_NORTHING + y, ORIGIN_EASTING + x) for x, y in regions],
        test_half_width_m=spec.test_half_width_m,
        generator={
            "generator": "model_export.synth",
            "seed": seed,
            "size": size,
            "runs": runs,
            "command": command,
            "origin_northing_easting": [ORIGIN_NORTHING, ORIGIN_EASTING],
            "town_m": [spec.town.width_m, spec.town.height_m],
            "route_m": round(float(travs[0].length), 1),
            "submaps": counts,
            "reversed_runs": [names[t.run] for t in travs if t.reversed],
            "gps_sigma_m": spec.gps_sigma_m,
            "crop_radius_m": spec.crop_radius_m,
            "sensor": sensor,
            "scan_step_m": scan_step,
            **({"single_scan": True} if single_scan else {}),
            # a still sweep and faults that are off are left out, so the towns generated
            # before keep their dataset.json
            "lidar": {
                k: v
                for k, v in vars(lidar_params).items()
                if not (k in ("sweep_motion_m", *FAULTS) and v == 0.0)
            },
            "true_positions": TRUE_CSV,
            # a mixed town: each run's sensor (the lidar block above is the first run's)
            **({"run_sensors": dict(zip(names, per_run, strict=True))} if "," in sensor else {}),
        },
    )
    info.generator.update(dict(changes))
    info.save(out / DATASET_JSON)
    if plot:
        _overview(out, town, travs, names, regions, spec.test_half_width_m, rows, seed, size)
    logger.info(
        "wrote %s: %d runs, %d submaps in %.1f s",
        out,
        runs,
        len(rows),
        time.perf_counter() - t0,
    )
    return info


def _run_of(row: tuple, run: int) -> bool:
    """True when a result row's timestamp belongs to run ``run``."""
    return (row[2] - RUN_EPOCH_US) // 86_400_000_000 == run


def _overview(
    out: Path,
    town: Town,
    travs: list[Traversal],
    names: list[str],
    regions: list[tuple[float, float]],
    half_width: float,
    rows: list[tuple],
    seed: int,
    size: str,
) -> None:
    """Overview PNG with a query submap and the same place on another run, plus another place."""
    from model_export.synth.plot import plot_overview

    def load(run: int, folder: int, ts: int) -> tuple[NDArray, NDArray]:
        d = out / names[run] / FOLDERS[folder][0]
        pts = np.fromfile(d / f"{ts}.bin", dtype=np.float64).reshape(-1, 3)
        return pts, np.load(d / f"{ts}{LABELS_SUFFIX}")

    eval_rows = [r for r in rows if r[0] == 0]
    examples = []
    run0 = [r for r in eval_rows if _run_of(r, 0)]
    run1 = [r for r in eval_rows if _run_of(r, 1)]
    if run0 and run1:
        a = run0[len(run0) // 3]
        b = min(run1, key=lambda r: np.hypot(r[5] - a[5], r[6] - a[6]))
        c = run0[(2 * len(run0)) // 3]
        for run, row in ((0, a), (1, b), (0, c)):
            pts, lab = load(run, 0, row[2])
            cap = f"{names[run]} {row[2]}\nN {row[3]:.0f} E {row[4]:.0f}"
            examples.append((cap, pts, lab))
    plot_overview(
        out / "overview.png",
        town,
        [(n, t.xy) for n, t in zip(names, travs, strict=True)],
        regions,
        half_width,
        examples,
        title=f"synthetic town (seed {seed}, {size}): {len(travs)} runs, test regions dashed",
    )
