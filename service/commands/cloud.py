"""`pcan cloud info|convert`: inspect and convert point-cloud files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, NoReturn

import typer

FORMAT_HELP = (
    "ply, pcd, las, laz, npy, kitti-bin, pnv-bin or xyz32-bin; inferred from the name/header "
    "if omitted (a .bin outside velodyne/ or pointcloud_*/ needs it)."
)
MAX_POINTS_HELP = "Refuse clouds with more points than this."
TO_HELP = "Output format; inferred from the output name (.ply, .pcd, .las, .laz, .npy) if omitted."

cloud_app = typer.Typer(
    help="Inspect and convert point-cloud files (PLY, PCD, LAS/LAZ, KITTI/PointNetVLAD/DH3D .bin, "
    ".npy).",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    """Add the `cloud` command group to the `pcan` app."""
    app.add_typer(cloud_app, name="cloud")


def _fail(message: str) -> NoReturn:
    """Print an error line and exit with code 2 (no traceback)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


@cloud_app.command("info")
def info(
    file: Annotated[Path, typer.Argument(help="Point-cloud file to describe.")],
    fmt: Annotated[str | None, typer.Option("--format", "-f", help=FORMAT_HELP)] = None,
    max_points: Annotated[int, typer.Option("--max-points", help=MAX_POINTS_HELP)] = 2_000_000,
) -> None:
    """Print a cloud's format, point count, bounds and per-point fields."""
    import numpy as np

    from service.errors import PcanError
    from service.pointcloud.formats import read_path

    try:
        cloud = read_path(file, fmt, max_points=max_points)
    except PcanError as exc:
        _fail(f"{file}: {exc.title}: {exc.detail}")
    except OSError as exc:
        _fail(f"{file}: {exc.strerror or exc}")
    lo, hi = cloud.xyz.min(axis=0), cloud.xyz.max(axis=0)
    typer.echo(f"file:    {file}")
    typer.echo(f"format:  {cloud.format}")
    typer.echo(f"points:  {cloud.n_points}")
    for axis, a, b in zip("xyz", lo, hi, strict=True):
        typer.echo(f"{axis}:       [{a:.6g}, {b:.6g}]")
    if not cloud.fields:
        typer.echo("fields:  (none)")
    for name, values in cloud.fields.items():
        vmin, vmax = np.min(values), np.max(values)
        typer.echo(f"field:   {name} ({values.dtype}) [{vmin:.6g}, {vmax:.6g}]")


@cloud_app.command("convert")
def convert(
    src: Annotated[Path, typer.Argument(help="Input point-cloud file.")],
    dst: Annotated[Path, typer.Argument(help="Output file (overwritten).")],
    from_fmt: Annotated[str | None, typer.Option("--from", help=f"Input: {FORMAT_HELP}")] = None,
    to_fmt: Annotated[str | None, typer.Option("--to", help=TO_HELP)] = None,
    ascii: Annotated[
        bool, typer.Option("--ascii", help="Write ascii PLY or PCD (default binary).")
    ] = False,
    compressed: Annotated[
        bool, typer.Option("--compressed", help="Write PCD binary_compressed (LZF).")
    ] = False,
    max_points: Annotated[int, typer.Option("--max-points", help=MAX_POINTS_HELP)] = 2_000_000,
) -> None:
    """Convert a point cloud between formats, keeping the per-point fields the target can hold
    (a warning names the ones it cannot)."""
    from service.errors import PcanError
    from service.pointcloud.formats import infer_format, read_path, write_cloud

    try:
        target = to_fmt if to_fmt is not None else infer_format(b"", str(dst))
        cloud = read_path(src, from_fmt, max_points=max_points)
        dropped = write_cloud(
            dst, cloud.xyz, target, fields=cloud.fields, ascii=ascii, compressed=compressed
        )
    except PcanError as exc:
        _fail(f"{exc.title}: {exc.detail}")
    except OSError as exc:
        _fail(f"{exc.filename or src}: {exc.strerror or exc}")
    if dropped:
        typer.echo(
            f"warning: {target} cannot hold the fields {', '.join(dropped)}; dropped", err=True
        )
    typer.echo(f"wrote {dst} ({target}, {cloud.n_points} points)")
