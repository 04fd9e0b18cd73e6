"""The ``pcan`` command line. Subcommands live in small modules that register themselves."""

from __future__ import annotations

import importlib
import logging

import typer

app = typer.Typer(
    name="pcan",
    help="PCAN LiDAR place recognition: prepare clouds, build benchmarks, train, export, serve.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Each module defines register(app). Training-side modules need the `train` extra (torch);
# they are still registered when torch is missing, because they import it lazily.
COMMAND_MODULES = [
    "service.commands.cloud",
    "service.commands.serve",
    "service.commands.ingest",
    "service.commands.reindex",
    "model_export.commands.synth",
    "model_export.commands.evaluate",
    "model_export.commands.train",
    "model_export.commands.export",
    "model_export.commands.attention",
    "bench.commands",
]


def _register_all() -> None:
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            # Only skip modules that do not exist (yet); a broken import inside one is a bug.
            if exc.name is not None and name.startswith(exc.name):
                continue
            raise
        module.register(app)


@app.callback()
def _main(verbose: bool = typer.Option(False, "--verbose", "-v", help="Debug logging.")) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    # faiss logs which CPU build it tried at INFO on every start; only its problems matter here
    logging.getLogger("faiss.loader").setLevel(logging.WARNING)


_register_all()

if __name__ == "__main__":
    app()
