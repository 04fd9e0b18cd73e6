"""The first `make serve`: it installs the serving half alone and says so, the service runs on
that install, and the demo-map build reports its progress.

- the Makefile's two stamps (a fake pip in a scratch venv): `make serve` installs the base
  dependencies only, `make test` adds the train and dev extras, neither order reinstalls or
  removes what the other did, and each install prints one line saying what and why;
- the service starts and answers ``/readyz`` with every module that only an extra provides
  blocked (as on the runtime-only venv);
- ``BuildProgress``: a line per ~10 % when stderr is no terminal, a bar on one, an end line with
  the time.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from service.demo import BuildProgress, ingest_prepared

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())

# The modules each distribution of the train and dev extras provides (and the serving half must
# not need). Kept equal to pyproject.toml's extras by a test below.
EXTRA_MODULES = {
    "torch": "torch",
    "onnx": None,  # also a base dependency
    "onnxscript": "onnxscript",
    "matplotlib": "matplotlib",
    "trimesh": "trimesh",
    "embreex": "embreex",
    "pytest": "pytest",
    "pytest-xdist": "xdist",
    "openvino": "openvino",
    "hypothesis": "hypothesis",
    "ruff": "ruff",
    "schemathesis": "schemathesis",
    "pyyaml": "yaml",
    "playwright": "playwright",
    "milvus": "milvus",  # the milvus package's server binary, for tests/milvus_server.py
}


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower()


# --- the Makefile's installs ---------------------------------------------------------------


@pytest.fixture
def scratch(tmp_path: Path) -> Path:
    """A folder with pyproject.toml and a .venv whose pip only logs its arguments."""
    if shutil.which("make") is None:
        pytest.skip("no make")
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    bin_ = tmp_path / ".venv" / "bin"
    bin_.mkdir(parents=True)
    (bin_ / "python").write_text("#!/bin/sh\nexit 0\n")
    (bin_ / "pip").write_text(f'#!/bin/sh\necho "$*" >> {tmp_path / "pip.log"}\n')
    for f in ("python", "pip"):
        (bin_ / f).chmod(0o755)
    os.utime(tmp_path / "pyproject.toml", (1_000_000, 1_000_000))  # older than any stamp
    return tmp_path


def _make(scratch: Path, target: str) -> tuple[str, list[str]]:
    """Run a target in ``scratch`` -> (its output, the pip calls it made)."""
    log = scratch / "pip.log"
    log.unlink(missing_ok=True)
    out = subprocess.run(
        ["make", "-s", "-f", str(REPO / "Makefile"), "-C", str(scratch), target],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    calls = log.read_text().splitlines() if log.is_file() else []
    return out.stdout, calls


def test_serve_installs_the_runtime_half_then_test_adds_the_extras(scratch: Path) -> None:
    out, pip = _make(scratch, "install-serve")
    assert pip == ["install -q -e ."]
    assert "installing the runtime (serving) dependencies into .venv: first start" in out
    assert "no torch or dev tools" in out
    assert _make(scratch, "install-serve") == ("", [])  # current: silent, no pip

    out, pip = _make(scratch, "install")
    assert pip == ["install -q -e .[train,dev]"]
    assert "installing the runtime, training and dev dependencies into .venv" in out
    assert "the tests need the training and dev extras, which make serve leaves out" in out
    # the full install covers serving: `make serve` after `make test` runs no pip
    assert _make(scratch, "install-serve") == ("", [])
    assert _make(scratch, "install") == ("", [])


def test_a_changed_pyproject_reinstalls_each_half_and_says_why(scratch: Path) -> None:
    _make(scratch, "install")
    later = time.time() + 100  # newer than both stamps, whatever the clock's resolution
    os.utime(scratch / "pyproject.toml", (later, later))
    out, pip = _make(scratch, "install-serve")
    assert pip == ["install -q -e ."]  # pip only adds: the extras stay installed
    assert "pyproject.toml changed since the last install" in out
    out, pip = _make(scratch, "install")
    assert pip == ["install -q -e .[train,dev]"]
    assert "pyproject.toml changed since the last install" in out


def test_a_venv_from_before_the_runtime_stamp_is_not_reinstalled(scratch: Path) -> None:
    (scratch / ".venv" / ".installed").touch()  # a full install made by the old Makefile
    assert _make(scratch, "install-serve") == ("", [])
    assert (scratch / ".venv" / ".installed-runtime").is_file()


def test_make_serve_depends_on_the_runtime_install_only() -> None:
    out = subprocess.run(
        ["make", "-n", "-p", "-f", str(REPO / "Makefile"), "serve"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    rule = re.search(r"^serve: (.*)$", out.stdout, re.MULTILINE)
    assert rule is not None, out.stdout[-2000:]
    assert rule.group(1).split() == [".venv/.installed-runtime"]
    assert re.search(r"^test: \.venv/\.installed$", out.stdout, re.MULTILINE)


# --- the serving half on the runtime install -----------------------------------------------


def test_the_extras_are_the_modules_the_serving_test_blocks() -> None:
    extras = PYPROJECT["project"]["optional-dependencies"]
    names = {_name(r) for group in ("train", "dev") for r in extras[group]}
    assert names == set(EXTRA_MODULES), "update EXTRA_MODULES to match pyproject.toml"
    base = {_name(r) for r in PYPROJECT["project"]["dependencies"]}
    only_extras = {d for d, m in EXTRA_MODULES.items() if m}
    assert not base & only_extras, "a module this test blocks is a base dependency"


def test_the_service_starts_without_any_extra() -> None:
    """As on the venv `make serve` installs: no train or dev extra. The app starts on the demo
    model, answers /healthz and /readyz, and no blocked module got loaded (an optional probe, as
    numba's for yaml or engine=auto's for openvino, meets ModuleNotFoundError as it would there)."""
    blocked = sorted(m for m in EXTRA_MODULES.values() if m)
    code = f"""
import sys, tempfile
from pathlib import Path
BLOCKED = {blocked!r}
class Absent:  # as if the train and dev extras were not installed
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{top!r}}", name=top)
sys.meta_path.insert(0, Absent())
from fastapi.testclient import TestClient
from service.api.app import create_app
from service.settings import DEMO_MODEL, Settings
s = Settings()
s.model.path = DEMO_MODEL
s.model.threads = 1
# the default engine=auto, which meets no openvino here; fp32: the int8 quantisation is not paid
s.model.precision = "fp32"
s.index.data_dir = Path(tempfile.mkdtemp())
with TestClient(create_app(s)) as c:
    assert c.get("/healthz").status_code == 200
    r = c.get("/readyz")
    assert r.status_code == 200 and r.json()["status"] == "ready", r.text
    info = c.get("/v1/info")
    assert info.status_code == 200
    engine = info.json()["engine"]
    assert engine["requested"]["engine"] == "auto" and engine["engine"] == "onnxruntime", engine
    notes = dict((x["engine"], x["note"]) for x in engine["candidates"])
    assert notes["openvino"] == "openvino is not installed", engine
loaded = sorted(n for n in sys.modules if n.split(".")[0] in BLOCKED)
assert not loaded, loaded
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=300
    )
    assert out.returncode == 0, out.stderr[-4000:]


# --- the demo-map build's progress ---------------------------------------------------------


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_progress_without_a_terminal_is_a_line_per_tenth_and_an_end_line() -> None:
    stream, clock = io.StringIO(), _Clock()
    p = BuildProgress(stream, clock=clock)
    assert p.tty is False  # a StringIO is no terminal
    p.start("town", 132)
    for _ in range(132):  # one at a time: still one line per tenth, not per submap
        p.advance(1)
    p.start("oxford", 35)
    p.advance(16)
    p.advance(16)
    p.advance(3)
    clock.t += 23.4
    assert p.finish() == pytest.approx(23.4)
    lines = stream.getvalue().splitlines()
    town = [line for line in lines if "map town" in line]
    assert town[0] == "building the demo map town: 0/132 submaps embedded"
    assert town[-1] == "building the demo map town: 132/132 submaps embedded"
    assert len(town) == 11  # 0 and each tenth
    assert "building the demo map oxford: 16/35 submaps embedded" in lines
    assert lines[-1] == "demo maps built in 23.4 s: town 132, oxford 35 submaps"
    assert "\r" not in stream.getvalue()


def test_progress_on_a_terminal_is_a_bar() -> None:
    stream = io.StringIO()
    p = BuildProgress(stream, tty=True)
    p.start("town", 132)
    p.advance(132)
    p.finish()
    text = stream.getvalue()
    assert "\r" in text and "building the demo map town: 132/132 submaps embedded |" in text
    assert text.splitlines()[-1].startswith("demo maps built in ")


def test_nothing_built_prints_nothing() -> None:
    stream = io.StringIO()
    assert BuildProgress(stream).finish() is None
    assert stream.getvalue() == ""


class _Pipeline:
    """What ``ingest_prepared`` uses of a pipeline: store_embedded stores every item."""

    def __init__(self) -> None:
        self.stored: list[str] = []

    def store_embedded(self, chunk, items, upsert=False):
        assert len(chunk) == len(items) <= 16
        self.stored += [i.meta.id for i in items]
        return items, {}


def test_ingest_reports_each_chunk_to_the_progress() -> None:
    stream = io.StringIO()
    p, pipeline = BuildProgress(stream), _Pipeline()
    n = 40
    clouds = np.zeros((n, 8, 3), np.float32)
    stored = ingest_prepared(
        pipeline, "town", [f"s{i}" for i in range(n)], clouds, [0.0] * n, [0.0] * n, "run_00",
        progress=p,
    )  # fmt: skip
    assert stored == n and len(pipeline.stored) == n and p.built == {"town": n}
    assert stream.getvalue().splitlines() == [
        f"building the demo map town: {k}/40 submaps embedded" for k in (0, 16, 32, 40)
    ]
    # without a progress it says nothing (callers other than build_demo_map)
    assert ingest_prepared(_Pipeline(), "x", ["a"], clouds[:1], [0.0], [0.0], "r") == 1
