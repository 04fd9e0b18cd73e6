"""How far a synthetic town's submaps are from the real Oxford ones ("look first").

Per prepared cloud (N, 3) in the network's normalised frame: height spread, radial spread,
nearest-neighbour spacing, and the share of points on vertical surfaces (walls: the 8-NN plane's
normal within 17 degrees of horizontal) and on horizontal ones. The real submaps go through the
service's own preprocessing (``real_eval.load_oxford``); a town's are read as written.

    python -m bench.learning.domain_stats data/synth_compact_pb data/synth_compact_pb_leafy \\
        --png bench/plots/domain_oxford_vs_town.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

KEYS = ("z_std", "r_mean", "nn_median", "wall_share", "flat_share")


def cloud_stats(cloud: NDArray[np.floating], k: int = 8) -> dict[str, float]:
    """One prepared cloud (N, 3) -> the KEYS statistics."""
    c = np.asarray(cloud, np.float64)
    dist, idx = cKDTree(c).query(c, k=k + 1)
    nb = c[idx] - c[idx].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", nb, nb) / (k + 1)
    _, vecs = np.linalg.eigh(cov)
    nz = np.abs(vecs[:, 2, 0])  # z of the smallest-eigenvalue direction: the surface normal
    return {
        "z_std": float(c[:, 2].std()),
        "r_mean": float(np.hypot(c[:, 0], c[:, 1]).mean()),
        "nn_median": float(np.median(dist[:, 1])),
        "wall_share": float(np.mean(nz < 0.3)),
        "flat_share": float(np.mean(nz > 0.9)),
    }


def set_stats(clouds: list[NDArray[np.floating]]) -> dict[str, float]:
    """Mean of cloud_stats over clouds, plus their count."""
    rows = [cloud_stats(c) for c in clouds]
    return {"clouds": len(rows), **{k: float(np.mean([r[k] for r in rows])) for k in KEYS}}


def town_clouds(root: Path, dataset: str = "town", count: int = 24) -> list[NDArray]:
    """``count`` evaluation submaps spread over a town's first run."""
    from model_export.benchmark import load_info, load_run, read_submap

    run = load_info(root, dataset).runs[0]
    subs = load_run(root, dataset, run, "eval")
    pick = np.unique(np.linspace(0, len(subs) - 1, min(count, len(subs))).astype(int))
    return [read_submap(subs[int(i)].path) for i in pick]


def picture(sets: dict[str, list[NDArray]], path: Path) -> None:
    """Top and side view of the first cloud of every set, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, len(sets), figsize=(4.5 * len(sets), 8), squeeze=False)
    for j, (name, clouds) in enumerate(sets.items()):
        c = clouds[0]
        ax[0, j].scatter(c[:, 0], c[:, 1], s=0.4, c=c[:, 2], cmap="viridis")
        ax[0, j].set_title(f"{name}: top (colour = height)")
        ax[1, j].scatter(c[:, 0], c[:, 2], s=0.4, c=c[:, 1], cmap="viridis")
        ax[1, j].set_title(f"{name}: side (x, z)")
        for a in ax[:, j]:
            a.set_aspect("equal")
            a.set_xlim(-1, 1)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=60)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    """Print one table row per set: the real Oxford submaps first, then each town."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("towns", nargs="*", type=Path, help="town benchmark roots (pcan synth OUT)")
    ap.add_argument("--dataset", default="town")
    ap.add_argument("--count", type=int, default=24, help="clouds per set")
    ap.add_argument("--png", type=Path, help="write a picture of one cloud of each set")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)
    from model_export.real_eval import load_oxford

    real = load_oxford()
    pick = np.unique(np.linspace(0, len(real.clouds) - 1, args.count).astype(int))
    sets = {"oxford (real)": [real.clouds[int(i)] for i in pick]}
    for root in args.towns:
        sets[root.name] = town_clouds(root, args.dataset, args.count)
    table = {name: set_stats(clouds) for name, clouds in sets.items()}
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        print("| set | clouds | " + " | ".join(KEYS) + " |")
        print("|---|---:|" + "---:|" * len(KEYS))
        for name, row in table.items():
            vals = " | ".join(f"{row[k]:.3f}" for k in KEYS)
            print(f"| {name} | {row['clouds']} | {vals} |")
    if args.png:
        picture(sets, args.png)


if __name__ == "__main__":
    main()
