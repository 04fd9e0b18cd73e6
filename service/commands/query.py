"""`pcan query FILE`: ask a running service which mapped places a cloud resembles."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

_KNOWN_MATCH_KEYS = {"rank", "distance", "submap", "distance_m"}


def register(app: typer.Typer) -> None:
    """Add ``pcan query``."""
    app.command("query")(query)


def query(
    file: Annotated[Path, typer.Argument(help="The query point cloud (any supported format).")],
    url: Annotated[str, typer.Option(help="Base URL of the service.")] = "http://127.0.0.1:8000",
    key: Annotated[
        str | None, typer.Option(envvar="PCAN_API_KEY", help="API key (or $PCAN_API_KEY).")
    ] = None,
    top_k: Annotated[int, typer.Option("--top-k", help="How many matches.")] = 5,
    fmt: Annotated[
        str | None,
        typer.Option("--format", help="Cloud format (default: from the name/header)."),
    ] = None,
    near: Annotated[
        tuple[float, float, float] | None,
        typer.Option(
            "--near", metavar="N E R", help="Only submaps within R metres of northing N, easting E."
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the whole answer as JSON.")
    ] = False,
    attention_ply: Annotated[
        Path | None,
        typer.Option(
            "--attention-ply",
            metavar="OUT.ply",
            help="Write the query cloud with a per-point `attention` field (asks attention=input).",
        ),
    ] = None,
    form: Annotated[
        list[str] | None,
        typer.Option("--form", metavar="KEY=VALUE", help="Extra form field (repeatable)."),
    ] = None,
    timeout: Annotated[float, typer.Option(help="Seconds per request.")] = 60.0,
) -> None:
    """Upload FILE to POST /v1/query and print the ranked matches (a table, or JSON)."""
    import logging

    from service.client import PcanClient, PcanClientError

    logging.getLogger("httpx").setLevel(logging.WARNING)
    extra = {}
    for item in form or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            _fail(f"--form takes KEY=VALUE, got {item!r}")
        extra[name] = value
    cloud = _local_cloud(file, fmt) if attention_ply is not None else None
    attention = "input" if attention_ply is not None else "none"
    try:
        with PcanClient(url, key=key, timeout=timeout) as client:
            result = client.query(
                file, format=fmt, top_k=top_k, near=near, attention=attention, **extra
            )
    except PcanClientError as exc:
        _fail(f"{exc.status or 'no answer'} {exc.title}: {exc.detail}")
    except OSError as exc:
        _fail(f"{file}: {exc.strerror or exc}")
    if attention_ply is not None:
        _write_attention(attention_ply, cloud, result.attention)
    if as_json:
        typer.echo(json.dumps(result.raw, indent=2))
    else:
        _print_table(result, near is not None)
    if attention_ply is not None:
        typer.echo(f"wrote {attention_ply} ({cloud.n_points} points with attention)", err=True)


def _fail(message: str):
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _local_cloud(file: Path, fmt: str | None):
    """The query cloud decoded here, as the service decodes it (for the attention PLY)."""
    from service.errors import PcanError
    from service.pointcloud.formats import read_path

    try:
        return read_path(file, fmt, max_points=50_000_000)
    except PcanError as exc:
        _fail(f"{file}: {exc.title}: {exc.detail}")
    except OSError as exc:
        _fail(f"{file}: {exc.strerror or exc}")


def _write_attention(out: Path, cloud, attention) -> None:
    """The input cloud with its fields and the per-input-point attention, as binary PLY."""
    import numpy as np

    from service.pointcloud.formats import write_ply

    if attention is None or attention.mode != "input" or len(attention.values) != cloud.n_points:
        got = "none" if attention is None else f"{attention.mode}, {len(attention.values)} values"
        _fail(f"the service sent no per-point attention for {cloud.n_points} points ({got})")
    fields = {**cloud.fields, "attention": np.asarray(attention.values, dtype=np.float32)}
    write_ply(out, cloud.xyz, fields)


def _print_table(result, with_metres: bool) -> None:
    """One line per match; scalar match fields the client does not know get their own column."""
    extra_keys: list[str] = []
    for m in result.matches:
        for k, v in m.raw.items():
            if k not in _KNOWN_MATCH_KEYS and k not in extra_keys and _scalar(v):
                extra_keys.append(k)
    head = ["rank", "id", "distance"] + (["metres"] if with_metres else [])
    head += ["run", "northing", "easting", *extra_keys]
    rows = []
    for m in result.matches:
        row = [str(m.rank), m.submap.id, f"{m.distance:.4f}"]
        if with_metres:
            row.append("" if m.distance_m is None else f"{m.distance_m:.1f}")
        row += [m.submap.run or "", _num(m.submap.northing), _num(m.submap.easting)]
        row += [_text(m.raw.get(k)) for k in extra_keys]
        rows.append(row)
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, *rows]:
        typer.echo("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    if not rows:
        typer.echo("(no matches: the map is empty or nothing is near the prior)")
    v = result.verification
    conf = "-" if result.confidence is None else f"{100 * result.confidence:.0f} %"
    line = f"verification {v.status}"
    if v.status not in ("off", "unavailable", "unverifiable"):
        line += f" ({v.verified} of {v.checked} checked verified)"
    typer.echo(f"{line}; confidence {conf} (P first match is the right place)")
    if v.detail:
        typer.echo(f"  {v.detail}")
    q = result.query_quality
    if q:
        ext = "x".join(f"{x:.1f}" for x in q["extent_m"]) + " m" if q.get("extent_m") else "-"
        typer.echo(
            f"query: {q['kept_points']} kept points, filler {100 * q['filler_share']:.0f} %, "
            f"voxel {q['voxel_m']:.2f} m, extent {ext}, rank {q.get('rank', '-')}, "
            f"{q['outside_crop']} outside the crop"
        )
    timings = ", ".join(f"{k} {v:.0f}" for k, v in result.timings_ms.items())
    typer.echo(f"model {result.model[:12]}  ms: {timings}")


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, str | int | float | bool)


def _num(v: float | None) -> str:
    return "" if v is None else f"{v:.1f}"


def _text(v: Any) -> str:
    if v is None:
        return ""
    return f"{v:.4g}" if isinstance(v, float) else str(v)
