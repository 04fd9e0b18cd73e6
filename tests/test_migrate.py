"""`pcan migrate`: a local map (SQLite + faiss) into SQLite or PostgreSQL + Milvus Lite, verified,
idempotent on re-run, with clear errors. Real engines throughout (no mocks)."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from service.cli import app as cli
from service.index.catalog import Filters
from service.index.catalog.clouds import PREPARED_STEP
from service.index.map_index import MapIndex
from service.index.milvus_index import MilvusMapIndex

D = 256  # the migrate command reads the dimension from the source's descriptors
SHA = "d" * 64
_prefixes = itertools.count()


@pytest.fixture(scope="module")
def lite(tmp_path_factory) -> str:
    return str(tmp_path_factory.mktemp("milvus") / "migrate.db")


@pytest.fixture
def prefix() -> str:
    return f"mig{next(_prefixes)}"


def make_source(path: Path, n: int = 150) -> list[dict]:
    """A local map: two maps, clouds on some submaps, a checkpoint and changes after it."""
    rng = np.random.default_rng(0)
    idx = MapIndex(path, model_sha=SHA, dim=D, checkpoint_every=40)
    idx.open()
    idx.catalog.create_map("oxford", "the second city")
    items = []
    for i in range(n):
        desc = rng.normal(size=D).astype(np.float32)  # not unit length: bytes must survive
        item = {
            "id": f"m{i:04d}",
            "descriptor": desc,
            "northing": float(rng.uniform(0, 500)),
            "easting": float(rng.uniform(0, 500)),
            "run": f"run{i % 4}",
            "timestamp": f"2025-0{1 + i % 9}-01",
            "tags": {"weather": "rain" if i % 2 else "sun"},
            "map": "oxford" if i % 3 == 0 else "default",
        }
        if i % 5 == 0:
            item["cloud"] = rng.uniform(-1, 1, size=(64, 3)).astype(np.float32)
            item["metric_cloud"] = item["cloud"] * 20
        items.append(item)
    idx.add_many(items[:100])
    for it in items[100:]:
        idx.add(**it)
    gone = items[7 % n]["id"]
    idx.delete(gone)
    idx.close()
    return [it for it in items if it["id"] != gone]


def run(*args: str):
    return CliRunner().invoke(cli, ["migrate", *args], catch_exceptions=False)


def open_target(to_dir: Path, lite: str, prefix: str, **kw) -> MilvusMapIndex:
    idx = MilvusMapIndex(to_dir, model_sha=SHA, dim=D, uri=lite, prefix=prefix, poll_s=0, **kw)
    idx.open()
    return idx


def check_target(target: MilvusMapIndex, items: list[dict]) -> None:
    assert target.count() == len(items) == target.size
    assert target.catalog.count_where(Filters(map="oxford")) == sum(
        it["map"] == "oxford" for it in items
    )
    for it in items[::17]:
        rec = target.get(it["id"], with_descriptor=True)
        assert rec.descriptor.tobytes() == it["descriptor"].tobytes()
        assert (rec.map, rec.run, rec.tags) == (it["map"], it["run"], it["tags"])
        got = target.search(it["descriptor"], 1, where=Filters(map=it["map"]))[0]
        assert got[0][0].id == it["id"] and got[0][1] < 1e-3
        if "cloud" in it:
            got = target.get_cloud(it["id"])  # within the stored grid (clouds.PREPARED_STEP)
            np.testing.assert_allclose(got, it["cloud"], rtol=0, atol=PREPARED_STEP / 2)
            assert target.metric_clouds_for([rec.int_id])[rec.int_id].shape == (64, 3)
    assert target.catalog.describe_map("oxford")["description"] == "the second city"


def test_sqlite_to_sqlite_plus_milvus_verified_and_idempotent(tmp_path, lite, prefix) -> None:
    items = make_source(tmp_path / "src")
    args = ["--from", str(tmp_path / "src"), "--to-milvus", lite, "--to-dir", str(tmp_path / "dst")]
    out = run(*args, "--prefix", prefix, "--sample", "50")
    assert out.exit_code == 0, out.output
    assert f"migrated {len(items)} submaps in 2 maps: {len(items)} copied, 0 already there" in (
        out.output
    )
    assert "50 sampled descriptors: exact bytes, cosine min 1.0000000" in out.output
    # a re-run copies nothing
    again = run(*args, "--prefix", prefix)
    assert again.exit_code == 0, again.output
    assert f"0 copied, {len(items)} already there" in again.output
    # a source change since is picked up: one upserted submap, one new one
    src = MapIndex(tmp_path / "src", model_sha=SHA, dim=D)
    src.open()
    changed = dict(items[3], run="moved")
    src.add(**changed, upsert=True)
    new = dict(items[4], id="fresh")
    src.add(**new)
    src.close()
    third = run(*args, "--prefix", prefix)
    assert third.exit_code == 0, third.output
    assert f"2 copied, {len(items) - 1} already there" in third.output
    target = open_target(tmp_path / "dst", lite, prefix)
    try:
        assert target.opened_from == "milvus"
        check_target(target, [changed if it["id"] == changed["id"] else it for it in items] + [new])
        assert target.get(changed["id"]).run == "moved"
    finally:
        target.close()


def test_sqlite_to_postgres_plus_milvus(tmp_path, lite, prefix, pg_url) -> None:
    items = make_source(tmp_path / "src", n=80)
    out = run(
        "--from",
        str(tmp_path / "src"),
        "--to-catalog",
        pg_url,
        "--to-milvus",
        lite,
        "--to-dir",
        str(tmp_path / "lock"),
        "--prefix",
        prefix,
        "--milvus-index",
        "IVF_FLAT",
        "--index-params",
        '{"nlist": 4}',
        "--search-params",
        '{"nprobe": 4}',
    )
    assert out.exit_code == 0, out.output
    assert f"target catalog {len(items)}, Milvus {len(items)}" in out.output
    target = open_target(
        tmp_path / "lock",
        lite,
        prefix,
        catalog_url=pg_url,
        index_type="IVF_FLAT",
        index_params={"nlist": 4},
        search_params={"nprobe": 4},
    )
    try:
        assert target.stats()["catalog"] == "postgresql" and target.opened_from == "milvus"
        check_target(target, items)
    finally:
        target.close()


def test_clear_errors(tmp_path, lite, prefix) -> None:
    missing = run("--from", str(tmp_path / "nowhere"), "--to-milvus", lite)
    assert missing.exit_code == 2 and "holds no catalog.sqlite3" in missing.output
    make_source(tmp_path / "src", n=10)
    base = ["--from", str(tmp_path / "src"), "--to-dir", str(tmp_path / "dst")]
    bad_uri = run(*base, "--to-milvus", "milvus.sqlite")
    assert bad_uri.exit_code == 2 and "milvus_uri must be" in bad_uri.output
    bad_json = run(*base, "--to-milvus", lite, "--index-params", "{nlist: 4}")
    assert bad_json.exit_code == 2 and "bad Milvus option" in bad_json.output
    bad_catalog = run(*base, "--to-milvus", lite, "--to-catalog", "mysql://x")
    assert bad_catalog.exit_code == 2 and "postgresql://" in bad_catalog.output
    same = run(
        "--from", str(tmp_path / "src"), "--to-dir", str(tmp_path / "src"), "--to-milvus", lite
    )
    assert same.exit_code == 2 and "must differ" in same.output
    down = run(*base, "--to-milvus", "http://127.0.0.1:1", "--prefix", prefix)
    assert down.exit_code == 2 and "Vector store unavailable" in down.output
    assert "127.0.0.1:1" in down.output
    # a source held by a live service is refused (the data-dir lock)
    from service.index.lock import DataDirLock

    with DataDirLock(tmp_path / "src", "pcan serve"):
        busy = run(*base, "--to-milvus", lite, "--prefix", prefix)
    assert busy.exit_code == 2 and "pcan serve" in busy.output
    # nothing was written to a target by any of these
    assert not (tmp_path / "dst" / "catalog.sqlite3").exists()


def test_a_source_of_two_models_is_refused(tmp_path, lite, prefix) -> None:
    make_source(tmp_path / "src", n=5)
    other = MapIndex(tmp_path / "src", model_sha="e" * 64, dim=D)
    other.catalog.put(descriptor=np.ones(D, np.float32), model_sha="e" * 64, id="other")
    other.close()
    out = run("--from", str(tmp_path / "src"), "--to-milvus", lite, "--to-dir", str(tmp_path / "d"))
    assert out.exit_code == 2 and "several models" in out.output and "reindex" in out.output


def test_verification_reports_what_does_not_match(tmp_path, lite, prefix) -> None:
    from service.commands.migrate import migrate

    items = make_source(tmp_path / "src", n=30)
    source = MapIndex(tmp_path / "src", model_sha=SHA, dim=D)
    source.open()
    target = open_target(tmp_path / "dst", lite, prefix)
    try:
        report = migrate(source, target, batch=7, sample=30)
        assert report.ok and report.copied == len(items) and report.sampled == len(items)
        # a vector lost from Milvus behind the catalog's back, and a descriptor changed there
        lost = target.get(items[0]["id"])
        target._store.remove([lost.int_id])
        twin = target.get(items[1]["id"], with_descriptor=True)
        row = target._store._row(twin)
        row["vector"] = -row["vector"]
        target._store._client.upsert(target._store.collection(twin.map), [row])
        report = migrate(source, target, sample=30)
        assert report.copied == 0 and not report.ok
        text = "\n".join(report.problems)
        assert f"Milvus holds {len(items) - 1} vectors, the target catalog {len(items)}" in text
        assert f"submap {items[0]['id']!r} has no vector in Milvus" in text
        assert f"submap {items[1]['id']!r}: Milvus vector cosine -1.0000000" in text
    finally:
        target.close()
        source.close()


def test_a_damaged_metric_cloud_is_reported_not_dropped_silently(tmp_path, lite, prefix) -> None:
    import sqlite3

    items = make_source(tmp_path / "src", n=30)
    db = sqlite3.connect(tmp_path / "src" / "catalog.sqlite3")
    with db:
        db.execute(
            "UPDATE clouds SET metric = substr(metric, 1, 90) WHERE int_id ="
            " (SELECT int_id FROM submaps WHERE id = 'm0005')"
        )
    db.close()
    args = ["--from", str(tmp_path / "src"), "--to-milvus", lite, "--to-dir", str(tmp_path / "dst")]
    out = run(*args, "--prefix", prefix)
    assert out.exit_code == 0, out.output
    assert f"{len(items)} copied" in out.output
    assert "1 submaps copied without their metric cloud" in out.output, out.output
    assert "'m0005'" in out.output
    target = open_target(tmp_path / "dst", lite, prefix)
    try:
        rec = target.get("m0005")
        assert rec.has_cloud and target.metric_clouds_for([rec.int_id]) == {}
    finally:
        target.close()
