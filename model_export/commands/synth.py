"""`pcan synth`: generate the synthetic multi-traversal LiDAR town benchmark."""

from __future__ import annotations

import sys
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    """Add the ``synth`` command to the CLI."""

    @app.command("synth")
    def synth(
        out: Path = typer.Argument(..., help="Benchmark root; writes OUT/<dataset>/..."),
        runs: int = typer.Option(2, "--runs", help="Traversals of the route (>= 2)."),
        seed: int = typer.Option(0, "--seed", help="Town and run seed (same seed = same bytes)."),
        size: str = typer.Option(
            "small",
            "--size",
            help="small (test, seconds) | medium (training, ~6 min) | "
            "compact (the demo model's 2.6 km town) | large.",
        ),
        dataset: str = typer.Option("town", "--dataset", help="Dataset folder name."),
        workers: int = typer.Option(2, "--workers", help="Worker processes (output is identical)."),
        plot: bool = typer.Option(True, "--plot/--no-plot", help="Write overview.png."),
        sensor: str = typer.Option(
            "spinning",
            "--sensor",
            help="spinning (16-beam, 360 deg every 3 m) | spinning32 | spinning64 | spinning128 "
            "(fleet units: more beams, 80-100 m range, the motion skew of a 10 Hz sweep) | "
            "pushbroom (a vertical 2D fan every 0.25 m, like Oxford RobotCar's SICK LMS-151). "
            "A comma list (pushbroom,spinning64) cycles over the runs: one town, several sensors.",
        ),
        single_scan: bool = typer.Option(
            False,
            "--single-scan",
            help="Spinning sensors: each submap is one sweep (what a vehicle uploads), not the "
            "scans of a 20 m window.",
        ),
        greenery: float = typer.Option(
            1.0,
            "--greenery",
            min=0.1,
            max=10.0,
            help="Vegetation density: street-tree lines, spacing and yard trees scale with it "
            "(1 = the original town; 3 = Oxford-like streets).",
        ),
        max_floors: int = typer.Option(
            7,
            "--max-floors",
            min=2,
            max=20,
            help="Buildings have 2..N storeys of 3 m (7 = the original town; 4 = Oxford-like "
            "heights).",
        ),
        seasons: float = typer.Option(
            0.0,
            "--seasons",
            min=0.0,
            max=1.0,
            help="Seasonal vegetation change between runs, 0..1: each run shrinks crowns, leaves "
            "some trees bare and cuts hedges back (0 = the original town).",
        ),
        beam_dropout: float = typer.Option(
            0.0,
            "--beam-dropout",
            min=0.0,
            max=0.75,
            help="Spinning sensors: each beam is silent for a whole sweep with this probability "
            "(a failed or blocked laser). Drawn per scan; 0 = off.",
        ),
        range_cut: float = typer.Option(
            0.0,
            "--range-cut",
            min=0.0,
            max=0.8,
            help="Each scan's max range is the sensor's times U(1 - CUT, 1) (dark or wet "
            "surfaces). 0 = off.",
        ),
        dropout_spread: float = typer.Option(
            0.0,
            "--dropout-spread",
            min=0.0,
            max=0.5,
            help="Each scan loses the sensor's dropout plus U(0, SPREAD) of its returns. 0 = off.",
        ),
    ) -> None:
        """Generate a procedural town seen on several runs, in the PointNetVLAD layout."""
        from tqdm import tqdm

        from model_export.synth.generate import SENSORS, SIZES, generate, run_sensors

        if size not in SIZES:
            raise typer.BadParameter(f"choose one of {', '.join(SIZES)}", param_hint="--size")
        try:
            per_run = run_sensors(sensor, max(runs, 1))
        except ValueError:
            raise typer.BadParameter(
                f"choose one of {', '.join(SENSORS)}, or a comma list of them",
                param_hint="--sensor",
            ) from None
        if single_scan and all(s == "pushbroom" for s in per_run):
            raise typer.BadParameter("needs a spinning sensor", param_hint="--single-scan")
        command = " ".join(["pcan", *sys.argv[1:]]) if sys.argv else "pcan synth"
        with tqdm(desc=f"synth {size}", unit="submap") as bar:

            def progress(done: int, total: int) -> None:
                bar.total = total
                bar.update(done)

            info = generate(
                out,
                dataset=dataset,
                runs=runs,
                seed=seed,
                size=size,
                workers=workers,
                plot=plot,
                command=command,
                progress=progress,
                sensor=sensor,
                greenery=greenery,
                max_floors=max_floors,
                seasons=seasons,
                single_scan=single_scan,
                beam_dropout=beam_dropout,
                range_cut=range_cut,
                dropout_spread=dropout_spread,
            )
        n = sum(sum(v.values()) for v in info.generator["submaps"].values())
        typer.echo(f"wrote {out / dataset}: {len(info.runs)} runs, {n} submaps")
