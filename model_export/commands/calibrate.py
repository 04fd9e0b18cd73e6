"""`pcan calibrate`: fit the calibrated `confidence` of a model (its confidence.json)."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("calibrate")
    def calibrate_cmd(
        model: Path = typer.Option(
            None, "--model", help="The ONNX model (default: the shipped demo model)."
        ),
        out: Path = typer.Option(
            None, "--out", "-o", help="confidence.json to write (default: beside the model)."
        ),
        report: Path = typer.Option(
            Path("runs/calibrate"), "--report", help="Folder for report.json and reliability.png."
        ),
        top: int = typer.Option(5, "--top", min=1, max=50, help="Candidates verified per query."),
        threads: int = typer.Option(1, "--threads", min=1, help="Model and verify threads."),
    ) -> None:
        """Fit P(first match is the right place) leave-one-run-out on the shared Oxford
        submaps, a synthetic spinning-LiDAR town and generated garbage; write confidence.json,
        the reliability diagram, ECE and the Brier score (about a minute on one core)."""
        import json

        from model_export.calibrate import calibrate, plot_reliability, report_lines
        from service.confidence import CONFIDENCE_NAME
        from service.paths import OXFORD_DH3D
        from service.settings import DEMO_MODEL

        model = model or DEMO_MODEL
        if not model.is_file():
            typer.echo(f"pcan calibrate: model not found: {model}", err=True)
            raise typer.Exit(code=2)
        if not (OXFORD_DH3D / "locations.csv").is_file():
            typer.echo(f"pcan calibrate: the Oxford submaps are missing ({OXFORD_DH3D})", err=True)
            raise typer.Exit(code=2)
        out = out or model.parent / CONFIDENCE_NAME
        rep = calibrate(model, out, top=top, threads=threads, say=lambda m: typer.echo(m, err=True))
        report.mkdir(parents=True, exist_ok=True)
        png = plot_reliability(rep, report / "reliability.png")
        slim = {k: v for k, v in rep.items() if k not in ("oxford",)}
        slim["oxford_records"] = rep["oxford"]["records"]
        (report / "report.json").write_text(json.dumps(slim, indent=1, default=float))
        typer.echo("\n".join(report_lines(rep)))
        typer.echo(f"wrote {out}; report {report / 'report.json'}; diagram {png}")
