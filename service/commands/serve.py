"""`pcan serve` and `pcan openapi`: run the HTTP service, write its OpenAPI document."""

from __future__ import annotations

import json
import logging
import secrets
from pathlib import Path

import typer

log = logging.getLogger(__name__)

DEMO_DATA_DIR = Path("data/demo")


def _demo_key(data_dir: Path) -> str:
    """A random write key made at the demo's first start and kept in its data dir."""
    path = data_dir / "demo_write_key.txt"
    if path.is_file():
        return path.read_text().strip()
    data_dir.mkdir(parents=True, exist_ok=True)
    key = "demo-" + secrets.token_urlsafe(18)
    path.write_text(key + "\n")
    path.chmod(0o600)
    return key


def register(app: typer.Typer) -> None:
    @app.command("serve")
    def serve(
        demo: bool = typer.Option(
            False, "--demo", help="Serve the shipped demo model; build the demo map at first start."
        ),
        host: str | None = typer.Option(None, help="Bind address (default from settings)."),
        port: int | None = typer.Option(None, help="Port (default from settings)."),
        data_dir: Path | None = typer.Option(
            None, help="SQLite catalog + faiss checkpoint folder."
        ),
        model: Path | None = typer.Option(None, help="ONNX model (manifest.json beside it)."),
        json_logs: bool = typer.Option(True, help="One JSON object per log line."),
    ) -> None:
        """Start the retrieval service (uvicorn, one process, a thread pool for requests)."""
        import uvicorn

        from service.api.app import create_app
        from service.logs import configure
        from service.settings import Settings

        settings = Settings()
        configure(settings.log_level, json_logs=json_logs)
        if demo and data_dir is None:
            data_dir = DEMO_DATA_DIR
        if data_dir is not None:
            settings.index.data_dir = data_dir
        if model is not None:
            settings.model.path = model
        if host is not None:
            settings.api.host = host
        if port is not None:
            settings.api.port = port
        if demo:
            from pydantic import SecretStr

            from service.demo import build_demo_map

            if not settings.auth.write_keys:
                key = _demo_key(settings.index.data_dir)
                settings.auth.write_keys = [SecretStr(key)]
                typer.echo(
                    f"demo write key (kept in {settings.index.data_dir}/demo_write_key.txt): {key}"
                )
        pipeline = None
        if demo:
            from service.api.app import build_pipeline
            from service.errors import PcanError

            try:
                pipeline = build_pipeline(settings)
            except PcanError as exc:
                typer.echo(f"error: {exc.title}: {exc.detail}", err=True)
                raise typer.Exit(2) from None
            counts = build_demo_map(pipeline)
            if counts:
                typer.echo(f"demo map built: {counts}")
            typer.echo(f"demo map: {pipeline.index.count()} submaps in {settings.index.data_dir}")
        typer.echo(f"serving on http://{settings.api.host}:{settings.api.port}  (docs at /docs)")
        uvicorn.run(
            create_app(settings, pipeline=pipeline),
            host=settings.api.host,
            port=settings.api.port,
            log_level=settings.log_level.lower(),
            log_config=None,
            timeout_graceful_shutdown=5,
        )

    @app.command("openapi")
    def openapi(
        out: Path = typer.Option(Path("openapi/openapi.json"), help="Where to write the document."),
        check: bool = typer.Option(False, "--check", help="Exit 1 if the file is stale."),
    ) -> None:
        """Write (or check) the OpenAPI document generated from the app."""
        from service.api.app import create_app

        text = json.dumps(create_app().openapi(), indent=2, sort_keys=True) + "\n"
        if check:
            if not out.is_file() or out.read_text() != text:
                typer.echo(f"{out} is stale: run `pcan openapi`", err=True)
                raise typer.Exit(1)
            typer.echo(f"{out} is up to date")
            return
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        typer.echo(f"wrote {out}")
