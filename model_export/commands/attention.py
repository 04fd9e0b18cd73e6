"""`pcan attention`: attention pictures and mean attention per class."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("attention")
    def attention(
        root: Path = typer.Argument(..., help="Benchmark root (PointNetVLAD layout, labelled)."),
        dataset: str = typer.Option("town", "--dataset", "-d"),
        onnx: Path = typer.Option(None, help="An exported model."),
        checkpoint: Path = typer.Option(None, help="A torch checkpoint."),
        out: Path = typer.Option(Path("runs/attention"), help="Where PNGs and tables go."),
        count: int = typer.Option(64, help="Labelled submaps averaged."),
        pictures: int = typer.Option(4, help="How many of them get a PNG."),
        threads: int = typer.Option(2),
        real: bool = typer.Option(
            True, "--real/--no-real", help="Also colour real Oxford submaps (from ../shared)."
        ),
    ) -> None:
        """Colour submaps by attention and tabulate mean attention per semantic class."""
        from model_export.attention_report import (
            attention_report,
            checkpoint_attention,
            onnx_attention,
            real_attention_pictures,
        )
        from model_export.real_eval import OXFORD_DIR

        if (onnx is None) == (checkpoint is None):
            typer.echo("error: give exactly one of --onnx or --checkpoint", err=True)
            raise typer.Exit(2)
        fn = onnx_attention(onnx, threads) if onnx else checkpoint_attention(checkpoint, threads)
        attention_report(root, dataset, fn, out, count=count, pictures=pictures)
        typer.echo((out / "attention_by_class.md").read_text())
        if real and OXFORD_DIR.is_dir():
            for path in real_attention_pictures(fn, out):
                typer.echo(f"real data: {path}")
        typer.echo(f"pictures and tables in {out}")
