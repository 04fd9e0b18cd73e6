"""The demo map that ``make serve`` builds at first start.

Two maps in one index, told apart by their ``run`` and the ``map`` tag:
- ``synthetic``: one evaluation run of the synthetic town the demo model was trained on, shipped as
  prepared submaps in ``service/model/demo/demo_map.npz`` (made by ``model_export.demo_assets``);
- ``oxford``: the real Oxford RobotCar submaps of run 2015-03-10-14-18-10 from ``../shared``
  (CC BY-NC-SA 4.0, see its SOURCE.md), preprocessed like any raw upload, when that folder exists.

Query examples: ``service/model/demo/examples/*.bin`` (synthetic submaps of another run) and the
Oxford run 2015-11-13-10-28-08 files in ``../shared``.
"""

from __future__ import annotations

import csv
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from service.paths import OXFORD_DH3D

log = logging.getLogger(__name__)

DEMO_DIR = Path(__file__).resolve().parent / "model" / "demo"
DEMO_MAP = DEMO_DIR / "demo_map.npz"
OXFORD_DIR = OXFORD_DH3D
OXFORD_MAP_RUN = "2015-03-10-14-18-10"
OXFORD_QUERY_RUN = "2015-11-13-10-28-08"
EXAMPLES_DIR = DEMO_DIR / "examples"


def _ingest_prepared(
    pipeline, ids, clouds, northing, easting, run, tag, metric=None, upsert=False
) -> int:
    from service.ingest import SubmapMeta

    stored = 0
    for start in range(0, len(ids), 16):
        chunk = np.asarray(clouds[start : start + 16], dtype=np.float32)
        descs, _att, _t = pipeline.embed_prepared(chunk)
        items = [
            SubmapMeta(
                id=str(ids[start + j]),
                northing=float(northing[start + j]),
                easting=float(easting[start + j]),
                run=run,
                tags={"map": tag},
            ).item(
                descs[j],
                pipeline.engine.sha,
                chunk[j],
                None if metric is None else metric[start + j],
            )
            for j in range(len(chunk))
        ]
        stored += len(pipeline.index.add_many(items, upsert=upsert))
    return stored


def _oxford_needs_metric(pipeline) -> bool:
    """A demo map built before verification existed: its Oxford submaps have no metric cloud."""
    records, _total = pipeline.index.list(offset=0, limit=1, run=OXFORD_MAP_RUN)
    return bool(records) and not pipeline.index.metric_clouds_for([records[0].int_id])


def build_demo_map(pipeline) -> dict[str, int]:
    """Fill an empty map index with the demo maps; a no-op when it already holds submaps
    (except that Oxford submaps stored without a metric cloud get one, for verification)."""
    if pipeline.index.count() > 0:
        if OXFORD_DIR.joinpath("locations.csv").is_file() and _oxford_needs_metric(pipeline):
            n = _add_oxford(pipeline, upsert=True)
            log.info("demo map: %d Oxford submaps re-stored with metric clouds", n)
            return {"oxford": n}
        return {}
    counts: dict[str, int] = {}
    if DEMO_MAP.is_file():
        with np.load(DEMO_MAP) as z:
            run = str(z["run"])
            counts["synthetic"] = _ingest_prepared(
                pipeline, z["ids"], z["clouds"], z["northing"], z["easting"], run, "synthetic"
            )
    else:
        log.warning("%s missing: no synthetic demo map", DEMO_MAP)
    if (OXFORD_DIR / "locations.csv").is_file():
        counts["oxford"] = _add_oxford(pipeline)
    else:
        log.warning("%s missing: no Oxford demo map", OXFORD_DIR)
    log.info("demo map built: %s", counts)
    return counts


def _add_oxford(pipeline, upsert: bool = False) -> int:
    """The Oxford map run, preprocessed like raw uploads, with metric clouds."""
    from service.pipeline import metric_points
    from service.pointcloud.formats import read_path
    from service.pointcloud.preprocess import preprocess

    ids, clouds, metric, north, east = [], [], [], [], []
    with open(OXFORD_DIR / "locations.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            if row["run"] != OXFORD_MAP_RUN:
                continue
            cloud = read_path(OXFORD_DIR / row["file"], "xyz32-bin")
            prep = preprocess(cloud.xyz, pipeline.preprocess_params, seed=pipeline.seed)
            ids.append(f"oxford_{row['run']}_{row['index']}")
            clouds.append(prep.points)
            metric.append(metric_points(cloud, prep))
            north.append(float(row["northing"]))
            east.append(float(row["easting"]))
    return _ingest_prepared(
        pipeline, ids, np.stack(clouds), north, east, OXFORD_MAP_RUN, "oxford", metric, upsert
    )


@dataclass(frozen=True)
class QueryExample:
    """A shipped query cloud the web page offers (``name`` is its key in ``/ui/examples``)."""

    name: str
    path: Path
    format: str
    group: str  # "synthetic" or "oxford"
    northing: float | None = None
    easting: float | None = None


def _csv_rows(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def query_examples() -> list[QueryExample]:
    """The demo's query examples: the synthetic ``run_04`` submaps shipped with the model and, when
    ``../shared`` has them, the Oxford traversal the demo map does not hold; recorded positions
    where known. Only files that exist are listed."""
    positions = {r["file"]: r for r in _csv_rows(EXAMPLES_DIR / "positions.csv")}
    out = []
    for path in sorted(EXAMPLES_DIR.glob("*.bin")):
        pos = positions.get(path.name, {})
        north, east = pos.get("northing"), pos.get("easting")
        out.append(
            QueryExample(
                name=f"synthetic/{path.name}",
                path=path,
                format="pnv-bin",
                group="synthetic",
                northing=float(north) if north else None,
                easting=float(east) if east else None,
            )
        )
    rows = [r for r in _csv_rows(OXFORD_DIR / "locations.csv") if r["run"] == OXFORD_QUERY_RUN]
    for row in sorted(rows, key=lambda r: int(r["index"])):
        path = OXFORD_DIR / row["file"]
        if path.is_file():
            out.append(
                QueryExample(
                    name=f"oxford/{row['file']}",
                    path=path,
                    format="xyz32-bin",
                    group="oxford",
                    northing=float(row["northing"]),
                    easting=float(row["easting"]),
                )
            )
    return out
