"""Where does the network look? Attention pictures and mean attention per semantic class.

For a few labelled submaps of a benchmark (the synthetic town keeps a class per point), embed with
a model (ONNX via the service engine, or a torch checkpoint), then write

- ``attention_<run>_<timestamp>.png``: top and side views coloured by attention, beside the
  classes;
- ``attention_by_class.json`` / ``.md``: mean attention per class over all the submaps, with the
  share of points of each class, so "the network trusts buildings and poles, not cars" can be read
  off a table.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from model_export.benchmark import Submap, load_info, load_run, read_labels, read_submap

# PCAN's claim (CVPR 2019): attention is lower on what changes between traversals.
GROUPS = {
    "stable": ("building", "pole_sign"),
    "unstable": ("vehicle", "pedestrian", "vegetation"),
}
AttentionFn = Callable[[NDArray[np.float32]], NDArray[np.float32]]  # (B, N, 3) -> (B, N)


def onnx_attention(model_path: str | Path, threads: int = 2) -> AttentionFn:
    """Attention from an exported model."""
    from service.model.engine import Engine

    engine = Engine(model_path, threads=threads)
    return lambda clouds: engine.embed(clouds).attention


def checkpoint_attention(path: str | Path, threads: int = 2) -> AttentionFn:
    """Attention from a torch checkpoint."""
    import torch

    from model_export.network_embed import embed_clouds, load_checkpoint

    torch.set_num_threads(threads)
    model, _cfg, _extra = load_checkpoint(path)
    return lambda clouds: embed_clouds(model, clouds)[1]


def _pick(root: Path, dataset: str, count: int, seed: int) -> list[Submap]:
    info = load_info(root, dataset)
    subs = [s for run in info.runs for s in load_run(root, dataset, run, "eval")]
    subs = [s for s in subs if s.labels_path.is_file()]
    rng = np.random.default_rng(seed)
    return [
        subs[i] for i in sorted(rng.choice(len(subs), size=min(count, len(subs)), replace=False))
    ]


def attention_report(
    root: str | Path,
    dataset: str,
    attention: AttentionFn,
    out_dir: str | Path,
    *,
    count: int = 64,
    pictures: int = 4,
    seed: int = 0,
) -> dict:
    """Per-class mean attention over ``count`` labelled submaps; PNGs for the first few."""
    root, out = Path(root), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    classes = load_info(root, dataset).classes
    subs = _pick(root, dataset, count, seed)
    if not subs:
        raise ValueError(f"{root}/{dataset} has no labelled evaluation submaps")
    sums = np.zeros(len(classes))
    counts = np.zeros(len(classes), dtype=np.int64)
    all_att = []
    for start in range(0, len(subs), 8):
        chunk = subs[start : start + 8]
        clouds = np.stack([read_submap(s.path) for s in chunk])
        att = attention(clouds)
        for s, cloud, a in zip(chunk, clouds, att, strict=True):
            labels = read_labels(s)
            np.add.at(sums, labels, a)
            np.add.at(counts, labels, 1)
            all_att.append(a)
            if len(all_att) <= pictures:
                _picture(cloud, a, labels, classes, out / f"attention_{s.run}_{s.timestamp}.png", s)
    flat = np.concatenate(all_att)
    table = {
        "submaps": len(subs),
        "attention_mean": float(flat.mean()),
        "attention_std": float(flat.std()),
        "by_class": {
            name: {
                "mean_attention": float(sums[i] / counts[i]) if counts[i] else None,
                "share_of_points": float(counts[i] / counts.sum()),
            }
            for i, name in enumerate(classes)
        },
    }
    # the paper's claim: lower attention on what changes between traversals
    for group, names in GROUPS.items():
        idx = [i for i, n in enumerate(classes) if n in names]
        n = counts[idx].sum()
        table[f"{group}_mean_attention"] = float(sums[idx].sum() / n) if n else None
    st, un = table["stable_mean_attention"], table["unstable_mean_attention"]
    table["stable_minus_unstable"] = None if st is None or un is None else st - un
    (out / "attention_by_class.json").write_text(json.dumps(table, indent=2) + "\n")
    lines = ["| class | mean attention | share of points |", "|---|---|---|"]
    for name, row in table["by_class"].items():
        m = "-" if row["mean_attention"] is None else f"{row['mean_attention']:.3f}"
        lines.append(f"| {name} | {m} | {100 * row['share_of_points']:.1f}% |")
    lines.append(f"| all | {table['attention_mean']:.3f} (std {table['attention_std']:.3f}) | |")
    for group in GROUPS:
        v = table[f"{group}_mean_attention"]
        lines.append(
            f"| {group} ({', '.join(GROUPS[group])}) | {'-' if v is None else f'{v:.3f}'} | |"
        )
    d = table["stable_minus_unstable"]
    lines.append(f"| stable - unstable | {'-' if d is None else f'{d:+.3f}'} | |")
    (out / "attention_by_class.md").write_text("\n".join(lines) + "\n")
    return table


def _picture(cloud, att, labels, classes, path: Path, s: Submap) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    order = np.argsort(att)  # high attention drawn last, on top
    sc = axes[0].scatter(cloud[order, 0], cloud[order, 1], c=att[order], s=2, cmap="viridis")
    axes[0].set_title("attention, top view")
    fig.colorbar(sc, ax=axes[0], fraction=0.046)
    axes[1].scatter(cloud[order, 0], cloud[order, 2], c=att[order], s=2, cmap="viridis")
    axes[1].set_title("attention, side view (x, z)")
    cmap = plt.get_cmap("tab10")
    for i, name in enumerate(classes):
        m = labels == i
        if m.any():
            axes[2].scatter(cloud[m, 0], cloud[m, 1], s=2, color=cmap(i), label=name)
    axes[2].set_title("classes, top view")
    axes[2].legend(markerscale=4, fontsize=7, loc="upper right")
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlim(-1, 1)
    fig.suptitle(f"{s.run} {s.timestamp} (normalised, sign-flipped coordinates)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def real_attention_pictures(attention: AttentionFn, out_dir: str | Path, count: int = 2) -> list:
    """Real Oxford submaps (both runs of one place) coloured by attention -> PNG paths."""
    import matplotlib

    from model_export.real_eval import load_oxford

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = load_oxford()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # the closest cross-run pair first: the same place seen eight months apart
    a_idx = [i for i, r in enumerate(data.runs) if r == data.runs[0]]
    b_idx = [i for i, r in enumerate(data.runs) if r != data.runs[0]]
    d = np.hypot(*(data.xy[a_idx][:, None] - data.xy[b_idx][None]).transpose(2, 0, 1))
    ia, ib = np.unravel_index(np.argmin(d), d.shape)
    picks = [a_idx[ia], b_idx[ib], *[i for i in a_idx if i != a_idx[ia]][: max(0, count - 2)]]
    att = attention(data.clouds[picks])
    paths = []
    fig, axes = plt.subplots(2, len(picks), figsize=(5 * len(picks), 9), squeeze=False)
    for col, (i, a) in enumerate(zip(picks, att, strict=True)):
        cloud = data.clouds[i]
        order = np.argsort(a)
        sc = axes[0, col].scatter(cloud[order, 0], cloud[order, 1], c=a[order], s=2)
        axes[0, col].set_title(f"{data.files[i]}\ntop view", fontsize=9)
        axes[1, col].scatter(cloud[order, 0], cloud[order, 2], c=a[order], s=2)
        axes[1, col].set_title("side view (x, z)", fontsize=9)
        fig.colorbar(sc, ax=axes[0, col], fraction=0.046)
        for ax in axes[:, col]:
            ax.set_aspect("equal")
            ax.set_xlim(-1, 1)
    fig.suptitle(
        "Real Oxford RobotCar submaps (DH3D, CC BY-NC-SA 4.0) coloured by attention; "
        f"the first two are one place {d[ia, ib]:.1f} m apart, eight months apart",
        fontsize=10,
    )
    fig.tight_layout()
    path = out / "attention_oxford.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    paths.append(path)
    return paths
