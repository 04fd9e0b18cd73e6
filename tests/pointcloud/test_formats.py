"""Tests for service.pointcloud.formats: round-trips, real data, hostile input, fuzzing."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service import errors
from service.paths import SHARED_DATA
from service.pointcloud.formats import (
    FORMAT_NAMES,
    Cloud,
    infer_format,
    read_cloud,
    read_path,
    to_bytes,
    write_cloud,
    write_ply,
    write_pnv_bin,
)

ROOT = Path(__file__).resolve().parents[2]
KITTI_SCAN = SHARED_DATA / "kitti_odometry" / "sequences" / "00" / "velodyne" / "000000.bin"
DH3D_SUBMAP = SHARED_DATA / "oxford_robotcar_dh3d" / "2015-03-10-14-18-10" / "22.bin"
HOSTILE = ROOT / "tests" / "data" / "hostile"


def _points(n: int = 257, seed: int = 0) -> np.ndarray:
    return (np.random.default_rng(seed).standard_normal((n, 3)) * 30).astype(np.float32)


def _ply_bytes(fmt: str, n: int, body: bytes, extra: str = "") -> bytes:
    header = (
        f"ply\nformat {fmt} 1.0\nelement vertex {n}\n"
        f"property float x\nproperty float y\nproperty float z\n{extra}end_header\n"
    )
    return header.encode() + body


# --- round trips ---------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", FORMAT_NAMES)
def test_every_format_round_trips_points(fmt: str, tmp_path: Path) -> None:
    xyz = _points()
    path = tmp_path / f"cloud.{fmt}"
    write_cloud(path, xyz, fmt)
    cloud = read_path(path, fmt)
    assert cloud.format == fmt
    assert cloud.xyz.dtype == np.float32 and cloud.xyz.flags.c_contiguous
    np.testing.assert_array_equal(cloud.xyz, xyz)
    assert read_cloud(to_bytes(xyz, fmt), fmt).xyz.tobytes() == xyz.tobytes()


@pytest.mark.parametrize("ascii", [False, True])
def test_ply_round_trips_extra_properties(ascii: bool) -> None:
    xyz = _points(100)
    fields = {
        "intensity": np.linspace(0, 1, 100, dtype=np.float32),
        "attention": np.random.default_rng(1).random(100).astype(np.float32),
        "label": (np.arange(100) % 7).astype(np.uint8),
        "ring": np.arange(100, dtype=np.int16),
        "range": np.linspace(-5, 5, 100),  # float64
        "keep": np.arange(100) % 2 == 0,  # bool -> uint8
        "idx": np.arange(100, dtype=np.int64),  # int64 -> int32
    }
    buf = io.BytesIO()
    write_ply(buf, xyz, fields, ascii=ascii)
    data = buf.getvalue()
    assert data.startswith(b"ply\nformat " + (b"ascii" if ascii else b"binary_little_endian"))
    assert b"property uchar label" in data and b"property float attention" in data
    cloud = read_cloud(data, filename="x.ply")
    np.testing.assert_array_equal(cloud.xyz, xyz)
    assert list(cloud.fields) == list(fields)
    for name, values in fields.items():
        np.testing.assert_array_equal(cloud.fields[name], values)
    assert cloud.fields["label"].dtype == np.uint8
    assert cloud.fields["range"].dtype == np.float64
    assert cloud.fields["keep"].dtype == np.uint8
    assert cloud.fields["idx"].dtype == np.int32


def test_ply_big_endian_and_doubles_are_read() -> None:
    xyz = _points(10).astype(">f8")
    header = (
        "ply\nformat binary_big_endian 1.0\ncomment made by hand\nelement vertex 10\n"
        "property double x\nproperty double y\nproperty double z\nproperty uchar intensity\n"
        "end_header\n"
    )
    rows = np.empty(10, dtype=[("x", ">f8"), ("y", ">f8"), ("z", ">f8"), ("intensity", "u1")])
    for i, c in enumerate("xyz"):
        rows[c] = xyz[:, i]
    rows["intensity"] = np.arange(10)
    cloud = read_cloud(header.encode() + rows.tobytes())
    np.testing.assert_array_equal(cloud.xyz, xyz.astype(np.float32))
    np.testing.assert_array_equal(cloud.fields["intensity"], np.arange(10))


def test_ply_mesh_with_faces_reads_vertices() -> None:
    xyz = _points(3)
    extra = "element face 1\nproperty list uchar int vertex_indices\n"
    body = xyz.tobytes() + bytes([3]) + np.arange(3, dtype="<i4").tobytes()
    cloud = read_cloud(_ply_bytes("binary_little_endian", 3, body, extra))
    np.testing.assert_array_equal(cloud.xyz, xyz)
    # faces before vertices take plyfile's slow path
    text = "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
    text += "element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    text += "3 0 1 2\n1 2 3\n4 5 6\n"
    np.testing.assert_array_equal(read_cloud(text.encode()).xyz, [[1, 2, 3], [4, 5, 6]])


def test_kitti_intensity_and_npy_four_columns_round_trip() -> None:
    xyz, inten = _points(50), np.linspace(0, 1, 50, dtype=np.float32)
    for fmt in ("kitti-bin", "npy"):
        cloud = read_cloud(to_bytes(xyz, fmt, fields={"intensity": inten}), fmt)
        np.testing.assert_array_equal(cloud.fields["intensity"], inten)
    assert read_cloud(to_bytes(xyz, "kitti-bin"), "kitti-bin").fields["intensity"].max() == 0
    assert read_cloud(to_bytes(xyz, "npy"), "npy").fields == {}


def test_pnv_bin_is_float64_and_npy_float64_is_read() -> None:
    xyz = _points(4096)
    buf = io.BytesIO()
    write_pnv_bin(buf, xyz)
    assert len(buf.getvalue()) == 4096 * 3 * 8
    np.testing.assert_array_equal(np.frombuffer(buf.getvalue(), "<f8").reshape(-1, 3), xyz)
    f64 = io.BytesIO()
    np.save(f64, np.asfortranarray(xyz.astype(np.float64)))
    np.testing.assert_array_equal(read_cloud(f64.getvalue(), filename="a.npy").xyz, xyz)


# --- inference -----------------------------------------------------------------------------------
def test_infer_format_rules() -> None:
    ply, npy = to_bytes(_points(4), "ply"), to_bytes(_points(4), "npy")
    assert infer_format(ply, None) == "ply"
    assert infer_format(npy, "scan.bin") == "npy"  # magic wins over the extension
    assert infer_format(b"junk", "SCAN.PLY") == "ply"
    assert infer_format(b"junk", "a.npy") == "npy"
    assert infer_format(b"", "seq/00/velodyne/000000.bin") == "kitti-bin"
    assert infer_format(b"", r"oxford\run\pointcloud_20m\123.bin") == "pnv-bin"
    with pytest.raises(errors.AmbiguousFormat, match="pnv-bin") as exc:
        infer_format(bytes(98304), "submap.bin")  # 4096 x 3 float64 fits all three
    assert "fits: kitti-bin, pnv-bin, xyz32-bin" in str(exc.value)
    with pytest.raises(errors.AmbiguousFormat, match=r"fits: xyz32-bin\)"):
        infer_format(bytes(36), "only-xyz32-fits.bin")  # even a single fit is not guessed
    with pytest.raises(errors.UnsupportedFormat, match="ply, kitti-bin, pnv-bin, xyz32-bin, npy"):
        infer_format(b"junk", "scan.pcd")
    with pytest.raises(errors.UnsupportedFormat):
        infer_format(b"junk", None)


def test_unknown_explicit_format_lists_names() -> None:
    with pytest.raises(errors.UnsupportedFormat, match="accepted formats: ply, kitti-bin"):
        read_cloud(b"1234", "las")
    with pytest.raises(errors.UnsupportedFormat):
        write_cloud(io.BytesIO(), _points(2), "pcd")
    assert read_cloud(to_bytes(_points(2), "npy"), " NPY ").format == "npy"


# --- real shared data ----------------------------------------------------------------------------
@pytest.mark.skipif(not KITTI_SCAN.exists(), reason=f"shared KITTI scan not found at {KITTI_SCAN}")
def test_reads_real_kitti_scan() -> None:
    cloud = read_path(KITTI_SCAN)  # inferred from the velodyne/ directory
    assert cloud.format == "kitti-bin" and cloud.n_points == 124_668
    assert cloud.fields["intensity"].dtype == np.float32
    assert cloud.fields["intensity"].min() >= 0 and cloud.fields["intensity"].max() <= 1
    assert np.abs(cloud.xyz).max() < 200


@pytest.mark.skipif(
    not DH3D_SUBMAP.exists(), reason=f"shared DH3D submap not found at {DH3D_SUBMAP}"
)
def test_reads_real_dh3d_submap() -> None:
    with pytest.raises(errors.AmbiguousFormat):
        read_path(DH3D_SUBMAP)
    cloud = read_path(DH3D_SUBMAP, "xyz32-bin")
    assert cloud.n_points == DH3D_SUBMAP.stat().st_size // 12 and cloud.fields == {}
    assert np.abs(cloud.xyz[:, :2]).max() < 25  # metres, submap-centred, radius ~20 m


# --- bad input -----------------------------------------------------------------------------------
BAD_INPUTS = [
    ("empty", b"", "kitti-bin", errors.EmptyCloud),
    ("empty npy", to_bytes(_points(1), "npy")[:128] + b"", "npy", errors.CorruptFile),
    ("odd multiple", bytes(17), "kitti-bin", errors.CorruptFile),
    ("odd multiple pnv", bytes(36), "pnv-bin", errors.CorruptFile),
    ("nan", np.array([[0, np.nan, 0]], "<f4").tobytes(), "xyz32-bin", errors.NonFiniteValues),
    ("inf", np.array([[0, 0, -np.inf]], "<f8").tobytes(), "pnv-bin", errors.NonFiniteValues),
    ("f64 overflow", np.array([[1e300, 0, 0]], "<f8").tobytes(), "pnv-bin", errors.NonFiniteValues),
    ("nan intensity", np.array([[0, 0, 0, np.nan]], "<f4").tobytes(), "kitti-bin",
     errors.NonFiniteValues),
    ("ply truncated", _ply_bytes("binary_little_endian", 5, bytes(59)), "ply", errors.CorruptFile),
    ("ply lying", _ply_bytes("binary_big_endian", 10**12, bytes(12)), "ply", errors.CorruptFile),
    ("ply zero", _ply_bytes("ascii", 0, b""), "ply", errors.EmptyCloud),
    ("ply no xyz", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
     "ply", errors.CorruptFile),
    ("ply list", _ply_bytes("ascii", 1, b"1 2 3 0\n", "property list uchar int n\n"), "ply",
     errors.CorruptFile),
    ("ply text", _ply_bytes("ascii", 1, b"1 two 3\n"), "ply", errors.CorruptFile),
    ("ply no end", b"ply\nformat ascii 1.0\nelement vertex 1\n", "ply", errors.CorruptFile),
    ("ply bad type", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n",
     "ply", errors.CorruptFile),
    ("ply no format", b"ply\nelement vertex 0\nend_header\n", "ply", errors.CorruptFile),
    ("ply int overflow", _ply_bytes("ascii", 1, b"1 2 3 99999999999\n", "property int i\n"), "ply",
     errors.CorruptFile),
    ("garbage", bytes(range(256)), "ply", errors.CorruptFile),
    ("npy garbage", b"\x93NUMPY\x01\x00\xff\xffjunk", "npy", errors.CorruptFile),
    ("npy not npy", bytes(64), "npy", errors.CorruptFile),
    ("npy int", to_bytes(_points(2), "npy").replace(b"<f4", b"<i4"), "npy", errors.CorruptFile),
]  # fmt: skip


@pytest.mark.parametrize(
    ("data", "fmt", "error"), [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS]
)
def test_bad_input_raises_the_specific_error(
    data: bytes, fmt: str, error: type[errors.PcanError]
) -> None:
    with pytest.raises(error) as exc:
        read_cloud(data, fmt)
    assert type(exc.value) is error and exc.value.detail


def test_too_many_points_is_checked_before_decoding() -> None:
    xyz = _points(11)
    for fmt in FORMAT_NAMES:
        with pytest.raises(errors.TooManyPoints, match="11 points"):
            read_cloud(to_bytes(xyz, fmt), fmt, max_points=10)
        assert read_cloud(to_bytes(xyz, fmt), fmt, max_points=11).n_points == 11


def test_slow_ply_path_bounds_rows() -> None:
    text = "ply\nformat ascii 1.0\nelement face 30\nproperty list uchar int vertex_indices\n"
    text += "element vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    data = (text + "1 0\n" * 30 + "1 2 3\n4 5 6\n").encode()
    assert read_cloud(data).n_points == 2
    with pytest.raises(errors.TooManyPoints, match="rows"):
        read_cloud(data, max_points=5)


def test_read_path_refuses_oversized_files(tmp_path: Path) -> None:
    path = tmp_path / "big.ply"
    path.write_bytes(bytes(70 * 1024))
    with pytest.raises(errors.TooManyPoints, match="bytes"):
        read_path(path, max_points=1)


def test_npy_pickle_is_never_loaded(tmp_path: Path) -> None:
    path = tmp_path / "evil.npy"
    np.save(path, np.array([object()], dtype=object), allow_pickle=True)
    with pytest.raises(errors.CorruptFile, match="pickle"):
        read_path(path)


def test_writer_rejects_bad_arrays() -> None:
    with pytest.raises(errors.InvalidInput):
        to_bytes(np.zeros((4, 2), np.float32), "ply")
    with pytest.raises(errors.NonFiniteValues):
        to_bytes(np.full((4, 3), np.nan, np.float32), "kitti-bin")
    with pytest.raises(errors.EmptyCloud):
        to_bytes(np.zeros((0, 3), np.float32), "npy")
    with pytest.raises(errors.InvalidInput, match="shape"):
        to_bytes(_points(4), "ply", fields={"a": np.zeros(3)})
    with pytest.raises(errors.InvalidInput, match="name"):
        to_bytes(_points(4), "ply", fields={"bad name": np.zeros(4)})
    with pytest.raises(errors.InvalidInput, match="ascii"):
        write_cloud(io.BytesIO(), _points(4), "npy", ascii=True)
    with pytest.raises(ValueError):
        Cloud(xyz=np.zeros((3, 3)), fields={}, format="npy")


# --- hostile corpus ------------------------------------------------------------------------------
MANIFEST = json.loads((HOSTILE / "manifest.json").read_text())


@pytest.mark.parametrize("name", sorted(MANIFEST))
def test_hostile_corpus_file_raises_expected_error(name: str) -> None:
    entry = MANIFEST[name]
    expected = getattr(errors, entry["error"])
    with pytest.raises(expected) as exc:
        read_path(HOSTILE / name, entry["format"])
    assert type(exc.value) is expected


def test_hostile_corpus_is_tiny_and_documented() -> None:
    files = [p for p in HOSTILE.iterdir() if p.name in MANIFEST]
    assert len(files) == len(MANIFEST)
    assert sum(p.stat().st_size for p in files) < 8 * 1024
    readme = (HOSTILE / "README.md").read_text()
    assert all(f"`{name}`" in readme for name in MANIFEST)


# --- fuzzing -------------------------------------------------------------------------------------
_FORMAT_OR_NONE = st.sampled_from((*FORMAT_NAMES, None))
_FILENAMES = st.sampled_from((None, "a.ply", "a.npy", "a.bin", "velodyne/a.bin", "a.txt"))


def _read_or_domain_error(data: bytes, fmt: str | None, filename: str | None) -> None:
    try:
        cloud = read_cloud(data, fmt, filename=filename, max_points=10_000)
    except errors.PcanError:
        return
    assert cloud.xyz.shape[1] == 3 and cloud.n_points >= 1
    assert np.isfinite(cloud.xyz).all()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.binary(max_size=600), fmt=_FORMAT_OR_NONE, filename=_FILENAMES)
def test_fuzz_arbitrary_bytes(data: bytes, fmt: str | None, filename: str | None) -> None:
    _read_or_domain_error(data, fmt, filename)


_HEADER_LINES = st.sampled_from(
    [
        "format ascii 1.0", "format binary_little_endian 1.0", "format binary_big_endian 1.0",
        "element vertex 2", "element vertex 0", "element vertex 99999999999", "element face 1",
        "element vertex -1", "property float x", "property float y", "property float z",
        "property double x", "property uchar intensity", "property int i",
        "property list uchar int vertex_indices", "property list float int bad", "comment hi",
        "property", "element", "end_header",
    ]
)  # fmt: skip
_BODY_TOKENS = st.sampled_from(["1", "-2.5", "nan", "inf", "1e40", "99999999999", "x", " ", "\n"])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lines=st.lists(_HEADER_LINES, max_size=10),
    text_body=st.lists(_BODY_TOKENS, max_size=30),
    raw_body=st.binary(max_size=64),
    use_text=st.booleans(),
)
def test_fuzz_ply_like_input(
    lines: list[str], text_body: list[str], raw_body: bytes, use_text: bool
) -> None:
    body = " ".join(text_body).encode() if use_text else raw_body
    data = ("ply\n" + "\n".join(lines) + "\nend_header\n").encode() + body
    _read_or_domain_error(data, None, None)


@settings(max_examples=100, deadline=None)
@given(
    shape=st.lists(st.integers(0, 5), min_size=0, max_size=3),
    dtype=st.sampled_from(["<f4", ">f8", "<i2", "|u1", "<f2", "<c8"]),
    chop=st.integers(0, 8),
    fortran=st.booleans(),
)
def test_fuzz_npy_headers(shape: list[int], dtype: str, chop: int, fortran: bool) -> None:
    buf = io.BytesIO()
    arr = np.zeros(shape, dtype=dtype)
    np.save(buf, np.asfortranarray(arr) if fortran else arr)
    data = buf.getvalue()
    _read_or_domain_error(data[: len(data) - chop], "npy", None)


# --- CLI ------------------------------------------------------------------------------------------
def _cli(*args: str) -> tuple[int, str]:
    import typer
    from typer.testing import CliRunner

    from service.commands.cloud import register

    app = typer.Typer()
    register(app)
    result = CliRunner().invoke(app, ["cloud", *args])
    return result.exit_code, result.output


def test_cli_info_and_convert(tmp_path: Path) -> None:
    src = tmp_path / "scan.npy"
    xyz = _points(20)
    write_cloud(src, xyz, "npy", fields={"intensity": np.ones(20, np.float32)})
    code, out = _cli("info", str(src))
    assert code == 0, out
    assert "format:  npy" in out and "points:  20" in out and "intensity (float32)" in out
    dst = tmp_path / "scan.ply"
    assert _cli("convert", str(src), str(dst), "--ascii")[0] == 0
    cloud = read_path(dst)
    np.testing.assert_array_equal(cloud.xyz, xyz)
    assert list(cloud.fields) == ["intensity"]
    assert _cli("convert", str(dst), str(tmp_path / "out.bin"), "--to", "pnv-bin")[0] == 0
    np.testing.assert_array_equal(read_path(tmp_path / "out.bin", "pnv-bin").xyz, xyz)


def test_cli_errors_exit_2_with_the_message() -> None:
    code, out = _cli("info", str(HOSTILE / "lying_header.ply"))
    assert code == 2 and "Corrupt or truncated" in out and "Traceback" not in out
    code, out = _cli("info", str(HOSTILE / "ambiguous.bin"))
    assert code == 2 and "xyz32-bin" in out
    code, out = _cli("convert", str(HOSTILE / "nan.bin"), "x.ply", "--from", "nope")
    assert code == 2 and "accepted formats" in out
    assert _cli("info", "/nonexistent/cloud.ply")[0] == 2
