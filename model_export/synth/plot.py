"""Overview figure of a synthetic town: map, traversals, test regions and example submaps."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from model_export.layout import CLASS_NAMES
from model_export.synth.world import Town

logger = logging.getLogger(__name__)

CLASS_COLOURS = ("#8c8c8c", "#c0504d", "#f0c020", "#3a9a3a", "#2f6fd0", "#d040d0", "#e08030")


def plot_overview(
    path: Path,
    town: Town,
    traversals: Sequence[tuple[str, NDArray[np.float64]]],
    test_regions: Sequence[tuple[float, float]],
    half_width: float,
    examples: Sequence[tuple[str, NDArray[np.floating], NDArray[np.uint8]]],
    title: str = "",
) -> None:
    """Write the overview PNG: town map with traversals (local xy) and example submaps by class.

    ``test_regions`` are local (x, y) centres; ``examples`` are (caption, points (4096, 3),
    labels (4096,)).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle, Polygon, Rectangle

    n_ex = max(1, len(examples))
    fig = plt.figure(figsize=(6 + 3.2 * n_ex, 8), dpi=100)
    grid = fig.add_gridspec(2, 1 + n_ex, width_ratios=[2.2] + [1] * n_ex)
    ax = fig.add_subplot(grid[:, 0])
    p = town.params

    # 1. the map: roads, buildings, trees, test regions, traversals
    ax.add_collection(
        LineCollection(
            list(town.roads), colors="#d9d9d9", linewidths=2 * p.road_half_width_m * 0.75, zorder=1
        )
    )
    ax.add_collection(
        PatchCollection(
            [Polygon(b.footprint) for b in town.buildings],
            facecolor="#c0504d",
            edgecolor="#7a2a28",
            linewidth=0.4,
            zorder=2,
        )
    )
    ax.add_collection(
        PatchCollection(
            [Circle((t[0], t[1]), t[4]) for t in town.trees],
            facecolor="#3a9a3a",
            alpha=0.6,
            edgecolor="none",
            zorder=3,
        )
    )
    for cx, cy in test_regions:
        ax.add_patch(
            Rectangle(
                (cx - half_width, cy - half_width),
                2 * half_width,
                2 * half_width,
                fill=False,
                edgecolor="k",
                linestyle="--",
                linewidth=1.2,
                zorder=5,
            )
        )
    colours = plt.get_cmap("tab10")
    for i, (name, xy) in enumerate(traversals):
        ax.plot(xy[:, 0], xy[:, 1], lw=0.8, color=colours(i % 10), label=name, zorder=4)
    ax.set_xlim(-10, p.width_m + 10)
    ax.set_ylim(-10, p.height_m + 10)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m, local)")
    ax.set_ylabel("north (m, local)")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax.set_title(title or "synthetic town", fontsize=10)

    # 2. example submaps, top view and 3D, coloured by class
    for i, (caption, pts, lab) in enumerate(examples):
        col = np.asarray(CLASS_COLOURS)[np.asarray(lab, dtype=np.int64)]
        for r in range(2):
            sub = fig.add_subplot(grid[r, 1 + i], projection="3d" if r == 1 else None)
            if r == 1:
                sub.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=col, s=0.5, depthshade=False)
                sub.view_init(elev=35, azim=-60)
                sub.set_zlim(-1, 1)
            else:
                sub.scatter(pts[:, 0], pts[:, 1], c=col, s=0.5)
                sub.set_aspect("equal")
                sub.set_title(caption + "\n(normalised, negated)", fontsize=8)
            sub.set_xlim(-1, 1)
            sub.set_ylim(-1, 1)
            sub.tick_params(labelsize=6)
    handles = [
        plt.Line2D([], [], marker="o", ls="", color=CLASS_COLOURS[k], label=CLASS_NAMES[k])
        for k in range(len(CLASS_NAMES))
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(CLASS_NAMES), fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    logger.info("wrote %s", path)
