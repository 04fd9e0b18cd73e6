"""Point-cloud file formats: decode bytes into a ``Cloud`` and encode clouds back to files.

Formats (explicit names, see ``FORMAT_NAMES``):

- ``ply``: PLY, ascii or binary little/big endian. Needs a ``vertex`` element with scalar x, y, z;
  every other scalar vertex property becomes a per-point field (e.g. ``intensity``). Written as
  binary little endian by default (ascii optional), extra fields as vertex properties.
- ``kitti-bin``: KITTI velodyne ``.bin``, little-endian float32 x, y, z, intensity (16 bytes/point).
- ``pnv-bin``: PointNetVLAD benchmark ``.bin``, little-endian float64 x, y, z (24 bytes/point).
  The benchmark's submaps hold 4096 points; any count is accepted here.
- ``xyz32-bin``: DH3D / Oxford-style ``.bin``, little-endian float32 x, y, z (12 bytes/point).
- ``npy``: NumPy ``.npy`` (v1/v2), float32 or float64, shape (M, 3) or (M, 4); column 4 is
  ``intensity``. Never unpickled: object and structured dtypes are refused.

Format inference (only when the caller gives no format), first rule that applies:

1. Magic bytes: ``ply\\n`` (or ``ply\\r\\n``) -> ``ply``; ``\\x93NUMPY`` -> ``npy``.
2. Extension: ``.ply`` -> ``ply``; ``.npy`` -> ``npy``.
3. ``.bin`` with a path hint: a directory named ``velodyne`` (KITTI layout) -> ``kitti-bin``; a
   directory whose name starts with ``pointcloud_`` (PointNetVLAD ``benchmark_datasets`` layout,
   e.g. ``oxford/<run>/pointcloud_20m/``) -> ``pnv-bin``.
4. Any other ``.bin`` raises ``AmbiguousFormat``: the three layouts have no header, and byte counts
   overlap (every multiple of 24 is one of 12; a 4096 x 3 float64 submap is 98304 bytes, also a
   multiple of 16). Even when the byte count fits only one layout the format is NOT guessed, so a
   client never depends on a scan's size; the error names the layouts that fit.
5. Anything else raises ``UnsupportedFormat`` listing the accepted names.

Limits: a header's claimed element counts are checked against the bytes present before anything
is allocated (``CorruptFile``), then the point count against ``max_points`` (``TooManyPoints``).
"""

from __future__ import annotations

import io
import logging
import os
import re
import tokenize
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from service.errors import (
    AmbiguousFormat,
    CorruptFile,
    EmptyCloud,
    InvalidInput,
    NonFiniteValues,
    TooManyPoints,
    UnsupportedFormat,
)

logger = logging.getLogger(__name__)

DEFAULT_MAX_POINTS = 2_000_000
PLY_MAGICS = (b"ply\n", b"ply\r\n")
NPY_MAGIC = b"\x93NUMPY"
BIN_FORMATS = ("kitti-bin", "pnv-bin", "xyz32-bin")
MAX_PLY_HEADER_BYTES = 64 * 1024
SLOW_PLY_ROWS_PER_POINT = 4  # ascii / list-before-vertex PLY: rows of all elements per point
MAX_PLY_LIST_ROWS_BEFORE_VERTEX = 1024
MAX_BYTES_PER_POINT = 1024  # read_path refuses larger files before reading (ascii PLY is ~60-300)

# PLY scalar type names (both spellings) -> numpy type codes without byte order.
_PLY_TYPES: dict[str, str] = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_PLY_BYTE_ORDER = {"ascii": "<", "binary_little_endian": "<", "binary_big_endian": ">"}
_ASCII_FORMATS = {"f4": "%.9g", "f8": "%.17g"}  # enough digits to round-trip exactly
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True, eq=False)
class Cloud:
    """A decoded point cloud: xyz (M, 3) float32 plus per-point fields, each (M,)."""

    xyz: NDArray[np.float32]
    fields: dict[str, NDArray[Any]] = field(default_factory=dict)
    format: str = ""

    def __post_init__(self) -> None:
        """Check shapes and dtype (a programming error otherwise, not bad input)."""
        x = self.xyz
        if x.dtype != np.float32 or x.ndim != 2 or x.shape[1] != 3 or not x.flags.c_contiguous:
            raise ValueError(
                f"Cloud.xyz must be C-contiguous float32 (M, 3), got {x.dtype} {x.shape}"
            )
        for name, values in self.fields.items():
            if values.shape != (x.shape[0],):
                raise ValueError(f"field {name!r} has shape {values.shape}, expected ({len(x)},)")

    @property
    def n_points(self) -> int:
        """Number of points M."""
        return int(self.xyz.shape[0])


Reader = Callable[[memoryview, int], Cloud]
Writer = Callable[[IO[bytes], NDArray[np.float32], dict[str, NDArray[Any]], bool], None]


@dataclass(frozen=True)
class _Format:
    name: str
    reader: Reader
    writer: Writer
    extensions: tuple[str, ...]
    description: str


# --- reading -------------------------------------------------------------------------------------
def read_cloud(
    data: bytes,
    fmt: str | None = None,
    *,
    filename: str | None = None,
    max_points: int = DEFAULT_MAX_POINTS,
) -> Cloud:
    """Decode ``data`` as ``fmt`` (inferred from magic / ``filename`` when None) into a Cloud."""
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points}")
    name = _check_format_name(fmt) if fmt is not None else None
    view = memoryview(data).cast("B")
    if len(view) == 0:
        raise EmptyCloud("the file is empty (0 bytes)")
    if name is None:
        name = infer_format(view, filename)
    return FORMATS[name].reader(view, max_points)


def read_path(
    path: str | os.PathLike[str], fmt: str | None = None, *, max_points: int = DEFAULT_MAX_POINTS
) -> Cloud:
    """Read a point-cloud file from disk; see ``read_cloud``."""
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size > max_points * MAX_BYTES_PER_POINT + MAX_PLY_HEADER_BYTES:
            raise TooManyPoints(
                f"{os.fspath(path)!r} is {size} bytes, more than any supported file of at most "
                f"{max_points} points can be"
            )
        data = f.read()
    return read_cloud(data, fmt, filename=os.fspath(path), max_points=max_points)


def infer_format(data: bytes, filename: str | None) -> str:
    """Format name from magic bytes and file name, by the rules in the module docstring."""
    head = bytes(data[:16])
    if head.startswith(PLY_MAGICS):
        return "ply"
    if head.startswith(NPY_MAGIC):
        return "npy"
    if filename is None:
        raise UnsupportedFormat(
            f"cannot infer the format without a file name; pass one of {_names()}", field="format"
        )
    path = PurePath(filename.replace("\\", "/"))
    ext = path.suffix.lower()
    for spec in FORMATS.values():
        if ext in spec.extensions and spec.name not in BIN_FORMATS:
            return spec.name
    if ext == ".bin":
        dirs = [p.lower() for p in path.parent.parts]
        if "velodyne" in dirs:
            return "kitti-bin"
        if any(d.startswith("pointcloud_") for d in dirs):
            return "pnv-bin"
        fits = [f for f in BIN_FORMATS if len(data) % _bin_record_bytes(f) == 0]
        fit_note = f" (byte count fits: {', '.join(fits) or 'none'})" if len(data) else ""
        raise AmbiguousFormat(
            f"{path.name!r}: a .bin file has no header, so name its format: one of "
            f"{', '.join(BIN_FORMATS)}{fit_note}",
            field="format",
        )
    raise UnsupportedFormat(
        f"cannot infer the format of {path.name!r}; accepted formats: {_names()}", field="format"
    )


# kitti-bin / pnv-bin / xyz32-bin: (little-endian dtype, columns) of a headerless record
_BIN_LAYOUT: dict[str, tuple[np.dtype[Any], int]] = {
    "kitti-bin": (np.dtype("<f4"), 4),
    "pnv-bin": (np.dtype("<f8"), 3),
    "xyz32-bin": (np.dtype("<f4"), 3),
}


def _bin_record_bytes(name: str) -> int:
    """Bytes per point of a headerless .bin layout."""
    dtype, cols = _BIN_LAYOUT[name]
    return dtype.itemsize * cols


def _read_bin(name: str, data: memoryview, max_points: int) -> Cloud:
    """Decode a headerless little-endian float record file."""
    dtype, cols = _BIN_LAYOUT[name]
    record = dtype.itemsize * cols
    if len(data) % record:
        raise CorruptFile(
            f"{name}: {len(data)} bytes is not a multiple of {record} "
            f"({cols} x {dtype.name}); the file is truncated or not {name}"
        )
    n = len(data) // record
    _check_count(n, max_points, name)
    arr = np.frombuffer(data, dtype=dtype).reshape(n, cols)
    fields = {"intensity": arr[:, 3]} if cols == 4 else {}
    return _make_cloud(arr[:, :3], fields, name)


def _read_npy(data: memoryview, max_points: int) -> Cloud:
    """Decode a .npy array (M, 3|4) of float32/float64 without ever unpickling."""
    if bytes(data[:6]) != NPY_MAGIC:
        raise CorruptFile("npy: missing the '\\x93NUMPY' magic")
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
        else:
            raise CorruptFile(f"npy: unsupported format version {version[0]}.{version[1]}")
    except (
        ValueError,
        TypeError,
        SyntaxError,
        OverflowError,
        EOFError,
        tokenize.TokenError,
    ) as exc:
        raise CorruptFile(f"npy: unreadable header ({exc})") from exc
    if dtype.hasobject:
        raise CorruptFile("npy: object arrays (pickles) are not accepted")
    if dtype.names is not None or dtype.subdtype is not None:
        raise CorruptFile(
            f"npy: structured dtype {dtype} is not accepted; save a plain (M, 3) array"
        )
    if dtype.kind != "f" or dtype.itemsize not in (4, 8):
        raise CorruptFile(f"npy: dtype must be float32 or float64, got {dtype}")
    if len(shape) != 2 or shape[1] not in (3, 4):
        raise CorruptFile(f"npy: shape must be (M, 3) or (M, 4), got {tuple(shape)}")
    n, cols = int(shape[0]), int(shape[1])
    body = data[stream.tell() :]
    expected = n * cols * dtype.itemsize
    if len(body) != expected:
        raise CorruptFile(
            f"npy: header says {n} x {cols} {dtype.name} ({expected} bytes) "
            f"but {len(body)} bytes follow"
        )
    _check_count(n, max_points, "npy")
    arr = np.frombuffer(body, dtype=dtype).reshape((n, cols), order="F" if fortran else "C")
    fields = {"intensity": arr[:, 3].astype(np.float32)} if cols == 4 else {}
    return _make_cloud(arr[:, :3], fields, "npy")


@dataclass
class _PlyElement:
    name: str
    count: int
    props: list[tuple[str, str, str | None]]  # (name, value type code, list length type or None)


def _read_ply(data: memoryview, max_points: int) -> Cloud:
    """Decode a PLY file's vertex element (validated header, bounded allocation)."""
    fmt, elements, body_start = _parse_ply_header(data)
    body_len = len(data) - body_start
    vertex = _ply_vertex_element(elements)

    # A lying header must not make us allocate: check claimed counts against the bytes present.
    needed = _ply_min_body_bytes(fmt, elements)
    if needed > body_len:
        raise CorruptFile(
            f"ply: the header's elements ({vertex.count} vertices) need at least {needed} bytes "
            f"but only {body_len} bytes follow the header"
        )
    _check_count(vertex.count, max_points, "ply")

    order = _PLY_BYTE_ORDER[fmt]
    before = elements[: elements.index(vertex)]
    list_rows = sum(e.count for e in before if any(p[2] is not None for p in e.props))
    if list_rows > MAX_PLY_LIST_ROWS_BEFORE_VERTEX:
        # Only plyfile's row-by-row Python parser can skip them: 10^6 rows took longer than any
        # request timeout. Real scans put the vertices first.
        raise CorruptFile(
            f"ply: {list_rows} rows of list properties before the vertex element (at most "
            f"{MAX_PLY_LIST_ROWS_BEFORE_VERTEX}); write the vertex element first"
        )
    if fmt != "ascii" and all(p[2] is None for e in before for p in e.props):
        # Fast path: fixed-size rows up to the vertex element, decode in place.
        offset = body_start + sum(e.count * _ply_row_dtype(e, order).itemsize for e in before)
        rows = np.frombuffer(data, _ply_row_dtype(vertex, order), vertex.count, offset)
    else:
        # plyfile parses row by row in Python: bound the rows so a crafted file cannot stall us.
        rows_total = sum(e.count for e in elements)
        if rows_total > SLOW_PLY_ROWS_PER_POINT * max_points:
            raise TooManyPoints(
                f"ply: {rows_total} rows in all elements, more than "
                f"{SLOW_PLY_ROWS_PER_POINT} x the limit of {max_points} points"
            )
        rows = _read_ply_with_plyfile(data)
    xyz = np.stack([rows["x"], rows["y"], rows["z"]], axis=1)
    fields = {name: rows[name] for name, _, _ in vertex.props if name not in ("x", "y", "z")}
    return _make_cloud(xyz, fields, "ply")


def _parse_ply_header(data: memoryview) -> tuple[str, list[_PlyElement], int]:
    """Parse a PLY header into (format, elements, body offset); CorruptFile on anything odd."""
    head = bytes(data[:MAX_PLY_HEADER_BYTES])
    if not head.startswith(PLY_MAGICS):
        raise CorruptFile("ply: missing the 'ply' magic line")
    match = re.search(rb"\nend_header(\r?\n)", head)
    if match is None:
        raise CorruptFile(f"ply: no 'end_header' line in the first {MAX_PLY_HEADER_BYTES} bytes")
    try:
        text = head[: match.start(1)].decode("ascii")
    except UnicodeDecodeError as exc:
        raise CorruptFile("ply: the header is not ASCII text") from exc
    fmt: str | None = None
    elements: list[_PlyElement] = []
    for lineno, raw in enumerate(text.splitlines()[1:-1], start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        where = f"ply header line {lineno}"
        if words[0] == "format":
            if len(words) != 3 or words[1] not in _PLY_BYTE_ORDER or words[2] != "1.0":
                raise CorruptFile(f"{where}: bad format line {raw!r}")
            fmt = words[1]
        elif words[0] == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise CorruptFile(f"{where}: expected 'element NAME COUNT', got {raw!r}")
            if any(e.name == words[1] for e in elements):
                raise CorruptFile(f"{where}: duplicate element {words[1]!r}")
            elements.append(_PlyElement(words[1], int(words[2]), []))
        elif words[0] == "property":
            if not elements:
                raise CorruptFile(f"{where}: property before any element")
            elements[-1].props.append(_parse_ply_property(words, where))
        else:
            raise CorruptFile(f"{where}: unexpected line {raw!r}")
    if fmt is None:
        raise CorruptFile("ply: header has no 'format' line")
    for e in elements:
        names = [p[0] for p in e.props]
        if len(set(names)) != len(names):
            raise CorruptFile(f"ply: element {e.name!r} has duplicate property names")
        if e.count and not e.props:
            raise CorruptFile(f"ply: element {e.name!r} has rows but no properties")
    return fmt, elements, match.end()


def _parse_ply_property(words: list[str], where: str) -> tuple[str, str, str | None]:
    """One 'property ...' header line -> (name, value type code, list length type or None)."""
    if len(words) > 1 and words[1] == "list":
        if len(words) != 5 or words[2] not in _PLY_TYPES or words[3] not in _PLY_TYPES:
            raise CorruptFile(f"{where}: expected 'property list LENTYPE TYPE NAME'")
        if _PLY_TYPES[words[2]][0] == "f":
            raise CorruptFile(f"{where}: list length type must be an integer type")
        name, vtype, ltype = words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]]
    else:
        if len(words) != 3 or words[1] not in _PLY_TYPES:
            raise CorruptFile(f"{where}: expected 'property TYPE NAME' with a PLY scalar type")
        name, vtype, ltype = words[2], _PLY_TYPES[words[1]], None
    if not _NAME_RE.match(name):
        raise CorruptFile(f"{where}: bad property name {name!r}")
    return name, vtype, ltype


def _ply_vertex_element(elements: list[_PlyElement]) -> _PlyElement:
    """The vertex element, checked to have scalar x, y, z and no list properties."""
    vertex = next((e for e in elements if e.name == "vertex"), None)
    if vertex is None:
        raise CorruptFile("ply: no 'vertex' element")
    lists = [p[0] for p in vertex.props if p[2] is not None]
    if lists:
        raise CorruptFile(f"ply: list properties on vertices are not supported: {lists}")
    missing = [c for c in ("x", "y", "z") if c not in {p[0] for p in vertex.props}]
    if missing:
        raise CorruptFile(f"ply: vertex element lacks properties {missing}")
    return vertex


def _ply_min_body_bytes(fmt: str, elements: list[_PlyElement]) -> int:
    """Fewest body bytes that could hold every element the header claims."""
    total = 0
    for e in elements:
        if fmt == "ascii":
            row = 2 * len(e.props)  # each value: at least one char and one separator
        else:
            row = sum(np.dtype(ltype or vtype).itemsize for _, vtype, ltype in e.props)
        total += e.count * row
    return total - 1 if fmt == "ascii" and total else total  # last newline may be missing


def _ply_row_dtype(e: _PlyElement, order: str) -> np.dtype[Any]:
    """Structured dtype of one fixed-size row of ``e``."""
    return np.dtype([(name, order + vtype) for name, vtype, _ in e.props])


def _read_ply_with_plyfile(data: memoryview) -> NDArray[Any]:
    """Slow path (ascii, or list elements before the vertices): let plyfile parse the body."""
    from plyfile import PlyData, PlyParseError

    try:
        ply = PlyData.read(io.BytesIO(data), mmap=False)
        return ply["vertex"].data
    except (PlyParseError, ValueError, TypeError, OverflowError, KeyError, IndexError) as exc:
        raise CorruptFile(f"ply: cannot parse the body ({exc})") from exc


def _check_count(n: int, max_points: int, name: str) -> None:
    """EmptyCloud / TooManyPoints for a point count announced before decoding."""
    if n == 0:
        raise EmptyCloud(f"{name}: the cloud has no points")
    if n > max_points:
        raise TooManyPoints(f"{name}: {n} points, more than the limit of {max_points}")


def _make_cloud(xyz: NDArray[Any], fields: dict[str, NDArray[Any]], name: str) -> Cloud:
    """Own copies in native float32, finiteness checked on xyz and float fields."""
    with np.errstate(over="ignore", invalid="ignore"):
        xyz32 = np.array(xyz, dtype=np.float32, order="C")  # float64 overflow -> inf, caught below
        out = {
            k: np.array(v, dtype=v.dtype.newbyteorder("="), order="C") for k, v in fields.items()
        }
    for key, values in {"xyz": xyz32, **out}.items():
        if values.dtype.kind == "f":
            bad = ~np.isfinite(values)
            if bad.any():
                first = int(np.argwhere(bad)[0][0])
                raise NonFiniteValues(
                    f"{name}: {int(bad.sum())} non-finite values in {key} (first at point {first})"
                )
    return Cloud(xyz=xyz32, fields=out, format=name)


# --- writing -------------------------------------------------------------------------------------
def write_cloud(
    path_or_file: str | os.PathLike[str] | IO[bytes],
    xyz: NDArray[np.floating[Any]],
    fmt: str,
    *,
    fields: dict[str, NDArray[Any]] | None = None,
    ascii: bool = False,
) -> None:
    """Write xyz (M, 3) and optional per-point fields (M,) as format ``fmt``."""
    spec = FORMATS[_check_format_name(fmt)]
    if ascii and spec.name != "ply":
        raise InvalidInput(
            f"ascii output is only available for ply, not {spec.name}", field="ascii"
        )
    points, extras = _check_points(xyz, fields)
    dropped = sorted(set(extras) - ({"intensity"} if spec.name in ("kitti-bin", "npy") else set()))
    if spec.name != "ply" and dropped:
        logger.debug("%s cannot store fields %s; they are not written", spec.name, dropped)
    with _open_binary(path_or_file) as stream:
        spec.writer(stream, points, extras, ascii)


def write_ply(
    path_or_file: str | os.PathLike[str] | IO[bytes],
    xyz: NDArray[np.floating[Any]],
    fields: dict[str, NDArray[Any]] | None = None,
    *,
    ascii: bool = False,
) -> None:
    """Write a PLY (binary little endian, or ascii) with fields as extra vertex properties."""
    write_cloud(path_or_file, xyz, "ply", fields=fields, ascii=ascii)


def write_pnv_bin(
    path_or_file: str | os.PathLike[str] | IO[bytes], xyz: NDArray[np.floating[Any]]
) -> None:
    """Write a PointNetVLAD benchmark .bin (little-endian float64 x, y, z)."""
    write_cloud(path_or_file, xyz, "pnv-bin")


def to_bytes(
    xyz: NDArray[np.floating[Any]], fmt: str, *, fields: dict[str, NDArray[Any]] | None = None
) -> bytes:
    """Encode xyz (M, 3) (+ fields) as ``fmt`` in memory."""
    buf = io.BytesIO()
    write_cloud(buf, xyz, fmt, fields=fields)
    return buf.getvalue()


def _check_points(
    xyz: NDArray[Any], fields: dict[str, NDArray[Any]] | None
) -> tuple[NDArray[np.float32], dict[str, NDArray[Any]]]:
    """Validate writer inputs: finite xyz (M, 3), fields (M,) of PLY-representable dtypes."""
    arr = np.asarray(xyz)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.dtype.kind not in "fiu":
        raise InvalidInput(f"xyz must be a numeric (M, 3) array, got {arr.dtype} {arr.shape}")
    cloud = _make_cloud(arr, {}, "write")
    if cloud.n_points == 0:
        raise EmptyCloud("refusing to write a cloud with no points")
    out: dict[str, NDArray[Any]] = {}
    for name, values in (fields or {}).items():
        v = np.asarray(values)
        if name in ("x", "y", "z") or not _NAME_RE.match(name):
            raise InvalidInput(f"bad field name {name!r}", field=name)
        if v.shape != (cloud.n_points,):
            raise InvalidInput(
                f"field {name!r} has shape {v.shape}, expected ({cloud.n_points},)", field=name
            )
        out[name] = _ply_compatible(name, v)
    return cloud.xyz, out


def _ply_compatible(name: str, v: NDArray[Any]) -> NDArray[Any]:
    """Cast a field to a PLY scalar dtype (bool -> uint8, 64-bit ints -> 32-bit when they fit)."""
    if v.dtype == np.bool_:
        return v.astype(np.uint8)
    if v.dtype.kind in "iu" and v.dtype.itemsize == 8:
        small = np.dtype(v.dtype.kind + "4")
        info = np.iinfo(small)
        if v.size and (v.min() < info.min or v.max() > info.max):
            raise InvalidInput(f"field {name!r} does not fit {small.name}", field=name)
        return v.astype(small)
    if v.dtype.kind not in "fiu" or v.dtype.itemsize > 8 or v.dtype == np.float16:
        raise InvalidInput(f"field {name!r}: dtype {v.dtype} has no PLY type", field=name)
    return v.astype(v.dtype.newbyteorder("="))


@contextmanager
def _open_binary(path_or_file: str | os.PathLike[str] | IO[bytes]) -> Iterator[IO[bytes]]:
    """Yield a writable binary stream: the given file object, or a newly opened path."""
    if hasattr(path_or_file, "write"):
        yield path_or_file  # type: ignore[misc]
    else:
        with open(path_or_file, "wb") as f:  # type: ignore[arg-type]
            yield f


def _write_ply(
    stream: IO[bytes], xyz: NDArray[np.float32], fields: dict[str, NDArray[Any]], ascii: bool
) -> None:
    """Encode a PLY with one vertex element: x, y, z float32, then each field."""
    from plyfile import PlyData, PlyElement

    dtype = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    dtype += [(k, v.dtype.newbyteorder("<").str) for k, v in fields.items()]
    rows = np.empty(len(xyz), dtype=dtype)
    for i, c in enumerate("xyz"):
        rows[c] = xyz[:, i]
    for k, v in fields.items():
        rows[k] = v
    element = PlyElement.describe(rows, "vertex")
    if not ascii:
        PlyData([element], byte_order="<").write(stream)
        return
    # plyfile writes ascii row by row (seconds per scan); one savetxt call is ~10x faster.
    stream.write(PlyData([element], text=True).header.encode("ascii") + b"\n")
    formats = [
        _ASCII_FORMATS.get(rows.dtype[i].kind + str(rows.dtype[i].itemsize), "%d")
        for i in range(len(rows.dtype))
    ]
    np.savetxt(stream, rows, fmt=formats, delimiter=" ", newline="\n")


def _write_raw(name: str) -> Writer:
    """Writer for a headerless .bin layout."""
    dtype, cols = _BIN_LAYOUT[name]

    def write(
        stream: IO[bytes], xyz: NDArray[np.float32], fields: dict[str, NDArray[Any]], ascii: bool
    ) -> None:
        arr = np.empty((len(xyz), cols), dtype=dtype)
        arr[:, :3] = xyz
        if cols == 4:
            arr[:, 3] = fields.get("intensity", 0.0)
        stream.write(arr.tobytes())

    return write


def _write_npy(
    stream: IO[bytes], xyz: NDArray[np.float32], fields: dict[str, NDArray[Any]], ascii: bool
) -> None:
    """Encode float32 (M, 3), or (M, 4) when an intensity field is given."""
    arr = xyz if "intensity" not in fields else np.column_stack([xyz, fields["intensity"]])
    np.save(stream, np.ascontiguousarray(arr, dtype=np.float32), allow_pickle=False)


def _check_format_name(fmt: str) -> str:
    """Normalise an explicit format name; UnsupportedFormat listing the names otherwise."""
    name = fmt.strip().lower() if isinstance(fmt, str) else ""
    if name not in FORMATS:
        raise UnsupportedFormat(
            f"unknown point-cloud format {fmt!r}; accepted formats: {_names()}", field="format"
        )
    return name


def _names() -> str:
    """The accepted format names, comma separated."""
    return ", ".join(FORMAT_NAMES)


def _bin_reader(name: str) -> Reader:
    """Reader for a headerless .bin layout."""
    return lambda data, max_points: _read_bin(name, data, max_points)


FORMATS: dict[str, _Format] = {
    "ply": _Format(
        "ply", _read_ply, _write_ply, (".ply",), "PLY ascii/binary, vertex x,y,z + extras",
    ),
    "kitti-bin": _Format(
        "kitti-bin", _bin_reader("kitti-bin"), _write_raw("kitti-bin"), (".bin",),
        "KITTI velodyne float32 x,y,z,intensity",
    ),
    "pnv-bin": _Format(
        "pnv-bin", _bin_reader("pnv-bin"), _write_raw("pnv-bin"), (".bin",),
        "PointNetVLAD benchmark float64 x,y,z",
    ),
    "xyz32-bin": _Format(
        "xyz32-bin", _bin_reader("xyz32-bin"), _write_raw("xyz32-bin"), (".bin",),
        "DH3D / Oxford float32 x,y,z",
    ),
    "npy": _Format("npy", _read_npy, _write_npy, (".npy",), "NumPy (M, 3|4) float32/float64"),
}  # fmt: skip
FORMAT_NAMES: tuple[str, ...] = tuple(FORMATS)
