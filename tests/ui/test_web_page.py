"""The page at / in headless Chromium (issue 17), against ``pcan serve --demo`` on 127.0.0.1: it
loads with no console error and no request leaving the loopback, draws the demo map and a
submap's cloud, queries shipped examples (the expected top id, the verification fields, the
overlay by pose), gates reads on a read key kept in the tab, and /docs + /redoc render offline.

Oxford RobotCar submaps (DH3D) from ../shared/data, CC BY-NC-SA 4.0."""

from __future__ import annotations

import re

import httpx
import pytest
from playwright.sync_api import expect
from uihelpers import OXFORD_QUERY, REPO, check_json, lit_pixels, start_server, stop_server

SYNTH_EXAMPLE = "run_04_1600345768178411.bin"
TIMEOUT_MS = 120_000  # a query embeds on one shared core


expect.set_options(timeout=TIMEOUT_MS)


def _open(watched, base: str, path: str = "/"):
    page = watched.page
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(base + path)
    return page


def test_map_view_draws_every_submap_and_shows_a_cloud(demo_server, watched, screenshot) -> None:
    total = httpx.get(f"{demo_server.base}/v1/submaps?limit=1").json()["total"]
    page = _open(watched, demo_server.base)
    expect(page.locator("#map-count")).to_contain_text(" submaps")
    assert page.inner_text("#map-count").startswith(f"{total} submaps")
    legend = page.inner_text("#map-legend")
    assert "synthetic" in legend
    if OXFORD_QUERY.is_file():
        assert "oxford" in legend
    page.select_option("#colour-by", "run")
    assert "town-run_00" in page.inner_text("#map-legend")
    page.select_option("#colour-by", "map")
    # hover = the id, click = its cloud
    sid = "run_00_1600000167149192"
    at = page.evaluate("(id) => window.pcanPage.mapPoint(id)", sid)
    assert at is not None
    page.mouse.move(at["x"], at["y"])
    page.wait_for_selector("#map-tip:not([hidden])")
    assert page.inner_text("#map-tip").startswith(sid)
    page.mouse.click(at["x"], at["y"])
    expect(page.locator("#submap-view .view-label")).to_contain_text("points")
    assert page.inner_text("#submap-title") == sid
    assert "4096 points" in page.inner_text("#submap-view .view-label")
    assert lit_pixels(page, "#submap-view") > 500
    if OXFORD_QUERY.is_file():  # an Oxford submap shows its metric cloud
        oid = "oxford_2015-03-10-14-18-10_104"
        at = page.evaluate("(id) => window.pcanPage.mapPoint(id)", oid)
        page.mouse.click(at["x"], at["y"])
        expect(page.locator("#submap-view .view-label")).to_contain_text("metres")
        assert page.inner_text("#submap-title") == oid
    screenshot(page, "map")
    watched.assert_clean()


def test_query_a_shipped_example_through_the_page(demo_server, watched, screenshot) -> None:
    want = check_json()["examples"][SYNTH_EXAMPLE]["top_ids"]
    page = _open(watched, demo_server.base, "/#query")
    page.wait_for_selector(f"#example option[value='synthetic/{SYNTH_EXAMPLE}']", state="attached")
    page.select_option("#example", f"synthetic/{SYNTH_EXAMPLE}")
    assert page.input_value("#format") == "pnv-bin"
    page.fill("#top-k", "3")
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    ids = page.locator("#matches tbody tr .sid").all_inner_texts()
    assert ids == want  # the demo model's recorded top 3
    # a prepared benchmark submap has no metric frame: nothing to verify, no pose
    assert page.inner_text("#verification-status") == "unavailable"
    expect(page.locator("#query-view .view-label")).to_contain_text("kept points")
    assert "4096 kept points" in page.inner_text("#query-view .view-label")
    assert lit_pixels(page, "#query-view") > 500
    assert not page.is_hidden("#attention-bar")
    expect(page.locator("#overlay-note")).to_contain_text("No overlay")
    assert "no metric frame" in page.inner_text("#overlay-note")
    screenshot(page, "query_synthetic")
    watched.assert_clean()


def test_upload_a_file_and_see_a_refusal_explained(demo_server, watched) -> None:
    name = "run_04_1600345875678411.bin"
    want = check_json()["examples"][name]["top_ids"][0]
    page = _open(watched, demo_server.base, "/#query")
    page.wait_for_selector("#example optgroup", state="attached")
    page.select_option("#example", "")  # upload instead
    page.set_input_files("#file", str(REPO / "service" / "model" / "demo" / "examples" / name))
    page.select_option("#format", "")  # "from the name": a .bin is refused, with the advice
    page.click("#run-query")
    expect(page.locator("#notice")).to_contain_text("the query failed")
    assert "format" in page.inner_text("#notice")
    assert watched.errors and all("status of 422" in e for e in watched.errors)
    watched.errors.clear()
    page.select_option("#format", "pnv-bin")
    page.click("#run-query")
    expect(page.locator("#matches tbody tr .sid").first).to_have_text(want)
    assert page.is_hidden("#notice")
    watched.assert_clean()


def test_oxford_query_verifies_and_overlays_by_pose(demo_server, watched, screenshot) -> None:
    if not OXFORD_QUERY.is_file():
        pytest.skip("the Oxford RobotCar submaps are not in ../shared/data")
    page = _open(watched, demo_server.base, "/#query")
    name = "oxford/2015-11-13-10-28-08/111.bin"  # 1.38 m from March's 104.bin
    page.wait_for_selector(f"#example option[value='{name}']", state="attached")
    page.select_option("#example", name)
    assert page.input_value("#format") == "xyz32-bin"
    page.check("#use-prior")  # the example's recorded position, 100 m
    assert page.input_value("#radius") == "100"
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    first = page.locator("#matches tbody tr").first
    assert first.locator(".sid").inner_text() == "oxford_2015-03-10-14-18-10_104"
    cells = first.locator("td").all_inner_texts()
    assert cells[4] == "yes"  # verified
    assert float(cells[3]) < 5.0  # metres from the prior (the recorded positions)
    assert float(cells[5]) >= 0.45  # score
    assert page.inner_text("#verification-status") == "verified"
    assert re.search(r"confidence 0\.\d\d", page.inner_text("#answer-summary"))
    expect(page.locator("#overlay-view .view-label")).to_contain_text("yaw")
    assert "oxford_2015-03-10-14-18-10_104" in page.inner_text("#overlay-title")
    assert page.inner_text("#overlay-note").startswith("Verified")
    assert "query, moved by the pose" in page.inner_text("#overlay-view .view-legend")
    assert lit_pixels(page, "#overlay-view") > 500
    screenshot(page, "query_oxford")
    watched.assert_clean()


def test_docs_and_redoc_render_offline(demo_server, watched, screenshot) -> None:
    page = _open(watched, demo_server.base, "/docs")
    page.wait_for_selector(".swagger-ui .opblock-summary-path")
    paths = page.locator(".opblock-summary-path").all_inner_texts()
    assert "/v1/query" in paths and "/v1/submaps/{submap_id}/cloud" in paths
    screenshot(page, "docs", full_page=False)
    page.goto(demo_server.base + "/redoc")
    expect(page.locator("h2", has_text="One submap's stored point cloud").first).to_be_visible()
    screenshot(page, "redoc", full_page=False)
    watched.assert_clean()


def test_reads_wait_for_a_read_key_kept_in_the_tab(watched, tmp_path) -> None:
    key = "ui-read-key"
    server = start_server(tmp_path, demo=False, env={"PCAN_AUTH__READ_KEYS": f'["{key}"]'})
    try:
        page = _open(watched, server.base)
        page.wait_for_selector("#key-form:not([hidden])")
        assert "needs a read key" in page.inner_text("#notice")
        page.wait_for_timeout(500)
        assert not [u for u in watched.requests if "/v1/" in u]  # nothing asked without a key
        page.fill("#key", key)
        page.click("#key-form button")
        expect(page.locator("#info")).to_contain_text("model")
        expect(page.locator("#map-count")).to_have_text(re.compile(r"^0 submaps"))
        assert page.evaluate("sessionStorage.getItem('pcan.readKey')") == key
        assert page.evaluate("localStorage.length") == 0
        assert page.evaluate("document.cookie") == ""
        assert page.input_value("#key") == ""  # not left in the field either
        watched.assert_clean()
    finally:
        stop_server(server)
