"""CLI command modules. Each module defines ``register(app: typer.Typer) -> None``.

Command modules must stay light at import time: heavy imports (torch, onnxruntime, faiss)
happen inside the command functions, so ``pcan --help`` is instant.
"""

from __future__ import annotations

import importlib

import typer

MODULES = ("cloud", "serve", "ingest", "query", "maps", "reindex", "migrate", "recode")


def register(app: typer.Typer) -> None:
    """Add the serving half's commands (``pcan.commands`` entry point ``service``)."""
    for name in MODULES:
        importlib.import_module(f"{__name__}.{name}").register(app)
