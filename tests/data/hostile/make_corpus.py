"""Regenerate the hostile corpus: `.venv/bin/python tests/data/hostile/make_corpus.py`."""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _ply(header_lines: list[str], body: bytes) -> bytes:
    return ("\n".join(["ply", *header_lines, "end_header"]) + "\n").encode() + body


def _npy(arr: np.ndarray, allow_pickle: bool = False) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=allow_pickle)
    return buf.getvalue()


XYZ_HEADER = ["element vertex {n}", "property float x", "property float y", "property float z"]


def _xyz_header(fmt: str, n: int) -> list[str]:
    return [f"format {fmt} 1.0", *(line.format(n=n) for line in XYZ_HEADER)]


def _pcd(
    fields: str, sizes: str, types: str, n: int, data: str, body: bytes, **lines: str
) -> bytes:
    """A PCD v0.7 file; ``lines`` override header lines by key (WIDTH="..." ...)."""
    count = " ".join("1" for _ in fields.split())
    header = {
        "VERSION": "0.7", "FIELDS": fields, "SIZE": sizes, "TYPE": types, "COUNT": count,
        "WIDTH": str(n), "HEIGHT": "1", "VIEWPOINT": "0 0 0 1 0 0 0", "POINTS": str(n),
        "DATA": data,
    }  # fmt: skip
    header.update(lines)
    text = "# .PCD v0.7 - made by make_corpus.py\n"
    text += "".join(f"{k} {v}\n" for k, v in header.items() if v is not None)
    return text.encode() + body


def _pcd_xyz(n: int, data: str, body: bytes, **lines: str) -> bytes:
    return _pcd("x y z", "4 4 4", "F F F", n, data, body, **lines)


def _las(pts: np.ndarray, *, compress: bool = False, **patch: tuple[int, str, object]) -> bytes:
    """A LAS 1.4 (point format 6) file of ``pts``; ``patch``: name -> (offset, format, value)."""
    import laspy

    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.zeros(3)
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    buf = io.BytesIO()
    las.write(buf, do_compress=compress)
    data = bytearray(buf.getvalue())
    for offset, fmt, value in patch.values():
        struct.pack_into(fmt, data, offset, value)
    return bytes(data)


def main() -> None:
    rng = np.random.default_rng(0)
    pts = rng.standard_normal((4, 3)).astype("<f4")
    nan_pts = pts.copy()
    nan_pts[2, 1] = np.nan
    # name -> (bytes, format passed to read_cloud or None, expected error class, note)
    corpus: dict[str, tuple[bytes, str | None, str, str]] = {
        "truncated.ply": (
            _ply(_xyz_header("binary_little_endian", 100), pts.tobytes()),
            None, "CorruptFile", "binary PLY claiming 100 vertices, 48 body bytes",
        ),
        "lying_header.ply": (
            _ply(_xyz_header("binary_little_endian", 10**12), pts.tobytes()),
            None, "CorruptFile", "header claims 10^12 vertices; must fail before allocating",
        ),
        "lying_ascii.ply": (
            _ply(_xyz_header("ascii", 10**12), b"1 2 3\n"),
            None, "CorruptFile", "ascii PLY claiming 10^12 vertices",
        ),
        "no_xyz.ply": (
            _ply(["format ascii 1.0", "element vertex 1", "property float a"], b"1\n"),
            None, "CorruptFile", "vertex element without x/y/z",
        ),
        "list_vertex.ply": (
            _ply(
                [*_xyz_header("ascii", 1), "property list uchar int idx"], b"1 2 3 2 4 5\n"
            ),
            None, "CorruptFile", "list property on vertices",
        ),
        "garbage_values.ply": (
            _ply(_xyz_header("ascii", 2), b"1 2 3\nfoo bar baz\n"),
            None, "CorruptFile", "ascii PLY with non-numeric values",
        ),
        "nan.ply": (
            _ply(_xyz_header("binary_little_endian", 2), np.full((2, 3), np.nan, "<f4").tobytes()),
            None, "EmptyCloud", "binary PLY whose every point is NaN (NaN points are dropped)",
        ),
        "zero_vertices.ply": (
            _ply(_xyz_header("binary_little_endian", 0), b""),
            None, "EmptyCloud", "PLY with 0 vertices",
        ),
        "odd_bytes.bin": (pts.tobytes()[:13], "kitti-bin", "CorruptFile", "13 bytes as kitti-bin"),
        "nan.bin": (nan_pts.tobytes(), "xyz32-bin", "NonFiniteValues", "NaN in xyz32-bin"),
        "inf.bin": (
            np.array([[1.0, 2.0, np.inf]], "<f8").tobytes(),
            "pnv-bin", "NonFiniteValues", "inf in pnv-bin",
        ),
        "ambiguous.bin": (
            pts.tobytes()[:48], None, "AmbiguousFormat", ".bin without a format (48 bytes)",
        ),
        "empty.bin": (b"", "kitti-bin", "EmptyCloud", "0 bytes"),
        "garbage.ply": (
            bytes(rng.integers(0, 256, 200, dtype=np.uint8)),
            None, "CorruptFile", "random bytes named .ply",
        ),
        "garbage.dat": (
            bytes(rng.integers(0, 256, 64, dtype=np.uint8)),
            None, "UnsupportedFormat", "random bytes, unknown extension",
        ),
        "object.npy": (
            _npy(np.array([{"a": 1}, None], dtype=object), allow_pickle=True),
            None, "CorruptFile", "object dtype (a pickle); never unpickled",
        ),
        "wrong_shape.npy": (_npy(np.zeros((4, 5), "<f4")), None, "CorruptFile", "(4, 5) array"),
        "one_dim.npy": (_npy(np.zeros(12, "<f4")), None, "CorruptFile", "1-D array"),
        "int.npy": (_npy(np.zeros((4, 3), "<i4")), None, "CorruptFile", "int32 dtype"),
        "list_rows_before_vertex.ply": (
            _ply(
                [
                    "format binary_little_endian 1.0",
                    "element face 5000",
                    "property list uchar int idx",
                    *(line.format(n=4) for line in XYZ_HEADER),
                ],
                b"\x00" * 5000 + np.zeros((4, 3), "<f4").tobytes(),
            ),
            None, "CorruptFile", "5,000 list rows before the vertices (plyfile's slow path)",
        ),
        "truncated.npy": (
            _npy(np.zeros((4, 3), "<f4"))[:-5], None, "CorruptFile", "body 5 bytes short",
        ),
        # --- PCD ---
        "truncated.pcd": (
            _pcd_xyz(100, "binary", pts.tobytes()),
            None, "CorruptFile", "binary PCD claiming 100 points, 48 body bytes",
        ),
        "lying_points.pcd": (
            _pcd_xyz(10**12, "binary", pts.tobytes()),
            None, "CorruptFile", "POINTS and WIDTH 10^12; must fail before allocating",
        ),
        "lying_ascii.pcd": (
            _pcd_xyz(10**9, "ascii", b"1 2 3\n"),
            None, "CorruptFile", "ascii PCD claiming 10^9 points, one line",
        ),
        "width_mismatch.pcd": (
            _pcd_xyz(4, "binary", pts.tobytes(), WIDTH="4", HEIGHT="2"),
            None, "CorruptFile", "WIDTH x HEIGHT (8) is not POINTS (4)",
        ),
        "bad_field_size.pcd": (
            _pcd("x y z", "2 2 2", "F F F", 4, "binary", pts.tobytes()[:24]),
            None, "CorruptFile", "TYPE F SIZE 2 (half floats are not PCD)",
        ),
        "size_count_mismatch.pcd": (
            _pcd("x y z", "4 4", "F F F", 4, "binary", pts.tobytes()),
            None, "CorruptFile", "SIZE has 2 entries for 3 FIELDS",
        ),
        "no_xyz.pcd": (
            _pcd("a b c", "4 4 4", "F F F", 4, "binary", pts.tobytes()),
            None, "CorruptFile", "fields a b c, no x y z",
        ),
        "too_many_fields.pcd": (
            _pcd(
                " ".join(["x", "y", "z", *(f"f{i}" for i in range(300))]),
                " ".join(["4"] * 303), " ".join(["F"] * 303), 0, "binary", b"",
            ),
            None, "CorruptFile", "303 fields (at most 256)",
        ),
        "nan.pcd": (
            _pcd_xyz(2, "ascii", b"nan nan nan\nnan 1 nan\n"),
            None, "EmptyCloud", "ascii PCD of holes only (PCL's organised-cloud NaN: dropped)",
        ),
        "garbage_values.pcd": (
            _pcd_xyz(2, "ascii", b"1 2 3\nfoo bar baz\n"),
            None, "CorruptFile", "ascii PCD with non-numeric values",
        ),
        "zero_points.pcd": (
            _pcd_xyz(0, "binary", b""), None, "EmptyCloud", "PCD with 0 points",
        ),
        "compressed_lying_size.pcd": (
            _pcd_xyz(4, "binary_compressed", struct.pack("<II", 10, 2**32 - 1) + bytes(10)),
            None, "CorruptFile", "binary_compressed claiming 4 GiB uncompressed",
        ),
        "compressed_short.pcd": (
            _pcd_xyz(4, "binary_compressed", struct.pack("<II", 5000, 48) + bytes(10)),
            None, "CorruptFile", "binary_compressed claiming 5000 compressed bytes, 10 follow",
        ),
        "compressed_ratio.pcd": (
            _pcd_xyz(10**6, "binary_compressed", struct.pack("<II", 16, 12 * 10**6) + bytes(16)),
            None, "CorruptFile", "16 compressed bytes claiming 12 MB (LZF expands <= 88x)",
        ),
        "compressed_garbage.pcd": (
            _pcd_xyz(4, "binary_compressed", struct.pack("<II", 40, 48) + b"\xff" * 40),
            None, "CorruptFile", "binary_compressed whose LZF stream is garbage",
        ),
        "not_ascii_header.pcd": (
            b"VERSION 0.7\nFIELDS x\xff\xfe y z\n", None, "CorruptFile", "non-ASCII header bytes",
        ),
        "garbage.pcd": (
            bytes(rng.integers(0, 256, 200, dtype=np.uint8)),
            None, "CorruptFile", "random bytes named .pcd",
        ),
        # --- LAS / LAZ; offsets are the LAS 1.4 public header's ---
        "truncated.las": (
            _las(pts)[:-40], None, "CorruptFile", "LAS whose last 40 point bytes are cut",
        ),
        "lying_count.las": (
            _las(pts, legacy=(107, "<I", 0), count=(247, "<Q", 2**40)),
            None, "CorruptFile", "header claims 2^40 points; must fail before allocating",
        ),
        "counts_disagree.las": (
            _las(pts, legacy=(107, "<I", 3)),
            None, "CorruptFile", "legacy count 3, LAS 1.4 count 4",
        ),
        "huge_header.las": (
            _las(pts, size=(94, "<H", 65535)),
            None, "CorruptFile", "header size 65535 in a small file",
        ),
        "bad_offset.las": (
            _las(pts, offset=(96, "<I", 2**32 - 1)),
            None, "CorruptFile", "point data offset past the end of the file",
        ),
        "vlr_bomb.las": (
            _las(pts, vlrs=(100, "<I", 10**9)),
            None, "CorruptFile", "10^9 VLRs claimed before the points",
        ),
        "evlr_lie.las": (
            _las(pts, evlrs=(243, "<I", 10**6)),
            None, "CorruptFile", "10^6 EVLRs claimed past the end",
        ),
        "short_record.las": (
            _las(pts, record=(105, "<H", 12)),
            None, "CorruptFile", "12-byte point records (format 6 needs 30)",
        ),
        "bad_version.las": (
            _las(pts, major=(24, "<B", 2)), None, "CorruptFile", "LAS version 2.4",
        ),
        "bad_point_format.las": (
            _las(pts, fmt=(104, "<B", 31)), None, "CorruptFile", "point format 31",
        ),
        "nan_scale.las": (
            _las(pts, scale=(131, "<d", float("nan"))),
            None, "NonFiniteValues", "x scale NaN",
        ),
        "zero_points.las": (
            _las(pts, legacy=(107, "<I", 0), count=(247, "<Q", 0)),
            None, "EmptyCloud", "LAS with 0 points",
        ),
        "garbage.las": (
            bytes(rng.integers(0, 256, 300, dtype=np.uint8)),
            None, "CorruptFile", "random bytes named .las",
        ),
        "truncated.laz": (
            _las(np.tile(pts, (50, 1)), compress=True)[:-60],
            None, "CorruptFile", "LAZ of 200 points cut short",
        ),
        "garbage_points.laz": (
            (lambda b: b[:-80] + bytes(rng.integers(0, 256, 80, dtype=np.uint8)))(
                _las(np.tile(pts, (50, 1)), compress=True)
            ),
            None, "CorruptFile", "LAZ whose last 80 compressed bytes are random",
        ),
        "lying_count.laz": (
            _las(pts, compress=True, legacy=(107, "<I", 0), count=(247, "<Q", 10**9)),
            None, "TooManyPoints", "LAZ claiming 10^9 points (nothing to check them against)",
        ),
    }  # fmt: skip
    manifest = {}
    for name, (data, fmt, error, note) in corpus.items():
        (HERE / name).write_bytes(data)
        manifest[name] = {"format": fmt, "error": error, "note": note}
    (HERE / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    lines = [
        "# Hostile point-cloud corpus",
        "",
        "Tiny malformed files; `tests/pointcloud/test_formats.py` reads each one with",
        "`service.pointcloud.formats.read_path(file, format)` and expects the domain error below",
        "(from `service/errors.py`). `manifest.json` is the machine-readable copy of this table.",
        "Regenerate with `.venv/bin/python tests/data/hostile/make_corpus.py`.",
        "",
        "| file | format passed | expected error | what it is |",
        "|---|---|---|---|",
    ]
    for name, entry in manifest.items():
        fmt = entry["format"] or "(inferred)"
        lines.append(f"| `{name}` | {fmt} | `{entry['error']}` | {entry['note']} |")
    (HERE / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
