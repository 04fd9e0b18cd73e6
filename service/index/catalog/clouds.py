"""The catalog's stored clouds: quantised on a stated grid, in their own order, compressed.

A submap stores its prepared cloud (the model's input, normalised to about [-1, 1]^3, what a
reindex re-embeds) and, for a raw upload, its metric cloud (the same kept points in metres,
what verification aligns onto). As float32 they were 2 x 48 KB per 4096-point submap; in this
format they are about 21 KB together on the real Oxford submaps (``bench/storage.py``).

Resolution (format versions 1 and 2, the constants below):

- the prepared cloud on a grid of ``PREPARED_STEP`` = 2^-12 normalised units (about 5.6 mm on
  an Oxford submap, whose normalisation scale is 16-31 m per unit): every coordinate decodes
  within ``PREPARED_STEP / 2`` of what was written. Coordinates beyond ``PREPARED_MAX_ABS`` are
  refused (a prepared cloud lies within [-1, 1]);
- the metric cloud on a grid of ``METRIC_STEP_M`` = 2 mm, absolute (the grid is anchored at 0
  of the submap's own frame): every coordinate decodes within 1 mm (plus float32's own rounding
  of the decoded value, which exceeds that only beyond 2^14 m). The catalog refuses metric
  coordinates beyond 1e7 m.

The point order is kept exactly (the model's grouping depends on it: its farthest point sampling
starts at point 0), so no sort, and no permutation to store. The preprocessing emits points in
voxel order, so the prepared cloud is delta coded point to point; the metric cloud is coded as its
residual to an integer affine prediction from the decoded prepared cloud (each metric point is the
input point nearest its voxel's mean, and the prepared point that voxel's mean, normalised, so
the residual is a few centimetres). Both integer streams are zigzag coded, split into byte planes
and compressed with LZMA2 (stdlib ``lzma``, raw, a 64 KiB dictionary).

Blob layout (little endian): ``b"PCQ"``, version (2), kind (1 prepared, 2 metric), byte planes,
two reserved bytes (0), points (uint32), step (float64), CRC-32 (uint32), and for a metric blob
the predictor (3 int64 multipliers of 2^-16, 3 int64 offsets, in grid steps); then the payload.
The CRC-32 of version 2 covers the whole blob (the header with its CRC field zeroed, the predictor
and the payload); version 1 (written on 2026-12-24 only, still read) covered the payload alone.
Whatever the version, a blob must also have zero reserved bytes, the prepared grid
(``PREPARED_STEP``) for a prepared cloud or a metric step within ``METRIC_STEP_RANGE_M``, and
decode to finite values within range (``PREPARED_MAX_ABS``, ``METRIC_MAX_ABS_M``); otherwise
``CorruptCloud``.

Rows written before this format (SQLite schema 4, PostgreSQL migration 3) hold raw float32
(N * 12 bytes) and still decode (``decode_cloud`` / ``decode_metric``). A raw row is told apart
by its header: one whose first float happens to begin with the magic bytes (about 2^-24 of
them: the low 24 bits of its first float, e.g. a first coordinate of 0.8174334) and whose header
then fails the checks above is read as raw float32 when it is N * 12 bytes long (an encoded blob
is far shorter). A blob that is neither raises ``CorruptCloud``, naming what is wrong.
"""

from __future__ import annotations

import lzma
import math
import struct
import zlib

import numpy as np
from numpy.typing import NDArray

from service.errors import CorruptCloud, InvalidInput

MAGIC = b"PCQ"
VERSION = 2  # written; 1 is still read (its CRC covered only the payload)
VERSIONS = (1, 2)
KIND_PREPARED = 1
KIND_METRIC = 2
PREPARED_STEP = 2.0**-12  # normalised units
PREPARED_MAX_ABS = 2.0**20  # normalised units; a prepared cloud lies within [-1, 1]
METRIC_STEP_M = 0.002  # metres
METRIC_STEP_RANGE_M = (1e-6, 1.0)  # metres; a metric blob's step outside it is damage
METRIC_MAX_ABS_M = 1e7  # metres; the catalog refuses metric coordinates beyond it
PREDICTOR_SHIFT = 16  # the metric predictor's multipliers are in units of 2^-16

_HEAD = struct.Struct("<3sBBBHIdI")  # magic, version, kind, planes, reserved, n, step, crc32
_PREDICTOR = struct.Struct("<6q")
_DICT = 1 << 16
_FILTERS = [  # measured on the Oxford submaps: preset 9 or a deeper search save < 1 %, 1.4x slower
    {"id": lzma.FILTER_LZMA2, "preset": 6, "dict_size": _DICT, "lc": 0, "lp": 0, "pb": 0,
     "mf": lzma.MF_BT2, "nice_len": 16}
]  # fmt: skip
_FILTERS_DECODE = [{"id": lzma.FILTER_LZMA2, "dict_size": _DICT, "lc": 0, "lp": 0, "pb": 0}]
_SAFE = 2**62  # |products| and |values| kept below this in the integer arithmetic


def encode_cloud(cloud: NDArray[np.floating]) -> bytes:
    """A prepared cloud (N, 3) as a blob of this format (``PREPARED_STEP`` grid, delta coded)."""
    p = np.asarray(cloud, dtype=np.float64)
    _check_shape(p, "cloud")
    if not np.isfinite(p).all() or float(np.abs(p).max()) > PREPARED_MAX_ABS:
        raise InvalidInput(
            f"cloud coordinates must be finite and within +-{PREPARED_MAX_ABS:g} "
            "(a prepared cloud lies within [-1, 1])",
            field="cloud",
        )
    q = _grid(p, PREPARED_STEP)
    delta = np.diff(q, axis=0, prepend=np.zeros((1, 3), np.int64))
    return _pack(KIND_PREPARED, PREPARED_STEP, delta, b"")


def encode_metric(
    metric: NDArray[np.floating], cloud: NDArray[np.floating], *, step: float = METRIC_STEP_M
) -> bytes:
    """A metric cloud (N, 3), metres, as a blob: its grid values (``step`` metres, recorded in
    the header; the catalog writes ``METRIC_STEP_M``), coded as the residual to an affine
    prediction from ``cloud`` (the same submap's prepared cloud, as ``decode_cloud`` will return
    it: the prediction is made from its grid values)."""
    lo, hi = METRIC_STEP_RANGE_M
    if not (math.isfinite(step) and lo <= step <= hi):
        raise ValueError(f"step must be within [{lo:g}, {hi:g}] metres, got {step!r}")
    m = np.asarray(metric, dtype=np.float64)
    _check_shape(m, "metric_cloud")
    if np.asarray(cloud).shape != m.shape:
        raise InvalidInput("metric_cloud needs a cloud of the same shape", field="metric_cloud")
    if not np.isfinite(m).all() or float(np.abs(m).max()) > METRIC_MAX_ABS_M:
        raise InvalidInput("metric_cloud coordinates are out of range", field="metric_cloud")
    qm = _grid(m, step)
    qp = _grid(np.asarray(cloud, dtype=np.float64), PREPARED_STEP)
    mul, off = _fit_predictor(qp, qm)
    residual = qm - _predict(qp, mul, off)
    return _pack(KIND_METRIC, step, residual, _PREDICTOR.pack(*mul, *off))


def decode_cloud(blob: bytes, n_points: int, *, what: str = "cloud") -> NDArray[np.float32]:
    """The prepared cloud (n_points, 3) float32 of a stored blob: this format, or the raw
    float32 rows written before it. ``CorruptCloud`` when it is neither."""
    blob = bytes(blob)
    qp = _prepared_grid(blob, n_points, what)
    if qp is None:
        return _legacy(blob, n_points, what)
    return _finite((qp * PREPARED_STEP).astype(np.float32), PREPARED_MAX_ABS, what)


def decode_metric(
    blob: bytes, n_points: int, cloud_blob: bytes, *, what: str = "metric cloud"
) -> NDArray[np.float32]:
    """The metric cloud (n_points, 3) float32 of a stored blob (this format: predicted from
    ``cloud_blob``, the same row's prepared cloud; or raw float32). ``CorruptCloud`` when it
    cannot be decoded."""
    blob = bytes(blob)
    got = _unpack_or_legacy(blob, n_points, KIND_METRIC, what)
    if got is None:
        return _legacy(blob, n_points, what)
    residual, step, extra = got
    cloud_blob = bytes(cloud_blob)
    qp = _prepared_grid(cloud_blob, n_points, f"{what}'s prepared cloud")
    if qp is None:  # a prepared cloud stored raw beside an encoded metric one (not written here)
        qp = _grid(_legacy(cloud_blob, n_points, what).astype(np.float64), PREPARED_STEP)
    vals = _PREDICTOR.unpack(extra)
    mul, off = np.array(vals[:3], np.int64), np.array(vals[3:], np.int64)
    if (np.abs(mul) > _SAFE >> 32).any() or (np.abs(off) > _SAFE >> 2).any():
        raise CorruptCloud(f"the stored {what} has an out-of-range predictor")
    out = ((residual + _predict(qp, mul, off)) * step).astype(np.float32)
    return _finite(out, METRIC_MAX_ABS_M, what)


def is_encoded(blob: bytes) -> bool:
    """Whether ``blob`` starts as this format's blobs do: the magic, a known version and a known
    kind. A raw float32 row can too, rarely (the low 24 bits of its first float equal to the
    magic, about 2^-24 of rows, and then the next two bytes a version and a kind: about 2^-40),
    which is why the decoders fall back to raw float32 when such a header fails its checks."""
    return (
        len(blob) >= _HEAD.size
        and blob[:3] == MAGIC
        and blob[3] in VERSIONS
        and blob[4] in (KIND_PREPARED, KIND_METRIC)
    )


def is_current(blob: bytes, n_points: int, *, metric: bool = False) -> bool:
    """Whether ``blob`` is a sound blob of the version this code writes (its header and checksum
    checked; what ``pcan recode-clouds`` leaves as it is). False for raw float32 rows (even one
    that begins with the magic bytes), older versions and damaged blobs."""
    blob = bytes(blob)
    if not is_encoded(blob) or blob[3] != VERSION:
        return False
    try:
        _check(blob, n_points, KIND_METRIC if metric else KIND_PREPARED, "cloud")
    except CorruptCloud:
        return False
    return True


# --- internals ------------------------------------------------------------------------------------
def _check_shape(a: NDArray[np.float64], name: str) -> None:
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0:
        raise InvalidInput(f"{name} must have shape (N, 3), got {a.shape}", field=name)


def _grid(a: NDArray[np.float64], step: float) -> NDArray[np.int64]:
    return np.rint(a / step).astype(np.int64)


def _fit_predictor(
    qp: NDArray[np.int64], qm: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Per axis, integer (multiplier of 2^-16, offset) with qm ~ qp * mul / 2^16 + off (least
    squares); (0, 0), the plain grid values, where the fit could overflow or does not help."""
    mul = np.zeros(3, np.int64)
    off = np.zeros(3, np.int64)
    for a in range(3):
        x, y = qp[:, a].astype(np.float64), qm[:, a].astype(np.float64)
        if np.ptp(x) == 0:
            continue
        slope, icpt = np.polyfit(x, y, 1)
        k = round(slope * (1 << PREDICTOR_SHIFT))
        if not np.isfinite(icpt) or abs(k) > _SAFE >> 32 or abs(icpt) > _SAFE >> 2:
            continue
        if abs(k) * (float(np.abs(qp[:, a]).max()) + 1) > _SAFE:
            continue
        mul[a], off[a] = k, round(icpt)
    return mul, off


def _predict(
    qp: NDArray[np.int64], mul: NDArray[np.int64], off: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Integer prediction (exact on every machine): (qp * mul + 2^15) >> 16, plus off."""
    half = np.int64(1 << (PREDICTOR_SHIFT - 1))
    return ((qp * mul[None] + half) >> PREDICTOR_SHIFT) + off[None]


def _finite(out: NDArray[np.float32], max_abs: float, what: str) -> NDArray[np.float32]:
    """``out``, or ``CorruptCloud`` when it holds values no sound blob decodes to."""
    if not np.isfinite(out).all() or float(np.abs(out).max()) > max_abs * (1 + 1e-6):
        raise CorruptCloud(f"the stored {what} decodes to non-finite or out-of-range values")
    return out


def _prepared_grid(blob: bytes, n_points: int, what: str) -> NDArray[np.int64] | None:
    """The grid values of an encoded prepared cloud, or None for a raw float32 row."""
    got = _unpack_or_legacy(blob, n_points, KIND_PREPARED, what)
    return None if got is None else np.cumsum(got[0], axis=0)


def _unpack_or_legacy(
    blob: bytes, n_points: int, kind: int, what: str
) -> tuple[NDArray[np.int64], float, bytes] | None:
    """``_unpack`` of a blob of this format; None for a raw float32 row (one that does not start
    with the magic, or, failing this format's checks, is a sound N * 12-byte float32 row)."""
    if len(blob) < _HEAD.size or blob[:3] != MAGIC:
        return None
    try:
        return _unpack(blob, n_points, kind, what)
    except CorruptCloud:
        if len(blob) == n_points * 12:
            try:
                _legacy(blob, n_points, what)
            except CorruptCloud:
                pass
            else:
                return None
        raise


def _crc(head: bytes, rest: bytes) -> int:
    """Version 2's CRC-32: the header with its CRC field (its last 4 bytes) zeroed, then the
    predictor and payload."""
    return zlib.crc32(rest, zlib.crc32(head[:-4] + b"\0\0\0\0"))


def _pack(kind: int, step: float, values: NDArray[np.int64], extra: bytes) -> bytes:
    """Header + LZMA2 of the zigzag byte planes of ``values`` (N, 3), axis-major."""
    flat = np.ascontiguousarray(values.T).reshape(-1)
    zz = ((flat << 1) ^ (flat >> 63)).astype("<u8")
    top = int(zz.max()) if len(zz) else 0
    planes = max(1, (top.bit_length() + 7) // 8)
    raw = zz.view(np.uint8).reshape(-1, 8)[:, :planes].T.tobytes()  # plane b: byte b of each
    payload = lzma.compress(raw, format=lzma.FORMAT_RAW, filters=_FILTERS)
    head = _HEAD.pack(MAGIC, VERSION, kind, planes, 0, len(values), step, 0)
    crc = _crc(head, extra + payload)
    return _HEAD.pack(MAGIC, VERSION, kind, planes, 0, len(values), step, crc) + extra + payload


def _unpack(
    blob: bytes, n_points: int, kind: int, what: str
) -> tuple[NDArray[np.int64], float, bytes]:
    """(values (n_points, 3), step, extra header bytes) of a blob of this format."""
    planes, step, extra, payload = _check(blob, n_points, kind, what)
    n = n_points
    want = n * 3 * planes
    try:
        dec = lzma.LZMADecompressor(format=lzma.FORMAT_RAW, filters=_FILTERS_DECODE)
        raw = dec.decompress(payload, max_length=want + 1)
    except lzma.LZMAError as exc:
        raise CorruptCloud(f"the stored {what} does not decompress: {exc}") from None
    if len(raw) != want:
        raise CorruptCloud(f"the stored {what} decompresses to {len(raw)} bytes, expected {want}")
    buf = np.zeros((n * 3, 8), np.uint8)
    buf[:, :planes] = np.frombuffer(raw, np.uint8).reshape(planes, n * 3).T
    zz = buf.view("<u8").reshape(-1).astype(np.uint64)
    flat = (zz >> np.uint64(1)).view(np.int64) ^ -(zz & np.uint64(1)).view(np.int64)
    return flat.reshape(3, n).T.copy(), float(step), extra


def _check(blob: bytes, n_points: int, kind: int, what: str) -> tuple[int, float, bytes, bytes]:
    """(byte planes, step, extra header bytes, payload) of a blob of this format whose header
    and checksum hold; ``CorruptCloud`` naming what does not."""
    _, version, got_kind, planes, reserved, n, step, crc = _HEAD.unpack_from(blob)
    if version not in VERSIONS:
        raise CorruptCloud(
            f"the stored {what} is in cloud format version {version}; this code reads "
            f"versions {', '.join(map(str, VERSIONS))} (and raw float32)"
        )
    if got_kind != kind or n != n_points or not 1 <= planes <= 8 or reserved != 0:
        raise CorruptCloud(
            f"the stored {what} has a bad header (kind {got_kind}, {n} points, {planes} byte "
            f"planes, reserved {reserved}; expected kind {kind}, {n_points} points)"
        )
    start = _HEAD.size + (_PREDICTOR.size if kind == KIND_METRIC else 0)
    extra, payload = blob[_HEAD.size : start], blob[start:]
    if len(extra) != start - _HEAD.size:
        raise CorruptCloud(f"the stored {what} is truncated or corrupt (checksum mismatch)")
    ok = (
        _crc(blob[: _HEAD.size], extra + payload) == crc
        if version >= 2
        else zlib.crc32(payload) == crc
    )
    if not ok:
        raise CorruptCloud(f"the stored {what} is truncated or corrupt (checksum mismatch)")
    lo, hi = METRIC_STEP_RANGE_M
    if (step != PREPARED_STEP) if kind == KIND_PREPARED else not (lo <= step <= hi):
        raise CorruptCloud(f"the stored {what} has a bad grid step {step!r}")
    return planes, float(step), extra, payload


def _legacy(blob: bytes, n_points: int, what: str) -> NDArray[np.float32]:
    """A raw float32 (n_points, 3) blob, as rows were written before this format."""
    if len(blob) != n_points * 12:
        raise CorruptCloud(
            f"the stored {what} is neither in the cloud format nor raw float32 "
            f"({len(blob)} bytes for {n_points} points)"
        )
    out = np.frombuffer(blob, dtype="<f4").reshape(n_points, 3).astype(np.float32)
    if not np.isfinite(out).all():
        raise CorruptCloud(f"the stored {what} holds NaN or infinite values")
    return out
