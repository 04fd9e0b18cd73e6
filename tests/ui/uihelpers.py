"""Helpers of the browser tests (``conftest.py`` has the fixtures): the real service (``pcan
serve`` on a free loopback port, the shipped demo model), Debian's chromium's flags for a closed
network, a watched page, pixels of a WebGL view.

Nothing here downloads a browser (``playwright install`` is never run): ``.ci/run`` installs
``chromium`` with apt when it is missing. Without it these tests skip locally and fail on CI.
``PCAN_UI_SCREENSHOTS=1`` also copies the screenshots to ``bench/plots/ui_*.png`` (the README's).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from service.paths import KITTI_ODOMETRY, OXFORD_DH3D

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
PLOTS = REPO / "bench" / "plots"
# A closed network: no component updates, no background fetches, no first-run pages; WebGL on
# SwiftShader (there is no GPU). Playwright gives every launch a fresh profile of its own.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--metrics-recording-only",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
LOOPBACK = {"127.0.0.1", "localhost", "[::1]", "::1"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Server:
    base: str
    proc: subprocess.Popen | None
    log: Path | None


def start_server(tmp: Path, *, demo: bool, env: dict[str, str] | None = None) -> Server:
    """``pcan serve`` on a free loopback port (the demo model; ``demo``: and the demo map), once
    /readyz answers 200."""
    port = _free_port()
    full_env = {
        **os.environ,
        "PCAN_MODEL__THREADS": "1",
        "PCAN_MODEL__ENGINE": "onnxruntime",  # not auto: its choice is tests/model's
        "PCAN_INDEX__DATA_DIR": str(tmp / "data"),
        "HOME": str(tmp),
        **(env or {}),
    }
    log = tmp / "server.log"
    cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(port), "--no-json-logs"]
    if demo:
        cmd += ["--demo", "--data-dir", str(tmp / "data")]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, env=full_env, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 600  # the demo map is embedded at first start (2 slow cores)
    while True:
        try:
            if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                return Server(base, proc, log)
        except httpx.TransportError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"server did not become ready:\n{log.read_text()[-4000:]}")
        time.sleep(0.5)


def stop_server(server: Server) -> None:
    server.proc.terminate()
    try:
        server.proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        server.proc.kill()
        server.proc.wait()


@dataclass
class Watched:
    """A page with what it did: console errors, page errors, requests that left the loopback
    (aborted), and every request URL."""

    page: object
    errors: list[str] = field(default_factory=list)
    outside: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)

    def assert_clean(self) -> None:
        assert not self.outside, f"requests left 127.0.0.1: {self.outside}"
        assert not self.errors, f"console errors: {self.errors}"


def lit_pixels(page, selector: str) -> int:
    """Pixels of the WebGL canvas in ``selector`` that differ from its background."""
    return page.evaluate(
        """(sel) => {
            const gl = document.querySelector(sel + " canvas");
            if (!gl) return -1;
            const c = document.createElement("canvas");
            c.width = gl.width; c.height = gl.height;
            const g = c.getContext("2d");
            g.drawImage(gl, 0, 0);
            const d = g.getImageData(0, 0, c.width, c.height).data;
            let n = 0;
            for (let i = 0; i < d.length; i += 4) {
                const diff = Math.abs(d[i] - 18) + Math.abs(d[i + 1] - 21)
                    + Math.abs(d[i + 2] - 28);
                if (diff > 30) n++;
            }
            return n;
        }""",
        selector,
    )


def colour_pixels(page, selector: str, rgb: tuple[int, int, int], tol: int = 40) -> int:
    """Pixels of the WebGL canvas in ``selector`` within ``tol`` (summed per channel) of ``rgb``:
    how much of one layer of a cloud view is drawn."""
    return page.evaluate(
        """([sel, rgb, tol]) => {
            const gl = document.querySelector(sel + " canvas");
            if (!gl) return -1;
            const c = document.createElement("canvas");
            c.width = gl.width; c.height = gl.height;
            const g = c.getContext("2d");
            g.drawImage(gl, 0, 0);
            const d = g.getImageData(0, 0, c.width, c.height).data;
            let n = 0;
            for (let i = 0; i < d.length; i += 4) {
                const diff = Math.abs(d[i] - rgb[0]) + Math.abs(d[i + 1] - rgb[1])
                    + Math.abs(d[i + 2] - rgb[2]);
                if (diff <= tol) n++;
            }
            return n;
        }""",
        [selector, list(rgb), tol],
    )


def canvas_pixels_near(page, canvas: str, at: dict, radius: int, rgb: tuple[int, int, int]) -> int:
    """Pixels of the 2-D canvas ``canvas`` within ``radius`` px of the page point ``at`` that are
    within 60 (summed per channel) of ``rgb``."""
    return page.evaluate(
        """([sel, at, radius, rgb]) => {
            const c = document.querySelector(sel);
            const r = c.getBoundingClientRect();
            const k = c.width / r.width;
            const [x, y] = [(at.x - r.left) * k, (at.y - r.top) * k];
            const s = Math.round(radius * k);
            const [x0, y0] = [Math.round(x) - s, Math.round(y) - s];
            const d = c.getContext("2d").getImageData(x0, y0, 2 * s, 2 * s).data;
            let n = 0;
            for (let i = 0; i < d.length; i += 4) {
                const diff = Math.abs(d[i] - rgb[0]) + Math.abs(d[i + 1] - rgb[1])
                    + Math.abs(d[i + 2] - rgb[2]);
                if (diff <= 60 && d[i + 3] > 0) n++;
            }
            return n;
        }""",
        [canvas, at, radius, list(rgb)],
    )


def check_json() -> dict:
    return json.loads((REPO / "service" / "model" / "demo" / "check.json").read_text())


OXFORD_QUERY = OXFORD_DH3D / "2015-11-13-10-28-08" / "111.bin"
OXFORD_QUERY_AT = (5735198.8, 620455.1)  # northing, easting where 111.bin was recorded
KITTI_SCAN = KITTI_ODOMETRY / "sequences" / "00" / "velodyne" / "000000.bin"
# the page's layer colours (web/src/query.js, mapview.js)
QUERY_RGB = (0xFF, 0x92, 0x2B)
SUBMAP_RGB = (0x74, 0xC0, 0xFC)
POSE_RGB = (0x70, 0x48, 0xE8)
