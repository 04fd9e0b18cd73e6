"""Bulk archives: limits checked while reading, hostile names refused, bounded answers.

The red team's inputs are rebuilt here, small: a tar.xz holding a CSV of 2 M rows, a zip whose
bzip2 member's headers claim 1,200 bytes but inflate to 200 MiB, duplicate / ``..`` / absolute /
link members, 5,001 rows, and bulk answers that echoed every id. Each is posted to
``/v1/submaps/bulk`` of a real app (tiny ONNX model, faiss, SQLite); memory is measured around
direct calls of ``service.archive.read_archive`` (tracemalloc, and ``ru_maxrss`` of a fresh
process for the C-level decoder buffers too).
"""

from __future__ import annotations

import bz2
import gzip
import importlib.util
import io
import json
import lzma
import random
import subprocess
import sys
import tarfile
import time
import tracemalloc
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from relhelpers import W, make_settings, pnv_bytes

from service.api.app import create_app
from service.archive import ArchiveLimits, read_archive, safe_member_name
from service.errors import InvalidInput, PayloadTooLarge, PcanError

REPO = Path(__file__).resolve().parents[2]
ARCHIVES = REPO / "tests" / "data" / "hostile" / "archives"
MANIFEST = json.loads((ARCHIVES / "manifest.json").read_text())
BULK_LIMITS = ArchiveLimits.for_body_limit(32 << 20, max_members=10_010, max_csv_rows=5000)


def _load_builders():
    spec = importlib.util.spec_from_file_location("make_archives", ARCHIVES / "make_archives.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


mk = _load_builders()


@pytest.fixture(scope="module")
def client(tiny_model: Path, tmp_path_factory) -> Iterator[TestClient]:
    cfg = make_settings(tiny_model, tmp_path_factory.mktemp("archives") / "data")
    with TestClient(create_app(cfg)) as c:
        yield c


@pytest.fixture(scope="module")
def lying_zip() -> bytes:
    """The red team's zip: one bzip2 member inflating to 200 MiB, headers claiming 1,200 bytes."""
    return mk.lying_zip(inflated=200 << 20, claimed=1200)


@pytest.fixture(scope="module")
def csv_bomb() -> bytes:
    """A tar.xz of a 12 MiB locations CSV: 2 M rows in about 2 KB."""
    return mk.csv_rows_bomb(size=12 << 20)


def _total(client: TestClient) -> int:
    return client.get("/v1/submaps", params={"limit": 1}).json()["total"]


def _bulk(client: TestClient, data: bytes, name: str = "run.tar", **form) -> tuple:
    files = {"file": (name, data, "application/octet-stream")}
    t0 = time.perf_counter()
    r = client.post("/v1/submaps/bulk", data=form, files=files, headers=W)
    return r, time.perf_counter() - t0


def _refused(client: TestClient, data: bytes, status: int, name: str = "run.tar") -> dict:
    """Post ``data``; expect a problem answer of ``status`` with the map unchanged. (That the
    refusal does bounded work is asserted by peak memory, _peak_traced, not by a wall clock.)"""
    before = _total(client)
    r, _took = _bulk(client, data, name)
    assert r.status_code == status, r.text
    body = r.json()
    assert body["status"] == status and body["field"] == "file", body
    assert _total(client) == before
    return body


def _peak_traced(data: bytes, limits: ArchiveLimits = BULK_LIMITS) -> tuple[int | None, int]:
    """(status or None when read, peak traced bytes) of one direct archive read."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    try:
        read_archive(data, limits)
        status = None
    except PcanError as exc:
        status = exc.status
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return status, peak


def _run_tar(rows: int, mode: str = "w", seed0: int = 0) -> bytes:
    """A good PointNetVLAD run: CSV + ``rows`` prepared pnv-bin submaps."""
    members: list[tuple[tarfile.TarInfo, bytes]] = []
    lines = [b"timestamp,northing,easting\n"]
    for i in range(rows):
        ts = str(5000 + seed0 + i)
        lines.append(f"{ts},{10.0 * i},{1.0}\n".encode())
        members.append((tarfile.TarInfo(f"run9/pointcloud_20m/{ts}.bin"), pnv_bytes(seed0 + i)))
    members.append((tarfile.TarInfo("run9/pointcloud_locations_20m.csv"), b"".join(lines)))
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode=mode) as tf:
        for info, data in members:
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
    return buf.getvalue()


# --- the red team's inputs -----------------------------------------------------------------------
def test_csv_of_2m_rows_stops_after_5001_rows(client: TestClient, csv_bomb: bytes) -> None:
    """Was: the whole CSV read and split into lines (60 MiB: 430 MB -> 4 GB RSS, 17 s)."""
    assert len(csv_bomb) < 4096
    body = _refused(client, csv_bomb, 422, "run.tar.xz")
    assert "more than 5000 data rows" in body["detail"]
    status, peak = _peak_traced(csv_bomb)
    assert status == 422
    assert peak < 32 << 20, f"peak {peak / 1e6:.1f} MB"  # measured: 9.4 MB, the xz dictionary


def test_zip_member_lying_about_its_size_stops_at_the_claim(
    client: TestClient, lying_zip: bytes
) -> None:
    """Was: the bzip2 member inflated whole (ZipFile.read) before any size check."""
    assert len(lying_zip) < 2048
    body = _refused(client, lying_zip, 422, "run.zip")
    assert "inflates past the 1200 bytes" in body["detail"] and "run/x.bin" in body["detail"]
    status, peak = _peak_traced(lying_zip)
    assert status == 422 and peak < 8 << 20, f"peak {peak / 1e6:.1f} MB"


def test_bombs_keep_a_fresh_process_small(tmp_path: Path, csv_bomb: bytes, lying_zip) -> None:
    """ru_maxrss growth of a fresh process reading each bomb (decoder buffers included)."""
    script = (
        "import resource, sys\n"
        "from service.archive import ArchiveLimits, read_archive\n"
        "from service.errors import PcanError\n"
        "data = open(sys.argv[1], 'rb').read()\n"
        "limits = ArchiveLimits.for_body_limit(32 << 20, max_csv_rows=5000)\n"
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "try:\n"
        "    read_archive(data, limits)\n"
        "    status = 200\n"
        "except PcanError as exc:\n"
        "    status = exc.status\n"
        "after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "print(status, (after - before) * 1024)\n"
    )
    bombs = {
        "csv.tar.xz": (csv_bomb, 422),
        "lying.zip": (lying_zip, 422),
        "member.tar.bz2": (mk.member_bomb(size=65 << 20, mode="w:bz2"), 413),
        "pax.tar.xz": (mk.pax_header_bomb(size=20 << 20), 413),
    }
    for name, (data, expected) in bombs.items():
        path = tmp_path / name
        path.write_bytes(data)
        out = subprocess.run(
            [sys.executable, "-c", script, str(path)],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 0, out.stderr
        status, grew = map(int, out.stdout.split())
        assert status == expected, (name, status)
        assert grew < 100 << 20, f"{name}: RSS grew {grew / 1e6:.0f} MB"


@pytest.mark.parametrize(
    ("names", "needle"),
    [
        (["run/a.bin", "run/a.bin"], "duplicate member name: 'run/a.bin'"),
        (["run/a.bin", "./run//a.bin"], "duplicate member name: 'run/a.bin'"),
        (["run/../x.bin"], "'..' refused: 'run/../x.bin'"),
        (["../x.bin"], "'..' refused: '../x.bin'"),
        (["/abs.bin"], "absolute path refused: '/abs.bin'"),
        (["run\\..\\x.bin"], "backslash refused"),
    ],
)
@pytest.mark.parametrize("container", ["tar", "zip"])
def test_hostile_member_names_are_refused_by_name(
    client: TestClient, names: list[str], needle: str, container: str
) -> None:
    data = mk.named_tar(names) if container == "tar" else mk.named_zip(names)
    body = _refused(client, data, 422, f"run.{container}")
    assert needle in body["detail"], body["detail"]


@pytest.mark.parametrize(
    "kind", [tarfile.SYMTYPE, tarfile.LNKTYPE, tarfile.CHRTYPE, tarfile.BLKTYPE, tarfile.FIFOTYPE]
)
def test_links_and_devices_are_refused(client: TestClient, kind: bytes) -> None:
    body = _refused(client, mk.special_tar(kind), 422, "run.tar.gz")
    assert "run/pointcloud_20m/1000.bin" in body["detail"]
    assert ("link" if kind in (tarfile.SYMTYPE, tarfile.LNKTYPE) else "special") in body["detail"]


def test_zip_symlink_is_refused(client: TestClient) -> None:
    assert "link member refused" in _refused(client, mk.symlink_zip(), 422, "run.zip")["detail"]


def test_5001_rows_refused_5000_accepted(client: TestClient) -> None:
    body = _refused(client, mk.rows_tar(5001), 422, "run.tar.gz")
    assert "more than 5000 data rows" in body["detail"]
    r, _took = _bulk(client, mk.rows_tar(5000), "run.tar.gz")
    assert r.status_code == 200, r.text
    assert r.json()["rows"] == 5000 and r.json()["failed"] == 5000  # no clouds in it


def test_failure_report_is_bounded(client: TestClient) -> None:
    """Was: every row echoed in full (9.4 KB upload -> 63 MB answer): now counts + 100 rows."""
    data = mk.rows_tar(5000, width=2000, mode="w:xz")  # 2,000-char timestamps, no clouds
    assert len(data) < 64 << 10
    before = _total(client)
    r, _took = _bulk(client, data, "run.tar.xz", run="r")
    assert r.status_code == 200, r.text[:300]
    assert len(r.content) < 100_000, len(r.content)  # was > 10 MB for this input
    body = r.json()
    assert body["rows"] == 5000 and body["failed"] == 5000 and body["created"] == 0
    assert body["failed_by_status"] == {"422": 5000}
    assert len(body["results"]) == 100 and body["results_truncated"] is True
    assert all(len(x["id"]) <= 160 for x in body["results"])
    assert body["results"][0]["line"] == 2
    assert _total(client) == before


@pytest.mark.slow  # over 40 s on CI's 2 cores; -m slow runs it (bench/RESULTS.md, "The suite")
def test_200_good_rows_answer_counts_and_a_bounded_list(client: TestClient) -> None:
    before = _total(client)
    r, _took = _bulk(client, _run_tar(200), "run9.tar", run="run9")
    assert r.status_code == 200, r.text[:300]
    body = r.json()
    assert body["created"] == 200 and body["failed"] == 0 and body["rows"] == 200
    assert len(body["results"]) == 100 and body["results_truncated"] is True
    first = body["results"][0]
    assert first == {
        "id": "run9_5000",
        "status": 201,
        "detail": None,
        "member": "run9/pointcloud_20m/5000.bin",
        "line": 2,
    }
    assert len(r.content) < 20_000, len(r.content)
    assert _total(client) == before + 200
    # again: every row is a 409, counted; 100 of them listed
    r, _ = _bulk(client, _run_tar(200), "run9.tar", run="run9")
    body = r.json()
    assert body["created"] == 0 and body["failed"] == 200
    assert body["failed_by_status"] == {"409": 200} and len(body["results"]) == 100
    assert _total(client) == before + 200


def test_zip_run_and_duplicate_rows(client: TestClient) -> None:
    """A zip run works like a tar; a timestamp twice in the CSV is one stored row + one 422."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("z/pointcloud_20m/7001.bin", pnv_bytes(71))
        zf.writestr("z/pointcloud_20m/7002.bin", pnv_bytes(72))
        zf.writestr("z/locations.csv", "timestamp,northing,easting\n7001,1,2\n7002,3,4\n7001,5,6\n")
    r, _ = _bulk(client, buf.getvalue(), "z.zip", run="zrun")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["created"] == 2 and body["failed"] == 1
    dup = body["results"][0]
    assert dup["status"] == 422 and dup["line"] == 4 and "line 2" in dup["detail"]
    assert client.get("/v1/submaps/zrun_7002").json()["position"]["northing"] == 3.0


@pytest.mark.parametrize("name", sorted(MANIFEST))
def test_hostile_archive_corpus(client: TestClient, name: str) -> None:
    """Each file of tests/data/hostile/archives answers the status its README table gives."""
    data = (ARCHIVES / name).read_bytes()
    assert len(data) < 20_000
    expected = MANIFEST[name]["status"]
    if expected >= 400:
        _refused(client, data, expected, name)
    else:
        before = _total(client)
        r, _took = _bulk(client, data, name)
        assert r.status_code == expected, r.text
        assert _total(client) == before


def test_corpus_table_lists_every_file() -> None:
    skip = (".py", ".md", ".json")
    files = {p.name for p in ARCHIVES.iterdir() if p.is_file() and p.suffix not in skip}
    assert files == set(MANIFEST)
    readme = (ARCHIVES / "README.md").read_text()
    assert all(f"`{name}`" in readme for name in MANIFEST)


# --- the archive module directly -----------------------------------------------------------------
FILES = {
    "run/pointcloud_locations_20m.csv": b"\xef\xbb\xbftimestamp,northing,easting\r\n1,2,3\r\n\r\n",
    "run/pointcloud_20m/1.bin": random.Random(0).randbytes(150_000),
    "run/pointcloud_20m/2.bin": b"\0" * 200_000,
}


def _tar_of(files: dict[str, bytes], mode: str) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode=mode) as tf:
        for n, b in files.items():
            info = tarfile.TarInfo(n)
            info.size = len(b)
            tf.addfile(info, io.BytesIO(b))
    return buf.getvalue()


def _zip_of(files: dict[str, bytes], method: int) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=method) as zf:
        zf.writestr("run/", b"")
        for n, b in files.items():
            zf.writestr(n, b)
    return buf.getvalue()


def _every_format() -> dict[str, bytes]:
    out = {m: _tar_of(FILES, m) for m in ("w", "w:gz", "w:bz2", "w:xz")}
    plain = out["w"]
    out["multi-stream gz"] = gzip.compress(plain[:70_000]) + gzip.compress(plain[70_000:])
    out["multi-stream bz2"] = bz2.compress(plain[:70_000]) + bz2.compress(plain[70_000:])
    out["gz + zero padding"] = gzip.compress(plain) + b"\0" * 100
    for method in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA):
        out[f"zip {method}"] = _zip_of(FILES, method)
    return out


@pytest.mark.parametrize(("label", "data"), list(_every_format().items()))
def test_every_format_reads_back(label: str, data: bytes) -> None:
    out = read_archive(data, BULK_LIMITS)
    assert out.files == {n: b for n, b in FILES.items() if not n.endswith(".csv")}, label
    table = out.tables["run/pointcloud_locations_20m.csv"]
    assert table.header == ["timestamp", "northing", "easting"]  # BOM and CRLF handled
    assert table.rows == [["1", "2", "3"]] and table.lines == [2]
    assert out.expanded_bytes == sum(map(len, FILES.values()))


def test_total_limit_counts_while_reading() -> None:
    """Members each under the member limit, their sum over the total: 413 while reading."""
    limits = ArchiveLimits(max_member_bytes=4 << 20, max_total_bytes=8 << 20)
    for data in (mk.members_total_bomb(3, 3 << 20, "w:xz"), mk.members_total_bomb(3, 3 << 20, "w")):
        with pytest.raises(PayloadTooLarge, match="expands past 8388608 bytes"):
            read_archive(data, limits)
    ok = ArchiveLimits(max_member_bytes=4 << 20, max_total_bytes=10 << 20)
    assert len(read_archive(mk.members_total_bomb(3, 3 << 20, "w:gz"), ok).files) == 3


def test_member_count_limit_tar_and_zip() -> None:
    limits = ArchiveLimits(max_members=10)
    names = [f"run/{i}.bin" for i in range(10)]
    for data in (mk.named_tar(names), mk.named_zip(names)):  # CSV + 10 = 11 members
        with pytest.raises(InvalidInput, match="more than 10 members"):
            read_archive(data, limits)
    assert len(read_archive(mk.named_tar(names[:9]), limits).files) == 9


def test_xz_decoder_memory_is_limited() -> None:
    data = lzma.compress(_tar_of(FILES, "w"), preset=9)  # needs a 64 MiB dictionary
    with pytest.raises(InvalidInput, match="not a readable"):
        read_archive(data, ArchiveLimits(xz_memlimit=16 << 20))
    assert read_archive(data, BULK_LIMITS).files


def test_name_normalisation() -> None:
    assert safe_member_name("./run//a/./b.bin") == "run/a/b.bin"
    assert safe_member_name("./") == ""
    for bad in ("/x", "a/../b", "..", "a\\b", "C:x", "a\x00b", "a\nb", "x" * 600):
        with pytest.raises(InvalidInput):
            safe_member_name(bad)


def test_damaged_archives_never_escape_as_other_errors() -> None:
    """Truncations and byte flips of every format: read, or a 413/422 domain error."""
    rng = random.Random(11)
    seen: dict[int | None, int] = {}
    for data in _every_format().values():
        for _ in range(40):
            damaged = bytearray(data)
            if rng.random() < 0.5:
                del damaged[rng.randrange(1, len(damaged)) :]
            else:
                for _ in range(rng.randint(1, 8)):
                    damaged[rng.randrange(len(damaged))] = rng.randrange(256)
            try:
                read_archive(bytes(damaged), BULK_LIMITS)
                status = None
            except PcanError as exc:
                assert exc.status in (413, 422), exc
                status = exc.status
            seen[status] = seen.get(status, 0) + 1
    assert seen.get(422, 0) > 100


def _one_tar(members: dict[str, bytes]) -> bytes:
    import tarfile

    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tf:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def _one_zip(members: dict[str, bytes]) -> bytes:
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


@pytest.mark.parametrize("pack", [_one_tar, _one_zip], ids=["tar", "zip"])
def test_a_member_of_exactly_the_limit_passes_and_one_byte_more_does_not(pack) -> None:
    """Blind spot: the declared-size check off by one (>= for >) survived.
    Mutations killed: ``declared >= max_member_bytes``, ``size >= limit``."""
    limits = ArchiveLimits(max_member_bytes=4096, max_total_bytes=1 << 20)
    ok = read_archive(pack({"run/a.bin": bytes(4096)}), limits)
    assert len(ok.files["run/a.bin"]) == 4096
    with pytest.raises(PayloadTooLarge, match="4096"):
        read_archive(pack({"run/a.bin": bytes(4097)}), limits)


@pytest.mark.parametrize("pack", [_one_tar, _one_zip], ids=["tar", "zip"])
def test_a_csv_over_its_byte_limit_is_refused_even_with_few_rows(pack) -> None:
    """Blind spot: the CSV byte limit ignored (only the row limit was tested)."""
    limits = ArchiveLimits(max_csv_bytes=1000, max_member_bytes=1 << 20)
    row = "1," + "9" * 290 + ",0\n"  # 5 rows of ~295 bytes: under every row limit, over 1000 B
    csv = ("timestamp,northing,easting\n" + row * 5).encode()
    with pytest.raises(PayloadTooLarge, match="1000"):
        read_archive(pack({"run/pointcloud_locations_20m.csv": csv}), limits)
    small = ("timestamp,northing,easting\n" + row * 3).encode()  # 27 + 3 x 295 = 912 bytes
    assert len(small) <= 1000
    out = read_archive(pack({"run/pointcloud_locations_20m.csv": small}), limits)
    assert len(out.tables["run/pointcloud_locations_20m.csv"].rows) == 3
