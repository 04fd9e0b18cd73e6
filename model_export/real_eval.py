"""Cross-traversal recall on the real Oxford RobotCar submaps in ``../shared`` (CC BY-NC-SA 4.0).

The 69 DH3D submaps come from two traversals eight months apart (``SOURCE.md`` there). Each run in
turn is the database and the other the queries; a query counts when the database holds a submap
within 25 m (the PointNetVLAD / DH3D threshold). Both directions are pooled: recall@N = queries
with a true place in the top N / queries evaluated (24 + 24 on the shared part).

Clouds go through the service's own preprocessing (raw metric submap -> 4096 normalised points),
as a vehicle's upload would, so the figure is what the service answers.
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from service.paths import OXFORD_DH3D

logger = logging.getLogger(__name__)

OXFORD_DIR = OXFORD_DH3D
TRUE_M = 25.0
OFFSET_BANDS_M = ((0.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, TRUE_M))
EmbedFn = Callable[[NDArray[np.float32]], NDArray[np.float32]]  # (B, N, 3) -> (B, D)


@dataclass(frozen=True)
class RealSet:
    """Preprocessed submaps of several runs with their positions."""

    clouds: NDArray[np.float32]  # (M, N, 3) normalised
    runs: tuple[str, ...]  # (M,)
    xy: NDArray[np.float64]  # (M, 2) northing, easting
    files: tuple[str, ...]


@lru_cache(maxsize=4)
def load_oxford(
    root: str = str(OXFORD_DIR), num_points: int = 4096, crop_radius_m: float | None = 25.0
) -> RealSet:
    """The shared Oxford submaps through ``service.pointcloud.preprocess`` (seed 0)."""
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    base = Path(root)
    if not (base / "locations.csv").is_file():
        raise FileNotFoundError(f"no Oxford submaps at {base} (locations.csv missing)")
    with open(base / "locations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    params = PreprocessParams(num_points=num_points, crop_radius_m=crop_radius_m)
    clouds = []
    for r in rows:
        xyz = np.fromfile(base / r["file"], dtype=np.float32).reshape(-1, 3)
        clouds.append(preprocess(xyz, params, seed=0).points)
    return RealSet(
        clouds=np.stack(clouds).astype(np.float32),
        runs=tuple(r["run"] for r in rows),
        xy=np.array([(float(r["northing"]), float(r["easting"])) for r in rows]),
        files=tuple(r["file"] for r in rows),
    )


def cross_run_recall(
    desc: NDArray[np.floating], runs: tuple[str, ...], xy: NDArray[np.float64], top: int = 25
) -> dict:
    """Pooled cross-run recall@1..top (fractions) over every ordered run pair."""
    desc = np.asarray(desc, np.float64)
    runs_arr = np.asarray(runs)
    names = sorted(set(runs))
    hits = np.zeros(top, np.int64)
    n = 0
    per_pair = {}
    band_q = np.zeros(len(OFFSET_BANDS_M), np.int64)  # queries by their nearest true match
    band_hit = np.zeros(len(OFFSET_BANDS_M), np.int64)
    for db in names:
        for q in names:
            if db == q:
                continue
            d_idx = np.flatnonzero(runs_arr == db)
            q_idx = np.flatnonzero(runs_arr == q)
            ph = np.zeros(top, np.int64)
            pn = 0
            for i in q_idx:
                true = np.hypot(*(xy[d_idx] - xy[i]).T) < TRUE_M
                if not true.any():
                    continue
                pn += 1
                order = np.argsort(np.linalg.norm(desc[d_idx] - desc[i], axis=1), kind="stable")
                first = np.flatnonzero(true[order])
                if len(first) and first[0] < top:
                    ph[first[0] :] += 1
                nearest = float(np.hypot(*(xy[d_idx] - xy[i]).T).min())
                b = next(j for j, (_, hi) in enumerate(OFFSET_BANDS_M) if nearest < hi)
                band_q[b] += 1
                band_hit[b] += int(len(first) > 0 and first[0] == 0)
            per_pair[f"{db}<-{q}"] = {"queries": pn, "recall@1": ph[0] / max(pn, 1)}
            hits += ph
            n += pn
    curve = hits / max(n, 1)
    return {
        "queries": n,
        "recall@1": float(curve[0]),
        "recall@5": float(curve[min(4, top - 1)]),
        "recall@N": [float(x) for x in curve],
        "pairs": per_pair,
        # recall@1 by how far the query's nearest same-place submap is (shift, less overlap)
        "by_offset": {
            f"{lo:g}-{hi:g} m": {"queries": int(q), "recall@1": float(h / q) if q else None}
            for (lo, hi), q, h in zip(OFFSET_BANDS_M, band_q, band_hit, strict=True)
        },
    }


def evaluate_real(embed: EmbedFn, data: RealSet | None = None, batch: int = 8) -> dict:
    """Embed every real submap with ``embed`` and score cross-run recall."""
    data = data or load_oxford()
    out = [embed(data.clouds[i : i + batch]) for i in range(0, len(data.clouds), batch)]
    return cross_run_recall(np.concatenate(out), data.runs, data.xy)


def torch_embed(model) -> EmbedFn:  # noqa: ANN001 - PlaceRecognitionNet (torch kept optional)
    """Descriptors of a PyTorch network in eval mode."""
    from model_export.network_embed import embed_clouds

    return lambda clouds: embed_clouds(model, clouds)[0]


def onnx_embed(model_path: Path | str, threads: int = 1) -> EmbedFn:
    """Descriptors of an exported ONNX model through the serving engine."""
    from service.model.engine import Engine

    engine = Engine(model_path, threads=threads)
    return lambda clouds: engine.embed(clouds).descriptors


def handcrafted_embed(name: str) -> EmbedFn:
    """A handcrafted descriptor of normalised clouds (``height-hist`` or the benchmark ones)."""
    if name == "height-hist":
        # 120 bins of normalised height: the simple baseline issue 12 measured at 64 %.
        def embed(clouds: NDArray[np.float32]) -> NDArray[np.float32]:
            h = [np.histogram(c[:, 2], bins=120, range=(-1, 1))[0] for c in clouds]
            x = np.asarray(h, np.float32)
            return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)

        return embed
    from model_export.baselines import HANDCRAFTED

    fn = HANDCRAFTED[name]
    return lambda clouds: np.stack([fn(c) for c in clouds]).astype(np.float32)


def main(argv: list[str] | None = None) -> None:
    """``python -m model_export.real_eval``: real Oxford cross-run recall of one descriptor."""
    import argparse
    import json

    p = argparse.ArgumentParser(description=main.__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--onnx", type=Path, help="an exported model (served through the engine)")
    g.add_argument("--checkpoint", type=Path, help="a torch training checkpoint")
    g.add_argument("--untrained", metavar="VARIANT", help="a fresh network: pcan, pointnetvlad")
    g.add_argument("--descriptor", help="height-hist or a handcrafted benchmark descriptor")
    p.add_argument("--seed", type=int, default=0, help="torch seed of --untrained")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    if args.onnx:
        embed = onnx_embed(args.onnx, threads=args.threads)
    elif args.descriptor:
        embed = handcrafted_embed(args.descriptor)
    else:
        import torch

        torch.set_num_threads(args.threads)
        if args.checkpoint:
            from model_export.network_embed import load_checkpoint

            model = load_checkpoint(args.checkpoint)[0]
        else:
            from model_export.network import NetworkConfig, build_network

            torch.manual_seed(args.seed)
            model = build_network(NetworkConfig(variant=args.untrained)).eval()
        embed = torch_embed(model)
    r = evaluate_real(embed)
    print(json.dumps({k: r[k] for k in ("queries", "recall@1", "recall@5", "by_offset")}))


if __name__ == "__main__":
    main()
