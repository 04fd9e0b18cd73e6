"""Regenerate the hostile bulk archives (`make_archives.py` in this folder, run by the venv python).

The builders are imported by `tests/reliability/test_archive_limits.py` too (bigger or smaller
variants of the same shapes). Each builder streams what it writes: a 60 MiB CSV is never held
in memory here either.
"""

from __future__ import annotations

import gzip
import io
import json
import lzma
import struct
import tarfile
import warnings
import zipfile
from collections.abc import Iterator
from pathlib import Path

HERE = Path(__file__).resolve().parent
HEADER = b"timestamp,northing,easting\n"
CSV_NAME = "run/pointcloud_locations_20m.csv"


class _Repeat:
    """``head`` then ``unit`` repeated, ``size`` bytes in all, as a readable file."""

    def __init__(self, unit: bytes, size: int, head: bytes = b"") -> None:
        self._pending, self._left = head, size
        self._block = unit * max(1, (1 << 20) // max(1, len(unit)))

    def read(self, n: int) -> bytes:
        n = min(n, self._left)
        out = bytearray()
        while len(out) < n:
            if not self._pending:
                self._pending = self._block
            take = self._pending[: n - len(out)]
            self._pending = self._pending[len(take) :]
            out += take
        self._left -= n
        return bytes(out)


def _tar(members: list[tuple[tarfile.TarInfo, _Repeat | bytes | None]], mode: str) -> bytes:
    """A GNU tar of ``members``; gzip without a timestamp so the bytes are reproducible."""
    gz = mode.endswith(":gz")
    buf = io.BytesIO()
    kw = {"preset": 6} if mode.endswith("xz") else {}
    with tarfile.open(fileobj=buf, mode="w" if gz else mode, format=tarfile.GNU_FORMAT, **kw) as tf:
        for info, data in members:
            if isinstance(data, bytes):
                info.size = len(data)
                data = io.BytesIO(data)
            tf.addfile(info, data)
    return gzip.compress(buf.getvalue(), mtime=0) if gz else buf.getvalue()


def _zinfo(name: str, method: int = zipfile.ZIP_DEFLATED) -> zipfile.ZipInfo:
    """A zip entry with a fixed date (reproducible bytes)."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = method
    return info


def _file(name: str, size: int = 0) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.size = size
    return info


def _csv(rows: int, width: int = 0) -> bytes:
    ts = "t" * width
    return HEADER + b"".join(f"{ts}{1000 + i},{i}.5,2.0\n".encode() for i in range(rows))


# --- builders ------------------------------------------------------------------------------------
def csv_rows_bomb(size: int = 60 << 20, mode: str = "w:xz") -> bytes:
    """One locations CSV of ``size`` bytes of 6-byte rows (60 MiB: 10.5 M rows)."""
    rows = (size - len(HEADER)) // 6
    total = len(HEADER) + 6 * rows
    stream = _Repeat(b"1,2,3\n", total, head=HEADER)
    return _tar([(_file(CSV_NAME, total), stream)], mode)


def member_bomb(size: int = 65 << 20, mode: str = "w:xz", name: str = "run/x.bin") -> bytes:
    """One member of ``size`` zero bytes (over the 64 MiB member limit by default)."""
    return _tar([(_file(name, size), _Repeat(b"\0", size))], mode)


def members_total_bomb(members: int, each: int, mode: str = "w:xz") -> bytes:
    """``members`` members of ``each`` zero bytes: each under the member limit, not the sum."""
    return _tar(
        [
            (_file(f"run/pointcloud_20m/{i}.bin", each), _Repeat(b"\0", each))
            for i in range(members)
        ],
        mode,
    )


def pax_header_bomb(size: int = 20 << 20) -> bytes:
    """A pax extended header claiming ``size`` bytes (tarfile reads such a header at once)."""
    head = tarfile.TarInfo("././@PaxHeader")
    head.type = tarfile.XHDTYPE
    head.size = size
    block = head.tobuf(format=tarfile.USTAR_FORMAT)
    out = io.BytesIO()
    comp = lzma.LZMACompressor(preset=6)
    out.write(comp.compress(block))
    piece = b"\0" * (1 << 20)
    for _ in range(size // len(piece)):
        out.write(comp.compress(piece))
    out.write(comp.compress(b"\0" * (size % len(piece) + 1024)))
    out.write(comp.flush())
    return out.getvalue()


def _patch_zip(data: bytes, name: str, **fields: int) -> bytes:
    """Overwrite fields of ``name``'s local header and central directory entry."""
    offsets = {  # (local header, central directory) offsets and struct formats
        "flags": (6, 8, "<H"),
        "method": (8, 10, "<H"),
        "file_size": (22, 24, "<L"),
        "external_attr": (None, 38, "<L"),
    }
    out = bytearray(data)
    key = name.encode()
    local = out.find(b"PK\x03\x04")
    while out[local + 30 : local + 30 + len(key)] != key:
        local = out.find(b"PK\x03\x04", local + 4)
    central = out.find(b"PK\x01\x02")
    while out[central + 46 : central + 46 + len(key)] != key:
        central = out.find(b"PK\x01\x02", central + 4)
    for field, value in fields.items():
        at_local, at_central, fmt = offsets[field]
        if at_local is not None:
            struct.pack_into(fmt, out, local + at_local, value)
        struct.pack_into(fmt, out, central + at_central, value)
    return bytes(out)


def lying_zip(inflated: int = 200 << 20, claimed: int = 1200, name: str = "run/x.bin") -> bytes:
    """A bzip2 member of ``inflated`` zero bytes whose headers claim ``claimed`` bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_BZIP2) as zf:
        with zf.open(_zinfo(name, zipfile.ZIP_BZIP2), "w") as fh:
            piece = b"\0" * (1 << 20)
            for _ in range(inflated // len(piece)):
                fh.write(piece)
            fh.write(b"\0" * (inflated % len(piece)))
        zf.writestr(_zinfo(CSV_NAME), _csv(1))
    return _patch_zip(buf.getvalue(), name, file_size=claimed)


def declared_big_zip(claimed: int = 200 << 20) -> bytes:
    """A stored member whose headers declare ``claimed`` bytes (refused before reading)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(_zinfo("run/x.bin", zipfile.ZIP_STORED), b"\0" * 64)
    return _patch_zip(buf.getvalue(), "run/x.bin", file_size=claimed)


def named_tar(names: list[str], mode: str = "w:gz") -> bytes:
    """A run archive with a good CSV and one small member per name (names kept verbatim)."""
    return _tar([(_file(CSV_NAME), _csv(1))] + [(_file(n), b"\0" * 96) for n in names], mode)


def named_zip(names: list[str]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(_zinfo(CSV_NAME), _csv(1))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # duplicate names are the point
            for n in names:
                zf.writestr(_zinfo(n), b"\0" * 96)
    return buf.getvalue()


def special_tar(kind: bytes, mode: str = "w:gz") -> bytes:
    """A run archive with one link or device member of tar type ``kind``."""
    info = tarfile.TarInfo("run/pointcloud_20m/1000.bin")
    info.type = kind
    info.linkname = "/etc/passwd" if kind in (tarfile.SYMTYPE, tarfile.LNKTYPE) else ""
    return _tar([(_file(CSV_NAME), _csv(1)), (info, None)], mode)


def symlink_zip() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(_zinfo(CSV_NAME), _csv(1))
        info = _zinfo("run/pointcloud_20m/1000.bin", zipfile.ZIP_STORED)
        info.external_attr = (0o120777) << 16
        zf.writestr(info, b"/etc/passwd")
    return buf.getvalue()


def rows_tar(rows: int, width: int = 0, mode: str = "w:gz") -> bytes:
    """A locations CSV of ``rows`` rows (timestamps ``width`` chars longer) and no clouds."""
    return _tar([(_file(CSV_NAME), _csv(rows, width))], mode)


def csv_tar(data: bytes, mode: str = "w:gz") -> bytes:
    return _tar([(_file(CSV_NAME), data)], mode)


def flagged_zip(**fields: int) -> bytes:
    """A run zip whose cloud member's flags / method are patched (encrypted, unknown method)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(_zinfo(CSV_NAME), _csv(1))
        zf.writestr(_zinfo("run/pointcloud_20m/1000.bin"), b"\0" * 96)
    return _patch_zip(buf.getvalue(), "run/pointcloud_20m/1000.bin", **fields)


def _cases() -> Iterator[tuple[str, bytes, int, str]]:
    yield (
        "csv_rows_bomb.tar.xz",
        csv_rows_bomb(),
        422,
        ("60 MiB locations CSV (10.5 M rows) in 9 KB: refused after 5,001 rows"),
    )
    yield (
        "lying_bzip2.zip",
        lying_zip(),
        422,
        ("bzip2 member inflating to 200 MiB, headers claim 1,200 bytes"),
    )
    yield "declared_big.zip", declared_big_zip(), 413, "member header declares 200 MiB"
    yield "member_bomb.tar.xz", member_bomb(), 413, "one 65 MiB member (64 MiB limit)"
    yield "pax_header_bomb.tar.xz", pax_header_bomb(), 413, "pax header claiming 20 MiB"
    yield "duplicate.tar.gz", named_tar(["run/a.bin", "run/a.bin"]), 422, "same member twice"
    yield (
        "duplicate_normalised.tar.gz",
        named_tar(["run/a.bin", "./run//a.bin"]),
        422,
        ("`run/a.bin` and `./run//a.bin`"),
    )
    yield "dotdot.tar.gz", named_tar(["run/../../x.bin"]), 422, "member `run/../../x.bin`"
    yield "absolute.tar.gz", named_tar(["/abs.bin"]), 422, "member `/abs.bin`"
    yield "dotdot.zip", named_zip(["../x.bin"]), 422, "zip member `../x.bin`"
    yield "backslash.zip", named_zip(["..\\x.bin"]), 422, "zip member `..\\x.bin`"
    yield "drive.zip", named_zip(["C:/x.bin"]), 422, "zip member `C:/x.bin`"
    yield "symlink.tar.gz", special_tar(tarfile.SYMTYPE), 422, "symlink to /etc/passwd"
    yield "hardlink.tar.gz", special_tar(tarfile.LNKTYPE), 422, "hard link to /etc/passwd"
    yield "device.tar.gz", special_tar(tarfile.CHRTYPE), 422, "character device member"
    yield "fifo.tar.gz", special_tar(tarfile.FIFOTYPE), 422, "FIFO member"
    yield "symlink.zip", symlink_zip(), 422, "zip member with a symlink mode"
    yield "rows_5001.tar.xz", rows_tar(5001, mode="w:xz"), 422, "locations CSV with 5,001 rows"
    yield "long_line.tar.gz", csv_tar(HEADER + b"1" * (1 << 20)), 422, "a 1 MiB CSV line"
    yield "not_utf8.tar.gz", csv_tar(HEADER + b"\xff\xfe,1,2\n"), 422, "CSV not UTF-8"
    yield "encrypted.zip", flagged_zip(flags=1), 422, "member flagged encrypted"
    yield "unknown_method.zip", flagged_zip(method=99), 422, "compression method 99 (AES)"
    whole = rows_tar(2000)
    yield "truncated.tar.gz", whole[: len(whole) // 2], 422, "gzip stream cut mid-CSV"
    yield "garbage.tar.xz", b"\xfd7zXZ\x00" + b"\x17" * 64, 422, "xz magic then garbage"
    yield (
        "no_clouds.tar.gz",
        rows_tar(2),
        200,
        ("well-formed, no cloud files: 200 with created 0, failed 2"),
    )


def main() -> None:
    manifest = {}
    for name, data, status, note in _cases():
        assert len(data) < 20_000, (name, len(data))
        (HERE / name).write_bytes(data)
        manifest[name] = {"status": status, "bytes": len(data), "note": note}
    (HERE / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    lines = [
        "# Hostile bulk archives",
        "",
        "Small hostile archives for `POST /v1/submaps/bulk`;",
        "`tests/reliability/test_archive_limits.py` posts each one and expects the status below",
        "(`tests/reliability/test_fuzz_api.py` also mixes them into generated requests).",
        "`manifest.json` is the machine-readable copy of this table. Regenerate with",
        "`.venv/bin/python tests/data/hostile/archives/make_archives.py`.",
        "",
        "| file | bytes | expected status | what it is |",
        "|---|---|---|---|",
    ]
    for name, entry in manifest.items():
        lines.append(f"| `{name}` | {entry['bytes']} | {entry['status']} | {entry['note']} |")
    (HERE / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
