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
    las_grid,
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
    if fmt in ("las", "laz"):  # scaled int32: exact from 2^23 x scale on, within scale / 2 below
        _assert_las_bound(cloud.xyz, xyz)
        xyz = np.where(np.abs(xyz) < 0.5, 1.0, xyz).astype(np.float32)  # span < 256 m: exact
    else:
        np.testing.assert_array_equal(cloud.xyz, xyz)
    assert read_cloud(to_bytes(xyz, fmt), fmt).xyz.tobytes() == xyz.tobytes()


def _assert_las_bound(got: np.ndarray, want: np.ndarray) -> None:
    """LAS xyz: exact where |v| >= 2^23 x the axis scale, within scale / 2 elsewhere."""
    for axis in range(3):
        scale, _offset = las_grid(want[:, axis])
        err = np.abs(got[:, axis].astype(np.float64) - want[:, axis])
        exact = np.abs(want[:, axis]) >= 2**23 * scale
        assert (err[exact] == 0).all(), axis
        assert (err <= scale / 2).all(), (axis, err.max(), scale)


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


# --- PCD and LAS/LAZ -------------------------------------------------------------------
def _chain_cloud(n: int = 300) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Coordinates with |v| >= 0.5 (exact in LAS for a span under 256 m) and typed fields."""
    xyz = _points(n, seed=3)
    xyz = np.where(np.abs(xyz) < 0.5, 0.75, xyz).astype(np.float32)
    fields = {
        "intensity": np.random.default_rng(4).random(n).astype(np.float32),
        "ring": (np.arange(n) % 64).astype(np.uint16),
        "time": np.linspace(0.0, 0.1, n),  # float64
        "label": (np.arange(n) % 5).astype(np.int8),
    }
    return xyz, fields


CHAIN = [
    ("ply", {}), ("pcd", {}), ("las", {}), ("pcd", {"ascii": True}), ("laz", {}),
    ("pcd", {"compressed": True}), ("ply", {"ascii": True}), ("npy", {}), ("ply", {}),
]  # fmt: skip


def test_round_trip_chain_ply_pcd_las_npy_keeps_xyz_and_fields() -> None:
    xyz, fields = _chain_cloud()
    current, held = xyz, dict(fields)
    for fmt, options in CHAIN:
        buf = io.BytesIO()
        dropped = write_cloud(buf, current, fmt, fields=held, **options)
        cloud = read_cloud(buf.getvalue())  # inferred from the magic bytes
        assert cloud.format == fmt, (fmt, options)
        np.testing.assert_array_equal(cloud.xyz, xyz, err_msg=f"{fmt} {options}")
        if fmt == "npy":
            assert dropped == ("ring", "time", "label")
            assert list(cloud.fields) == ["intensity"]
        else:
            assert dropped == () and list(cloud.fields) == list(held), (fmt, list(cloud.fields))
        for name, values in cloud.fields.items():
            np.testing.assert_array_equal(values, fields[name], err_msg=f"{fmt} {name}")
            assert values.dtype == fields[name].dtype, (fmt, name, values.dtype)
        current, held = cloud.xyz, cloud.fields


def test_las_scale_bound_on_arbitrary_float32() -> None:
    rng = np.random.default_rng(5)
    xyz = (rng.standard_normal((2000, 3)) * 40).astype(np.float32)
    xyz[:10] = rng.standard_normal((10, 3)).astype(np.float32) * 1e-6  # finer than any grid
    xyz[10] = [1e-30, -1e-30, 0.0]
    for fmt in ("las", "laz"):
        cloud = read_cloud(to_bytes(xyz, fmt), fmt)
        _assert_las_bound(cloud.xyz, xyz)
        assert not np.array_equal(cloud.xyz, xyz)  # the tiny ones moved (by < 3e-8 m)
    assert las_grid(np.array([-100.0, 155.9], np.float32))[0] == 2.0**-24
    assert las_grid(np.array([-100.0, 156.1], np.float32))[0] == 2.0**-23
    # map-frame coordinates (Oxford UTM northing): float32 steps of 0.5 m, all on the grid
    utm = (np.array([5735694.0, 620088.0, 100.0]) + rng.uniform(-60, 60, (500, 3))).astype(
        np.float32
    )
    np.testing.assert_array_equal(read_cloud(to_bytes(utm, "laz")).xyz, utm)
    one = np.array([[1e-7, 2.5, -3.0]], np.float32)  # one point: offset = the value
    np.testing.assert_array_equal(read_cloud(to_bytes(one, "las")).xyz, one)


def test_las_fields_standard_extra_and_prefixed() -> None:
    import laspy

    xyz, n = _points(50), 50
    fields = {
        "intensity": np.arange(n, dtype=np.uint16) * 1000,  # fits the standard dimension
        "classification": np.full(n, 2, np.uint8),
        "user_data": np.full(n, 300, np.int32),  # does not fit uint8: pcan_user_data
        "attention": np.linspace(0, 1, n, dtype=np.float32),
        "k" * 33: np.zeros(n, np.float32),  # LAS extra-bytes names hold 32 bytes
    }
    buf = io.BytesIO()
    assert write_cloud(buf, xyz, "las", fields=fields) == ("k" * 33,)
    las = laspy.read(io.BytesIO(buf.getvalue()))
    assert las.header.version.minor == 4 and las.header.point_format.id == 6
    assert list(las.point_format.extra_dimension_names) == ["pcan_user_data", "attention"]
    np.testing.assert_array_equal(las.intensity, fields["intensity"])
    assert (las.user_data == 0).all()
    cloud = read_cloud(buf.getvalue())
    assert set(cloud.fields) == {"intensity", "classification", "user_data", "attention"}
    for name in cloud.fields:
        np.testing.assert_array_equal(cloud.fields[name], fields[name])
    # float intensity: pcan_intensity, read back as intensity (float32)
    inten = np.linspace(0, 1, n, dtype=np.float32)
    cloud = read_cloud(to_bytes(xyz, "laz", fields={"intensity": inten}))
    assert list(cloud.fields) == ["intensity"] and cloud.fields["intensity"].dtype == np.float32
    np.testing.assert_array_equal(cloud.fields["intensity"], inten)
    # a field called X never lands in the coordinates; a 32-byte name fits
    f2 = {"X": np.arange(n, dtype=np.int32), "a" * 32: np.ones(n, np.float32)}
    buf = io.BytesIO()
    assert write_cloud(buf, xyz, "las", fields=f2) == ()
    cloud = read_cloud(buf.getvalue())
    _assert_las_bound(cloud.xyz, xyz)
    np.testing.assert_array_equal(cloud.fields["X"], f2["X"])
    assert set(cloud.fields) == {"X", "a" * 32, "intensity"}
    # zero standard dimensions are left out, intensity is always there
    cloud = read_cloud(to_bytes(xyz, "las"))
    assert list(cloud.fields) == ["intensity"] and not cloud.fields["intensity"].any()


@pytest.mark.parametrize(
    ("point_format", "version", "compress"), [(1, "1.2", True), (3, "1.2", False), (7, "1.4", True)]
)
def test_reads_las_written_by_laspy(point_format: int, version: str, compress: bool) -> None:
    import laspy

    header = laspy.LasHeader(point_format=point_format, version=version)
    header.scales, header.offsets = np.array([0.01, 0.01, 0.01]), np.array([1000.0, 2000.0, 0.0])
    las = laspy.LasData(header)
    xyz = np.round(_points(120).astype(np.float64) * 100) / 100 + [1000, 2000, 0]
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.intensity = np.arange(120)
    las.classification = np.full(120, 6)
    las.gps_time = np.linspace(0, 1, 120)
    buf = io.BytesIO()
    las.write(buf, do_compress=compress)
    cloud = read_cloud(buf.getvalue())
    assert cloud.format == ("laz" if compress else "las") and cloud.n_points == 120
    np.testing.assert_allclose(cloud.xyz, xyz, rtol=0, atol=1e-3)
    assert {"intensity", "classification", "gps_time"} <= set(cloud.fields)
    np.testing.assert_array_equal(cloud.fields["gps_time"], np.linspace(0, 1, 120))


def _pcd_text(fields: str, size: str, type_: str, count: str, w: int, h: int, data: str) -> bytes:
    return (
        f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\n"
        f"TYPE {type_}\nCOUNT {count}\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\n"
        f"POINTS {w * h}\nDATA {data}\n"
    ).encode()


def test_pcd_pcl_layouts_padding_counts_and_organised_clouds() -> None:
    # PCL's PointXYZ binary: x y z plus 4 bytes of "_" padding
    rows = np.zeros(6, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("pad", "u1", 4)])
    xyz = _points(6)
    rows["x"], rows["y"], rows["z"] = xyz.T
    data = _pcd_text("x y z _", "4 4 4 1", "F F F U", "1 1 1 4", 3, 2, "binary") + rows.tobytes()
    cloud = read_cloud(data)
    assert cloud.format == "pcd" and cloud.fields == {}
    np.testing.assert_array_equal(cloud.xyz, xyz)
    assert read_cloud(data + b"\n").n_points == 6  # a trailing newline is tolerated
    # a descriptor (COUNT 3) is skipped, scalar fields kept with their dtype
    text = _pcd_text("x y z normal intensity", "4 4 4 4 2", "F F F F U", "1 1 1 3 1", 1, 1, "ascii")
    cloud = read_cloud(text + b"1 2\t3   0.1 0.2 0.3 7\n", filename="one.pcd")  # one point
    np.testing.assert_array_equal(cloud.xyz, [[1, 2, 3]])
    assert list(cloud.fields) == ["intensity"] and cloud.fields["intensity"].dtype == np.uint16
    # optional COUNT, lower-case keys
    text = b"VERSION .7\nfields x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3"
    np.testing.assert_array_equal(read_cloud(text).xyz, [[1, 2, 3]])


def test_pcd_writes_pcl_compatible_headers() -> None:
    xyz = _points(5)
    data = to_bytes(xyz, "pcd", fields={"intensity": np.ones(5, np.float32)})
    header = data[: data.index(b"DATA binary\n")].decode()
    assert "FIELDS x y z intensity" in header and "SIZE 4 4 4 4" in header
    assert "TYPE F F F F" in header and "WIDTH 5" in header and "POINTS 5" in header
    buf = io.BytesIO()
    write_cloud(buf, np.repeat(xyz, 20, axis=0), "pcd", compressed=True)
    assert b"DATA binary_compressed\n" in buf.getvalue()
    buf = io.BytesIO()
    write_cloud(buf, xyz, "pcd", compressed=True)  # LZF cannot shrink 5 random points: binary
    assert b"DATA binary\n" in buf.getvalue()
    np.testing.assert_array_equal(read_cloud(buf.getvalue()).xyz, xyz)
    with pytest.raises(errors.InvalidInput, match="compressed"):
        write_cloud(io.BytesIO(), xyz, "las", compressed=True)
    with pytest.raises(errors.InvalidInput, match="exclude"):
        write_cloud(io.BytesIO(), xyz, "pcd", ascii=True, compressed=True)


def test_converting_to_a_format_without_fields_warns(caplog: pytest.LogCaptureFixture) -> None:
    xyz, fields = _chain_cloud(20)
    with caplog.at_level("WARNING", logger="service.pointcloud.formats"):
        assert write_cloud(io.BytesIO(), xyz, "xyz32-bin", fields=fields) == tuple(fields)
        assert write_cloud(io.BytesIO(), xyz, "kitti-bin", fields=fields) == (
            "ring",
            "time",
            "label",
        )
        assert write_cloud(io.BytesIO(), xyz, "pcd", fields=fields) == ()
    assert "xyz32-bin cannot hold fields" in caplog.text and "kitti-bin" in caplog.text


def test_lying_pcd_and_las_headers_allocate_nothing() -> None:
    import tracemalloc

    names = ("lying_points.pcd", "compressed_lying_size.pcd", "compressed_ratio.pcd",
             "lying_count.las", "lying_count.laz", "lying_ascii.pcd")  # fmt: skip
    cases = [HOSTILE / n for n in names]
    for path in cases:
        data = path.read_bytes()
        tracemalloc.start()
        with pytest.raises(errors.PcanError):
            read_cloud(data, filename=path.name)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 1_000_000, (path.name, peak)


@pytest.mark.skipif(not KITTI_SCAN.exists(), reason=f"shared KITTI scan not found at {KITTI_SCAN}")
def test_real_kitti_scan_through_pcd_and_laz() -> None:
    scan = read_path(KITTI_SCAN)
    for fmt, options in (("pcd", {"compressed": True}), ("laz", {})):
        buf = io.BytesIO()
        write_cloud(buf, scan.xyz, fmt, fields=scan.fields, **options)
        assert len(buf.getvalue()) < KITTI_SCAN.stat().st_size  # both compress
        cloud = read_cloud(buf.getvalue())
        np.testing.assert_array_equal(cloud.fields["intensity"], scan.fields["intensity"])
        if fmt == "pcd":
            np.testing.assert_array_equal(cloud.xyz, scan.xyz)
        else:
            _assert_las_bound(cloud.xyz, scan.xyz)
            assert (cloud.xyz == scan.xyz).mean() > 0.98  # 98.5 %: all but |v| < 0.5 m


# --- inference -----------------------------------------------------------------------------------
def test_infer_format_rules() -> None:
    ply, npy = to_bytes(_points(4), "ply"), to_bytes(_points(4), "npy")
    assert infer_format(ply, None) == "ply"
    assert infer_format(npy, "scan.bin") == "npy"  # magic wins over the extension
    assert infer_format(b"junk", "SCAN.PLY") == "ply"
    assert infer_format(b"junk", "a.npy") == "npy"
    assert infer_format(b"", "seq/00/velodyne/000000.bin") == "kitti-bin"
    assert infer_format(b"", r"oxford\run\pointcloud_20m\123.bin") == "pnv-bin"
    assert infer_format(b"junk", "kitti0.pcd") == "pcd"
    assert infer_format(b"junk", "a.LAS") == "las" and infer_format(b"junk", "a.laz") == "laz"
    assert infer_format(to_bytes(_points(4), "pcd"), "scan.bin") == "pcd"  # magic
    assert infer_format(to_bytes(_points(4), "laz"), None) == "laz"  # LASF + compressed bit
    assert infer_format(to_bytes(_points(4), "las"), "x.laz") == "las"
    with pytest.raises(errors.AmbiguousFormat, match="pnv-bin") as exc:
        infer_format(bytes(98304), "submap.bin")  # 4096 x 3 float64 fits all three
    assert "fits: kitti-bin, pnv-bin, xyz32-bin" in str(exc.value)
    with pytest.raises(errors.AmbiguousFormat, match="fit only xyz32-bin") as exc:
        infer_format(bytes(36), "only-xyz32-fits.bin")  # even a single fit is not guessed
    assert "send format=xyz32-bin" in str(exc.value)
    with pytest.raises(errors.AmbiguousFormat, match="13 bytes fit none"):
        infer_format(bytes(13), "odd.bin")
    with pytest.raises(errors.UnsupportedFormat) as exc:
        infer_format(b"junk", "scan.e57")
    assert str(exc.value).startswith("unsupported format '.e57' of 'scan.e57'; supported: ply")
    for name in ("ply (.ply)", "pcd (.pcd)", "las (.las)", "laz (.laz)", "npy (.npy)", "kitti-bin"):
        assert name in str(exc.value)
    with pytest.raises(errors.UnsupportedFormat, match=r"unsupported format \(no extension\)"):
        infer_format(b"junk", "scan")
    with pytest.raises(errors.UnsupportedFormat):
        infer_format(b"junk", None)


def test_unknown_explicit_format_lists_names() -> None:
    with pytest.raises(
        errors.UnsupportedFormat, match="unsupported format 'e57'; supported: ply, kitti-bin"
    ):
        read_cloud(b"1234", "e57")
    with pytest.raises(errors.UnsupportedFormat):
        write_cloud(io.BytesIO(), _points(2), "e57")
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
    ("pcd huge header", b"VERSION 0.7\n" + b"# comment\n" * 7000 + b"DATA ascii\n", "pcd",
     errors.CorruptFile),
    ("pcd no DATA", b"VERSION 0.7\nFIELDS x y z\n", "pcd", errors.CorruptFile),
    ("pcd unknown line", b"VERSION 0.7\nCOLOR red\nDATA ascii\n", "pcd", errors.CorruptFile),
    ("pcd bad DATA", to_bytes(_points(2), "pcd").replace(b"DATA binary", b"DATA binary_x"), "pcd",
     errors.CorruptFile),
    ("pcd dup field", to_bytes(_points(2), "pcd", fields={"a": np.zeros(2, np.float32)}).replace(
        b"FIELDS x y z a", b"FIELDS x y z x"), "pcd", errors.CorruptFile),
    ("pcd count on x", to_bytes(_points(2), "pcd").replace(b"COUNT 1 1 1", b"COUNT 2 1 1"), "pcd",
     errors.CorruptFile),
    ("pcd trailing bytes", to_bytes(_points(2), "pcd") + b"abcdef", "pcd", errors.CorruptFile),
    ("pcd ascii extra row", to_bytes(_points(1), "pcd").split(b"DATA")[0]
     + b"DATA ascii\n1 2 3\n4 5 6\n", "pcd", errors.CorruptFile),
    ("pcd ascii int overflow", _pcd_text("x y z i", "4 4 4 1", "F F F U", "1 1 1 1", 1, 1, "ascii")
     + b"1 2 3 999\n", "pcd", errors.CorruptFile),
    ("pcd inf intensity", to_bytes(_points(2), "pcd", fields={"intensity": np.array([1, np.inf],
     np.float32)}), "pcd", errors.NonFiniteValues),
    ("las as laz", b"LASF" + bytes(300), "laz", errors.CorruptFile),
    ("las short", b"LASF" + bytes(100), "las", errors.CorruptFile),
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
    assert sum(p.stat().st_size for p in files) < 32 * 1024  # LAZ and PCD cases: ~16 KiB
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
    assert code == 2 and "unsupported format 'nope'; supported:" in out
    assert _cli("info", "/nonexistent/cloud.ply")[0] == 2


def test_cli_pcd_and_las_info_convert_and_dropped_field_warning(tmp_path: Path) -> None:
    xyz, fields = _chain_cloud(30)
    src = tmp_path / "scan.ply"
    write_ply(src, xyz, fields)
    for name, extra in (("scan.pcd", ["--compressed"]), ("scan.laz", []), ("scan.las", [])):
        code, out = _cli("convert", str(src), str(tmp_path / name), *extra)
        assert code == 0 and "warning" not in out, out
        code, out = _cli("info", str(tmp_path / name))
        assert code == 0 and f"format:  {name[5:]}" in out and "points:  30" in out, out
        assert "field:   ring (uint16)" in out and "field:   time (float64)" in out
        np.testing.assert_array_equal(read_path(tmp_path / name).xyz, xyz)
    code, out = _cli(
        "convert", str(tmp_path / "scan.laz"), str(tmp_path / "x.bin"), "--to", "xyz32-bin"
    )
    assert (
        code == 0
        and "warning: xyz32-bin cannot hold the fields intensity, ring, time, label" in out
    )
    code, out = _cli("convert", str(src), str(tmp_path / "a.pcd"), "--ascii")
    assert code == 0 and b"DATA ascii" in (tmp_path / "a.pcd").read_bytes()
    code, out = _cli("convert", str(src), str(tmp_path / "a.e57"))
    assert code == 2 and "unsupported format '.e57'" in out and "pcd (.pcd)" in out
    code, out = _cli("info", str(HOSTILE / "compressed_lying_size.pcd"))
    assert code == 2 and "Corrupt or truncated" in out and "Traceback" not in out


def _raw_cloud(xyz: np.ndarray, fmt: str) -> bytes:
    """xyz as binary PCD or PLY, written by hand: the writer refuses NaN."""
    n, body = len(xyz), np.asarray(xyz, "<f4").tobytes()
    if fmt == "ply":
        return _ply_bytes("binary_little_endian", n, body)
    head = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    )
    return head.encode() + body


@pytest.mark.parametrize("fmt", ["pcd", "ply"])
def test_nan_points_of_an_organised_cloud_are_dropped_and_counted(fmt: str) -> None:
    """Regression: NaN points (missing returns) were refused outright."""
    xyz = _points(50)
    xyz[[3, 7, 11]] = np.nan
    xyz[20, 2] = np.nan  # one coordinate is enough
    cloud = read_cloud(_raw_cloud(xyz, fmt), fmt)
    assert cloud.dropped_nan == 4 and cloud.n_points == 46
    np.testing.assert_array_equal(cloud.xyz, np.delete(xyz, [3, 7, 11, 20], axis=0))
    with pytest.raises(errors.EmptyCloud, match="NaN"):
        read_cloud(_raw_cloud(np.full((5, 3), np.nan, np.float32), fmt), fmt)
    inf = _points(5)
    inf[0, 0] = np.inf
    with pytest.raises(errors.NonFiniteValues):  # an infinity is no missing return
        read_cloud(_raw_cloud(inf, fmt), fmt)


def test_a_corrupt_pcd_body_names_no_library_internals() -> None:
    buf = io.BytesIO()
    write_cloud(buf, np.repeat(_points(5), 40, axis=0), "pcd", compressed=True)
    head, body = buf.getvalue().split(b"DATA binary_compressed\n", 1)
    bad = head + b"DATA binary_compressed\n" + body[:8] + bytes(len(body) - 8)
    with pytest.raises(errors.CorruptFile) as exc:
        read_cloud(bad, "pcd")
    assert "NoneType" not in str(exc.value) and "cannot be decoded" in str(exc.value)
