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

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D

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
    first_hits: list[int] = []  # per query (db run, query run, file order): 1 if right at rank 1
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
                first_hits.append(int(len(first) > 0 and first[0] == 0))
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
        "hits@1": first_hits,  # for paired comparisons of two descriptors on the same queries
        # recall@1 by how far the query's nearest same-place submap is (shift, less overlap)
        "by_offset": {
            f"{lo:g}-{hi:g} m": {"queries": int(q), "recall@1": float(h / q) if q else None}
            for (lo, hi), q, h in zip(OFFSET_BANDS_M, band_q, band_hit, strict=True)
        },
    }


def paired_difference(
    a: list[int] | NDArray, b: list[int] | NDArray, n_boot: int = 10_000, seed: int = 0
) -> dict:
    """Recall@1 of ``a`` minus ``b`` on the same queries (0/1 hits each), with a 95 % paired
    bootstrap interval (queries resampled with replacement) and the discordant counts."""
    x, y = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if x.shape != y.shape or x.ndim != 1 or not len(x):
        raise ValueError(f"paired hits need equal 1-d shapes, got {x.shape} and {y.shape}")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(x), size=(n_boot, len(x)))
    boot = (x[idx] - y[idx]).mean(axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {
        "queries": int(len(x)),
        "a": float(x.mean()),
        "b": float(y.mean()),
        "difference": float(x.mean() - y.mean()),
        "ci95": [float(lo), float(hi)],
        "only_a": int(((x == 1) & (y == 0)).sum()),
        "only_b": int(((x == 0) & (y == 1)).sum()),
    }


def kitti_drive(
    embed: EmbedFn, root: Path | str = KITTI_ODOMETRY, model_dir: Path | str | None = None
) -> list[dict]:
    """Descriptor distance of each shared KITTI 00 scan to frame 0 against the distance driven
    (``velodyne_positions.csv``). The scans go through the service's preprocessing, with the
    ``preprocess`` block of ``model_dir``'s manifest (default: the demo model's), as a query."""
    from service.demo import DEMO_DIR
    from service.factory import manifest_preprocess
    from service.model.manifest import load_manifest
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    seq = Path(root) / "sequences" / "00"
    with open(seq / "velodyne_positions.csv", newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].startswith("frame")]
    pos = {r[0]: np.array([float(v) for v in r[1:4]]) for r in rows}
    frames = sorted(p.stem for p in (seq / "velodyne").glob("*.bin") if p.stem in pos)
    if not frames or frames[0] != "000000":
        raise FileNotFoundError(f"no KITTI frame 000000 with a position under {seq}")
    manifest = load_manifest(Path(model_dir or DEMO_DIR) / "model.onnx", check_sha=False)
    params = PreprocessParams(**manifest_preprocess(manifest))
    clouds = []
    for f in frames:
        xyz = np.fromfile(seq / "velodyne" / f"{f}.bin", dtype=np.float32).reshape(-1, 4)[:, :3]
        clouds.append(preprocess(xyz, params, seed=0).points)
    desc = np.asarray(embed(np.stack(clouds).astype(np.float32)), np.float64)
    return [
        {
            "frame": f,
            "driven_m": float(np.linalg.norm(pos[f] - pos[frames[0]])),
            "descriptor_distance": float(np.linalg.norm(desc[i] - desc[0])),
        }
        for i, f in enumerate(frames)
    ]


def evaluate_real(embed: EmbedFn, data: RealSet | None = None, batch: int = 8) -> dict:
    """Embed every real submap with ``embed`` and score cross-run recall."""
    data = data or load_oxford()
    out = [embed(data.clouds[i : i + batch]) for i in range(0, len(data.clouds), batch)]
    return cross_run_recall(np.concatenate(out), data.runs, data.xy)


def torch_embed(model) -> EmbedFn:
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
        # 120 bins of normalised height: the simple baseline measured at 64 %.
        def embed(clouds: NDArray[np.float32]) -> NDArray[np.float32]:
            h = [np.histogram(c[:, 2], bins=120, range=(-1, 1))[0] for c in clouds]
            x = np.asarray(h, np.float32)
            return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)

        return embed
    from model_export.baselines import HANDCRAFTED

    fn = HANDCRAFTED[name]
    return lambda clouds: np.stack([fn(c) for c in clouds]).astype(np.float32)


def rank_correlation(x: list[float], y: list[float]) -> float:
    """Spearman's rho (ties by average rank): does descriptor distance grow with distance?"""
    from scipy.stats import spearmanr

    return float(spearmanr(x, y).statistic)


def _embed_for(kind: str, value: str, seed: int, threads: int) -> EmbedFn:
    """onnx PATH | checkpoint PATH | untrained VARIANT | descriptor NAME -> an embed function."""
    if kind == "onnx":
        return onnx_embed(value, threads=threads)
    if kind == "descriptor":
        return handcrafted_embed(value)
    import torch

    torch.set_num_threads(threads)
    if kind == "checkpoint":
        from model_export.network_embed import load_checkpoint

        return torch_embed(load_checkpoint(value)[0])
    from model_export.network import NetworkConfig, build_network

    torch.manual_seed(seed)
    return torch_embed(build_network(NetworkConfig(variant=value)).eval())


def main(argv: list[str] | None = None) -> None:
    """``python -m model_export.real_eval``: real Oxford cross-run recall of one descriptor;
    with ``--against``, the paired difference to a second one on the same queries (bootstrap
    95 % interval); with ``--kitti``, descriptor distance to KITTI 00 frame 0 by distance driven."""
    import argparse
    import json

    p = argparse.ArgumentParser(description=main.__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--onnx", type=Path, help="an exported model (served through the engine)")
    g.add_argument("--checkpoint", type=Path, help="a torch training checkpoint")
    g.add_argument("--untrained", metavar="VARIANT", help="a fresh network: pcan, pointnetvlad")
    g.add_argument("--descriptor", help="height-hist or a handcrafted benchmark descriptor")
    p.add_argument(
        "--against",
        nargs=2,
        metavar=("KIND", "VALUE"),
        help="the second descriptor, paired on the same queries: onnx PATH, checkpoint PATH, "
        "untrained VARIANT or descriptor NAME",
    )
    p.add_argument("--kitti", action="store_true", help="also the KITTI 00 drive table")
    p.add_argument("--seed", type=int, default=0, help="torch seed of --untrained")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    kinds = ("onnx", "checkpoint", "untrained", "descriptor")
    kind = next(k for k in kinds if getattr(args, k) is not None)
    embed = _embed_for(kind, str(getattr(args, kind)), args.seed, args.threads)
    r = evaluate_real(embed)
    out: dict = {k: r[k] for k in ("queries", "recall@1", "recall@5", "by_offset")}
    other = None
    if args.against:
        if args.against[0] not in kinds:
            p.error(f"--against KIND must be one of {kinds}")
        other = _embed_for(args.against[0], args.against[1], args.seed, args.threads)
        out["against"] = {"descriptor": args.against, **paired_difference(
            r["hits@1"], evaluate_real(other)["hits@1"])}  # fmt: skip
    if args.kitti:
        for key, fn in (("kitti", embed), ("kitti_against", other)):
            if fn is not None:
                rows = kitti_drive(fn)
                rho = rank_correlation([r["driven_m"] for r in rows],
                                       [r["descriptor_distance"] for r in rows])  # fmt: skip
                out[key] = {"spearman": rho, "frames": rows}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
