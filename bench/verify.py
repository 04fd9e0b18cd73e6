"""Geometric verification on real data (issues 14, 28): answers by offset band with and without
verification, the precision of ``verified``, the calibrated confidence, pose error on KITTI, and
the time verification adds next to the model's own.

    .venv/bin/python -m bench.verify [--top 5] [--threads 1] [--plot bench/plots/reliability.png]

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
    p.add_argument("--plot", type=Path, default=None, help="reliability diagram (PNG)")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    from model_export.verify_eval import kitti, verify_report
    from service.factory import get_engine, get_preprocess, get_verify
    from service.pipeline import Pipeline
    from service.settings import Settings

    settings = Settings()
    settings.model.threads = args.threads
    settings.verify.threads = args.threads
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical cores")
    report, lines = verify_report(settings, args.top, png=args.plot)
    print("\n".join(lines))
    engine = get_engine(settings)
    pipeline = Pipeline(engine, None, get_preprocess(settings, engine.manifest))  # no map needed
    rows = kitti(pipeline, get_verify(settings))
    print("KITTI 00 pairs (query -> map):")
    for r in rows:
        print("  ", json.dumps(r))
    if args.json:
        args.json.write_text(json.dumps({"oxford": report, "kitti": rows}, indent=1))


if __name__ == "__main__":
    main()
