"""Geometric verification on real data (issue 14): recall with and without it, the precision of
``verified``, pose error on KITTI, and the time verification adds next to the model's own.

    .venv/bin/python -m bench.verify [--top 5] [--threads 1] [--plot bench/plots/verify_pr.png]

The evaluation itself is ``model_export/verify_eval.py`` (also ``pcan evaluate --verify``).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from bench.engines import cpu_flags
from bench.grouping import cpu_model


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--top", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    from model_export.verify_eval import kitti, oxford, plot_pr, summary
    from service.factory import get_engine, get_preprocess, get_verify
    from service.pipeline import Pipeline
    from service.settings import Settings

    settings = Settings()
    settings.model.threads = args.threads
    settings.verify.threads = args.threads
    engine = get_engine(settings)
    pipeline = Pipeline(engine, None, get_preprocess(settings, engine.manifest))  # no map needed
    params = get_verify(settings)
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical cores")
    ox = oxford(pipeline, params, args.top)
    print("\n".join(summary(ox, args.top, params.min_score)))
    rows = kitti(pipeline, params)
    print("KITTI 00 pairs (query -> map):")
    for r in rows:
        print("  ", json.dumps(r))
    if args.json:
        args.json.write_text(json.dumps({"oxford": ox, "kitti": rows}, indent=1))
    if args.plot:
        print("wrote", plot_pr(ox["decisions"], args.plot, args.top, params.min_score))


if __name__ == "__main__":
    main()
