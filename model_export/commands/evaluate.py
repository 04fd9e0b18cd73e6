"""`pcan evaluate`: the PointNetVLAD protocol for a handcrafted or learned descriptor."""

from __future__ import annotations

from pathlib import Path

import typer


def _split_runs(runs: list[str] | None) -> list[str] | None:
    """Accept repeated ``--runs a --runs b`` and comma lists ``--runs a,b``."""
    if not runs:
        return None
    return [r.strip() for item in runs for r in item.split(",") if r.strip()]


def _fail(message: str) -> typer.Exit:
    typer.echo(f"pcan evaluate: {message}", err=True)
    return typer.Exit(code=2)


def _verify_eval(root: Path, onnx: Path | None, top: int, threads: int, out: Path) -> None:
    import json

    from model_export.verify_eval import verify_report
    from service.settings import Settings

    if not (root / "locations.csv").is_file():
        raise _fail(
            f"--verify needs metric submaps: {root}/locations.csv is missing (columns file, "
            "run, northing, easting; the layout of ../shared/data/oxford_robotcar_dh3d). "
            "PointNetVLAD benchmark clouds are normalised and have no metric frame."
        )
    settings = Settings()
    if onnx is not None:
        settings.model.path = onnx
    settings.model.threads = settings.verify.threads = threads
    report, lines = verify_report(settings, top, root, out / "reliability.png")
    typer.echo("\n".join(lines))
    out.mkdir(parents=True, exist_ok=True)
    (out / "verify.json").write_text(json.dumps(report, indent=1))
    typer.echo(f"report: {out / 'verify.json'}")


def register(app: typer.Typer) -> None:
    @app.command("evaluate")
    def evaluate_cmd(
        root: Path = typer.Argument(
            ...,
            help="Benchmark root <root>/<dataset>/<run>/..., or a folder of metric submaps with "
            "a locations.csv (the Oxford DH3D layout of ../shared/data) for --verify.",
        ),
        dataset: str | None = typer.Option(
            None, "--dataset", "-d", help="Dataset folder under ROOT (benchmark layout)."
        ),
        descriptor: str | None = typer.Option(
            None, "--descriptor", help="Handcrafted descriptor: range-height, ring-key, ring-fft."
        ),
        checkpoint: Path | None = typer.Option(
            None, "--checkpoint", help="PyTorch training checkpoint (needs the train extra)."
        ),
        onnx: Path | None = typer.Option(None, "--onnx", help="Exported ONNX model."),
        runs: list[str] | None = typer.Option(
            None, "--runs", help="Evaluation runs (repeat or comma-separate); default: all."
        ),
        out: Path = typer.Option(
            Path("runs/eval"), "--out", "-o", help="Folder for the JSON report and PNG."
        ),
        batch_size: int = typer.Option(16, "--batch-size", min=1, help="Submaps per embed call."),
        progress: bool = typer.Option(True, "--progress/--no-progress", help="Progress bar."),
        verify: bool = typer.Option(
            False,
            "--verify",
            help="Cross-run answers with geometric verification of the top --verify-top, as "
            "the service answers, by offset band of the nearest true submap (0-5, 5-10, 10-15, "
            "15-25 m): descriptor and verified recall@1, verified precision, true candidates "
            "accepted; and the reliability diagram of `confidence` (PNG). On metric submaps "
            "(ROOT with locations.csv; --onnx, default the shipped demo model).",
        ),
        verify_top: int = typer.Option(5, "--verify-top", min=1, max=50),
        threads: int = typer.Option(1, "--threads", min=1, help="Model and verify threads."),
    ) -> None:
        """Average recall (AR@1, AR@5, AR@1%) over all run pairs, PointNetVLAD protocol; with
        --verify, recall with and without geometric verification on metric submaps."""
        if verify:
            _verify_eval(root, onnx, verify_top, threads, out)
            return
        if dataset is None:
            raise _fail("--dataset is required (or --verify on a folder with locations.csv)")
        from model_export.benchmark import build_eval_sets
        from model_export.evaluate import evaluate, write_report
        from service.errors import PcanError

        chosen = [n for n, v in (("--descriptor", descriptor), ("--checkpoint", checkpoint),
                                 ("--onnx", onnx)) if v is not None]  # fmt: skip
        if len(chosen) != 1:
            raise _fail(f"give exactly one of --descriptor, --checkpoint, --onnx (got {chosen})")

        # 1. The descriptor function; learned ones come from modules built elsewhere.
        if descriptor is not None:
            from model_export.baselines import HANDCRAFTED, handcrafted_embed

            if descriptor not in HANDCRAFTED:
                raise _fail(f"unknown --descriptor {descriptor!r}; choose {sorted(HANDCRAFTED)}")
            make_embed, source, name = handcrafted_embed, descriptor, descriptor
        elif checkpoint is not None:
            try:
                from model_export.network_embed import checkpoint_embed
            except ImportError as exc:
                raise _fail(
                    "--checkpoint needs model_export.network_embed.checkpoint_embed and torch "
                    f"(not built yet, or the train extra is missing): {exc}"
                ) from exc
            make_embed, source, name = checkpoint_embed, checkpoint, checkpoint.stem
        else:
            try:
                import service.model.engine  # noqa: F401 - the serving engine (onnxruntime)
            except ImportError as exc:
                raise _fail(f"--onnx needs service.model.engine (onnxruntime): {exc}") from exc
            from model_export.benchmark import onnx_embed

            make_embed, source, name = onnx_embed, onnx, onnx.stem

        # 2. Sets, descriptors, protocol, report.
        try:
            sets = build_eval_sets(root, dataset, _split_runs(runs))
            embed = make_embed(source)
            result = evaluate(sets, embed, name=name, batch_size=batch_size, progress=progress)
        except (PcanError, FileNotFoundError) as exc:
            raise _fail(str(exc)) from exc
        json_path, png_path = write_report(result, out, prefix=f"eval_{dataset}_{name}")

        # 3. Summary and per-pair table.
        typer.echo(f"{name} on {dataset}: {result.n_pairs} run pairs")
        typer.echo(f"AR@1 {result.ar1:6.2f}   AR@5 {result.ar5:6.2f}   AR@1% {result.ar1p:6.2f}")
        typer.echo(
            f"chance (random ranking): AR@1 {result.chance_ar1:6.2f}   "
            f"AR@1% {result.chance_ar1p:6.2f}"
        )
        typer.echo(f"{'db run':<24} {'query run':<24} {'queries':>7} {'skip':>5} {'k1%':>4} "
                   f"{'R@1':>7} {'R@1%':>7}")  # fmt: skip
        for p in result.pairs:
            r1 = "-" if p["recall@1"] is None else f"{p['recall@1']:.2f}"
            r1p = "-" if p["recall@1%"] is None else f"{p['recall@1%']:.2f}"
            typer.echo(
                f"{p['db_run']:<24} {p['query_run']:<24} {p['n_queries']:>7} "
                f"{p['n_skipped']:>5} {p['one_percent_k']:>4} {r1:>7} {r1p:>7}"
            )
        typer.echo(f"report: {json_path}" + (f"  plot: {png_path}" if png_path else ""))
