"""The sensor grid: models x (sensor x town style x seasons) on fresh-seed towns, one run.

Every cell is the PointNetVLAD protocol's AR@1 / AR@5 (``pcan evaluate``) on a town generated
here from a seed no recipe was tuned on; every model is scored on the same towns in the same run,
the untrained network included, so the gains are paired by construction.

    python -m bench.learning.grid --model shipped=service/model/demo/model.onnx \\
        --model untrained=untrained:pointnetvlad --seed 23 --runs 3 --out bench/learning/grid.json

A model is ``NAME=PATH.onnx``, ``NAME=PATH.pt`` (a checkpoint) or ``NAME=untrained:VARIANT``
(torch seed 0). Towns are cached under ``--data`` by their spec; ``--cells`` picks a subset
(``spinning/default/0``: sensor / style / seasons).

``--height-std-min X`` scores every model a second time on the same towns, each stored submap
given the service's ``PreprocessParams(height_std_min=X)`` step (``stretch_height``, a function
of the prepared points alone, so the stored submap with it equals a sweep prepared with it), as
``NAME+h``: the preparation change paired with the current one in one run.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

STYLES = {
    "default": {"greenery": 1.0, "max_floors": 7},
    "oxlike": {"greenery": 3.0, "max_floors": 4},
}
SENSORS = ("spinning", "pushbroom")
SEASONS = (0.0, 0.8)


def cells(spec: str | None) -> list[tuple[str, str, float]]:
    """Every (sensor, style, seasons) cell, or those named ``s/st/x,...``."""
    from model_export.synth.generate import SENSORS as ANY_SENSOR

    every = [(s, st, x) for s in SENSORS for st in STYLES for x in SEASONS]
    if not spec:
        return every
    out = []
    for item in spec.split(","):
        sensor, style, seasons = item.strip().split("/")
        if sensor not in ANY_SENSOR or style not in STYLES or not 0 <= float(seasons) <= 1:
            raise SystemExit(
                f"unknown cell {item!r}: sensor/style/seasons with a sensor of {ANY_SENSOR}, a "
                f"style of {list(STYLES)} and seasons within 0..1"
            )
        out.append((sensor, style, float(seasons)))
    return out


def town(
    data: Path,
    sensor: str,
    style: str,
    seasons: float,
    seed: int,
    runs: int,
    size: str,
    single_scan: bool = False,
) -> Path:
    """The fresh town of a cell, generated once (``pcan synth`` with those options)."""
    from model_export.synth.generate import generate

    scan = "_scan" if single_scan else ""
    name = f"{sensor}{scan}_{style}_s{seasons:g}_seed{seed}_r{runs}_{size}"
    root = data / name
    if not (root / ".grid_done").is_file():
        generate(
            root, runs=runs, seed=seed, size=size, sensor=sensor, seasons=seasons,
            single_scan=single_scan,
            workers=1, plot=False, **STYLES[style],
        )  # fmt: skip
        (root / ".grid_done").write_text("ok\n")
    return root


def embedder(
    spec: str, threads: int, height_std_min: float | None = None
) -> Callable[[Sequence[Any]], np.ndarray]:
    """``PATH.onnx`` | ``PATH.pt`` | ``untrained:VARIANT`` -> descriptors of benchmark submaps,
    each first given ``stretch_height`` when ``height_std_min`` is set."""
    from model_export.network_embed import read_cloud
    from service.pointcloud.preprocess import stretch_height

    def load(submaps: Sequence[Any]) -> np.ndarray:
        clouds = [read_cloud(s) for s in submaps]
        if height_std_min is not None:
            clouds = [stretch_height(c, height_std_min)[0] for c in clouds]
        return np.stack(clouds).astype(np.float32)

    if spec.endswith(".onnx"):
        from service.model.engine import Engine

        engine = Engine(spec, threads=threads, max_batch=8)
        return lambda submaps: engine.embed(load(submaps)).descriptors
    import torch

    torch.set_num_threads(threads)
    from model_export.network_embed import checkpoint_embed, embed_clouds

    if spec.endswith(".pt"):
        if height_std_min is not None:
            raise SystemExit("--height-std-min takes .onnx and untrained:VARIANT models")
        return checkpoint_embed(Path(spec))
    if not spec.startswith("untrained:"):
        raise SystemExit(f"a model is PATH.onnx, PATH.pt or untrained:VARIANT, got {spec!r}")
    from model_export.network import NetworkConfig, build_network

    torch.manual_seed(0)
    net = build_network(NetworkConfig(variant=spec.split(":", 1)[1])).eval()

    def embed(submaps: Sequence[Any]) -> np.ndarray:
        out = [np.empty((0, net.config.output_dim), np.float32)]
        for i in range(0, len(submaps), 8):
            clouds = load(submaps[i : i + 8])
            out.append(embed_clouds(net, clouds)[0])
        return np.concatenate(out)

    return embed


def run(args: argparse.Namespace) -> dict[str, Any]:
    from model_export.benchmark import build_eval_sets
    from model_export.evaluate import evaluate

    models = dict(m.split("=", 1) for m in args.model)
    result: dict[str, Any] = {
        "command": "python -m bench.learning.grid " + " ".join(args.argv),
        "cpu": platform.processor() or platform.machine(),
        "seed": args.seed,
        "runs": args.runs,
        "size": args.size,
        "models": models,
        "cells": [],
    }
    if args.height_std_min is not None and any(s.endswith(".pt") for s in models.values()):
        raise SystemExit("--height-std-min takes .onnx and untrained:VARIANT models")
    embeds = {name: embedder(spec, args.threads) for name, spec in models.items()}
    if args.height_std_min is not None:
        result["height_std_min"] = args.height_std_min
        for name, spec in models.items():
            embeds[name + "+h"] = embedder(spec, args.threads, args.height_std_min)
    for sensor, style, seasons in cells(args.cells):
        t0 = time.perf_counter()
        single = args.single_scan and sensor != "pushbroom"
        root = town(
            Path(args.data), sensor, style, seasons, args.seed, args.runs, args.size, single
        )
        sets = build_eval_sets(root, "town")
        row: dict[str, Any] = {"sensor": sensor + (" single scan" if single else "")}
        row.update(style=style, seasons=seasons)
        for name, embed in embeds.items():
            r = evaluate(sets, embed, name=name, batch_size=8, progress=False)
            row[name] = {"ar1": round(r.ar1, 2), "ar5": round(r.ar5, 2), "pairs": r.n_pairs}
            # each ordered run pair's recall@1 (database run, query run order), for paired tests
            row[name]["pair_ar1"] = [
                None if p["recall@1"] is None else round(p["recall@1"], 2) for p in r.pairs
            ]
        row["seconds"] = round(time.perf_counter() - t0, 1)
        result["cells"].append(row)
        print(json.dumps(row), flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return result


def table(result: dict[str, Any]) -> str:
    """Markdown: one row per cell, AR@1 / AR@5 per model."""
    names = list(result["cells"][0])[3:-1] if result["cells"] else list(result["models"])
    head = "| sensor | style | seasons | " + " | ".join(f"{n} AR@1 / AR@5" for n in names) + " |"
    lines = [head, "|---|---|---:|" + "---:|" * len(names)]
    for c in result["cells"]:
        vals = " | ".join(f"{c[n]['ar1']:.1f} / {c[n]['ar5']:.1f}" for n in names)
        lines.append(f"| {c['sensor']} | {c['style']} | {c['seasons']:g} | {vals} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    import sys

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", required=True, help="NAME=PATH|untrained:V")
    ap.add_argument("--seed", type=int, default=23, help="the towns' seed (no recipe used it)")
    ap.add_argument("--runs", type=int, default=3, help="traversals per town (pairs: r(r-1))")
    ap.add_argument("--size", default="compact", help="pcan synth --size of every town")
    ap.add_argument(
        "--single-scan",
        action="store_true",
        help="spinning towns of one sweep per submap (what a vehicle uploads)",
    )
    ap.add_argument("--cells", default=None, help="sensor/style/seasons,... (default: all 8)")
    ap.add_argument("--data", default="data/grid", help="where the towns are cached")
    ap.add_argument(
        "--height-std-min",
        type=float,
        default=None,
        help="also score every model with PreprocessParams(height_std_min=X), as NAME+h",
    )
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="JSON written after every cell")
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    print(table(run(args)))


if __name__ == "__main__":
    main()
