"""Find the submaps of a run folder for ingestion (no torch, no model_export import).

Two layouts are understood:
- PointNetVLAD: ``RUN/pointcloud_locations_20m.csv`` (timestamp,northing,easting) with
  ``RUN/pointcloud_20m/<timestamp>.bin`` (``split="train"``: the ``_10overlap`` pair);
- a CSV with a ``file`` column (path relative to the CSV) and northing/easting, optionally
  ``run`` and ``index`` columns, like the shared Oxford RobotCar DH3D ``locations.csv``.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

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


def _safe(text: str) -> str:
    return _SAFE.sub("-", text)[:128]


def find_rows(folder: Path, *, run: str | None = None, split: str = "eval"):
    """(csv_path, [Row]) for a run folder or a CSV file; raises FileNotFoundError/ValueError."""
    folder = Path(folder)
    if folder.is_file() and folder.suffix == ".csv":
        csv_path = folder
    else:
        name = (
            "pointcloud_locations_20m.csv"
            if split == "eval"
            else "pointcloud_locations_20m_10overlap.csv"
        )
        csv_path = folder / name
        if not csv_path.is_file():
            csvs = sorted(folder.glob("*.csv"))
            if len(csvs) == 1:
                csv_path = csvs[0]
            else:
                raise FileNotFoundError(f"no {name} (or a single CSV) in {folder}")
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        fields = reader.fieldnames or []
        raw = list(reader)
    rows = []
    if "file" in fields:
        for r in raw:
            path = (csv_path.parent / r["file"]).resolve()
            run_name = run or r.get("run") or csv_path.parent.name
            stem = r.get("index") or Path(r["file"]).stem
            rows.append(
                Row(
                    id=_safe(f"{run_name}_{stem}"),
                    path=path,
                    northing=float(r["northing"]),
                    easting=float(r["easting"]),
                    run=run_name,
                    timestamp=r.get("timestamp") or None,
                )
            )
    elif {"timestamp", "northing", "easting"} <= set(fields):
        sub = "pointcloud_20m" if split == "eval" else "pointcloud_20m_10overlap"
        run_name = run or csv_path.parent.name
        for r in raw:
            rows.append(
                Row(
                    id=_safe(f"{run_name}_{r['timestamp']}"),
                    path=csv_path.parent / sub / f"{r['timestamp']}.bin",
                    northing=float(r["northing"]),
                    easting=float(r["easting"]),
                    run=run_name,
                    timestamp=r["timestamp"],
                    format="pnv-bin",
                )
            )
    else:
        raise ValueError(
            f"{csv_path}: expected columns timestamp,northing,easting or file,northing,easting"
        )
    missing = [r.path for r in rows if not r.path.is_file()]
    if missing:
        raise FileNotFoundError(
            f"{len(missing)} cloud files listed in {csv_path} are missing, e.g. {missing[0]}"
        )
    return csv_path, rows
