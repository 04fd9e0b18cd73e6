"""Learning curves of training runs (``curve.jsonl``, written when ``curve_every_steps`` > 0).

``python -m bench.learning.curves runs/a runs/b --out curves.png`` draws, against global steps, the
loss, recall@1 on training places, held-out AR@1 and real Oxford recall@1 of every run; each
run's step-0 point (the untrained network, same preprocessing) is a dashed line of its colour.

``python -m bench.learning.curves out/pcan/results.json out/pnv/results.json --out s.png`` draws the
issue's targets themselves from ``device_train run`` results (``--score-every``): AR@1 and AR@5 on
the fresh-seed town and real Oxford recall@1 against steps, from the untrained network (step 0,
also a dashed line) through every mid-run score to the trained network, with the target
(dotted, from the first file's untrained value).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

PANELS = (
    ("loss", "training loss (mean since last point)", 1.0),
    ("train_recall@1", "recall@1, training places (%)", 100.0),
    ("eval_ar@1", "AR@1, held-out runs (%)", 1.0),
    ("real_recall@1", "recall@1, real Oxford cross-run (%)", 100.0),
)
# drawn when a run's curve scores a fresh town too (TrainConfig.curve_fresh), with the target
FRESH_PANEL = ("fresh_ar@1", "AR@1, fresh-seed town (%)", 1.0)


def read_curve(run: Path) -> list[dict]:
    """The points of one run, in step order."""
    path = Path(run) / "curve.jsonl"
    points = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return sorted(points, key=lambda p: p["global_step"])


SCORE_PANELS = (
    ("fresh_town", "ar1", "AR@1, fresh-seed town (%)", 1.0),
    ("fresh_town", "ar5", "AR@5, fresh-seed town (%)", 1.0),
    ("oxford", "recall@1", "recall@1, real Oxford cross-run (%)", 100.0),
)


def target(group: str, key: str, untrained: float) -> float | None:
    """The target for a panel, from the untrained value (in the panel's units)."""
    if (group, key) == ("fresh_town", "ar1"):
        return untrained + 15.0
    if (group, key) == ("oxford", "recall@1"):
        return max(untrained + 10.0, 80.0)
    return None


def read_scores(results: Path) -> list[dict]:
    """``results.json`` of ``device_train run`` -> [{"step", "fresh_town", "oxford"}, ...] in step
    order: the untrained network at step 0, the mid-run scores, the trained network last."""
    return _score_points(json.loads(Path(results).read_text()))


def _score_points(res: dict) -> list[dict]:
    points = [{"step": 0, **res["untrained"]}]
    points += [p for p in res.get("scores", []) if p["step"] > 0]
    if "trained" in res and res.get("steps", 0) > points[-1]["step"]:
        points.append({"step": res["steps"], **res["trained"]})
    return points


def plot_scores(results: list[Path], out: Path, title: str = "") -> Path:
    """One PNG with a panel per target and a line per ``results.json``."""
    fig, axes, plt = _figure(len(SCORE_PANELS))
    for i, path in enumerate(results):
        res = json.loads(Path(path).read_text())
        points = _score_points(res)
        name = res.get("config", {}).get("variant") or Path(path).parent.name
        for ax, (group, key, label, scale) in zip(axes, SCORE_PANELS, strict=True):
            have = [p for p in points if p.get(group, {}).get(key) is not None]
            if not have:
                continue
            xs = [p["step"] for p in have]
            ys = [p[group][key] * scale for p in have]
            _line(ax, xs, ys, f"C{i}", name, label, baseline=True)
            goal = target(group, key, ys[0]) if i == 0 and xs[0] == 0 else None
            if goal is not None:
                ax.axhline(goal, color="0.4", ls=":", lw=1.0, label="target")
    axes[0].legend(fontsize=7)
    return _save(fig, plt, out, title)


def _figure(n_panels: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n_panels, figsize=(4.2 * n_panels, 3.6))
    return fig, axes, plt


def _line(
    ax,
    xs: list,
    ys: list,
    colour: str,
    name: str,
    label: str,
    baseline: bool,
) -> None:
    """One run in one panel; its step-0 value (the untrained network) dashed across."""
    ax.plot(xs, ys, "o-", color=colour, label=name, ms=3)
    if baseline and xs[0] == 0:
        ax.axhline(ys[0], color=colour, ls="--", lw=0.8)
    ax.set_title(label, fontsize=9)
    ax.set_xlabel("step")


def _save(fig, plt, out: Path, title: str) -> Path:
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def plot_curves(runs: list[Path], out: Path, title: str = "") -> Path:
    """One PNG with a panel per metric and a line per run (a fresh-town panel, with the issue's
    +15 AR@1 target over the first run's step 0, when a curve scores one)."""
    curves = [read_curve(run) for run in runs]
    fresh = any(FRESH_PANEL[0] in p for points in curves for p in points)
    panels = (*PANELS, FRESH_PANEL) if fresh else PANELS
    fig, axes, plt = _figure(len(panels))
    for i, (run, points) in enumerate(zip(runs, curves, strict=True)):
        for ax, (key, label, scale) in zip(axes, panels, strict=True):
            xs = [p["global_step"] for p in points if p.get(key) is not None]
            ys = [p[key] * scale for p in points if p.get(key) is not None]
            if xs:
                _line(ax, xs, ys, f"C{i}", Path(run).name, label, baseline=key != "loss")
            if xs and key == FRESH_PANEL[0] and i == 0 and xs[0] == 0:
                ax.axhline(target("fresh_town", "ar1", ys[0]), color="0.4", ls=":", label="target")
    axes[0].legend(fontsize=7)
    return _save(fig, plt, out, title)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "runs",
        nargs="+",
        type=Path,
        help="run folders holding curve.jsonl, or device_train results.json files",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/curves.png"))
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    if all(p.is_file() and p.suffix == ".json" for p in args.runs):
        print(plot_scores(args.runs, args.out, args.title))
    elif any(p.is_file() for p in args.runs):
        parser.error("give either run folders (curve.jsonl) or results.json files, not both")
    else:
        print(plot_curves(args.runs, args.out, args.title))


if __name__ == "__main__":
    main()
