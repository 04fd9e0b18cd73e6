"""`pcan export`: a training checkpoint -> model.onnx + manifest.json, checked against torch."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("export")
    def export_cmd(
        checkpoint: Path = typer.Argument(
            ..., exists=True, dir_okay=False, help="PyTorch checkpoint written by `pcan train`."
        ),
        out: Path = typer.Option(..., "--out", "-o", help="Folder for model.onnx + manifest.json."),
        opset: int = typer.Option(18, "--opset", min=17, help="ONNX opset of the graph."),
        weights: str = typer.Option(
            "fp32",
            "--weights",
            help="Weight storage: fp32 (exact), fp16 (large weights fp16, ~half size), "
            "int8-fc (NetVLAD FC int8 per channel + fp16 rest, < 25 MB; cosine >= 0.999).",
        ),
        eval_json: Path | None = typer.Option(
            None,
            "--eval-json",
            exists=True,
            dir_okay=False,
            help="JSON report of `pcan evaluate` to record in the manifest.",
        ),  # fmt: skip
        exporter: str = typer.Option(
            "torchscript", "--exporter", help="torch exporter: torchscript (fast) or dynamo."
        ),
        clouds: int = typer.Option(24, "--clouds", min=20, help="Parity clouds (half Oxford)."),
        threads: int = typer.Option(2, "--threads", min=1, help="ONNX Runtime threads for parity."),
    ) -> None:
        """Export CHECKPOINT to ONNX; writes nothing and exits 1 when torch/ORT parity fails."""
        from model_export.export import (
            EXPORTERS,
            WEIGHT_VARIANTS,
            ParityError,
            default_parity_clouds,
            export_onnx,
        )
        from model_export.network_embed import load_checkpoint

        if weights not in WEIGHT_VARIANTS:
            typer.echo(f"pcan export: --weights must be one of {WEIGHT_VARIANTS}", err=True)
            raise typer.Exit(code=2)
        if exporter not in EXPORTERS:
            typer.echo(f"pcan export: --exporter must be one of {EXPORTERS}", err=True)
            raise typer.Exit(code=2)
        evaluation = json.loads(eval_json.read_text()) if eval_json else None
        _, config, _ = load_checkpoint(checkpoint)
        training = {"checkpoint": str(checkpoint)}
        try:
            path = export_onnx(
                checkpoint,
                out,
                opset=opset,
                weights=weights,
                parity_clouds=default_parity_clouds(config.num_points, clouds),
                training_info=training,
                evaluation=evaluation,
                exporter=exporter,
                threads=threads,
            )
        except ParityError as exc:
            typer.echo("pcan export: parity failed, nothing written", err=True)
            typer.echo(json.dumps(exc.figures, indent=2), err=True)
            raise typer.Exit(code=1) from None
        manifest = json.loads((path.parent / "manifest.json").read_text())
        typer.echo(
            f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB, sha {manifest['sha256'][:12]})"
        )
        typer.echo(
            json.dumps({"parity": manifest["parity"], "variants": manifest["variants"]}, indent=2)
        )
