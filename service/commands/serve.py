"""`pcan serve`: start the HTTP service (not built yet)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    @app.command("serve")
    def serve(demo: bool = typer.Option(False, "--demo", help="Serve the shipped demo model and map.")) -> None:
        """Start the retrieval service (uvicorn)."""
        typer.echo("pcan serve: the HTTP service is not built yet (see the open issues).", err=True)
        raise typer.Exit(code=2)
