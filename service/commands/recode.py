"""`pcan recode-clouds`: rewrite the clouds a catalog holds as raw float32 (written before the
cloud format, ``service/index/catalog/clouds.py``) in the current format, in place.

Descriptors, records and the change log are untouched (no index rebuilds, no replica replays);
every cloud then reads back within the format's grid. Batches commit one by one, so an
interrupted run resumes where it stopped. On a SQLite data dir it takes the data dir's lock (the
service stopped, as for ``pcan reindex``); on a PostgreSQL catalog it may run beside serving
replicas only when every one of them runs this release (an older one cannot read what it writes:
``service/docs/operations.md``, Stored clouds). A catalog that cannot be reached or is not a pcan
catalog: one line on stderr, exit 1.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import typer


def _db_errors(url: str | None) -> tuple[type[BaseException], ...]:
    """The driver errors of a catalog that cannot be reached or is not a pcan catalog."""
    if not url:
        return (sqlite3.Error,)
    import psycopg

    return (psycopg.Error, sqlite3.Error)


def recode_clouds(
    data_dir: Path | None = typer.Option(None, help="Map data dir (default from settings)."),
    batch: int = typer.Option(200, min=1, help="Rows per transaction."),
) -> None:
    """Rewrite raw float32 clouds (catalogs written before schema 5 / migration 4) compressed."""
    from service.errors import PcanError
    from service.index.lock import DataDirBusy, DataDirLock
    from service.index.map_index import CATALOG_FILE
    from service.settings import Settings

    settings = Settings()
    if data_dir is not None:
        settings.index.data_dir = data_dir
    url = settings.catalog.url
    lock = None
    where = "the PostgreSQL catalog" if url else str(settings.index.data_dir / CATALOG_FILE)
    try:
        if url:
            import psycopg

            from service.index.catalog.postgres import PgCatalog

            with psycopg.connect(url, connect_timeout=5) as conn:
                row = conn.execute("SELECT value FROM meta WHERE key = 'descriptor_dim'").fetchone()
            catalog = PgCatalog(url, descriptor_dim=256 if row is None else int(row[0]))
        else:
            from service.commands.migrate import source_dim
            from service.index.catalog import Catalog

            path = settings.index.data_dir / CATALOG_FILE
            if not path.is_file():
                typer.echo(f"pcan recode-clouds: {path} does not exist", err=True)
                raise typer.Exit(2)
            lock = DataDirLock(settings.index.data_dir, "pcan recode-clouds").acquire()
            catalog = Catalog(path, descriptor_dim=source_dim(path, default=256))
        try:
            done = catalog.recode_clouds(batch=batch)
        finally:
            catalog.close()
    except (DataDirBusy, PcanError) as exc:
        typer.echo(f"pcan recode-clouds: {exc.detail}", err=True)
        raise typer.Exit(2) from None
    except _db_errors(url) as exc:  # unreachable, or not a pcan catalog: one line, no traceback
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        typer.echo(
            f"pcan recode-clouds: cannot read {where} (unreachable, or not a pcan catalog): "
            f"{reason}",
            err=True,
        )
        raise typer.Exit(1) from None
    finally:
        if lock is not None:
            lock.release()
    typer.echo(f"recoded the clouds of {done} submaps")


def register(app: typer.Typer) -> None:
    """Add this command to ``pcan``."""
    app.command("recode-clouds")(recode_clouds)
