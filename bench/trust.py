"""Trust in one run: the verifier as it was (no query gates, no tight inliers, 15 GICP
iterations) against the verifier now, paired on the same queries: real Oxford RobotCar answers by
offset band, the hostile corpus (``model_export/hostile.py``, the tests' seed 2), and the time
verification adds next to the model's own.

    .venv/bin/python -m bench.trust [--seed 2] [--threads 1]

Oxford RobotCar (DH3D, CC BY-NC-SA 4.0) and KITTI odometry (CC BY-NC-SA 3.0) from ../shared/data.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from collections import Counter

from bench.engines import cpu_flags
from bench.grouping import cpu_model

TRUE_M = 25.0


def before(params):
    """The verifier of 04ae127: whole-query score only, no gates, 15 GICP iterations (and,
    through ``consistency=False``, no check between verified candidates)."""
    return dataclasses.replace(
        params, min_tight_score=0.0, min_overlap_score=1.0, min_overlap_fraction=1.0,
        min_axis_m=0.0, min_extent_m=0.0, max_filler_share=1.0, max_scatter=1.0,
        max_descriptor_distance=2.0, max_iterations=15,
    )  # fmt: skip


def hostile(pipeline, params, d: dict, seed: int, top: int, consistency: bool):
    """The corpus against every Oxford submap as one map -> (status counts by category, the
    names of the queries verified at a wrong place)."""
    from model_export.hostile import corpus
    from model_export.verify_eval import answer_embedded
    from service.errors import PcanError

    where = dict(zip(d["files"], map(tuple, d["xy"]), strict=True))
    counts: Counter = Counter()
    wrong = []
    for h in corpus(seed):
        try:
            emb = pipeline.embed_bytes(h.data, h.fmt)
        except PcanError as exc:
            counts[(h.category, str(exc.status))] += 1
            continue
        res, o = answer_embedded(emb, d["desc"], d["xy"], d["clouds"], params, top, consistency)
        counts[(h.category, res["status"])] += 1
        if res["status"] == "verified":
            first = o[res["order"][0]]
            home = h.source is not None and math.dist(where[h.source], d["xy"][first]) < TRUE_M
            if not home:
                wrong.append(h.name)
    return counts, wrong


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--top", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    from model_export.verify_eval import band_table, oxford
    from service.factory import get_confidence, get_engine, get_preprocess, get_verify
    from service.pipeline import Pipeline
    from service.settings import Settings

    settings = Settings()
    settings.model.threads = settings.verify.threads = args.threads
    engine = get_engine(settings)
    now = get_verify(settings, get_confidence(settings, engine.model_path))
    print(f"CPU: {cpu_model()}; flags: {cpu_flags()}; {os.cpu_count()} logical cores")
    print(f"threads {args.threads}; verify top {args.top}; hostile seed {args.seed}\n")
    rows = {}
    for name, params in (("before", before(now)), ("now", now)):
        pipeline = Pipeline(
            engine, None, get_preprocess(settings, engine.manifest), verify_params=params
        )
        consistency = name == "now"  # before: no ambiguous status either
        ox = oxford(pipeline, params, args.top, consistency=consistency)
        counts, wrong = hostile(pipeline, params, ox["data"], args.seed, args.top, consistency)
        rows[name] = (ox, band_table(ox["records"], args.top), counts, wrong)

    print("Oxford cross-run, by offset of the nearest true submap: first match verified and right")
    print(f"  {'band':<6} {'queries':>7} {'descriptor r@1':>15} {'before':>8} {'now':>8}")
    for b0, b1 in zip(rows["before"][1], rows["now"][1], strict=True):
        print(
            f"  {b0['band']:<6} {b0['queries']:>7} {100 * b0['descriptor_recall@1']:>14.1f}% "
            f"{100 * b0['verified_and_right']:>7.1f}% {100 * b1['verified_and_right']:>7.1f}%"
        )
    for name in ("before", "now"):
        ox = rows[name][0]
        ver = [r for r in ox["records"] if r["status"] == "verified"]
        right = sum(r["right"] for r in ver)
        cold, warm, model = ox["t_verify_ms_p50"], ox["t_verify_warm_ms_p50"], ox["t_model_ms_p50"]
        print(
            f"  {name:<6}: {len(ver)} verified, {right} right; verify top {args.top} p50 "
            f"{cold:.1f} ms cold ({cold / model:.2f}x the model's {model:.1f} ms), {warm:.1f} ms "
            f"with the candidates prepared ({warm / model:.2f}x)"
        )
    print("\nHostile corpus against all 69 Oxford submaps: answers by category and status")
    cats = sorted({c for n in rows for c, _ in rows[n][2]})
    for name in ("before", "now"):
        counts, wrong = rows[name][2], rows[name][3]
        print(f"  {name}: {sum(counts.values())} queries, verified at a wrong place: {len(wrong)}")
        for c in cats:
            parts = ", ".join(f"{s} {k}" for (cc, s), k in sorted(counts.items()) if cc == c)
            print(f"    {c:<13} {parts}")
        if wrong:
            print("    wrong:", ", ".join(wrong[:12]) + (" ..." if len(wrong) > 12 else ""))


if __name__ == "__main__":
    main()
