"""The page at / in headless Chromium, against ``pcan serve --demo`` on 127.0.0.1: it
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
    base = demo_server.base
    town = httpx.get(f"{base}/v1/maps/town/submaps?limit=1").json()["total"]
    page = _open(watched, base, "/?map=town")
    expect(page.locator("#map-count")).to_contain_text(" submaps")
    assert page.input_value("#map-pick") == "town"
    assert page.inner_text("#map-count").startswith(f"{town} submaps")
    assert "town-run_00" in page.inner_text("#map-legend")  # coloured by run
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
    screenshot(page, "map")
    watched.assert_clean()


def test_map_picker_scopes_the_map_the_cloud_and_queries(demo_server, watched, screenshot) -> None:
    if not OXFORD_QUERY.is_file():
        pytest.skip("the Oxford RobotCar submaps are not in ../shared/data")
    base = demo_server.base
    maps = {m["name"]: m["count"] for m in httpx.get(f"{base}/v1/maps").json()["items"]}
    page = _open(watched, base)
    expect(page.locator("#map-count")).to_contain_text(" submaps")
    # every map, with its count; the demo's unscoped routes serve oxford, so it comes first
    options = page.locator("#map-pick option").all_inner_texts()
    assert options == [f"{n} ({c})" for n, c in sorted(maps.items())]
    assert page.input_value("#map-pick") == "oxford"
    assert page.inner_text("#map-count").startswith(f"{maps['oxford']} submaps")
    assert "2015-03-10-14-18-10" in page.inner_text("#map-legend")
    assert page.evaluate("(id) => window.pcanPage.mapPoint(id)", "run_00_1600000167149192") is None
    oid = "oxford_2015-03-10-14-18-10_104"
    at = page.evaluate("(id) => window.pcanPage.mapPoint(id)", oid)
    page.mouse.click(at["x"], at["y"])
    expect(page.locator("#submap-view .view-label")).to_contain_text("metres")
    assert page.inner_text("#submap-title") == oid
    # another map: the list and the 3-D view follow
    page.select_option("#map-pick", "town")
    expect(page.locator("#map-count")).to_contain_text(f"{maps['town']} submaps")
    assert page.evaluate("(id) => window.pcanPage.mapPoint(id)", oid) is None
    assert page.inner_text("#submap-title") == "Submap"
    assert "map=town" in page.url
    # a query with a prior wide enough for both maps (all 35 + all 132 submaps lie within
    # 1500 m of it) answers from the picked one only
    page.click(".tab[data-view='query']")
    page.select_option("#example", "")  # upload instead: no example switches the map
    page.set_input_files("#file", str(OXFORD_QUERY))
    page.select_option("#format", "xyz32-bin")
    page.select_option("#map-pick", "oxford")
    expect(page.locator("#map-count")).to_contain_text(f"{maps['oxford']} submaps")
    page.check("#use-prior")
    page.fill("#northing", "5735198.8")  # where 111.bin was recorded
    page.fill("#easting", "620455.1")
    page.fill("#radius", "1500")
    page.fill("#top-k", "10")
    page.select_option("#verify", "off")
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    ids = page.locator("#matches tbody tr .sid").all_inner_texts()
    assert len(ids) == 10 and all(i.startswith("oxford_") for i in ids), ids
    assert all(
        w.startswith("oxford ·") for w in page.locator("#matches tbody small").all_inner_texts()
    )
    assert any("/v1/maps/oxford/query" in u for u in watched.requests)
    screenshot(page, "map_picker")
    # the same upload on the town map: the town's submaps
    page.select_option("#map-pick", "town")
    assert page.is_hidden("#answer")  # the oxford answer is gone with its map
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    ids = page.locator("#matches tbody tr .sid").all_inner_texts()
    assert ids and not any(i.startswith("oxford_") for i in ids), ids
    # picking an example of the other map switches to it
    page.select_option("#example", "oxford/2015-11-13-10-28-08/111.bin")
    expect(page.locator("#map-pick")).to_have_value("oxford")
    assert page.inner_text("#overlay-title") == "Overlay"  # nothing of the town's answer left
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
    # the demo model's attention varies: a ramp from the lowest value to the highest
    assert not page.is_hidden("#attention-bar i")
    lo, hi = (float(v) for v in re.findall(r"\d\.\d+e[-+]\d+", page.inner_text("#attention-bar")))
    assert 0.0 < lo < hi < 1.0
    expect(page.locator("#overlay-note")).to_contain_text("No overlay")
    assert "no metric frame" in page.inner_text("#overlay-note")
    screenshot(page, "query_synthetic")
    watched.assert_clean()


def test_attention_the_same_at_every_point_is_said_not_drawn(demo_server, watched) -> None:
    """A model whose attention is constant (PointNetVLAD grafted into PCAN's graph): the page
    says so instead of a one-value ramp. The service's real answer, its attention set to 0.5."""
    page = _open(watched, demo_server.base, "/#query")

    def flatten(route) -> None:
        response = route.fetch()
        body = response.json()
        body["attention"]["values"] = [0.5] * len(body["attention"]["values"])
        route.fulfill(response=response, json=body)

    page.route(re.compile(r".*/query(\?.*)?$"), flatten)
    page.wait_for_selector(f"#example option[value='synthetic/{SYNTH_EXAMPLE}']", state="attached")
    page.select_option("#example", f"synthetic/{SYNTH_EXAMPLE}")
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    expect(page.locator("#attention-bar")).to_contain_text("5.00e-1 at every point")
    assert page.is_hidden("#attention-bar i")
    watched.assert_clean()


def test_upload_a_file_and_see_a_refusal_explained(demo_server, watched) -> None:
    name = "run_04_1600345875678411.bin"
    want = check_json()["examples"][name]["top_ids"][0]
    page = _open(watched, demo_server.base, "/#query")
    page.wait_for_selector("#example optgroup", state="attached")
    page.select_option("#example", "")  # upload instead
    page.select_option("#map-pick", "town")  # a synthetic submap: query the town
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


def test_a_scan_in_the_wrong_format_is_unverifiable_and_says_why(demo_server, watched) -> None:
    """The wrong-format case: a KITTI scan sent as pnv-bin decodes as garbage; the page shows the
    refusal, the reason, the query's quality and a confidence near 0 (KITTI odometry 00,
    CC BY-NC-SA 3.0)."""
    from service.paths import KITTI_ODOMETRY

    scan = KITTI_ODOMETRY / "sequences" / "00" / "velodyne" / "000000.bin"
    if not scan.is_file():
        pytest.skip("the KITTI scans are not in ../shared/data")
    page = _open(watched, demo_server.base, "/#query")
    page.wait_for_selector("#example optgroup", state="attached")
    page.select_option("#example", "")
    page.select_option("#map-pick", "oxford")
    page.set_input_files("#file", str(scan))
    page.select_option("#format", "pnv-bin")
    page.click("#run-query")
    page.wait_for_selector("#matches tbody tr .sid")
    assert page.inner_text("#verification-status") == "unverifiable"
    summary = page.inner_text("#answer-summary")
    assert "rank-deficient" in summary or "filler" in summary, summary
    conf = re.search(r"confidence (\d+) %", summary)
    assert conf and int(conf.group(1)) <= 5, summary
    assert "filler 51 %" in page.inner_text("#query-quality")
    page.locator("#matches tbody tr").first.click()
    expect(page.locator("#overlay-note")).to_contain_text("refused before alignment")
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
    # the calibrated probability, in per cent; the query's quality under it
    conf = re.search(r"confidence (\d+) %", page.inner_text("#answer-summary"))
    assert conf and int(conf.group(1)) >= 80, page.inner_text("#answer-summary")
    quality = page.inner_text("#query-quality")
    assert "kept points" in quality and "rank 3" in quality and "filler" in quality, quality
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


def test_the_map_picker_pages_through_many_maps(watched, tmp_path) -> None:
    """More maps than a /v1/maps page (100): the picker lists the first page and a "more" entry
    that loads the next; a map named in the address past the first page is listed at once."""
    key = "ui-write-key"
    server = start_server(tmp_path, demo=False, env={"PCAN_AUTH__WRITE_KEYS": f'["{key}"]'})
    try:
        with httpx.Client(base_url=server.base, headers={"X-API-Key": key}) as c:
            for i in range(105):
                assert c.post("/v1/maps", json={"name": f"m{i:03d}"}).status_code == 201
        names = ["default", *(f"m{i:03d}" for i in range(105))]  # the list is by name
        page = _open(watched, server.base, "/?map=m104")
        expect(page.locator("#map-pick")).to_have_value("m104")
        options = page.locator("#map-pick option")
        values = [options.nth(i).get_attribute("value") for i in range(options.count())]
        assert values == [*names[:100], "m104", " more"]
        assert "next 6 of 6 more" in options.last.inner_text()
        page.select_option("#map-pick", " more")  # the next page, and the picked map stays
        expect(page.locator("#map-pick option")).to_have_count(106)
        values = page.eval_on_selector_all("#map-pick option", "os => os.map(o => o.value)")
        assert sorted(values) == names and values[:100] == names[:100]
        assert page.input_value("#map-pick") == "m104"
        assert len([u for u in watched.requests if "/v1/maps?" in u]) == 2  # one per page
        page.select_option("#map-pick", "m099")
        assert "map=m099" in page.url
        watched.assert_clean()
    finally:
        stop_server(server)
