from pathlib import Path

import numpy as np
import pytest

from model_export.baselines import (
    HANDCRAFTED,
    RINGS,
    SECTORS,
    handcrafted_embed,
    scan_context,
)
from model_export.benchmark import load_run, read_submap
from service.errors import InvalidInput
from support.toybench import make_toy_benchmark


@pytest.fixture(scope="module")
def clouds(tmp_path_factory: pytest.TempPathFactory) -> list[np.ndarray]:
    root = make_toy_benchmark(tmp_path_factory.mktemp("b"), runs=2, n=4, with_train=False)
    return [read_submap(s.path) for s in load_run(root, "toy", "run_00")]


def rotate_z(xyz: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (xyz.astype(np.float64) @ rot.T).astype(np.float32)


@pytest.mark.parametrize("name", sorted(HANDCRAFTED))
def test_shape_dtype_norm(name: str, clouds: list[np.ndarray]) -> None:
    d = HANDCRAFTED[name](clouds[0])
    assert d.ndim == 1 and d.dtype == np.float32 and np.isfinite(d).all()
    assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-5)
    assert len(HANDCRAFTED[name](clouds[1])) == len(d)


@pytest.mark.parametrize("name", sorted(HANDCRAFTED))
@pytest.mark.parametrize(
    ("angle", "tol"),
    [(np.pi / 2, 1e-4), (2 * np.pi / SECTORS * 7, 1e-4), (1.234, 0.15), (-0.4, 0.15)],
)
def test_rotation_about_up_axis(
    name: str, angle: float, tol: float, clouds: list[np.ndarray]
) -> None:
    # Every descriptor is rotation-invariant by construction: ranges and heights do not change,
    # and ring statistics / DFT magnitudes ignore which sector is which. A rotation by whole
    # sectors (90 deg = 15 sectors, 7 sectors) is a circular shift: (near-)identical. An arbitrary
    # angle moves points across sector edges (measured: <= 0.094 for ring-fft), still well below
    # the distance between two different places (>= 0.3).
    fn = HANDCRAFTED[name]
    d = fn(clouds[0])
    same = np.linalg.norm(d - fn(rotate_z(clouds[0], angle)))
    assert same < tol
    assert same < 0.5 * np.linalg.norm(d - fn(clouds[2]))


def test_scan_context_bins() -> None:
    # One point at range 0.5 straight along +x, 0.2 up (z = -0.2 in the negated frame).
    xyz = np.array([[0.5, 0.0, -0.2]], dtype=np.float32)
    sc = scan_context(xyz)
    assert sc.shape == (RINGS, SECTORS)
    ring = int(0.5 / 1.2 * RINGS)
    assert sc[ring, 0] == pytest.approx(1.2) and np.count_nonzero(sc) == 1


def test_invalid_input() -> None:
    for bad in (np.zeros((10, 2)), np.zeros((0, 3)), np.full((5, 3), np.nan)):
        with pytest.raises(InvalidInput):
            HANDCRAFTED["ring-key"](bad)
    with pytest.raises(InvalidInput, match="range-height"):
        handcrafted_embed("sift")


def test_handcrafted_embed_reads_submaps(tmp_path: Path) -> None:
    make_toy_benchmark(tmp_path, runs=2, n=3, with_train=False, with_labels=False)
    submaps = load_run(tmp_path, "toy", "run_01")
    out = handcrafted_embed("ring-fft")(submaps)
    assert out.shape == (3, len(HANDCRAFTED["ring-fft"](read_submap(submaps[0].path))))
    assert out.dtype == np.float32
