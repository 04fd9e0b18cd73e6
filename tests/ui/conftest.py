"""Fixtures of the browser tests: Debian's chromium (never a downloaded browser), the demo
server, a watched page, screenshots. See uihelpers.py."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from playwright.sync_api import sync_playwright
from uihelpers import (
    CHROMIUM,
    CHROMIUM_ARGS,
    LOOPBACK,
    PLOTS,
    Server,
    Watched,
    start_server,
    stop_server,
)


@pytest.fixture(scope="session")
def chromium_path() -> Path:
    if not CHROMIUM.is_file():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs it (apt-get install chromium)")
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    return CHROMIUM


@pytest.fixture(scope="session")
def browser(chromium_path: Path, tmp_path_factory):
    # a home of its own: the real one's profile, caches and crash reports stay out of the tests
    home = tmp_path_factory.mktemp("chromium-home")
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config"),
           "XDG_CACHE_HOME": str(home / ".cache")}  # fmt: skip
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(chromium_path), args=CHROMIUM_ARGS, env=env)
        yield b
        b.close()


@pytest.fixture(scope="session")
def demo_server(tmp_path_factory) -> Iterator[Server]:
    """The demo: shipped model, demo map (synthetic town + Oxford when ../shared has it).

    ``PCAN_UI_TEST_SERVER=http://127.0.0.1:PORT`` uses an already running ``pcan serve --demo``
    instead (while working on the page: the demo map takes minutes to embed)."""
    running = os.environ.get("PCAN_UI_TEST_SERVER")
    if running:
        yield Server(running.rstrip("/"), None, None)
        return
    server = start_server(tmp_path_factory.mktemp("ui_demo"), demo=True)
    yield server
    stop_server(server)


@pytest.fixture
def watched(browser) -> Iterator[Watched]:
    """A fresh browser context and page; any request to another host is aborted and recorded."""
    context = browser.new_context(viewport={"width": 1440, "height": 960})
    page = context.new_page()
    w = Watched(page)

    def route(r) -> None:
        url = r.request.url
        w.requests.append(url)
        host = urlsplit(url).hostname or ""
        if url.startswith(("data:", "blob:")) or host in LOOPBACK:
            r.continue_()
        else:
            w.outside.append(url)
            r.abort()

    context.route("**/*", route)
    page.on("console", lambda m: w.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: w.errors.append(f"page error: {e}"))
    yield w
    context.close()


@pytest.fixture
def screenshot(tmp_path):
    """Save a screenshot under the test's tmp dir (and bench/plots with PCAN_UI_SCREENSHOTS=1)."""

    def save(page, name: str, *, full_page: bool = True) -> Path:
        path = tmp_path / f"ui_{name}.png"
        page.screenshot(path=str(path), full_page=full_page)
        assert path.stat().st_size > 10_000, "an empty screenshot"
        if os.environ.get("PCAN_UI_SCREENSHOTS"):
            PLOTS.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, PLOTS / path.name)
        return path

    return save
