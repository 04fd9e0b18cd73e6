"""CLI command modules. Each module defines ``register(app: typer.Typer) -> None``.

Command modules must stay light at import time: heavy imports (torch, onnxruntime, faiss)
happen inside the command functions, so ``pcan --help`` is instant.
"""
