"""The committed page bundle: small, self-contained, and what ``make web`` builds from web/src."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import pytest
from uihelpers import REPO

WEB = REPO / "web"
BUNDLE = REPO / "service" / "api" / "static" / "ui" / "app.js"
OUTFILE = "--outfile=../service/api/static/ui/app.js"


def test_bundle_is_small_and_names_no_other_host() -> None:
    text = BUNDLE.read_text()
    assert BUNDLE.stat().st_size < 700_000
    # the only absolute URL is the XHTML namespace name three.js creates elements with
    assert set(re.findall(r"https?://[^\s\"'`)]+", text)) <= {"http://www.w3.org/1999/xhtml"}
    lock = json.loads((WEB / "package-lock.json").read_text())
    assert lock["packages"][""]["dependencies"] == {"three": "0.187.0"}


def test_the_bundle_and_its_sources_are_the_ones_recorded() -> None:
    """Runs everywhere (no node): web/src, package.json and the lock hash to what
    service/api/static/ui/bundle.json recorded at the last ``make web``, and the bundle too, so
    an edit of the sources without a rebuild, or of the bundle by hand, fails here."""
    import runpy

    record = runpy.run_path(str(WEB / "record_bundle.py"))
    recorded = json.loads(record["RECORD"].read_text())
    now = record["current"]()
    assert now["bundle_sha256"] == recorded["bundle_sha256"], "app.js changed without make web"
    assert now["web_sources_sha256"] == recorded["web_sources_sha256"], (
        "web/ sources changed since the bundle was built: run `make web` and commit"
    )


def test_committed_bundle_is_the_build_of_web_src(tmp_path) -> None:
    esbuild = WEB / "node_modules" / ".bin" / "esbuild"
    if not esbuild.exists() or shutil.which("node") is None:
        pytest.skip("web/node_modules is absent: `make web` installs it (npm ci) and rebuilds")
    script = json.loads((WEB / "package.json").read_text())["scripts"]["build"]
    assert OUTFILE in script
    out = tmp_path / "app.js"
    env = {**os.environ, "PATH": f"{esbuild.parent}{os.pathsep}{os.environ['PATH']}"}
    cmd = script.replace(OUTFILE, f"--outfile={out}").split()
    subprocess.run(cmd, cwd=WEB, env=env, check=True, capture_output=True)
    assert out.read_bytes() == BUNDLE.read_bytes(), "stale bundle: run `make web` and commit it"
