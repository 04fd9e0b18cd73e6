"""Regenerate the hostile corpus: `.venv/bin/python tests/data/hostile/make_corpus.py`."""

from __future__ import annotations

import io
import json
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
            _ply(_xyz_header("binary_little_endian", 4), nan_pts.tobytes()),
            None, "NonFiniteValues", "binary PLY with a NaN coordinate",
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
