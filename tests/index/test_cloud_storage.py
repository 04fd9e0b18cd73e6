"""Stored clouds (service/index/catalog/clouds.py): real Oxford and KITTI clouds round-trip
within the stated grid in their own order and under the size target; rows written as raw
float32 before the format still read (SQLite and PostgreSQL), ``recode_clouds`` rewrites them;
a damaged blob gives a clear error (``CorruptCloud``), and verification's reads leave it out."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from service.errors import CorruptCloud, InvalidInput
from service.index.catalog import Catalog, Filters
from service.index.catalog.clouds import (
    METRIC_STEP_M,
    PREPARED_STEP,
    decode_cloud,
    decode_metric,
    encode_cloud,
    encode_metric,
)
from service.paths import KITTI_ODOMETRY, OXFORD_DH3D
from service.pointcloud.preprocess import preprocess

D = 256
SHA = "c" * 64
TARGET_BYTES = 25_000  # issue 33: stored bytes per submap (clouds + descriptor)


def _real(path: Path, cols: int) -> tuple[np.ndarray, np.ndarray]:
    raw = np.fromfile(path, dtype=np.float32).reshape(-1, cols)[:, :3]
    prep = preprocess(raw)
    return prep.points, np.ascontiguousarray(raw[prep.kept_index], np.float32)


@pytest.fixture(scope="module")
def real_clouds() -> list[tuple[np.ndarray, np.ndarray]]:
    """(prepared (4096, 3), metric (4096, 3)) of two Oxford submaps and one KITTI scan."""
    ox = OXFORD_DH3D / "2015-03-10-14-18-10"
    files = sorted(ox.glob("*.bin"))[:2]
    out = [_real(f, 3) for f in files]
    out.append(_real(KITTI_ODOMETRY / "sequences" / "00" / "velodyne" / "000000.bin", 4))
    return out


def _desc(seed: int) -> np.ndarray:
    x = np.random.default_rng(seed).normal(size=D).astype(np.float32)
    return x / np.linalg.norm(x)


def test_real_clouds_round_trip_within_the_grid_in_order_and_under_target(real_clouds) -> None:
    for cloud, metric in real_clouds:
        blob_c, blob_m = encode_cloud(cloud), encode_metric(metric, cloud)
        got_c = decode_cloud(blob_c, len(cloud))
        got_m = decode_metric(blob_m, len(cloud), blob_c)
        assert got_c.dtype == got_m.dtype == np.float32 and got_c.shape == cloud.shape
        # point by point (the order kept), within half a grid step
        assert np.abs(got_c.astype(np.float64) - cloud).max() <= PREPARED_STEP / 2 + 1e-9
        assert np.abs(got_m.astype(np.float64) - metric).max() <= METRIC_STEP_M / 2 + 1e-5
        assert len(blob_c) + len(blob_m) + D * 4 <= TARGET_BYTES
        # a second round trip is exact (a copy, e.g. by pcan migrate, adds no error)
        again_c = decode_cloud(encode_cloud(got_c), len(cloud))
        np.testing.assert_array_equal(again_c, got_c)
        np.testing.assert_array_equal(
            decode_metric(encode_metric(got_m, got_c), len(cloud), encode_cloud(got_c)), got_m
        )


def test_stored_row_under_target_in_the_catalog(tmp_path: Path, real_clouds) -> None:
    cloud, metric = real_clouds[0]
    with Catalog(tmp_path / "c.sqlite3", descriptor_dim=D) as cat:
        cat.put(id="ox", descriptor=_desc(0), model_sha=SHA, cloud=cloud, metric_cloud=metric)
        rec = cat.get("ox")
        np.testing.assert_allclose(cat.get_cloud("ox"), cloud, rtol=0, atol=PREPARED_STEP / 2)
        got = cat.metric_clouds_for([rec.int_id])[rec.int_id]
        np.testing.assert_allclose(got, metric, rtol=0, atol=METRIC_STEP_M / 2 + 1e-5)
    conn = sqlite3.connect(tmp_path / "c.sqlite3")
    stored = conn.execute(
        "SELECT length(c.cloud) + length(c.metric) + length(s.descriptor) FROM clouds c"
        " JOIN submaps s ON s.int_id = c.int_id"
    ).fetchone()[0]
    conn.close()
    assert stored <= TARGET_BYTES, stored


def test_a_cloud_the_grid_cannot_hold_is_refused_and_nothing_is_stored(tmp_path: Path) -> None:
    with Catalog(tmp_path / "c.sqlite3", descriptor_dim=D) as cat:
        with pytest.raises(InvalidInput, match="within"):
            cat.put(id="big", descriptor=_desc(1), model_sha=SHA, cloud=np.full((8, 3), 3e6))
        assert cat.count() == 0


def _legacy_rows_sqlite(path: Path, cloud: np.ndarray, metric: np.ndarray) -> None:
    """Make the catalog at ``path`` look written by schema 4: raw float32 clouds."""
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE clouds SET cloud = ?, metric = ?", (cloud.tobytes(), metric.tobytes()))
        conn.execute("UPDATE meta SET value = '4' WHERE key = 'schema_version'")
    conn.close()


def test_old_float32_rows_still_read_and_recode_sqlite(tmp_path: Path, real_clouds) -> None:
    cloud, metric = real_clouds[1]
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.put(id="old", descriptor=_desc(2), model_sha=SHA, cloud=cloud, metric_cloud=metric)
    _legacy_rows_sqlite(path, cloud, metric)
    with Catalog(path, descriptor_dim=D) as cat:
        assert cat.get_meta("schema_version") == "5"
        int_id = cat.get("old").int_id
        np.testing.assert_array_equal(cat.get_cloud("old"), cloud)  # exactly as stored
        np.testing.assert_array_equal(cat.metric_clouds_for([int_id])[int_id], metric)
        np.testing.assert_array_equal(cat.clouds_for([int_id])[int_id], cloud)
        gen = cat.generation()
        assert cat.recode_clouds(batch=1) == 1 and cat.recode_clouds() == 0
        assert cat.generation() == gen  # no change-log entry: descriptors are untouched
        np.testing.assert_allclose(cat.get_cloud("old"), cloud, rtol=0, atol=PREPARED_STEP / 2)
        got = cat.metric_clouds_for([int_id])[int_id]
        np.testing.assert_allclose(got, metric, rtol=0, atol=METRIC_STEP_M / 2 + 1e-5)
    conn = sqlite3.connect(path)
    size = conn.execute("SELECT length(cloud) + length(metric) FROM clouds").fetchone()[0]
    conn.close()
    assert size < TARGET_BYTES - D * 4


def test_old_float32_rows_still_read_and_recode_postgres(pg_url: str, real_clouds) -> None:
    import psycopg

    from service.index.catalog.postgres import SCHEMA_VERSION, PgCatalog

    cloud, metric = real_clouds[0]
    cat = PgCatalog(pg_url, descriptor_dim=D)
    cat.put(id="old", descriptor=_desc(3), model_sha=SHA, cloud=cloud, metric_cloud=metric)
    cat.close()
    with psycopg.connect(pg_url, autocommit=True) as conn:  # as migration 3 left it
        conn.execute(
            "UPDATE clouds SET cloud = %s, metric = %s", (cloud.tobytes(), metric.tobytes())
        )
        conn.execute("UPDATE meta SET value = %s WHERE key = 'schema_version'", (str(3),))
    cat = PgCatalog(pg_url, descriptor_dim=D)
    try:
        assert cat.get_meta("schema_version") == str(SCHEMA_VERSION)
        int_id = cat.get("old").int_id
        np.testing.assert_array_equal(cat.get_cloud("old"), cloud)
        np.testing.assert_array_equal(cat.metric_clouds_for([int_id])[int_id], metric)
        assert cat.recode_clouds() == 1 and cat.recode_clouds() == 0
        np.testing.assert_allclose(cat.clouds_for([int_id])[int_id], cloud, atol=PREPARED_STEP)
        got = cat.metric_clouds_for([int_id])[int_id]
        np.testing.assert_allclose(got, metric, rtol=0, atol=METRIC_STEP_M / 2 + 1e-5)
    finally:
        cat.close()
    with psycopg.connect(pg_url) as conn:
        size = conn.execute("SELECT length(cloud) + length(metric) FROM clouds").fetchone()[0]
    assert size < TARGET_BYTES - D * 4


@pytest.mark.parametrize("damage", ["flip", "truncate", "version", "garbage"])
def test_a_damaged_blob_gives_a_clear_error(tmp_path: Path, real_clouds, damage: str) -> None:
    cloud, metric = real_clouds[0]
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.put(id="bad", descriptor=_desc(4), model_sha=SHA, cloud=cloud, metric_cloud=metric)
        cat.put(id="good", descriptor=_desc(5), model_sha=SHA, cloud=cloud, metric_cloud=metric)
        bad, good = cat.get("bad").int_id, cat.get("good").int_id
    conn = sqlite3.connect(path)
    blob = bytearray(
        conn.execute("SELECT cloud FROM clouds WHERE int_id = ?", (bad,)).fetchone()[0]
    )
    if damage == "flip":
        blob[len(blob) // 2] ^= 0xFF
    elif damage == "truncate":
        blob = blob[: len(blob) // 2]
    elif damage == "version":
        blob[3] = 99
    else:
        blob = bytearray(b"not a cloud at all")
    with conn:
        conn.execute("UPDATE clouds SET cloud = ? WHERE int_id = ?", (bytes(blob), bad))
    conn.close()
    expected = {
        "flip": "checksum",
        "truncate": "checksum",
        "version": "format version 99",
        "garbage": "neither in the cloud format nor raw float32",
    }[damage]
    with Catalog(path, descriptor_dim=D) as cat:
        with pytest.raises(CorruptCloud, match=expected) as info:
            cat.get_cloud("bad")
        assert "'bad'" in info.value.detail and info.value.status != 500
        with pytest.raises(CorruptCloud, match=expected):
            cat.clouds_for([bad, good])  # a reindex stops with the reason, not silently
        # verification reads leave the damaged one out (its metric blob needs the cloud)
        assert set(cat.metric_clouds_for([bad, good])) == {good}
        np.testing.assert_allclose(cat.get_cloud("good"), cloud, atol=PREPARED_STEP / 2)
        assert cat.recode_clouds() == 0  # left as it is


def test_a_damaged_metric_blob_is_left_out_of_verification(tmp_path: Path, real_clouds) -> None:
    cloud, metric = real_clouds[0]
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.put(id="m", descriptor=_desc(6), model_sha=SHA, cloud=cloud, metric_cloud=metric)
        int_id = cat.get("m").int_id
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE clouds SET metric = substr(metric, 1, 40)")
    conn.close()
    with Catalog(path, descriptor_dim=D) as cat:
        assert cat.metric_clouds_for([int_id]) == {}
        np.testing.assert_allclose(cat.get_cloud("m"), cloud, atol=PREPARED_STEP / 2)


def test_pcan_recode_clouds_rewrites_an_existing_store(tmp_path: Path, real_clouds) -> None:
    from typer.testing import CliRunner

    from service.cli import app as cli

    cloud, metric = real_clouds[2]
    path = tmp_path / "catalog.sqlite3"  # a data dir's catalog (map_index.CATALOG_FILE)
    with Catalog(path, descriptor_dim=D) as cat:
        for i in range(3):
            cat.put(id=f"k{i}", descriptor=_desc(7 + i), model_sha=SHA, cloud=cloud,
                    metric_cloud=metric)  # fmt: skip
    _legacy_rows_sqlite(path, cloud, metric)
    args = ["recode-clouds", "--data-dir", str(tmp_path), "--batch", "2"]
    out = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert out.exit_code == 0 and "recoded the clouds of 3 submaps" in out.output, out.output
    out = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert "recoded the clouds of 0 submaps" in out.output
    with Catalog(path, descriptor_dim=D) as cat:
        ids = cat.int_ids_where(Filters())
        got = cat.metric_clouds_for(ids.tolist())
        assert len(got) == 3
        for m in got.values():
            np.testing.assert_allclose(m, metric, rtol=0, atol=METRIC_STEP_M / 2 + 1e-5)
    conn = sqlite3.connect(path)
    sizes = [r[0] for r in conn.execute("SELECT length(cloud) + length(metric) FROM clouds")]
    conn.close()
    assert max(sizes) < TARGET_BYTES - D * 4


# --- header damage, old version-1 blobs, raw rows that begin like a header (review fixes) -------
HEAD = 24  # magic, version, kind, planes, reserved, points, step (offset 12), CRC (offset 20)
PREDICTOR = 48  # a metric blob's 6 int64 after the header


def _as_version_1(blob: bytes, metric: bool = False) -> bytearray:
    """``blob`` as the first release wrote it: version 1, the CRC over the payload only."""
    import struct
    import zlib

    b = bytearray(blob)
    b[3] = 1
    struct.pack_into("<I", b, 20, zlib.crc32(bytes(b[HEAD + (PREDICTOR if metric else 0) :])))
    return b


@pytest.mark.parametrize("version", [2, 1])
@pytest.mark.parametrize(
    "damage", ["step", "metric step", "reserved", "predictor", "metric offset", "step nan"]
)
def test_header_damage_is_caught_not_decoded_to_wrong_values(
    real_clouds, damage: str, version: int
) -> None:
    import struct

    cloud, metric = real_clouds[0]
    n = len(cloud)
    blob_c, blob_m = bytearray(encode_cloud(cloud)), bytearray(encode_metric(metric, cloud))
    if version == 1:
        blob_c, blob_m = _as_version_1(blob_c), _as_version_1(blob_m, metric=True)
    if damage == "step":
        struct.pack_into("<d", blob_c, 12, 1e40)
    elif damage == "step nan":
        struct.pack_into("<d", blob_c, 12, float("nan"))
    elif damage == "metric step":
        struct.pack_into("<d", blob_m, 12, 1e40)
    elif damage == "reserved":
        blob_c[6] = 7
    elif damage == "predictor":
        blob_m[HEAD + 3] ^= 0x10  # a multiplier
    else:  # an offset of 2^59 grid steps: in the old range check, a value of ~1e15 m
        struct.pack_into("<q", blob_m, HEAD + 24, 1 << 59)
    if version == 1 and damage == "predictor":  # v1's CRC did not cover it; the values can
        got = decode_metric(bytes(blob_m), n, bytes(blob_c))  # only be checked for range
        assert np.isfinite(got).all()
        return
    with pytest.raises(CorruptCloud):
        decode_metric(bytes(blob_m), n, bytes(blob_c))
    if damage in ("step", "step nan", "reserved"):
        with pytest.raises(CorruptCloud):
            decode_cloud(bytes(blob_c), n)


def test_version_1_blobs_still_read(real_clouds) -> None:
    cloud, metric = real_clouds[1]
    blob_c, blob_m = encode_cloud(cloud), encode_metric(metric, cloud)
    old_c, old_m = bytes(_as_version_1(blob_c)), bytes(_as_version_1(blob_m, metric=True))
    n = len(cloud)
    np.testing.assert_array_equal(decode_cloud(old_c, n), decode_cloud(blob_c, n))
    np.testing.assert_array_equal(decode_metric(old_m, n, old_c), decode_metric(blob_m, n, blob_c))


def _starts_like_a_header(cloud: np.ndarray, version_byte: int) -> np.ndarray:
    """A raw float32 cloud whose first float's bytes are b"PCQ" + ``version_byte`` (and, with
    version byte 2, whose next float's first byte is a valid kind)."""
    out = np.array(cloud, dtype=np.float32)
    out[0, 0] = np.frombuffer(b"PCQ" + bytes([version_byte]), "<f4")[0]
    if version_byte == 2:
        out[0, 1] = np.frombuffer(b"\x01" + out[0, 1].tobytes()[1:], "<f4")[0]
    assert out.tobytes()[:3] == b"PCQ" and np.isfinite(out).all()
    return out


@pytest.mark.parametrize("version_byte", [0x3F, 0xBF, 2])
def test_a_raw_row_that_begins_with_the_magic_still_reads_and_recodes(
    tmp_path: Path, real_clouds, version_byte: int
) -> None:
    cloud, metric = real_clouds[0]
    raw = _starts_like_a_header(cloud, version_byte)
    np.testing.assert_array_equal(decode_cloud(raw.tobytes(), len(raw)), raw)
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.put(id="old", descriptor=_desc(11), model_sha=SHA, cloud=raw, metric_cloud=metric)
    _legacy_rows_sqlite(path, raw, metric)
    with Catalog(path, descriptor_dim=D) as cat:
        np.testing.assert_array_equal(cat.get_cloud("old"), raw)
        assert cat.recode_clouds() == 1 and cat.recode_clouds() == 0  # not skipped as encoded
        np.testing.assert_allclose(cat.get_cloud("old"), raw, rtol=0, atol=PREPARED_STEP / 2)


def test_a_damaged_cloud_is_named_by_its_public_id_and_map(tmp_path: Path, real_clouds) -> None:
    cloud, metric = real_clouds[0]
    path = tmp_path / "c.sqlite3"
    with Catalog(path, descriptor_dim=D) as cat:
        cat.create_map("city", "")
        cat.put(id="ok", descriptor=_desc(12), model_sha=SHA, cloud=cloud, metric_cloud=metric)
        cat.put(id="broken", map="city", descriptor=_desc(13), model_sha=SHA, cloud=cloud,
                metric_cloud=metric)  # fmt: skip
        bad, good = cat.get("broken").int_id, cat.get("ok").int_id
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE clouds SET metric = substr(metric, 1, 80) WHERE int_id = ?", (bad,))
        conn.execute("UPDATE clouds SET cloud = substr(cloud, 1, 60) WHERE int_id = ?", (bad,))
    conn.close()
    with Catalog(path, descriptor_dim=D) as cat:
        with pytest.raises(CorruptCloud) as info:
            cat.clouds_for([good, bad])
        assert "submap 'broken' (map 'city')" in info.value.detail, info.value.detail
        assert "int_id" not in info.value.detail
        damaged: list[int] = []
        assert set(cat.metric_clouds_for([good, bad], damaged=damaged)) == {good}
        assert damaged == [bad]
        with pytest.raises(CorruptCloud, match="submap 'broken'"):
            cat.get_metric_cloud("broken")  # the strict read: not left out
        assert cat.get_metric_cloud("ok").shape == cloud.shape


def test_pcan_recode_clouds_on_what_is_not_a_catalog_gives_one_line(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from service.cli import app as cli

    (tmp_path / "catalog.sqlite3").write_bytes(b"this is not a database" * 100)
    out = CliRunner().invoke(cli, ["recode-clouds", "--data-dir", str(tmp_path)])
    assert out.exit_code == 1, out.output
    assert "pcan recode-clouds: cannot read" in out.output and "Traceback" not in out.output
    other = tmp_path / "other"
    other.mkdir()
    conn = sqlite3.connect(other / "catalog.sqlite3")
    conn.execute("CREATE TABLE t (x)")
    conn.close()
    out = CliRunner().invoke(cli, ["recode-clouds", "--data-dir", str(other)])
    assert out.exit_code == 1 and "not a pcan catalog" in out.output, out.output


def test_pcan_recode_clouds_with_an_unreachable_database_gives_one_line(
    tmp_path: Path, monkeypatch
) -> None:
    from typer.testing import CliRunner

    from service.cli import app as cli

    monkeypatch.setenv("PCAN_CATALOG__URL", "postgresql://pcan:secret@127.0.0.1:1/pcan")
    out = CliRunner().invoke(cli, ["recode-clouds", "--data-dir", str(tmp_path)])
    assert out.exit_code == 1, out.output
    assert "pcan recode-clouds: cannot read the PostgreSQL catalog" in out.output
    assert "secret" not in out.output and "Traceback" not in out.output
