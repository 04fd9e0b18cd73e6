"""`pcan migrate`: copy a local map (SQLite catalog + faiss data dir) into a catalog URL + Milvus.

Every map and submap of the source is written through the target's ``MilvusMapIndex`` (so the
target catalog validates it and Milvus mirrors it from the change log), in batches; a submap
already in the target with the same descriptor, map and metadata is skipped, so a re-run (after an
interruption, or to pick up source changes) copies only what is missing or changed. Then it
verifies: per-map counts equal, Milvus holds one vector per target submap, and for a seeded
sample of submaps the target catalog's descriptor has the source's exact bytes and the vector in
Milvus has cosine 1 (1e-6) to the source's faiss vector. ``created_at`` / ``updated_at`` are the
target's (the copy's time).
"""

from __future__ import annotations

import json
import logging
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import typer

log = logging.getLogger(__name__)

BATCH = 200
COSINE_TOL = 1e-6


@dataclass
class MigrateReport:
    """What a migration copied and what its verification found."""

    maps: dict[str, int] = field(default_factory=dict)  # source count per map
    copied: int = 0
    skipped: int = 0
    target_count: int = 0
    milvus_count: int = 0
    sampled: int = 0
    cosine_min: float = 1.0
    problems: list[str] = field(default_factory=list)
    # submaps copied without their metric cloud: its stored blob could not be decoded (damaged)
    dropped_metric: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def source_dim(catalog_path: Path, default: int) -> int:
    """Descriptor length of a SQLite catalog (``default`` when it holds no submap)."""
    conn = sqlite3.connect(f"file:{catalog_path}?mode=ro", uri=True)
    try:
        row = conn.execute("SELECT length(descriptor) FROM submaps LIMIT 1").fetchone()
    finally:
        conn.close()
    return default if row is None else int(row[0]) // 4


def _item(rec: Any, cloud: Any, metric: Any) -> Any:
    """The write that copies record ``rec`` (with its clouds) into the target map index."""
    from service.index.catalog import META_FIELDS, SubmapIn, SubmapWrite

    meta = SubmapIn.model_validate({name: getattr(rec, name) for name in META_FIELDS})
    return SubmapWrite(
        meta, rec.descriptor, rec.model_sha, cloud, metric if cloud is not None else None
    )


def _metric_clouds(src: Any, recs: dict[int, Any], report: MigrateReport) -> dict[int, Any]:
    """The metric clouds of ``recs`` in ``src``; a damaged one is left out and its submap's id
    added to ``report.dropped_metric`` (copied without it, and said so)."""
    damaged: list[int] = []
    metric = src.metric_clouds_for(list(recs), damaged=damaged)
    report.dropped_metric.extend(recs[i].id for i in damaged if i in recs)
    return metric


def _same(a: Any, b: Any) -> bool:
    """Whether two records carry the same submap (descriptor bytes, map, metadata)."""
    from service.index.catalog import META_FIELDS

    keys = (*(k for k in META_FIELDS if k != "id"), "has_cloud")  # found by id
    return all(getattr(a, k) == getattr(b, k) for k in keys) and (
        np.asarray(a.descriptor).tobytes() == np.asarray(b.descriptor).tobytes()
    )


def migrate(
    source: Any,
    target: Any,
    *,
    batch: int = BATCH,
    sample: int = 100,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> MigrateReport:
    """Copy every map and submap of ``source`` (an open MapIndex) into ``target`` (an open
    MilvusMapIndex), then verify counts and a sample of descriptors."""
    from service.index.catalog import Filters

    report = MigrateReport()
    src, dst = source, target
    # 1. maps (the default map exists everywhere)
    for m in src.maps():
        report.maps[m["name"]] = int(m["count"])
        if not dst.has_map(m["name"]):
            dst.create_map(m["name"], m["description"], m.get("frame") or "unspecified")
    # 2. submaps, in batches of ascending int id; unchanged ones are skipped
    ids = src.int_ids_where(Filters())
    done = 0
    for start in range(0, len(ids), batch):
        chunk = ids[start : start + batch]
        recs = src.get_by_int_ids(chunk, with_descriptor=True)
        clouds = src.clouds_for(list(recs))
        metric = _metric_clouds(src, recs, report)
        wanted = [r.id for r in recs.values()]
        present = {r.id: r for r in _records_by_id(dst, wanted)}
        todo = []
        for int_id, rec in recs.items():
            old = present.get(rec.id)
            if old is not None and _same(old, rec):
                report.skipped += 1
                continue
            todo.append(_item(rec, clouds.get(int_id), metric.get(int_id)))
        if todo:
            target.add_many(todo, upsert=True)
            report.copied += len(todo)
        done += len(chunk)
        if progress is not None:
            progress(done, len(ids))
    target.sync()
    # 3. verify: counts per map, one Milvus vector per target submap, a sample of descriptors
    for name, n in report.maps.items():
        got = dst.count_where(Filters(map=name))
        if got != n:
            report.problems.append(f"map {name!r}: {n} submaps in the source, {got} in the target")
    store = target.vector_store()
    report.target_count = dst.count()
    report.milvus_count = store.refresh_count()
    if report.milvus_count != report.target_count:
        report.problems.append(
            f"Milvus holds {report.milvus_count} vectors, the target catalog {report.target_count}"
        )
    rng = np.random.default_rng(seed)
    picks = ids if len(ids) <= sample else np.sort(rng.choice(ids, size=sample, replace=False))
    src_recs = src.get_by_int_ids(picks, with_descriptor=True)
    dst_recs = {r.id: r for r in _records_by_id(dst, [r.id for r in src_recs.values()])}
    vectors = store.reconstruct([r.int_id for r in dst_recs.values()])
    src_vectors = _source_vectors(source, list(src_recs))
    for int_id, rec in src_recs.items():
        twin = dst_recs.get(rec.id)
        if twin is None:
            report.problems.append(f"submap {rec.id!r} is missing from the target")
            continue
        if np.asarray(twin.descriptor).tobytes() != np.asarray(rec.descriptor).tobytes():
            report.problems.append(f"submap {rec.id!r}: the target's descriptor bytes differ")
        vec = vectors.get(twin.int_id)
        if vec is None:
            report.problems.append(f"submap {rec.id!r} has no vector in Milvus")
            continue
        ref = src_vectors.get(int_id, np.asarray(rec.descriptor, np.float64))
        cos = float(np.dot(vec, ref) / (np.linalg.norm(vec) * np.linalg.norm(ref)))
        report.cosine_min = min(report.cosine_min, cos)
        if cos < 1 - COSINE_TOL:
            report.problems.append(f"submap {rec.id!r}: Milvus vector cosine {cos:.7f} to source")
        report.sampled += 1
    return report


def _records_by_id(index: Any, ids: list[str]) -> list[Any]:
    """Records (with descriptors) of the ids that exist in ``index`` (a MapIndex)."""
    present = index.existing(ids)
    return [index.get(i, with_descriptor=True) for i in ids if i in present]


def _source_vectors(source: Any, int_ids: list[int]) -> dict[int, np.ndarray]:
    """The source faiss store's vectors of these ids (those it holds)."""
    store = source.vector_store()
    held = set(store.ids().tolist())
    keep = [i for i in int_ids if i in held]
    if not keep:
        return {}
    vecs = store.reconstruct(np.asarray(keep, dtype=np.int64))
    return {i: v.astype(np.float64) for i, v in zip(keep, vecs, strict=True)}


def migrate_cmd(
    source_dir: Path = typer.Option(
        ..., "--from", help="Source data dir: catalog.sqlite3 + the faiss checkpoint."
    ),
    to_milvus: str = typer.Option(
        ..., "--to-milvus", help="Target Milvus: http://host:19530, or a Milvus Lite .db file."
    ),
    to_catalog: str = typer.Option(
        "",
        "--to-catalog",
        help="Target catalog: postgresql://... (empty: SQLite in --to-dir).",
    ),
    to_dir: Path = typer.Option(
        Path("data/migrated"), "--to-dir", help="Target data dir (SQLite catalog, lock)."
    ),
    prefix: str | None = typer.Option(None, help="Milvus collection prefix (settings')."),
    milvus_index: str | None = typer.Option(None, help="Milvus index type (settings')."),
    index_params: str | None = typer.Option(None, help="Index build parameters, JSON."),
    search_params: str | None = typer.Option(None, help="Search parameters, JSON."),
    batch: int = typer.Option(BATCH, min=1, help="Submaps per target transaction."),
    sample: int = typer.Option(100, min=1, help="Submaps whose descriptors are compared."),
) -> None:
    """Copy a local map into PostgreSQL (or SQLite) + Milvus and verify it; safe to re-run."""
    from tqdm import tqdm

    from service.errors import PcanError
    from service.index.lock import DataDirLock
    from service.index.map_index import CATALOG_FILE
    from service.settings import IndexSettings, Settings

    settings = Settings()
    catalog_path = source_dir / CATALOG_FILE
    if not catalog_path.is_file():
        _fail(f"{source_dir} holds no {CATALOG_FILE}: not a map data dir")
    if to_catalog and not to_catalog.startswith(("postgresql://", "postgres://")):
        _fail(f"--to-catalog must be a postgresql:// URL or empty, got {to_catalog!r}")
    if not to_catalog and to_dir.resolve() == source_dir.resolve():
        _fail("--to-dir must differ from --from when the target catalog is SQLite")
    try:
        target_settings = IndexSettings(
            **{
                **settings.index.model_dump(),
                "milvus_uri": to_milvus,
                **({"milvus_collection_prefix": prefix} if prefix else {}),
                **({"milvus_index": milvus_index} if milvus_index else {}),
                **({"milvus_index_params": json.loads(index_params)} if index_params else {}),
                **({"milvus_search_params": json.loads(search_params)} if search_params else {}),
            }
        )
    except ValueError as exc:  # pydantic's ValidationError and json's JSONDecodeError
        _fail(f"bad Milvus option: {exc}")
    locks = []
    source = target = None
    try:
        locks.append(DataDirLock(source_dir, "pcan migrate").acquire())
        locks.append(DataDirLock(to_dir, "pcan migrate").acquire())
        dim = source_dim(catalog_path, default=256)
        sha = _source_model(source_dir, dim)
        source, target = _open_indexes(
            settings, source_dir, to_dir, to_catalog, target_settings, sha, dim
        )
        bar = tqdm(desc="migrate", unit="submap")

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

        report = migrate(source, target, batch=batch, sample=sample, progress=progress)
        bar.close()
    except PcanError as exc:
        _fail(f"{exc.title}: {exc.detail}")
    finally:
        for idx in (target, source):
            if idx is not None:
                idx.close()
        for lock in reversed(locks):
            lock.release()
    _print_report(report)


def _fail(msg: str, code: int = 2) -> NoReturn:
    typer.echo(f"pcan migrate: {msg}", err=True)
    raise typer.Exit(code)


def _source_model(source_dir: Path, dim: int) -> str:
    """The one model sha the source's descriptors come from ("empty-map" when it holds none);
    a source mixing models is refused (reindex it first)."""
    from service.index.map_index import MapIndex

    probe = MapIndex(source_dir, model_sha="probe", dim=dim)
    shas = probe.model_shas()
    probe.close()
    if len(shas) > 1:
        shown = ", ".join(f"{s[:12]} ({n})" for s, n in sorted(shas.items()))
        _fail(f"the source mixes descriptors of several models ({shown}): reindex first")
    return next(iter(shas), "empty-map")


def _open_indexes(settings, source_dir, to_dir, to_catalog, target_index, sha, dim):
    """(source, target), both through the factory: the source as a local faiss map, the target
    as Milvus (and PostgreSQL with --to-catalog), one process writing it (no polling)."""
    from service.factory import get_index

    source_cfg = settings.model_copy(
        update={
            "index": settings.index.model_copy(update={"data_dir": source_dir, "backend": "faiss"}),
            "catalog": settings.catalog.model_copy(update={"url": ""}),
        }
    )
    source = get_index(source_cfg, model_sha=sha, dim=dim)
    target_cfg = settings.model_copy(
        update={
            "index": target_index.model_copy(update={"data_dir": to_dir, "backend": "milvus"}),
            "catalog": settings.catalog.model_copy(update={"url": to_catalog or "", "poll_s": 0}),
        }
    )
    try:
        return source, get_index(target_cfg, model_sha=sha, dim=dim)
    except BaseException:
        source.close()
        raise


def _print_report(report: MigrateReport) -> None:
    total = sum(report.maps.values())
    typer.echo(
        f"migrated {total} submaps in {len(report.maps)} maps: {report.copied} copied, "
        f"{report.skipped} already there; target catalog {report.target_count}, Milvus "
        f"{report.milvus_count}; {report.sampled} sampled descriptors: exact bytes, "
        f"cosine min {report.cosine_min:.7f}"
    )
    if report.dropped_metric:
        shown = ", ".join(repr(i) for i in report.dropped_metric[:20])
        more = len(report.dropped_metric) - 20
        typer.echo(
            f"warning: {len(report.dropped_metric)} submaps copied without their metric cloud "
            f"(its stored blob in the source is damaged; verification cannot use them until "
            f"ingested again): {shown}{f' and {more} more' if more > 0 else ''}",
            err=True,
        )
    if not report.ok:
        for problem in report.problems[:20]:
            typer.echo(f"verification: {problem}", err=True)
        _fail(f"verification failed ({len(report.problems)} problems)", code=1)


def register(app: typer.Typer) -> None:
    """Add these commands to ``pcan``."""
    app.command("migrate")(migrate_cmd)
