"""Read tar (plain, gz, bz2, xz) and zip archives with every limit checked while reading.

Nothing trusts a header: each member is decompressed here in pieces of ``chunk_bytes`` and the
reader stops as soon as a member, the total or a CSV crosses its limit, whatever sizes the
archive claims. Zip members are inflated by this module (not ``ZipFile.open``, whose bzip2 and
lzma paths inflate a whole compressed block at once), xz streams get a decoder memory limit.

Memory held at most: the kept member bytes and CSV text (``max_total_bytes``), one member being
read (``max_member_bytes``), decoder state (``xz_memlimit``) and the parsed CSV rows (at most
``max_csv_files`` x ``max_csv_rows`` rows of ``max_csv_fields`` fields, each row from one line of
at most ``max_line_chars``).

Errors: ``PayloadTooLarge`` (413) when a size limit is crossed, ``InvalidInput`` (422,
field="file") for malformed archives, refused member names or types and too many members/rows.
"""

from __future__ import annotations

import bz2
import csv
import io
import lzma
import re
import stat
import struct
import tarfile
import unicodedata
import zipfile
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, BinaryIO

from service.errors import InvalidInput, PayloadTooLarge, PcanError

KiB, MiB, GiB = 1 << 10, 1 << 20, 1 << 30
_GZIP, _BZIP2, _XZ, _ZIP = b"\x1f\x8b", b"BZh", b"\xfd7zXZ\x00", (b"PK\x03\x04", b"PK\x05\x06")
_DRIVE = re.compile(r"^[A-Za-z]:")
# What a corrupt archive or a decoder can raise; all of them mean "malformed input" (422).
_DECODE_ERRORS = (
    tarfile.TarError,
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    lzma.LZMAError,
    zlib.error,
    csv.Error,
    struct.error,
    OSError,
    EOFError,
    ValueError,  # UnicodeDecodeError included
    NotImplementedError,
    RuntimeError,
    OverflowError,
    IndexError,
    KeyError,
)


@dataclass(frozen=True)
class ArchiveLimits:
    """Bounds of one archive read; the defaults fit a 5,000-row PointNetVLAD run."""

    max_members: int = 2 * 5000 + 10  # every entry counts: files, directories, links
    max_member_bytes: int = 64 * MiB  # expanded bytes of one member
    max_total_bytes: int = 1 * GiB  # expanded bytes of all kept members and CSVs together
    max_csv_rows: int = 5000  # data rows (after the header) per CSV
    max_csv_files: int = 4
    max_csv_bytes: int = 16 * MiB
    max_csv_fields: int = 32
    max_line_chars: int = 2048
    max_name_chars: int = 512
    max_header_bytes: int = 1 * MiB  # one tar header block (pax / GNU long name)
    chunk_bytes: int = 64 * KiB
    xz_memlimit: int = 128 * MiB  # decoder memory (xz -9 needs 65 MiB)

    @classmethod
    def for_body_limit(cls, max_body_bytes: int, **overrides: int) -> ArchiveLimits:
        """Limits for bodies of at most ``max_body_bytes``: total = 16x the body, 64 MiB-1 GiB."""
        total = min(1 * GiB, max(64 * MiB, 16 * max_body_bytes))
        values: dict[str, int] = {
            "max_total_bytes": total,
            "max_member_bytes": min(64 * MiB, total),
        }
        values.update(overrides)
        return cls(**values)


@dataclass
class CsvTable:
    """A CSV member: its header, data rows and the line number of each row."""

    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)


@dataclass
class ArchiveContents:
    """Regular members by normalised name; ``*.csv`` members parsed into ``tables``."""

    kind: str  # tar, tar.gz, tar.bz2, tar.xz, zip
    files: dict[str, bytes] = field(default_factory=dict)
    tables: dict[str, CsvTable] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)  # directories
    members: int = 0
    expanded_bytes: int = 0


def read_archive(source: bytes | BinaryIO, limits: ArchiveLimits | None = None) -> ArchiveContents:
    """Every regular member of a tar or zip archive, read within ``limits``."""
    limits = limits or ArchiveLimits()
    fh: BinaryIO = io.BytesIO(source) if isinstance(source, bytes | bytearray) else source
    fh.seek(0)
    head = fh.read(8)
    fh.seek(0)
    try:
        if head.startswith(_ZIP):
            return _Reader(limits, "zip").zip(fh)
        kind, make = _tar_codec(head, limits)
        return _Reader(limits, kind).tar(_Inflated(fh, make, limits))
    except PcanError:
        raise
    except _DECODE_ERRORS as exc:
        raise InvalidInput(f"not a readable tar or zip archive: {_why(exc)}", field="file") from exc


def safe_member_name(raw: str, max_chars: int = 512) -> str:
    """The normalised POSIX name of a member ("" for the root); InvalidInput when refused."""
    shown = ascii(raw[:80])
    if len(raw) > max_chars:
        raise InvalidInput(f"member name longer than {max_chars} chars: {shown}", field="file")
    if "\\" in raw:
        raise InvalidInput(f"member name with a backslash refused: {shown}", field="file")
    if any(ord(c) < 32 or ord(c) == 127 for c in raw):
        raise InvalidInput(f"member name with control characters refused: {shown}", field="file")
    if raw.startswith("/") or _DRIVE.match(raw):
        raise InvalidInput(f"member with an absolute path refused: {shown}", field="file")
    parts = [p for p in raw.split("/") if p not in ("", ".")]
    if ".." in parts:
        raise InvalidInput(f"member path with '..' refused: {shown}", field="file")
    return "/".join(parts)


# --- decompression -------------------------------------------------------------------------------
def _tar_codec(head: bytes, limits: ArchiveLimits) -> tuple[str, Callable[[], Any] | None]:
    if head.startswith(_GZIP):
        return "tar.gz", lambda: zlib.decompressobj(wbits=31)
    if head.startswith(_BZIP2):
        return "tar.bz2", bz2.BZ2Decompressor
    if head.startswith(_XZ):
        return "tar.xz", lambda: lzma.LZMADecompressor(lzma.FORMAT_XZ, memlimit=limits.xz_memlimit)
    return "tar", None


def _inflate(
    read: Callable[[int], bytes], make: Callable[[], Any], chunk: int, multi: bool
) -> Iterator[bytes]:
    """Decompressed pieces of at most ``chunk`` bytes; ``multi``: concatenated streams too."""
    d = make()
    is_zlib = not hasattr(d, "needs_input")
    pending = b""  # compressed input not yet given to ``d``
    full = False  # the last piece filled ``chunk``: ``d`` may hold more output
    while True:
        if d.eof:
            if not multi:
                return
            rest = d.unused_data + pending
            while not rest.strip(b"\0"):  # nothing or zero padding so far
                rest = read(chunk)
                if not rest:
                    return
            d, pending, full = make(), rest.lstrip(b"\0"), False
        if is_zlib:
            data = d.unconsumed_tail
            if not data and not full:
                data, pending = pending or read(chunk), b""
                if not data:
                    raise EOFError("compressed data ends before its end marker")
        elif d.needs_input:
            data, pending = pending or read(chunk), b""
            if not data:
                raise EOFError("compressed data ends before its end marker")
        else:
            data = b""
        out = d.decompress(data, chunk)
        full = len(out) >= chunk
        if out:
            yield out


class _Inflated:
    """The decompressed bytes of a tar stream as a forward-only file for ``tarfile``.

    Counts every byte produced (headers and skipped data included) against the total limit and
    refuses any single read over ``max_header_bytes`` (``tarfile`` reads a pax header at once).
    """

    def __init__(self, raw: BinaryIO, make: Callable[[], Any] | None, limits: ArchiveLimits):
        self._limits = limits
        self._max_pos = limits.max_total_bytes + limits.max_members * 2 * KiB + 4 * MiB
        step = limits.chunk_bytes
        self._pieces = (
            iter(lambda: raw.read(step), b"")
            if make is None
            else _inflate(raw.read, make, step, multi=True)
        )
        self._buf = b""
        self._off = 0  # bytes of ``_buf`` already handed out
        self._pos = 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self._pos

    def read(self, n: int = -1) -> bytes:
        cap = max(self._limits.max_header_bytes, self._limits.chunk_bytes)
        if n is None or n < 0 or n > cap:
            raise PayloadTooLarge(
                f"a tar header block of {n} bytes is over the limit of {cap} bytes", field="file"
            )
        out = []
        got = 0
        while got < n:
            if self._off >= len(self._buf):
                self._buf, self._off = next(self._pieces, b""), 0
                if not self._buf:
                    break
            take = self._buf[self._off : self._off + n - got]
            self._off += len(take)
            out.append(take)
            got += len(take)
        self._advance(got)
        return out[0] if len(out) == 1 else b"".join(out)

    def seek(self, pos: int, whence: int = 0) -> int:
        target = pos if whence == 0 else self._pos + pos if whence == 1 else -1
        if target < self._pos:
            raise io.UnsupportedOperation("the archive is read forward only")
        while self._pos < target:
            if not self.read(min(target - self._pos, self._limits.chunk_bytes)):
                break
        return self._pos

    def _advance(self, n: int) -> None:
        self._pos += n
        if self._pos > self._max_pos:
            raise PayloadTooLarge(
                f"the archive expands past {self._limits.max_total_bytes} bytes", field="file"
            )


# --- members -------------------------------------------------------------------------------------
class _Reader:
    """One archive read: member count, names seen, bytes kept."""

    def __init__(self, limits: ArchiveLimits, kind: str) -> None:
        self.limits = limits
        self.out = ArchiveContents(kind=kind)
        self._seen: set[str] = set()

    def tar(self, stream: _Inflated) -> ArchiveContents:
        with tarfile.open(fileobj=stream, mode="r:") as tf:
            while True:
                member = tf.next()
                if member is None:
                    break
                tf.members = []  # keep no list of every header read
                name = self._admit(member.name, member.isdir())
                if name is None:
                    continue
                if member.issym() or member.islnk():
                    raise InvalidInput(f"link member refused: {ascii(name)}", field="file")
                if not member.isfile():
                    raise InvalidInput(f"special member refused: {ascii(name)}", field="file")
                self._check_declared(name, member.size)
                fh = tf.extractfile(member)
                if fh is None:  # pragma: no cover - isfile() members always have data
                    raise InvalidInput(f"member has no data: {ascii(name)}", field="file")
                self._keep(name, _chunks(fh, self.limits.chunk_bytes))
        return self.out

    def zip(self, fh: BinaryIO) -> ArchiveContents:
        _check_zip_directory(fh, self.limits)
        with zipfile.ZipFile(fh) as zf:
            for info in zf.infolist():
                kind = stat.S_IFMT(info.external_attr >> 16)  # 0: no Unix type recorded
                name = self._admit(info.filename, info.is_dir() or kind == stat.S_IFDIR)
                if name is None:
                    continue
                if kind == stat.S_IFLNK:
                    raise InvalidInput(f"link member refused: {ascii(name)}", field="file")
                if kind not in (0, stat.S_IFREG):
                    raise InvalidInput(f"special member refused: {ascii(name)}", field="file")
                if info.flag_bits & 0x1:
                    raise InvalidInput(f"encrypted member refused: {ascii(name)}", field="file")
                self._check_declared(name, info.file_size)
                self._keep(name, _zip_member(fh, info, name, self.limits))
        return self.out

    def _admit(self, raw: str, is_dir: bool) -> str | None:
        """Count the entry and check its name; None for entries to skip (directories)."""
        self.out.members += 1
        if self.out.members > self.limits.max_members:
            raise InvalidInput(
                f"the archive holds more than {self.limits.max_members} members", field="file"
            )
        name = safe_member_name(raw, self.limits.max_name_chars)
        if is_dir or not name:
            if not is_dir:
                raise InvalidInput(f"member with an empty name: {ascii(raw[:80])}", field="file")
            self.out.skipped.append(name or ".")
            return None
        key = unicodedata.normalize("NFC", name)
        if key in self._seen:
            raise InvalidInput(f"duplicate member name: {ascii(name)}", field="file")
        self._seen.add(key)
        return name

    def _check_declared(self, name: str, declared: int) -> None:
        """Refuse early what the header already says is too large (the reading still checks)."""
        if declared > self.limits.max_member_bytes:
            raise _too_large(name, self.limits.max_member_bytes)

    def _counted(self, name: str, pieces: Iterable[bytes], limit: int) -> Iterator[bytes]:
        """The member's pieces, counted against its limit and the total while they arrive."""
        size = 0
        for piece in pieces:
            size += len(piece)
            self.out.expanded_bytes += len(piece)
            if size > limit:
                raise _too_large(name, limit)
            if self.out.expanded_bytes > self.limits.max_total_bytes:
                raise PayloadTooLarge(
                    f"the archive expands past {self.limits.max_total_bytes} bytes "
                    f"(at member {ascii(name)})",
                    field="file",
                )
            yield piece

    def _keep(self, name: str, pieces: Iterable[bytes]) -> None:
        if name.lower().endswith(".csv"):
            if len(self.out.tables) >= self.limits.max_csv_files:
                raise InvalidInput(
                    f"the archive holds more than {self.limits.max_csv_files} CSV files",
                    field="file",
                )
            limit = min(self.limits.max_csv_bytes, self.limits.max_member_bytes)
            self.out.tables[name] = _read_csv(name, self._counted(name, pieces, limit), self.limits)
            return
        buf = io.BytesIO()
        for piece in self._counted(name, pieces, self.limits.max_member_bytes):
            buf.write(piece)
        self.out.files[name] = buf.getvalue()


def _chunks(fh: BinaryIO, size: int) -> Iterator[bytes]:
    while piece := fh.read(size):
        yield piece


def _too_large(name: str, limit: int) -> PayloadTooLarge:
    return PayloadTooLarge(
        f"member {ascii(name)} expands past the limit of {limit} bytes", field="file"
    )


# --- zip -----------------------------------------------------------------------------------------
_EOCD = struct.Struct("<4s4H2LH")
_EOCD64_LOCATOR = struct.Struct("<4sLQL")
_EOCD64 = struct.Struct("<4sQ2H2L4Q")
_CENTRAL = struct.Struct("<4s6H3L5H2L")
_LOCAL = struct.Struct("<4s5H3L2H")


def _check_zip_directory(fh: BinaryIO, limits: ArchiveLimits) -> None:
    """Count the central directory's entries before ``ZipFile`` builds an object for each."""
    end = fh.seek(0, io.SEEK_END)
    tail_start = max(0, end - (_EOCD.size + 65535))
    fh.seek(tail_start)
    tail = fh.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _EOCD.size:
        return  # not a zip end record: ZipFile explains
    _sig, _d, _dcd, _n_disk, _n, cd_size, _cd_off, _c = _EOCD.unpack_from(tail, at)
    record_at = tail_start + at
    loc = at - _EOCD64_LOCATOR.size
    if loc >= 0 and tail[loc : loc + 4] == b"PK\x06\x07":
        record_at = tail_start + loc - _EOCD64.size
        fh.seek(record_at)
        rec = fh.read(_EOCD64.size)
        if len(rec) == _EOCD64.size and rec[:4] == b"PK\x06\x06":
            cd_size = _EOCD64.unpack(rec)[8]
    start = record_at - cd_size
    if start < 0:
        return
    fh.seek(start)
    count, pos = 0, 0
    while pos < cd_size:
        head = fh.read(_CENTRAL.size)
        if len(head) < _CENTRAL.size or head[:4] != b"PK\x01\x02":
            break  # ZipFile reports the damage
        fields = _CENTRAL.unpack(head)
        extra = fields[10] + fields[11] + fields[12]
        count += 1
        if count > limits.max_members:
            raise InvalidInput(
                f"the archive holds more than {limits.max_members} members", field="file"
            )
        fh.seek(extra, io.SEEK_CUR)
        pos += _CENTRAL.size + extra
    fh.seek(0)


def _zip_decoder(
    info: zipfile.ZipInfo, name: str, first: bytes, limits: ArchiveLimits
) -> tuple[Callable[[], Any], int]:
    """(decoder factory, bytes of ``first`` to skip) for the member's compression method."""
    method = info.compress_type
    if method == zipfile.ZIP_DEFLATED:
        return (lambda: zlib.decompressobj(wbits=-15)), 0
    if method == zipfile.ZIP_BZIP2:
        return bz2.BZ2Decompressor, 0
    if method == zipfile.ZIP_LZMA:
        # 2-byte version, 2-byte properties size, then lc/lp/pb and the dictionary size
        if len(first) < 9:
            raise EOFError("lzma member too short")
        props_len = int.from_bytes(first[2:4], "little")
        props = first[4 : 4 + props_len]
        if props_len != 5 or len(props) != 5:
            raise ValueError("bad lzma properties")
        d, dict_size = props[0], int.from_bytes(props[1:5], "little")
        if dict_size > limits.xz_memlimit:
            raise PayloadTooLarge(
                f"lzma dictionary of {dict_size} bytes is over {limits.xz_memlimit}", field="file"
            )
        filt = {
            "id": lzma.FILTER_LZMA1,
            "dict_size": dict_size,
            "lc": d % 9,
            "lp": (d // 9) % 5,
            "pb": d // 45,
        }
        return (lambda: lzma.LZMADecompressor(lzma.FORMAT_RAW, filters=[filt])), 4 + props_len
    raise InvalidInput(
        f"member {ascii(name)}: unsupported zip compression method {method}", field="file"
    )


def _zip_member(
    fh: BinaryIO, info: zipfile.ZipInfo, name: str, limits: ArchiveLimits
) -> Iterator[bytes]:
    """The member's bytes in pieces, inflated here; stops past the size its header declares."""
    fh.seek(info.header_offset)
    local = fh.read(_LOCAL.size)
    if len(local) < _LOCAL.size or local[:4] != b"PK\x03\x04":
        raise zipfile.BadZipFile(f"bad local header of {ascii(name)}")
    fields = _LOCAL.unpack(local)
    fh.seek(fields[9] + fields[10], io.SEEK_CUR)
    left = info.compress_size

    def read(n: int) -> bytes:
        nonlocal left
        data = fh.read(min(n, left)) if left > 0 else b""
        left -= len(data)
        return data

    if info.compress_type == zipfile.ZIP_STORED:
        pieces: Iterator[bytes] = iter(lambda: read(limits.chunk_bytes), b"")
    else:
        first = read(min(limits.chunk_bytes, 64))
        make, skip = _zip_decoder(info, name, first, limits)
        head = [first[skip:]]

        def read_rest(n: int) -> bytes:
            data = head.pop() if head else b""
            return data or read(n)

        pieces = _inflate(read_rest, make, limits.chunk_bytes, multi=False)
    size, crc = 0, 0
    for piece in pieces:
        size += len(piece)
        if size > info.file_size:
            raise InvalidInput(
                f"member {ascii(name)} inflates past the {info.file_size} bytes its header "
                "declares",
                field="file",
            )
        crc = zlib.crc32(piece, crc)
        yield piece
    if size != info.file_size or crc != info.CRC:
        raise InvalidInput(f"member {ascii(name)} is truncated or corrupt (CRC)", field="file")


# --- CSV -----------------------------------------------------------------------------------------
class _PieceStream(io.RawIOBase):
    """Pieces of bytes as a raw binary stream (for ``TextIOWrapper``)."""

    def __init__(self, pieces: Iterable[bytes]) -> None:
        self._pieces = iter(pieces)
        self._buf = b""

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        if not self._buf:
            self._buf = next(self._pieces, b"")
        n = min(len(b), len(self._buf))
        b[:n] = self._buf[:n]
        self._buf = self._buf[n:]
        return n


def _read_csv(name: str, pieces: Iterable[bytes], limits: ArchiveLimits) -> CsvTable:
    """Parse a CSV member while it streams: bounded lines, fields and data rows."""
    raw = io.BufferedReader(_PieceStream(pieces), buffer_size=limits.chunk_bytes)
    text = io.TextIOWrapper(raw, encoding="utf-8-sig", newline="")
    shown = ascii(name)

    def lines() -> Iterator[str]:
        while True:
            line = text.readline(limits.max_line_chars + 1)
            if not line:
                return
            if len(line) > limits.max_line_chars:
                raise InvalidInput(
                    f"{shown}: a line is longer than {limits.max_line_chars} chars", field="file"
                )
            yield line

    reader = csv.reader(lines())
    try:
        return _csv_rows(shown, reader, limits)
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"{shown} is not UTF-8 text", field="file") from exc
    except csv.Error as exc:
        raise InvalidInput(f"{shown} line {reader.line_num}: {exc}", field="file") from exc


def _csv_rows(shown: str, reader: Any, limits: ArchiveLimits) -> CsvTable:
    table: CsvTable | None = None
    for row in reader:
        if not row or not any(cell.strip() for cell in row):
            continue
        if len(row) > limits.max_csv_fields:
            raise InvalidInput(
                f"{shown} line {reader.line_num}: more than {limits.max_csv_fields} fields",
                field="file",
            )
        if table is None:
            table = CsvTable(header=[h.strip() for h in row])
            continue
        if len(table.rows) >= limits.max_csv_rows:
            raise InvalidInput(
                f"{shown} has more than {limits.max_csv_rows} data rows", field="file"
            )
        table.rows.append(row)
        table.lines.append(reader.line_num)
    return table or CsvTable(header=[])


def _why(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text[:200]
