"""The synthetic town benchmark: layout, labels, dataset.json, determinism, true neighbours."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from model_export.layout import (
    CLASS_NAMES,
    CSV_HEADER,
    DATASET_JSON,
    EVAL_CSV,
    EVAL_FOLDER,
    LABELS_SUFFIX,
    TRAIN_CSV,
    TRAIN_FOLDER,
    TRUE_NEIGHBOUR_M,
    DatasetInfo,
)
from model_export.synth import generate

FOLDERS = ((EVAL_FOLDER, EVAL_CSV), (TRAIN_FOLDER, TRAIN_CSV))


@pytest.fixture(scope="module")
def gens(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Small town: seed 3 serial with plot, seed 3 with 2 workers, seed 4."""
    out = {}
    for key, seed, workers, plot in (("a", 3, 1, True), ("b", 3, 2, False), ("c", 4, 2, False)):
        root = tmp_path_factory.mktemp(key)
        generate(root, dataset="town", runs=2, seed=seed, size="small", workers=workers, plot=plot)
        out[key] = root / "town"
    return out


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    """(header, rows (N, 3) float64) of a locations CSV; timestamps parsed as float."""
    lines = path.read_text().splitlines()
    rows = [line.split(",") for line in lines[1:]]
    return lines[0].split(","), np.array(rows, dtype=np.float64).reshape(-1, 3)


def _files(d: Path) -> dict[str, bytes]:
    """Every file under d by relative path -> bytes."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_layout(gens: dict[str, Path]) -> None:
    d = gens["a"]
    info = DatasetInfo.load(d / DATASET_JSON)
    for run in info.runs:
        for folder, csv in FOLDERS:
            header, rows = _csv(d / run / csv)
            assert tuple(header) == CSV_HEADER
            stamps = [line.split(",")[0] for line in (d / run / csv).read_text().splitlines()[1:]]
            assert all(s.isdigit() for s in stamps)
            assert np.all(np.diff(np.array(stamps, dtype=np.int64)) > 0)  # unique, increasing
            bins = sorted(p.name for p in (d / run / folder).glob("*.bin"))
            assert bins == sorted(f"{s}.bin" for s in stamps)
            assert len(bins) >= 5
            pts = np.fromfile(d / run / folder / bins[0], dtype=np.float64)
            assert pts.size == 4096 * 3
            assert np.all(np.abs(pts) <= 1.0) and np.isfinite(pts).all()
            # northing / easting in the UTM-like frame
            assert np.all(rows[:, 1] > 5e6) and np.all(rows[:, 2] > 5e5)
    assert (d / "overview.png").stat().st_size > 10_000


def test_labels(gens: dict[str, Path]) -> None:
    d = gens["a"]
    seen = np.zeros(len(CLASS_NAMES), bool)
    for f in sorted(d.glob(f"run_*/{EVAL_FOLDER}/*{LABELS_SUFFIX}")):
        lab = np.load(f)
        assert lab.shape == (4096,) and lab.dtype == np.uint8
        assert lab.max() < len(CLASS_NAMES)
        assert Path(str(f).replace(LABELS_SUFFIX, ".bin")).exists()
        seen[np.unique(lab)] = True
    assert seen[CLASS_NAMES.index("building")] and seen[CLASS_NAMES.index("vegetation")]


def test_dataset_json(gens: dict[str, Path]) -> None:
    info = DatasetInfo.load(gens["a"] / DATASET_JSON)
    assert info.name == "town" and info.runs == ["run_00", "run_01"]
    assert info.test_regions and 0 < info.test_half_width_m <= 150
    assert info.generator["seed"] == 3 and info.generator["size"] == "small"
    assert list(info.classes) == list(CLASS_NAMES)


def test_deterministic_across_workers_and_seed_dependent(gens: dict[str, Path]) -> None:
    a = {k: v for k, v in _files(gens["a"]).items() if k != "overview.png"}
    b, c = _files(gens["b"]), _files(gens["c"])
    assert a.keys() == b.keys()
    assert [k for k in a if a[k] != b[k]] == []
    bins_a = [v for k, v in a.items() if k.endswith(".bin")]
    bins_c = {v for k, v in c.items() if k.endswith(".bin")}
    assert not any(v in bins_c for v in bins_a)


def test_queries_have_true_neighbours(gens: dict[str, Path]) -> None:
    d = gens["a"]
    info = DatasetInfo.load(d / DATASET_JSON)
    _, q = _csv(d / info.runs[1] / EVAL_CSV)
    _, db = _csv(d / info.runs[0] / EVAL_CSV)
    hw = info.test_half_width_m
    inside = np.zeros(len(q), bool)
    for n, e in info.test_regions:
        inside |= (np.abs(q[:, 1] - n) <= hw) & (np.abs(q[:, 2] - e) <= hw)
    assert inside.any()
    for n, e in q[inside, 1:]:
        assert np.hypot(db[:, 1] - n, db[:, 2] - e).min() < TRUE_NEIGHBOUR_M


def test_cli_help() -> None:
    from service.cli import app

    res = CliRunner().invoke(app, ["synth", "--help"])
    assert res.exit_code == 0 and "--runs" in res.output and "--size" in res.output


def test_pushbroom_sensor_sweeps_a_vertical_fan_across_the_heading() -> None:
    """One push-broom scan lies in the vertical plane across the direction of travel."""
    from model_export.synth.generate import _run_context, _scan, sensor_setup

    params, step = sensor_setup("small", "pushbroom")
    assert params.kind == "pushbroom" and step == pytest.approx(0.25)
    trav, _, _, _ = _run_context(0, "small", 0, "pushbroom")
    k = 200
    pts, cls = _scan(0, "small", 0, k, "pushbroom")
    again, _ = _scan(0, "small", 0, k, "pushbroom")
    assert len(pts) > 50 and np.array_equal(pts, again)
    xy, yaw = trav.at(np.array([k * step]))
    fwd = np.array([np.cos(yaw[0]), np.sin(yaw[0])])
    along = (pts[:, :2] - xy[0]) @ fwd  # distance of each return along the heading
    from model_export.synth.world import VEG

    hard = cls != VEG  # leaves flutter by design
    assert np.abs(along[hard]).max() < 0.05, "the fan must be the plane across the heading"
    assert pts[:, 2].max() - pts[:, 2].min() > 2.0  # it sees up the walls, not one ring


def test_pushbroom_town_is_deterministic_and_differs_from_the_spinning_one(
    tmp_path: Path,
) -> None:
    from model_export.synth.generate import generate

    a = generate(tmp_path / "a", size="small", seed=3, workers=1, plot=False, sensor="pushbroom")
    generate(tmp_path / "b", size="small", seed=3, workers=2, plot=False, sensor="pushbroom")
    assert a.generator["sensor"] == "pushbroom" and a.generator["scan_step_m"] == 0.25
    fa = sorted((tmp_path / "a" / "town").rglob("*.bin"))
    fb = sorted((tmp_path / "b" / "town").rglob("*.bin"))
    assert len(fa) > 20 and [p.name for p in fa] == [p.name for p in fb]
    assert all(x.read_bytes() == y.read_bytes() for x, y in zip(fa, fb, strict=True))
    with pytest.raises(ValueError, match="sensor"):
        generate(tmp_path / "c", size="small", sensor="flash")


def test_greenery_adds_vegetation_and_the_default_keeps_the_town(
    gens: dict[str, Path], tmp_path: Path
) -> None:
    from dataclasses import replace

    from model_export.synth.generate import SIZES
    from model_export.synth.world import build_town

    base = SIZES["small"].town
    plain, leafy = build_town(3, base), build_town(3, replace(base, greenery=3.0))
    assert len(leafy.trees) > 2 * len(plain.trees)
    np.testing.assert_array_equal(build_town(3, replace(base, greenery=1.0)).trees, plain.trees)
    # greenery=1 writes the very bytes of a town generated before the option existed
    again = generate(
        tmp_path / "one", runs=2, seed=3, size="small", workers=1, plot=False, greenery=1.0
    )
    assert "greenery" not in again.generator
    mine = {k: v for k, v in _files(tmp_path / "one" / "town").items() if k.endswith(".bin")}
    assert mine and mine == {k: v for k, v in _files(gens["a"]).items() if k.endswith(".bin")}
    # and a green town is deterministic, with more vegetation points than buildings' share
    info = generate(
        tmp_path / "g", runs=2, seed=3, size="small", workers=2, plot=False, greenery=3.0
    )
    assert info.generator["greenery"] == 3.0

    def share(root: Path, cls: str) -> float:
        lab = np.concatenate([np.load(p) for p in sorted(root.rglob(f"*{LABELS_SUFFIX}"))])
        return float(np.mean(lab == CLASS_NAMES.index(cls)))

    assert share(tmp_path / "g", "vegetation") > 2 * share(gens["a"], "vegetation")
    assert share(tmp_path / "g", "building") < share(gens["a"], "building")
    with pytest.raises(ValueError, match="greenery"):
        generate(tmp_path / "bad", size="small", greenery=0.0)


def test_max_floors_caps_building_heights(tmp_path: Path) -> None:
    from dataclasses import replace

    from model_export.synth.generate import SIZES
    from model_export.synth.world import build_town

    base = SIZES["small"].town

    def tallest(town) -> float:  # top of the highest box of any building
        return max(float((b.boxes[:, 2] + b.boxes[:, 5]).max()) for b in town.buildings)

    low, plain = build_town(3, replace(base, max_floors=3)), build_town(3, base)
    assert tallest(low) - low.ground.height(0, 0) < tallest(plain) - plain.ground.height(0, 0)
    main_blocks = [b.boxes[0, 5] for b in low.buildings]  # sunk 1 m, scaled by up to 1.12
    assert max(main_blocks) <= (3 * 3.0 + 1.5) * 1.12 + 1.0
    info = generate(tmp_path, runs=2, seed=3, size="small", workers=1, plot=False, max_floors=4)
    assert info.generator["max_floors"] == 4 and "greenery" not in info.generator
    with pytest.raises(ValueError, match="max_floors"):
        generate(tmp_path / "bad", size="small", max_floors=1)


def test_seasons_change_vegetation_between_runs_only(tmp_path: Path) -> None:
    from dataclasses import replace

    from model_export.synth.generate import SIZES
    from model_export.synth.traversal import make_traversal
    from model_export.synth.world import CLS, build_scene, build_town

    town = build_town(3, replace(SIZES["small"].town, greenery=3.0, seasons=0.8))
    plain = build_town(3, replace(SIZES["small"].town, greenery=3.0))
    np.testing.assert_array_equal(town.trees, plain.trees)  # the layout is the same town

    def veg_faces(t, run: int) -> int:
        trav = make_traversal(t, 3, run)
        scene = build_scene(t, 3, run, trav.xy, trav.yaw)
        return int((scene.face_class == CLS["vegetation"]).sum())

    seasonal = [veg_faces(town, r) for r in range(3)]
    still = [veg_faces(plain, r) for r in range(3)]
    assert all(s < p for s, p in zip(seasonal, still, strict=True))  # crowns drop, never grow
    assert max(seasonal) - min(seasonal) > 3 * (max(still) - min(still))  # runs differ
    assert seasonal == [veg_faces(town, r) for r in range(3)]  # deterministic by seed
    info = generate(tmp_path, runs=2, seed=3, size="small", workers=1, plot=False, seasons=0.5)
    assert info.generator["seasons"] == 0.5
    with pytest.raises(ValueError, match="seasons"):
        generate(tmp_path / "bad", size="small", seasons=1.5)


def _room(half: float = 20.0):
    """A closed 40 m x 40 m x 20 m box around the origin, every face a building."""
    import trimesh

    from model_export.synth.world import Scene

    mesh = trimesh.creation.box(extents=[2 * half, 2 * half, 20.0])
    return Scene(mesh, np.ones(len(mesh.faces), np.uint8), np.zeros(0, np.int64), np.zeros((0, 3)))


def test_fleet_spinning_sensors_have_their_beams_and_a_skewed_sweep() -> None:
    """A moving spinning sensor reports each point from the sweep's start pose: the wall ahead,
    hit half way through the sweep, comes 0.4 m closer at 0.8 m per sweep; a still sweep puts it
    where it is."""
    from dataclasses import replace

    from model_export.synth.generate import SENSORS, sensor_setup
    from model_export.synth.lidar import Lidar

    p64, step = sensor_setup("small", "spinning64")
    assert p64.beams == 64 and p64.sweep_motion_m == pytest.approx(0.8) and step > 0
    assert sensor_setup("small", "spinning")[0].sweep_motion_m == 0.0  # old towns keep bytes
    assert {"spinning32", "spinning128"} <= set(SENSORS)
    exact = {"range_noise_m": 0.0, "dropout": 0.0, "max_range_m": 100.0, "vfov_deg": (-5, 5)}
    scene = _room()
    origin = np.array([0.0, 0.0, 0.0])
    for motion, front_x in ((0.0, 20.0), (0.8, 19.6)):
        lidar = Lidar(scene, replace(p64, sweep_motion_m=motion, **exact))
        pts, _ = lidar.scan(origin, 0.0, np.random.default_rng(0))
        front = pts[(pts[:, 0] > 15) & (np.abs(pts[:, 1]) < 1.0)]
        assert len(front) > 10
        np.testing.assert_allclose(front[:, 0], front_x, atol=0.02)
    still16 = Lidar(scene, replace(sensor_setup("small", "spinning")[0], **exact))
    n16 = len(still16.scan(origin, 0.0, np.random.default_rng(0))[0])
    n64 = len(Lidar(scene, replace(p64, **exact)).scan(origin, 0.0, np.random.default_rng(0))[0])
    assert n64 == pytest.approx(4 * n16, rel=0.05)  # 4x the beams, the same azimuth steps


def test_single_scan_submaps_are_one_sweep(tmp_path: Path) -> None:
    from model_export.synth.generate import generate

    info = generate(tmp_path / "s", size="small", seed=3, runs=2, workers=1, plot=False,
                    sensor="spinning64", single_scan=True)  # fmt: skip
    assert info.generator["single_scan"] is True and info.generator["sensor"] == "spinning64"
    assert info.generator["lidar"]["beams"] == 64
    bins = sorted((tmp_path / "s" / "town").rglob("*.bin"))
    assert len(bins) > 10
    with pytest.raises(ValueError, match="spinning"):
        generate(tmp_path / "p", size="small", sensor="pushbroom", single_scan=True)


def test_a_mixed_town_is_each_sensors_town_run_by_run(tmp_path: Path) -> None:
    """``--sensor pushbroom,spinning64``: run 0 is the push-broom town's run 0 and run 1 the
    spinning64 town's run 1, byte for byte (same routes, so positives pair the two sensors)."""
    from model_export.synth.generate import generate, run_sensors

    assert run_sensors("pushbroom,spinning64", 5) == ["pushbroom", "spinning64"] * 2 + ["pushbroom"]
    with pytest.raises(ValueError, match="comma list"):
        run_sensors("pushbroom,lidar9000", 2)
    kw = {"size": "small", "seed": 4, "runs": 2, "workers": 1, "plot": False}
    mixed = generate(tmp_path / "m", sensor="pushbroom,spinning64", single_scan=True, **kw)
    assert mixed.generator["run_sensors"] == {"run_00": "pushbroom", "run_01": "spinning64"}
    generate(tmp_path / "p", sensor="pushbroom", **kw)
    generate(tmp_path / "s", sensor="spinning64", single_scan=True, **kw)
    for run, alone in (("run_00", "p"), ("run_01", "s")):
        got = sorted((tmp_path / "m" / "town" / run).rglob("*.bin"))
        want = sorted((tmp_path / alone / "town" / run).rglob("*.bin"))
        assert len(got) > 3 and [p.name for p in got] == [p.name for p in want]
        assert all(a.read_bytes() == b.read_bytes() for a, b in zip(got, want, strict=True))
    with pytest.raises(ValueError, match="spinning"):
        generate(tmp_path / "x", sensor="pushbroom,pushbroom", single_scan=True, **kw)


def test_sensor_faults_silence_beams_cut_the_range_and_drop_points() -> None:
    """Faults are drawn per scan: a dead beam loses its whole ring, a range cut drops what lies
    beyond the scan's cut, a dropout spread loses more returns; off, nothing is drawn."""
    from dataclasses import replace

    from model_export.synth.generate import sensor_setup
    from model_export.synth.lidar import Lidar

    p64, _ = sensor_setup("small", "spinning64")
    exact = {"range_noise_m": 0.0, "dropout": 0.0, "sweep_motion_m": 0.0, "vfov_deg": (-20, 20)}
    scene, origin = _room(), np.array([0.0, 0.0, 0.0])

    def rings(pts: np.ndarray) -> int:
        el = np.degrees(np.arctan2(pts[:, 2], np.hypot(pts[:, 0], pts[:, 1])))
        return len(np.unique(np.round((el + 20) / (40 / 63))))

    base = Lidar(scene, replace(p64, **exact)).scan(origin, 0.0, np.random.default_rng(0))[0]
    assert rings(base) == 64
    dead = Lidar(scene, replace(p64, beam_dropout=0.5, **exact))
    counts = [rings(dead.scan(origin, 0.0, np.random.default_rng(s))[0]) for s in range(8)]
    assert 20 <= np.mean(counts) <= 44 and len(set(counts)) > 1, counts

    cut = Lidar(scene, replace(p64, range_cut=0.5, **{**exact, "max_range_m": 40.0}))
    far = []
    for s in range(8):
        pts = cut.scan(origin, 0.0, np.random.default_rng(s))[0]
        far.append(float(np.linalg.norm(pts, axis=1).max()))
    # the walls lie 20..30 m away: each scan's cut, 20..40 m, keeps a different part of them
    assert all(20.0 - 1e-3 <= f <= 40.0 for f in far) and max(far) - min(far) > 1.0, far

    spread = Lidar(scene, replace(p64, dropout_spread=0.4, **exact))
    kept = [len(spread.scan(origin, 0.0, np.random.default_rng(s))[0]) for s in range(8)]
    kept = [k / len(base) for k in kept]
    assert all(0.55 < k <= 1.0 for k in kept) and np.mean(kept) < 0.92, kept

    # off: the same draws as a sensor without the fields, so towns generated before keep bytes
    a = Lidar(scene, p64).scan(origin, 0.3, np.random.default_rng(5))[0]
    b = Lidar(scene, replace(p64, beam_dropout=0.0, range_cut=0.0)).scan(
        origin, 0.3, np.random.default_rng(5)
    )[0]
    np.testing.assert_array_equal(a, b)


def test_a_town_with_sensor_faults_records_them_and_differs(tmp_path: Path) -> None:
    from model_export.synth.generate import generate

    kw = dict(size="small", seed=3, runs=2, workers=1, plot=False, sensor="spinning64",
              single_scan=True)  # fmt: skip
    clean = generate(tmp_path / "c", **kw)
    assert not {"beam_dropout", "range_cut", "dropout_spread"} & set(clean.generator["lidar"])
    faulty = generate(tmp_path / "f", beam_dropout=0.3, range_cut=0.4, **kw)
    lidar = faulty.generator["lidar"]
    assert lidar["beam_dropout"] == 0.3 and lidar["range_cut"] == 0.4
    assert "dropout_spread" not in lidar
    sizes = {}
    for name in ("c", "f"):
        bins = sorted((tmp_path / name / "town").rglob("*.bin"))
        assert len(bins) > 10
        sizes[name] = [b.read_bytes() for b in bins[:5]]
    assert sizes["c"] != sizes["f"]
    with pytest.raises(ValueError, match="beam_dropout must be within"):
        generate(tmp_path / "x", beam_dropout=0.9, **kw)
