"""The serving half imports no training half: no model_export, torch or bench in `service.*`."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FOREIGN = ("model_export", "torch", "bench")


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)


def test_every_service_module_imports_without_the_other_half() -> None:
    code = f"""
import importlib, pkgutil, sys
import service
names = [m.name for m in pkgutil.walk_packages(service.__path__, "service.")]
for name in names:
    importlib.import_module(name)
foreign = sorted(n for n in sys.modules if n.split(".")[0] in {FOREIGN!r})
assert not foreign, foreign
print(len(names))
"""
    out = _run(code)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 40  # every module was walked (cli, api, index, model, ...)


def test_cli_without_the_training_half_serves_and_says_what_is_missing() -> None:
    """As in the runtime image: model_export absent, `pcan serve` works, --help names the gap."""
    block = """
import sys
class Absent:  # as if model_export and torch were not installed
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in ("model_export", "torch"):
            raise ModuleNotFoundError(f"No module named {top!r}", name=top)
sys.meta_path.insert(0, Absent())
"""
    out = _run(block + "sys.argv = ['pcan', '--help']; from service.cli import main; main()")
    assert out.returncode == 0, out.stderr
    assert "serve" in out.stdout and "ingest" in out.stdout and "synth" not in out.stdout
    assert "Not available here: model_export" in " ".join(out.stdout.split())
    out = _run(
        block + "sys.argv = ['pcan', 'serve', '--help']; from service.cli import main; main()"
    )
    assert out.returncode == 0 and "--port" in out.stdout, out.stderr


def test_cli_loads_the_training_half_through_its_entry_point() -> None:
    out = _run("import sys; from service.cli import app, skipped; "
               "names = {c.name for c in app.registered_commands}; "
               "assert {'serve', 'train', 'synth', 'export'} <= names, names; "
               "assert not skipped, skipped; print(sorted(names))")  # fmt: skip
    assert out.returncode == 0, out.stderr + out.stdout


def test_a_broken_group_is_raised_an_absent_one_skipped(monkeypatch) -> None:
    import service.cli as cli

    def eps(value: str):
        return lambda group: [EntryPoint("extra", value, group)]

    monkeypatch.setattr(cli, "entry_points", eps("zzz_absent_package.commands:register"))
    app, skipped = cli.build_app()
    assert "No module named 'zzz_absent_package'" in skipped["extra"]
    assert "Not available here: extra" in app.info.epilog
    # a module missing *inside* an installed package is a bug, not a missing extra
    monkeypatch.setattr(cli, "entry_points", eps("json.zzz_missing:register"))
    with pytest.raises(ModuleNotFoundError):
        cli.build_app()
