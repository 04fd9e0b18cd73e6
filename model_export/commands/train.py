"""`pcan train`: train PCAN or a baseline on a PointNetVLAD-layout benchmark."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

HELP = (
    "With RECIPE (a staged recipe such as model_export/recipes/demo_model.json): build a whole "
    "model, stage by stage (data, pretrain, graft, head, export) in --work; finished stages are "
    "skipped on a rerun, --stage NAME runs one, --force reruns. `make demo-model` rebuilds the "
    "shipped model this way."
    "\n\n"
    "Without RECIPE: train PCAN (or a baseline) with the released-code recipe: lazy "
    "quadruplet loss, Adam, lr 5e-5 x0.9 every 5 epochs, BN momentum schedule, "
    "rotation augmentation, hard negatives."
    "\n\n"
    "Settings come from the TrainConfig defaults, then --config FILE.json (a TrainConfig object "
    "or a run's config.json), then --set KEY=VALUE, then the named flags. With --resume and no "
    "--config, OUT/config.json is the base, so `pcan train --out runs/pcan --resume` continues "
    "a run exactly."
    "\n\n"
    "Writes OUT/config.json, OUT/last.pt (resumable), OUT/best.pt (best eval AR@1%), "
    "OUT/metrics.jsonl (one line per evaluation) and OUT/eval_final.json. "
    "Recipe for a ~1 h CPU demo: model_export/recipes/demo_pcan.json."
)


def _parse_set(items: list[str] | None) -> dict:
    """``KEY=VALUE`` pairs; VALUE is read as JSON when it parses, else kept as a string."""
    out: dict = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise typer.BadParameter(f"expected KEY=VALUE, got {item!r}", param_hint="--set")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


GRAFT_HELP = (
    "Carry a trained PointNetVLAD into PCAN's graph (the ONNX contract): backbone and NetVLAD "
    "copied, the attention branch's output layer zeroed, so the attention is 0.5 at every point "
    "and the descriptor is exactly PointNetVLAD's. Then `pcan train RECIPE --stage head` or "
    "`pcan export`."
)


def _run_recipe(
    path: Path, work: Path, stage: str | None, force: bool, device: str | None, threads: int | None
) -> None:
    """``pcan train RECIPE``: the staged runner (model_export.recipe)."""
    from model_export.recipe import STAGES, Recipe, RecipeRunner, ReferenceMismatch, is_recipe

    if not path.is_file():
        typer.echo(f"pcan train: {path}: no such file", err=True)
        raise typer.Exit(code=2)
    if not is_recipe(path):
        typer.echo(
            f"pcan train: {path} is not a staged recipe (no 'data' stage); a TrainConfig file "
            "goes with --config",
            err=True,
        )
        raise typer.Exit(code=2)
    if stage is not None and stage not in STAGES:
        typer.echo(f"pcan train: --stage must be one of {list(STAGES)}, got {stage!r}", err=True)
        raise typer.Exit(code=2)
    try:
        rec = Recipe.load(path)
    except ValueError as exc:
        typer.echo(f"pcan train: {exc}", err=True)
        raise typer.Exit(code=2) from exc
    rec = rec.overridden(device, threads)
    from model_export.recipe import configure_logging

    configure_logging()
    command = f"pcan train {path} --work {work}"
    for flag, value in (("--stage", stage), ("--device", device), ("--threads", threads)):
        command += f" {flag} {value}" if value is not None else ""
    command += " --force" if force else ""
    runner = RecipeRunner(rec, work, recipe_path=path, echo=typer.echo, command=command)
    try:
        records = runner.run(only=stage, force=force)
    except ReferenceMismatch as exc:
        typer.echo(f"pcan train: {exc}", err=True)
        raise typer.Exit(code=1) from exc
    except (RuntimeError, ValueError, OSError) as exc:
        typer.echo(f"pcan train: {exc}", err=True)
        raise typer.Exit(code=2) from exc
    for name, r in records.items():
        typer.echo(f"{name}: {work / name / 'stage.json'} ({r['elapsed_s']:.0f} s)")


def register(app: typer.Typer) -> None:
    """Add the ``train`` command to the CLI."""

    @app.command("graft", help=GRAFT_HELP)
    def graft_cmd(
        checkpoint: Path = typer.Argument(..., help="A pointnetvlad checkpoint (pcan train)."),
        out: Path = typer.Argument(..., help="The PCAN checkpoint to write (for pcan export)."),
        seed: int = typer.Option(0, "--seed", help="Seed of the attention branch's other weights."),
    ) -> None:
        from model_export.graft import graft_checkpoint

        if not checkpoint.is_file():
            typer.echo(f"pcan graft: {checkpoint}: no such file", err=True)
            raise typer.Exit(code=2)
        command = " ".join(["pcan", *sys.argv[1:]])
        try:
            info = graft_checkpoint(checkpoint, out, {"command": command}, seed=seed)
        except ValueError as exc:
            typer.echo(f"pcan graft: {exc}", err=True)
            raise typer.Exit(code=2) from exc
        typer.echo(f"{out}: {info['graft']}")

    @app.command("train", help=HELP)
    def train_cmd(
        recipe: Path | None = typer.Argument(
            None, help="A staged recipe JSON (data/pretrain/graft/head/export); see above."
        ),
        work: Path = typer.Option(
            Path("runs/recipe"), "--work", "-w", help="With RECIPE: the folder of every stage."
        ),
        stage: str | None = typer.Option(
            None, "--stage", help="With RECIPE: run this stage only (its inputs must be done)."
        ),
        force: bool = typer.Option(
            False, "--force", help="With RECIPE: rerun the stages even when they are done."
        ),
        data: str | None = typer.Option(
            None, "--data", help="Benchmark root holding <dataset>/<run>/... folders."
        ),
        dataset: str | None = typer.Option(None, "--dataset", "-d", help="Dataset under --data."),
        variant: str | None = typer.Option(
            None, "--variant", help="pcan | pointnetvlad | pn_max | pan."
        ),
        out: str | None = typer.Option(
            None, "--out", "-o", help="Run folder (config.json, last.pt, best.pt, metrics)."
        ),
        config: Path | None = typer.Option(
            None, "--config", "-c", help="JSON file with TrainConfig fields (e.g. a recipe)."
        ),
        resume: bool = typer.Option(
            False, "--resume", help="Continue OUT/last.pt: model, optimizer, step, RNGs, cache."
        ),
        epochs: int | None = typer.Option(None, "--epochs", min=1, help="Epochs (PCAN: 20)."),
        max_steps_per_epoch: int | None = typer.Option(
            None, "--max-steps-per-epoch", min=0, help="Cap steps per epoch (0 = all queries)."
        ),
        batch: int | None = typer.Option(None, "--batch", min=1, help="Queries per step."),
        positives: int | None = typer.Option(None, "--positives", min=1, help="Per query."),
        negatives: int | None = typer.Option(None, "--negatives", min=1, help="Per query."),
        loss: str | None = typer.Option(None, "--loss", help="quadruplet | triplet."),
        lr: float | None = typer.Option(None, "--lr", help="Initial learning rate (5e-5)."),
        hard_mining: bool | None = typer.Option(
            None, "--hard-mining/--no-hard-mining", help="Mine hard negatives."
        ),
        hard_from_epoch: int | None = typer.Option(
            None, "--hard-from-epoch", min=0, help="First (0-based) epoch with hard negatives."
        ),
        cache_refresh_steps: int | None = typer.Option(
            None, "--cache-refresh-steps", min=1, help="Steps between descriptor refreshes."
        ),
        num_points: int | None = typer.Option(None, "--num-points", min=1, help="Points/cloud."),
        seed: int | None = typer.Option(None, "--seed", help="Seed of init, tuples, rotations."),
        threads: int | None = typer.Option(
            None, "--threads", min=0, help="torch threads (0 = torch default)."
        ),
        device: str | None = typer.Option(None, "--device", help="auto | cpu | cuda[:i]."),
        checkpoint_every: int | None = typer.Option(
            None, "--checkpoint-every", min=0, help="Save last.pt every N steps (0 = epoch end)."
        ),
        eval_every: int | None = typer.Option(
            None, "--eval-every", min=0, help="Evaluate every N epochs (0 = only at the end)."
        ),
        cache_dir: str | None = typer.Option(
            None, "--cache-dir", help="Grouping cache (default DATA/.grouping_cache)."
        ),
        cache_workers: int | None = typer.Option(
            None, "--cache-workers", min=0, help="Processes building the grouping cache."
        ),
        settings: list[str] | None = typer.Option(
            None, "--set", help="Any TrainConfig field, KEY=VALUE (JSON value); repeatable."
        ),
        stop_after_steps: int | None = typer.Option(
            None, "--stop-after-steps", min=1, help="Save and stop after N global steps."
        ),
        progress: bool | None = typer.Option(None, "--progress/--no-progress", help="Bars."),
    ) -> None:
        if recipe is not None:
            _run_recipe(recipe, work, stage, force, device, threads)
            return
        if stage is not None or force:
            typer.echo("pcan train: --stage and --force need a RECIPE", err=True)
            raise typer.Exit(code=2)
        from model_export.train import TrainConfig, train

        flags = {
            "data": data,
            "dataset": dataset,
            "variant": variant,
            "out": out,
            "epochs": epochs,
            "max_steps_per_epoch": max_steps_per_epoch,
            "batch": batch,
            "positives": positives,
            "negatives": negatives,
            "loss": loss,
            "lr": lr,
            "hard_mining": hard_mining,
            "hard_from_epoch": hard_from_epoch,
            "cache_refresh_steps": cache_refresh_steps,
            "num_points": num_points,
            "seed": seed,
            "threads": threads,
            "device": device,
            "checkpoint_every": checkpoint_every,
            "eval_every": eval_every,
            "cache_dir": cache_dir,
            "cache_workers": cache_workers,
            "progress": progress,
        }
        try:
            # 1. Base: --config, else on --resume the run's own config.json, else defaults.
            if config is not None:
                cfg = TrainConfig.load(config)
            elif resume and out is not None and (Path(out) / "config.json").is_file():
                cfg = TrainConfig.load(Path(out) / "config.json")
            else:
                cfg = TrainConfig()
            # 2. --set, then named flags.
            cfg = cfg.override(**_parse_set(settings)).override(**flags)
        except (ValueError, TypeError, OSError) as exc:
            typer.echo(f"pcan train: {exc}", err=True)
            raise typer.Exit(code=2) from exc
        from service.errors import PcanError

        command = " ".join(["pcan", *sys.argv[1:]])
        try:
            result = train(cfg, resume=resume, stop_after_steps=stop_after_steps, command=command)
        except (PcanError, OSError, ValueError) as exc:
            typer.echo(f"pcan train: {exc}", err=True)
            raise typer.Exit(code=2) from exc
        if result is not None:
            typer.echo(
                f"{cfg.variant}: AR@1 {result['ar@1']:.2f}  AR@1% {result['ar@1%']:.2f}  "
                f"-> {Path(cfg.out) / 'eval_final.json'}"
            )
