"""The ``pcan`` command line, built from the ``pcan.commands`` entry points.

Each entry point names a ``register(app)`` function (``pyproject.toml``:
``[project.entry-points."pcan.commands"]``): ``service`` adds the serving half's commands,
``model_export`` the training half's. This module names no other package: the serving half's
commands are registered directly (so a checkout run without an install still serves), every other
group through its entry point. A group whose import fails because it, or a package of the
``train`` extra, is not installed (the runtime Docker image has neither) is skipped and named in
``pcan --help``; any other import error is a bug and raised.

The app is built on first use of ``app`` (``from service.cli import app``, the ``pcan`` script,
``python -m service.cli``), not on import, so importing this module loads no other half.
"""

from __future__ import annotations

import logging
import re
from importlib.metadata import EntryPoint, PackageNotFoundError, entry_points, requires

import typer

COMMAND_GROUP = "pcan.commands"
DISTRIBUTION = "pcan-service"
_OWN = "service"  # this half's entry point, registered directly

log = logging.getLogger(__name__)


def _train_extra_modules() -> set[str]:
    """Top-level import names of the ``train`` extra's packages (from the installed metadata)."""
    try:
        reqs = requires(DISTRIBUTION) or []
    except PackageNotFoundError:
        reqs = []
    names = set()
    for req in reqs:
        if re.search(r"""extra\s*==\s*["']train["']""", req):
            m = re.match(r"[A-Za-z0-9_.-]+", req)
            if m:
                names.add(m.group(0).lower().replace("-", "_"))
    return names


def _missing_optional(exc: BaseException, ep: EntryPoint) -> bool:
    """The import failed because the group's package (not a module inside it) or a ``train``
    extra package is absent."""
    if not isinstance(exc, ModuleNotFoundError) or not exc.name:
        return False
    package = ep.value.split(":")[0].split(".")[0]
    return exc.name == package or exc.name.split(".")[0] in _train_extra_modules()


def _main(verbose: bool = typer.Option(False, "--verbose", "-v", help="Debug logging.")) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    # faiss logs which CPU build it tried at INFO on every start; only its problems matter here
    logging.getLogger("faiss.loader").setLevel(logging.WARNING)


def build_app() -> tuple[typer.Typer, dict[str, str]]:
    """The CLI with every command group that imports; (app, {skipped group: why})."""
    from service.commands import register as register_service

    skipped: dict[str, str] = {}
    app = typer.Typer(
        name="pcan",
        help="PCAN LiDAR place recognition: prepare clouds, build benchmarks, train, export, "
        "serve.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    app.callback()(_main)
    register_service(app)
    for ep in sorted(entry_points(group=COMMAND_GROUP), key=lambda e: e.name):
        if ep.name == _OWN:
            continue
        try:
            register = ep.load()
        except ImportError as exc:
            if not _missing_optional(exc, ep):
                raise
            skipped[ep.name] = f"{exc} (these commands need the train extra: make install)"
            log.debug("pcan: %s commands skipped: %s", ep.name, skipped[ep.name])
            continue
        register(app)
    if skipped:
        lines = "; ".join(f"{name}: {why}" for name, why in skipped.items())
        app.info.epilog = f"Not available here: {lines}."
    return app, skipped


_built: tuple[typer.Typer, dict[str, str]] | None = None


def __getattr__(name: str):  # PEP 562: ``app`` is built on first use
    global _built
    if name in ("app", "skipped"):
        if _built is None:
            _built = build_app()
        return _built[0] if name == "app" else _built[1]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main() -> None:
    """The ``pcan`` script."""
    __getattr__("app")()


if __name__ == "__main__":
    main()
