"""CLI command modules. Each module defines ``register(app: typer.Typer) -> None``.

Command modules must stay light at import time: heavy imports (torch, onnxruntime, faiss)
happen inside the command functions, so ``pcan --help`` is instant.
"""

from __future__ import annotations

import importlib

import typer

MODULES = ("synth", "evaluate", "train", "export", "attention", "calibrate")


def register(app: typer.Typer) -> None:
    """Add the training half's commands (``pcan.commands`` entry point ``model_export``); they
    need the ``train`` extra only when they run."""
    for name in MODULES:
        importlib.import_module(f"{__name__}.{name}").register(app)
