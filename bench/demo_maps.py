"""The demo's Oxford figures through the HTTP API: the other traversal's queries against
the demo maps, both maps searched as one (how the one-map demo answered) vs the ``oxford`` map.

    .venv/bin/python -m bench.demo_maps [--threads 1] [--radius 1500]

Builds the demo maps (``service.demo``) with the shipped demo model in a temporary data dir and
sends every November query with a March place within 25 m (24 of the 34) through the app. A hit
is a first match within 25 m of the query's recorded position (the PointNetVLAD protocol); a
"town" answer is a synthetic submap first. The prior is a disc of ``--radius`` metres around the
query's recorded position, as a fleet vehicle would send it.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import tempfile
from pathlib import Path

from bench.engines import cpu_flags
from bench.grouping import cpu_model


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--radius", type=float, default=1500.0)
    args = p.parse_args(argv)
    from service.demo import OXFORD, OXFORD_DIR, OXFORD_MAP_RUN, OXFORD_QUERY_RUN, build_demo_map
    from service.factory import get_pipeline
    from service.index.catalog import Filters
    from service.settings import Settings

    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical cores")
    with open(OXFORD_DIR / "locations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    refs = [r for r in rows if r["run"] == OXFORD_MAP_RUN]
    queries = []
    for r in rows:
        if r["run"] != OXFORD_QUERY_RUN:
            continue
        n, e = float(r["northing"]), float(r["easting"])
        if any(math.hypot(n - float(m["northing"]), e - float(m["easting"])) < 25 for m in refs):
            queries.append((r, n, e))
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings()
        settings.model.threads = args.threads
        settings.index.data_dir = Path(tmp)
        pipeline = get_pipeline(settings)
        print(f"demo maps built: {build_demo_map(pipeline)}")
        print(f"{len(queries)} November queries with a March place within 25 m")
        print("| searched | prior | verify | recall@1 | town submap first |")
        print("|---|---|---|---|---|")
        for label, where in (("both maps as one (the one-map demo)", None), ("oxford", OXFORD)):
            for prior in (False, True):
                for verify in ("off", "auto"):
                    hits = town = 0
                    for r, n, e in queries:
                        res = pipeline.query(
                            (OXFORD_DIR / r["file"]).read_bytes(),
                            "xyz32-bin",
                            top_k=1,
                            near=(n, e, args.radius) if prior else None,
                            where=None if where is None else Filters(map=where),
                            verify=verify,
                        )
                        rec = res.matches[0][0]
                        town += rec.map != OXFORD
                        hits += math.hypot(rec.northing - n, rec.easting - e) < 25
                    pr = f"{args.radius:g} m" if prior else "none"
                    print(
                        f"| {label} | {pr} | {verify} | {hits}/{len(queries)} | "
                        f"{town}/{len(queries)} |"
                    )
        pipeline.index.close()


if __name__ == "__main__":
    main()
