"""Property tests of every point-cloud parser and of preprocessing on hostile and odd input.

The contract: ``read_cloud`` / ``preprocess`` return a result that satisfies its invariants, or
raise a ``PcanError`` subclass (which the API maps to a 4xx). Any other exception is a bug.
Generators produce NEARLY valid files (real PLY / npy headers with wrong counts, types and
shapes; byte strings a few bytes off a record multiple), not only random bytes.

``PCAN_FUZZ_EXAMPLES=N`` raises the number of examples of each property.
"""

from __future__ import annotations

import ast
import io
import os
import struct
import subprocess
import sys
import textwrap
import tracemalloc
from functools import cache

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from relhelpers import COUNTS, fuzz_examples

from service.errors import PcanError
from service.pointcloud.formats import FORMAT_NAMES, Cloud, read_cloud, write_cloud
from service.pointcloud.preprocess import PreprocessParams, preprocess

EXAMPLES = fuzz_examples(150)
PROPS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
    # Fixed examples per test: one random draw once spent 15+ minutes inside Hypothesis itself
    # (sizing a huge integer while generating), which would stall CI; `-m slow` draws more.
    derandomize=True,
)
FORMATS = [*FORMAT_NAMES, None]
PLY_TYPES = ["char", "uchar", "short", "ushort", "int", "uint", "float", "double", "float32",
             "int8", "uint8", "int16", "uint16", "int32", "uint32", "float64"]  # fmt: skip
PLY_BAD_TYPES = ["float16", "long", "", "list", "Float"]


# --- strategies ----------------------------------------------------------------------------------
@st.composite
def filenames(draw) -> str | None:
    if draw(st.booleans()):
        return None
    folder = draw(st.sampled_from(["", "velodyne/", "oxford/r1/pointcloud_20m/", "a\\b/", "../"]))
    stem = draw(st.text(min_size=0, max_size=12))
    ext = draw(
        st.sampled_from(
            [".ply", ".npy", ".bin", ".BIN", ".dat", "", ".ply.bin", ".", ".pcd", ".las", ".LAZ"]
        )
    )
    return folder + stem + ext


@st.composite
def near_multiple_bytes(draw) -> bytes:
    """Headerless float records, a few bytes short of or over a 12 / 16 / 24 byte multiple."""
    record = draw(st.sampled_from([12, 16, 24]))
    n = draw(st.integers(0, 64))
    delta = draw(st.sampled_from([0, 0, 0, -1, 1, -4, 4, -8, 8]))
    size = max(0, record * n + delta)
    if draw(st.booleans()):
        values = draw(st.lists(st.floats(width=32), min_size=size // 4 + 1, max_size=size // 4 + 1))
        raw = np.asarray(values, dtype="<f4").tobytes()
    else:
        raw = draw(st.binary(min_size=size, max_size=size))
    return raw[:size]


@st.composite
def ply_files(draw) -> bytes:
    """A PLY whose header is valid or nearly so, with a body that may not match it."""
    fmt = draw(
        st.sampled_from(
            [
                "ascii",
                "binary_little_endian",
                "binary_big_endian",
                "binary_little_endian 2.0",
                "ascii 1.0 x",
                "utf8",
            ]  # fmt: skip
        )
    )
    lines = ["ply", f"format {fmt} 1.0" if " " not in fmt else f"format {fmt}"]
    if draw(st.booleans()):
        lines.append("comment made by hypothesis")
    elements = []
    n_elements = draw(st.integers(1, 3))
    vertex_at = draw(st.integers(0, n_elements - 1))
    for i in range(n_elements):
        name = "vertex" if i == vertex_at else draw(st.sampled_from(["face", "edge", "vertex"]))
        count = draw(
            st.one_of(st.integers(0, 40), st.sampled_from([10**12, 2**31, 2**63, 2**64 + 1, 4096]))
        )
        lines.append(f"element {name} {count}")
        if name == "vertex":
            axes = draw(st.permutations(["x", "y", "z"]))
            keep = draw(st.integers(0, 3)) if draw(st.integers(0, 4)) == 0 else 3
            props = list(axes[:keep])
            props += draw(st.lists(st.sampled_from(["intensity", "ring", "x", "t"]), max_size=2))
        else:
            props = draw(st.lists(st.sampled_from(["a", "b", "vertex_indices"]), max_size=2))
        for p in props:
            kind = draw(st.integers(0, 9))
            if kind == 0:
                ltype = draw(st.sampled_from(["uchar", "int", "float"]))
                lines.append(f"property list {ltype} {draw(st.sampled_from(PLY_TYPES))} {p}")
            elif kind == 1:
                lines.append(f"property {draw(st.sampled_from(PLY_BAD_TYPES))} {p}")
            else:
                lines.append(f"property {draw(st.sampled_from(PLY_TYPES))} {p}")
        elements.append((name, min(count, 64), len(props)))
    lines.append(draw(st.sampled_from(["end_header", "end_header", "end_header\r", "endheader"])))
    header = ("\n".join(lines) + "\n").encode()
    if fmt == "ascii":
        rows = []
        for _, count, n_props in elements:
            for _ in range(count + draw(st.integers(-1, 1))):
                k = max(0, n_props + draw(st.sampled_from([0, 0, 0, -1, 1])))
                vals = draw(
                    st.lists(
                        st.one_of(
                            st.floats(allow_nan=True).map(repr),
                            st.integers(-300, 300).map(str),
                            st.sampled_from(["nan", "inf", "x", "1e999", "-", "0x10"]),
                        ),
                        min_size=k,
                        max_size=k,
                    )
                )
                rows.append(" ".join(vals))
        body = ("\n".join(rows) + draw(st.sampled_from(["", "\n", "\n\n"]))).encode()
    else:
        size = sum(c * max(n, 1) * draw(st.sampled_from([1, 2, 4, 8])) for _, c, n in elements)
        size = max(0, size + draw(st.integers(-3, 3)))
        body = draw(st.binary(min_size=size, max_size=size))
    return header + body


NPY_DESCRS = ["<f4", "<f8", ">f4", ">f8", "<f2", "<i4", "|u1", "|O", "<c8", "|b1", "zz",
              "[('x', '<f4'), ('y', '<f4'), ('z', '<f4')]", "('<f4', (3,))", "'<f4'"]  # fmt: skip


@st.composite
def npy_files(draw) -> bytes:
    """A .npy whose header is well formed or nearly so, with odd shapes and body sizes."""
    descr = draw(st.sampled_from(NPY_DESCRS))
    dims = draw(st.lists(st.sampled_from([0, 1, 2, 3, 4, 5, 4096, 10**12, -1]), max_size=3))
    shape = "(" + ", ".join(map(str, dims)) + ("," if len(dims) == 1 else "") + ")"
    fortran = draw(st.booleans())
    descr_src = descr if descr.startswith(("[", "(", "'")) else repr(descr)
    header = f"{{'descr': {descr_src}, 'fortran_order': {fortran}, 'shape': {shape}, }}"
    if draw(st.integers(0, 9)) == 0:
        header = header.replace(draw(st.sampled_from(["'shape'", "}", ":", "'descr'"])), "", 1)
    major = draw(st.sampled_from([1, 1, 2, 3, 0, 9]))
    prefix_len = 10 if major == 1 else 12
    pad = -(prefix_len + len(header) + 1) % 64
    header_bytes = (header + " " * pad + "\n").encode("latin-1")
    length = struct.pack("<H" if major == 1 else "<I", len(header_bytes))
    if draw(st.integers(0, 9)) == 0:
        length = length[::-1]
    try:
        itemsize = np.dtype(ast.literal_eval(descr_src)).itemsize
    except (TypeError, ValueError, SyntaxError):
        itemsize = 4
    n_items = int(np.prod([min(max(d, 0), 64) for d in dims])) if dims else 1
    size = max(0, n_items * itemsize + draw(st.sampled_from([0, 0, -1, 1, -4, 4, -5])))
    body = draw(st.binary(min_size=size, max_size=size))
    return b"\x93NUMPY" + bytes([major, 0]) + length + header_bytes + body


def unbalanced_npy() -> bytes:
    """A .npy whose header dict lacks its closing brace (found by test_read_npy_nearly_valid)."""
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), "
    header += " " * (-(10 + len(header) + 1) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + bytes(24)


PCD_TYPES = ["F 4", "F 8", "U 1", "U 2", "U 4", "U 8", "I 1", "I 2", "I 4", "I 8", "F 2", "X 4",
             "U 3", "F 0"]  # fmt: skip


@st.composite
def pcd_files(draw) -> bytes:
    """A PCD whose header is valid or nearly so, with a body that may not match it."""
    names = draw(st.permutations(["x", "y", "z"]))[: draw(st.sampled_from([3, 3, 3, 2]))]
    names += draw(st.lists(st.sampled_from(["intensity", "_", "ring", "x", "normal"]), max_size=3))
    types = [draw(st.sampled_from(PCD_TYPES)).split() for _ in names]
    counts = [draw(st.sampled_from([1, 1, 1, 2, 0, 33])) for _ in names]
    n = draw(st.one_of(st.integers(0, 30), st.sampled_from([10**12, 2**32, 2**63])))
    width, height = n, 1
    if draw(st.integers(0, 4)) == 0:
        width, height = draw(st.sampled_from([(n, 2), (0, 1), (-1, -n), (n + 1, 1)]))
    data = draw(st.sampled_from(["ascii", "binary", "binary_compressed", "Binary", "lzf"]))
    lines = {
        "VERSION": "0.7", "FIELDS": " ".join(names), "SIZE": " ".join(t[1] for t in types),
        "TYPE": " ".join(t[0] for t in types), "COUNT": " ".join(map(str, counts)),
        "WIDTH": str(width), "HEIGHT": str(height), "VIEWPOINT": "0 0 0 1 0 0 0",
        "POINTS": str(n), "DATA": data,
    }  # fmt: skip
    for key in draw(st.lists(st.sampled_from(sorted(lines)), max_size=2)):
        lines[key] = draw(st.sampled_from(["", "nan", "1 2", "-5", "99999999999999999999"]))
    header = "".join(f"{k} {v}\n" for k, v in lines.items()).encode()
    values = sum(max(c, 0) for c in counts)
    rows = min(n, 40) + draw(st.integers(-1, 1))
    if data == "ascii":
        token = st.sampled_from(["1", "-2.5", "nan", "inf", "1e40", "300", "x", "-1", "0"])
        body = "\n".join(
            " ".join(draw(st.lists(token, min_size=values, max_size=values + 1)))
            for _ in range(max(rows, 0))
        ).encode()
    elif data.startswith("binary") and draw(st.booleans()):
        row_bytes = sum(int(t[1]) * max(c, 0) for t, c in zip(types, counts, strict=True))
        raw = draw(st.binary(min_size=0, max_size=max(0, rows) * row_bytes + 8))
        sizes = struct.pack("<II", len(raw), draw(st.sampled_from([len(raw), rows * row_bytes,
                                                                   2**32 - 1, 0])))  # fmt: skip
        body = (sizes if data == "binary_compressed" else b"") + raw
    else:
        body = draw(st.binary(max_size=300))
    return header + body


@cache
def las_seeds() -> tuple[bytes, ...]:
    """Valid LAS / LAZ files (point formats 1, 3, 6 with extra bytes) to mutate."""
    import laspy

    rng = np.random.default_rng(0)
    xyz = (rng.standard_normal((200, 3)) * 20).astype(np.float32)
    fields = {"attention": rng.random(200).astype(np.float32), "ring": np.arange(200, dtype="u2")}
    out = []
    for fmt in ("las", "laz"):
        buf = io.BytesIO()
        write_cloud(buf, xyz, fmt, fields=fields)
        out.append(buf.getvalue())
    for point_format, compress in ((1, True), (3, False)):
        las = laspy.LasData(laspy.LasHeader(point_format=point_format, version="1.2"))
        las.x, las.y, las.z = xyz.T
        buf = io.BytesIO()
        las.write(buf, do_compress=compress)
        out.append(buf.getvalue())
    return tuple(out)


@st.composite
def las_files(draw) -> bytes:
    """A real LAS/LAZ with a few header or body bytes overwritten, or cut short."""
    data = bytearray(draw(st.sampled_from(las_seeds())))
    for _ in range(draw(st.integers(0, 4))):
        at = draw(st.one_of(st.integers(0, 400), st.integers(0, len(data) - 1)))
        patch = draw(st.sampled_from([b"\xff\xff\xff\x7f", b"\x00" * 4, b"\xff" * 8,
                                      b"\x01", bytes([draw(st.integers(0, 255))])]))  # fmt: skip
        data[at : at + len(patch)] = patch
    if draw(st.integers(0, 3)) == 0:
        data = data[: draw(st.integers(0, len(data)))]
    return bytes(data)


# Known findings: exceptions that escape read_cloud today (none since the npy TokenError fix).
KNOWN_ESCAPES: tuple[type[BaseException], ...] = ()


hostile_bytes = st.one_of(
    st.binary(max_size=256),
    near_multiple_bytes(),
    ply_files(),
    npy_files(),
    pcd_files(),
    las_files(),
)


# --- parsers -------------------------------------------------------------------------------------
def check_cloud(cloud: Cloud, max_points: int) -> None:
    """Invariants of a decoded cloud."""
    assert isinstance(cloud, Cloud)
    x = cloud.xyz
    assert x.dtype == np.float32 and x.ndim == 2 and x.shape[1] == 3 and x.flags.c_contiguous
    assert 1 <= x.shape[0] <= max_points
    assert np.isfinite(x).all()
    assert cloud.format in FORMAT_NAMES
    for name, values in cloud.fields.items():
        assert values.shape == (x.shape[0],), name


def read_or_domain_error(data: bytes, fmt, filename, max_points: int) -> Cloud | None:
    """read_cloud's result checked against its invariants, or None after a PcanError."""
    COUNTS["parser inputs"] += 1
    try:
        cloud = read_cloud(data, fmt, filename=filename, max_points=max_points)
    except KNOWN_ESCAPES as exc:
        COUNTS[f"parser KNOWN FINDING {type(exc).__name__}"] += 1
        return None
    except PcanError as exc:
        assert exc.detail, type(exc)
        COUNTS[f"parser outcome {type(exc).__name__}"] += 1
        return None
    check_cloud(cloud, max_points)
    COUNTS["parser outcome Cloud"] += 1
    return cloud


@PROPS
@given(
    data=hostile_bytes,
    fmt=st.sampled_from(FORMATS),
    filename=filenames(),
    max_points=st.sampled_from([1, 7, 4096, 2_000_000]),
)
def test_read_cloud_hostile(data: bytes, fmt, filename, max_points: int) -> None:
    read_or_domain_error(data, fmt, filename, max_points)


@PROPS
@given(data=ply_files(), filename=filenames())
def test_read_ply_nearly_valid(data: bytes, filename) -> None:
    for fmt in ("ply", None):
        read_or_domain_error(data, fmt, filename, 4096)


@PROPS
@given(data=npy_files(), filename=filenames())
def test_read_npy_nearly_valid(data: bytes, filename) -> None:
    for fmt in ("npy", None):
        read_or_domain_error(data, fmt, filename, 4096)


@PROPS
@given(data=pcd_files(), filename=filenames())
def test_read_pcd_nearly_valid(data: bytes, filename) -> None:
    for fmt in ("pcd", None):
        read_or_domain_error(data, fmt, filename, 4096)


@PROPS
@given(data=las_files(), filename=filenames())
def test_read_las_mutated(data: bytes, filename) -> None:
    for fmt in ("las", "laz", None):
        read_or_domain_error(data, fmt, filename, 4096)


# laz-rs and LZF are native code: a lying size there is not an exception but an abort (a 53 GB
# chunk table, a 4 GiB layer reserved before reading it, both found by this test). So mutate
# real files in a child process with an address-space limit and require it to exit cleanly.
NATIVE_FUZZ = textwrap.dedent(
    """
    import io, resource, sys
    import numpy as np
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))
    from service.errors import PcanError
    from service.pointcloud.formats import read_cloud, write_cloud

    rng = np.random.default_rng(int(sys.argv[1]))
    xyz = (rng.standard_normal((300, 3)) * 20).astype(np.float32)
    fields = {"intensity": rng.random(300).astype(np.float32), "ring": np.arange(300, dtype="u2")}
    seeds = []
    for fmt, kw in [("laz", {}), ("las", {}), ("pcd", {"compressed": True}), ("pcd", {})]:
        buf = io.BytesIO()
        write_cloud(buf, np.repeat(xyz, 2, axis=0)[:300], fmt, fields=fields, **kw)
        seeds.append((fmt, buf.getvalue()))
    escapes = 0
    for i in range(int(sys.argv[2])):
        fmt, seed = seeds[i % len(seeds)]
        data = bytearray(seed)
        kind = i // len(seeds) % 4
        if kind == 0:
            for _ in range(rng.integers(1, 8)):
                data[rng.integers(0, len(data))] = rng.integers(0, 256)
        elif kind == 1:
            data = data[: rng.integers(0, len(data))]
        else:
            at = rng.integers(0, len(data) if kind == 2 else min(len(data), 400))
            data[at : at + 4] = b"\\xff\\xff\\xff\\x7f" if kind == 2 else rng.bytes(4)
        try:
            read_cloud(bytes(data), fmt, max_points=100_000)
        except PcanError:
            pass
        except Exception as exc:
            escapes += 1
            print("escape", fmt, kind, type(exc).__name__, exc)
    print("inputs", sys.argv[2], "escapes", escapes)
    """
)


@pytest.mark.parametrize("seed", [1, 2])
def test_native_decoders_never_abort_on_mutated_files(seed: int) -> None:
    n = str(fuzz_examples(150) * 4)
    out = subprocess.run(
        [sys.executable, "-c", NATIVE_FUZZ, str(seed), n],
        capture_output=True, text=True, timeout=600, env={**os.environ, "RUST_BACKTRACE": "0"},
    )  # fmt: skip
    COUNTS["native decoder inputs (child process)"] += int(n)
    assert out.returncode == 0, f"child died ({out.returncode}): {out.stderr[-2000:]}"
    assert out.stdout.strip().endswith("escapes 0"), out.stdout[-2000:]


@PROPS
@given(data=near_multiple_bytes())
def test_read_bin_near_record_multiples(data: bytes) -> None:
    for fmt in ("kitti-bin", "pnv-bin", "xyz32-bin"):
        cloud = read_or_domain_error(data, fmt, None, 2_000_000)
        record = {"kitti-bin": 16, "pnv-bin": 24, "xyz32-bin": 12}[fmt]
        if cloud is not None:
            assert len(data) % record == 0 and cloud.n_points == len(data) // record


@PROPS
@given(fmt=st.one_of(st.text(max_size=12), st.sampled_from(["PLY", " ply", "bin", "npz"])))
def test_unknown_format_names(fmt: str) -> None:
    assume(fmt not in FORMAT_NAMES)
    read_or_domain_error(b"ply\nformat ascii 1.0\n", fmt, "a.ply", 10)


def test_unbalanced_npy_header_is_corrupt_file() -> None:
    with pytest.raises(PcanError):
        read_cloud(unbalanced_npy(), "npy")


def lying_files() -> dict[str, bytes]:
    """~1 KB files whose headers claim 10^12 points."""
    pad = b"\x00" * 900
    binary = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
    binary += b"property float x\nproperty float y\nproperty float z\nend_header\n"
    ascii_ = binary.replace(b"binary_little_endian", b"ascii")
    listy = (
        b"ply\nformat binary_little_endian 1.0\nelement face 1000000000000\n"
        b"property list uchar int vertex_indices\nelement vertex 1000000000000\n"
        b"property float x\nproperty float y\nproperty float z\nend_header\n"
    )
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 3), }"
    header += " " * (-(10 + len(header) + 1) % 64) + "\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode()
    pcd = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
    pcd += b"WIDTH 1000000000000\nHEIGHT 1\nPOINTS 1000000000000\nDATA binary_compressed\n"
    las = bytearray(las_seeds()[1])  # LAZ, LAS 1.4
    struct.pack_into("<Q", las, 247, 10**12)
    return {
        "binary.ply": binary + pad,
        "ascii.ply": ascii_ + b"1 2 3\n" * 150,
        "list.ply": listy + pad,
        "lying.npy": npy + pad,
        "lying.pcd": pcd + struct.pack("<II", 900, 12 * 10**12 % 2**32) + pad,
        "lying-ascii.pcd": pcd.replace(b"binary_compressed", b"ascii") + b"1 2 3\n" * 150,
        "lying.laz": bytes(las[:2000]),
    }


@pytest.mark.parametrize("name", sorted(lying_files()))
def test_lying_header_bounded_memory(name: str) -> None:
    data = lying_files()[name]
    assert len(data) <= 2048
    tracemalloc.start()
    try:
        with pytest.raises(PcanError):
            read_cloud(data, filename=name)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 4 * 2**20, f"{name}: peak {peak} bytes while refusing a 1 KB file"


# --- preprocessing --------------------------------------------------------------------------------
@st.composite
def clouds(draw) -> np.ndarray:
    """Finite (M, 3) clouds: boxes of any scale, planes, lines, duplicates, far offsets."""
    n = draw(st.one_of(st.integers(0, 40), st.integers(40, 3000), st.sampled_from([256, 4096])))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([1e-9, 1e-4, 0.01, 1.0, 10.0, 25.0, 1e3, 1e6]))
    shape = draw(st.sampled_from(["box", "plane", "line", "duplicates", "point", "ground+box"]))
    pts = rng.uniform(-1, 1, size=(n, 3)) * scale
    if shape == "plane":
        pts[:, 2] = draw(st.sampled_from([0.0, -1.7, 3.0]))
    elif shape == "line":
        pts = np.outer(rng.uniform(-1, 1, n), rng.normal(size=3)) * scale
    elif shape == "duplicates" and n:
        pts = pts[rng.integers(0, max(1, n // 50), n)]
    elif shape == "point":
        pts[:] = draw(st.sampled_from([0.0, 5.0, 1e6]))
    elif shape == "ground+box":
        pts[: n // 2, 2] = -1.7
    pts += draw(st.sampled_from([0.0, 0.0, 1e6, -3e5]))
    if draw(st.booleans()):
        pts = np.clip(pts / max(scale, 1e-300), -1, 1)  # sometimes already normalised
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    out = pts.astype(dtype)
    assume(np.isfinite(out).all())
    return out


@st.composite
def params(draw) -> PreprocessParams:
    num_points = draw(st.sampled_from([64, 256, 4096]))
    return PreprocessParams(
        num_points=num_points,
        min_points=draw(st.sampled_from([1, 16, num_points // 4, num_points])),
        crop_box_m=draw(st.sampled_from([None, (-25.0, 25.0, -25.0, 25.0, -5.0, 20.0)])),
        crop_radius_m=draw(st.sampled_from([None, 25.0, 1e-3])),
        ground=draw(st.sampled_from(["ransac", "none", "ransac_tiles"])),
        ransac_iterations=draw(st.sampled_from([1, 20, 100])),
    )


@settings(PROPS, max_examples=max(10, EXAMPLES // 2))
@given(xyz=clouds(), p=params(), prepared=st.sampled_from([None, None, False, True]))
def test_preprocess_result_or_domain_error(xyz: np.ndarray, p: PreprocessParams, prepared):
    COUNTS["preprocess inputs"] += 1
    try:
        out = preprocess(xyz, p, seed=0, prepared=prepared)
    except PcanError as exc:
        assert exc.detail
        COUNTS[f"preprocess outcome {type(exc).__name__}"] += 1
        return
    COUNTS["preprocess outcome Prepared"] += 1
    m = len(xyz)
    assert out.points.shape == (p.num_points, 3) and out.points.dtype == np.float32
    assert np.isfinite(out.points).all()
    assert (np.abs(out.points) <= 1.0).all()
    assert out.kept_index.shape == (p.num_points,)
    assert ((out.kept_index >= 0) & (out.kept_index < m)).all()
    assert out.input_to_kept.shape == (m,)
    assert ((out.input_to_kept >= 0) & (out.input_to_kept < p.num_points)).all()


@cache
def _ros_types():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE).types


@st.composite
def pointcloud2(draw):
    """A well-formed PointCloud2 (x, y, z float32 and an intensity) with at most one thing off:
    the step, a field's offset, datatype or count, the row step, the dimensions, the payload's
    length or the byte order (what a bag of a misconfigured driver holds)."""
    types = _ros_types()
    field = types["sensor_msgs/msg/PointField"]
    width, height = draw(st.integers(1, 64)), draw(st.integers(1, 3))
    step = draw(st.sampled_from([16, 20, 32]))
    spec = [["x", 0, 7, 1], ["y", 4, 7, 1], ["z", 8, 7, 1], ["intensity", 12, 7, 1]]
    payload = draw(st.binary(min_size=step * width * height, max_size=step * width * height))
    row_step, bigendian = step * width, False
    change = draw(st.sampled_from(
        ["none", "step", "offset", "datatype", "count", "row_step", "size", "width", "endian"]
    ))  # fmt: skip
    if change == "step":
        step = draw(st.one_of(st.integers(0, 15), st.sampled_from([2**31, 2**32 - 1])))
    elif change in ("offset", "datatype", "count"):
        k = draw(st.integers(0, 3))
        col = {"offset": 1, "datatype": 2, "count": 3}[change]
        spec[k][col] = draw(st.integers(0, 2**16) if col == 1 else st.integers(0, 12))
    elif change == "row_step":
        row_step = draw(st.integers(0, 4096))
    elif change == "size":
        payload = payload[: draw(st.integers(0, len(payload)))]
    elif change == "width":
        width = draw(st.sampled_from([0, width + 1, 10**9]))
    elif change == "endian":
        bigendian = True
    fields = [field(name=n, offset=o, datatype=d, count=c) for n, o, d, c in spec]
    stamp = types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="lidar")
    COUNTS[f"pointcloud2 change {change}"] += 1
    return types["sensor_msgs/msg/PointCloud2"](
        header=header, height=height, width=width, fields=fields, is_bigendian=bigendian,
        point_step=step, row_step=row_step, data=np.frombuffer(payload, np.uint8),
        is_dense=False,
    )  # fmt: skip


@settings(PROPS)
@given(msg=pointcloud2())
def test_a_malformed_pointcloud2_decodes_or_is_a_domain_error(msg) -> None:
    """Malformed PointCloud2 messages: (N, 3) finite float32 points (NaN and values past float32
    dropped), or a PcanError (the ingest counts that row as failed and goes on); never another
    exception. Found by it: a float64 field past 3.4e38 became inf in the float32 cloud."""
    from service.sources import pointcloud2_arrays

    COUNTS["pointcloud2 messages"] += 1
    try:
        xyz, extra = pointcloud2_arrays(msg)
    except PcanError as exc:
        assert exc.detail
        COUNTS["pointcloud2 refused"] += 1
        return
    COUNTS["pointcloud2 decoded"] += 1
    assert xyz.ndim == 2 and xyz.shape[1] == 3 and xyz.dtype == np.float32
    assert np.isfinite(xyz).all()  # missing returns (NaN) and overflowing values are dropped
    assert xyz.shape[0] <= msg.width * msg.height
    assert all(len(v) == len(xyz) for v in extra.values())
