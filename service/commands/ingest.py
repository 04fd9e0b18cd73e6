"""`pcan ingest FOLDER --url ...`: load a run folder into a running service over its HTTP API.

Ids are deterministic (``RUN_TIMESTAMP`` or ``RUN_INDEX``), so an interrupted ingest resumes by
running the same command again: submaps already stored answer 409 and count as done, and a
state file next to the CSV skips them without a request.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

import typer

from service.errors import PcanError
from service.layout import read_run

_SAFE = re.compile(r"[^A-Za-z0-9._:-]")


@dataclass
class Row:
    """One submap to ingest."""

    id: str
    path: Path
    northing: float | None
    easting: float | None
    run: str | None
    timestamp: str | None
    format: str | None = None  # the layout's own format, when it has one


def find_rows(folder: Path, *, run: str | None = None, split: str = "eval"):
    """(csv_path, [Row]) of a run folder or CSV (``service.layout.read_run``); ids RUN_KEY."""
    table = read_run(folder, split=split)
    if table.missing:
        raise FileNotFoundError(
            f"{len(table.missing)} cloud files listed in {table.csv} are missing, "
            f"e.g. {table.missing[0].file}"
        )
    csv_path = Path(table.csv)
    rows = []
    for r in table.rows:
        run_name = run or r.run or csv_path.parent.name
        rows.append(
            Row(
                id=_SAFE.sub("-", f"{run_name}_{r.key}")[:128],
                path=Path(r.file),
                northing=r.northing,
                easting=r.easting,
                run=run_name,
                timestamp=r.timestamp,
                format=r.format,
            )
        )
    return csv_path, rows


def _state_path(csv_path: Path, url: str) -> Path:
    import hashlib

    tag = hashlib.sha1(f"{csv_path.resolve()}|{url}".encode()).hexdigest()[:10]
    return Path.home() / ".cache" / "pcan" / f"ingest-{tag}.json"


def register(app: typer.Typer) -> None:
    @app.command("ingest")
    def ingest(
        folder: Path = typer.Argument(
            ..., help="A run folder (PointNetVLAD layout) or a CSV file."
        ),
        url: str = typer.Option("http://127.0.0.1:8000", help="Base URL of the service."),
        key: str = typer.Option(
            None, envvar="PCAN_API_KEY", help="Write API key (or $PCAN_API_KEY)."
        ),
        run: str = typer.Option(
            None, help="Run name (default: the folder name or the CSV's run column)."
        ),
        split: str = typer.Option(
            "eval", help="PointNetVLAD split: eval (pointcloud_20m) or train."
        ),
        fmt: str = typer.Option(None, "--format", help="Cloud format (default: from the files)."),
        prepared: bool = typer.Option(
            None, help="Files are prepared 4096-point submaps (default: detect)."
        ),
        upsert: bool = typer.Option(
            False, help="Replace submaps that exist (PUT) instead of skipping."
        ),
        limit: int = typer.Option(None, help="Ingest at most this many rows."),
        retries: int = typer.Option(5, help="Retries per submap on connection errors / 503."),
        timeout: float = typer.Option(60.0, help="Seconds per request."),
    ) -> None:
        """Ingest every submap of a run, with a progress bar; re-run the same command to resume."""
        import logging

        import httpx
        from tqdm import tqdm

        logging.getLogger("httpx").setLevel(logging.WARNING)

        try:
            csv_path, rows = find_rows(folder, run=run, split=split)
        except (FileNotFoundError, ValueError, PcanError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        if limit is not None:
            rows = rows[:limit]
        state_file = _state_path(csv_path, url)
        done: set[str] = set()
        if state_file.is_file() and not upsert:
            done = set(json.loads(state_file.read_text()))
        headers = {"X-API-Key": key} if key else {}
        counts = {"stored": 0, "skipped": 0, "failed": 0}
        failures: list[str] = []
        with httpx.Client(base_url=url, headers=headers, timeout=timeout) as client:
            bar = tqdm(rows, desc=f"ingest {csv_path.parent.name}", unit="submap")
            for row in bar:
                if row.id in done:
                    counts["skipped"] += 1
                    continue
                form = {
                    k: str(v)
                    for k, v in {
                        "northing": row.northing,
                        "easting": row.easting,
                        "run": row.run,
                        "timestamp": row.timestamp,
                        "format": fmt or row.format,
                        "prepared": None if prepared is None else str(prepared).lower(),
                    }.items()
                    if v is not None
                }
                data = row.path.read_bytes()
                for attempt in range(retries + 1):
                    try:
                        files = {"file": (row.path.name, data, "application/octet-stream")}
                        if upsert:
                            r = client.put(f"/v1/submaps/{row.id}", data=form, files=files)
                        else:
                            r = client.post("/v1/submaps", data={**form, "id": row.id}, files=files)
                    except httpx.TransportError:
                        r = None
                    if r is not None and r.status_code != 503:
                        break
                    time.sleep(min(2**attempt * 0.5, 10))
                if r is None or r.status_code == 503:
                    typer.echo(
                        f"\nerror: the service at {url} is unreachable; re-run to resume", err=True
                    )
                    raise typer.Exit(3)
                if r.status_code in (200, 201):
                    counts["stored"] += 1
                    done.add(row.id)
                elif r.status_code == 409:
                    counts["skipped"] += 1
                    done.add(row.id)
                elif r.status_code in (401, 403):
                    typer.echo(f"\nerror: {r.status_code} {r.json().get('detail')}", err=True)
                    raise typer.Exit(2)
                else:
                    counts["failed"] += 1
                    try:
                        detail = r.json().get("detail")
                    except ValueError:
                        detail = r.text[:200]
                    failures.append(f"{row.id}: {r.status_code} {detail}")
                bar.set_postfix(counts)
                if len(done) % 20 == 0:
                    _save_state(state_file, done)
        _save_state(state_file, done)
        c = counts
        typer.echo(f"stored {c['stored']}, already there {c['skipped']}, failed {c['failed']}")
        for line in failures[:20]:
            typer.echo(f"  {line}")
        if counts["failed"]:
            raise typer.Exit(1)


def _save_state(path: Path, done: set[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(sorted(done)))
    tmp.replace(path)
