"""The results browser in a real browser: Debian's headless Chromium, driven by Playwright,
opens the report of a tiny real results folder from ``file://``, and the numbers the Compare
page shows for two variants are the paired differences the project computes.

Needs ``/usr/bin/chromium`` (``apt-get install -y chromium``; ``.ci/run`` installs it) and
the ``playwright`` package (the ``test`` extra); Playwright's own browser download is not
used. Where either is missing the tests are skipped, saying which. With
``IPPBENCH_REPORT_SCREENSHOTS=DIR`` the screenshots are also written to ``DIR`` (how
``docs/report/*.png`` are made).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from test_report_site import _main, make_results

from ippbench.aggregate import paired_difference
from ippbench.results import load_episodes
from ippbench.webreport import build_report

from cli_helpers import cli

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]

playwright_api = pytest.importorskip(
    "playwright.sync_api",
    reason="the report's browser test needs playwright (pip install -e '.[test]')")
if not Path(CHROMIUM).is_file():
    pytest.skip(f"the report's browser test needs Debian's chromium at {CHROMIUM} "
                "(apt-get install -y chromium; .ci/run installs it where apt-get exists)",
                allow_module_level=True)

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> tuple[Path, Path]:
    results = make_results(tmp_path_factory.mktemp("browser") / "results", _main)
    out = results.parent / "site"
    build_report([results], out, n_panels=1, workers=1)
    return results, out


@pytest.fixture(scope="module")
def page():
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        pg = browser.new_page(viewport={"width": 1500, "height": 950})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        # the report must need nothing from the network: any request off file:// fails
        pg.route(lambda url: not url.startswith("file://"), lambda route: route.abort())
        pg.errors = errors
        yield pg
        browser.close()


def _open(page, site: Path, name: str) -> None:
    page.goto((site / name).resolve().as_uri())
    page.wait_for_selector("body[data-ready='1']", timeout=30_000)


def _shot(page, tmp_path: Path, name: str) -> None:
    path = tmp_path / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    assert path.stat().st_size > 10_000
    if folder := os.environ.get("IPPBENCH_REPORT_SCREENSHOTS"):
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, Path(folder) / path.name)


def test_overview_opens_from_file_and_sorts(page, site, tmp_path):
    _, out = site
    _open(page, out, "index.html")
    table = "#overview-continuous-static"
    assert page.locator(f"{table} tbody tr").count() == 2
    page.click(f"{table} th:nth-child(3)")  # II, ascending: coverage first
    page.click(f"{table} th:nth-child(3)")  # descending: greedy first
    assert page.inner_text(f"{table} tbody tr:first-child td:first-child") == "greedy (ours)"
    _shot(page, tmp_path, "overview")
    assert page.errors == []


def test_compare_shows_the_paired_difference_of_two_chosen_variants(page, site, tmp_path,
                                                                   capsys):
    results, out = site
    _open(page, out, "compare.html")
    page.select_option("#compare-a", "coverage (ours)")
    page.select_option("#compare-b", "greedy (ours)")
    page.select_option("#compare-metric", "ii")
    row = "#pairs tr[data-cell='continuous/static']"
    page.wait_for_selector(row)
    want = paired_difference(load_episodes([results]), "ii",
                             {"label": "coverage", "formulation": "ours"},
                             {"label": "greedy", "formulation": "ours"})
    shown = {k: page.inner_text(f"{row} .{k}") for k in ("mean", "lo", "hi", "poi",
                                                         "poi-lo", "poi-hi")}
    assert shown == {"mean": f"{100 * want['mean']:+.2f}", "lo": f"{100 * want['lo']:+.2f}",
                     "hi": f"{100 * want['hi']:+.2f}", "poi": f"{want['poi']:.2f}",
                     "poi-lo": f"{want['poi_lo']:.2f}", "poi-hi": f"{want['poi_hi']:.2f}"}
    assert page.inner_text(f"{row} .n") == str(want["n"])
    # and what the command line says for the same pair (summarize --compare, in x100)
    code, out, err = cli(capsys, "summarize", str(results), "--compare", "coverage (ours)",
                         "greedy (ours)", "--format", "json")
    assert code == 0, err
    (cmd,) = [c for c in json.loads(out)["comparisons"]
              if (c["mission"], c["protocol"], c["metric"]) == ("continuous", "static", "ii")]
    assert {k: shown[k] for k in ("mean", "lo", "hi")} == \
        {k: f"{cmd[k]:+.2f}" for k in ("mean", "lo", "hi")}
    assert shown["poi"] == f"{cmd['p_better']:.2f}" and cmd["n"] == want["n"]
    n_points = page.evaluate(
        "document.getElementById('scatter-continuous-static').data[0].x.length")
    assert n_points == want["n"]
    _shot(page, tmp_path, "compare")
    assert page.errors == []


def test_a_curve_toggles_off_and_on(page, site, tmp_path):
    _, out = site
    _open(page, out, "curves.html")
    plot = "document.getElementById('curves-continuous-static')"
    key = page.get_attribute("#toggle-0", "data-key")

    def visible() -> dict[str, bool]:
        return {t["name"]: t["visible"] is not False for t in page.evaluate(
            f"{plot}.data.map(t => ({{name: t.meta + '|' + t.name, visible: t.visible}}))")}

    assert all(visible().values()) and len(visible()) == 4  # 2 variants x (band, line)
    page.uncheck("#toggle-0")
    hidden = {k for k, v in visible().items() if not v}
    assert hidden and all(k.startswith(key + "|") for k in hidden) and len(hidden) == 2
    _shot(page, tmp_path, "curves")
    page.check("#toggle-0")
    assert all(visible().values())
    assert page.errors == []


def test_a_mission_opens_its_panels_side_by_side(page, site, tmp_path):
    _, out = site
    _open(page, out, "missions.html")
    assert page.locator("#missions-table tbody tr").count() == 12
    page.fill("#mission-filter", "greedy")
    assert page.locator("#missions-table tbody tr").count() == 6
    page.fill("#mission-filter", "")
    page.click("tr[data-mission='continuous/static/0/0']")
    images = page.locator("#panel img")
    assert images.count() == 2
    for i in range(2):
        images.nth(i).scroll_into_view_if_needed()
        page.wait_for_function("img => img.complete && img.naturalWidth > 1000",
                               arg=images.nth(i).element_handle())
    _shot(page, tmp_path, "missions")
    page.click("tr[data-mission='continuous/static/1/2']")  # not drawn: says how to draw it
    assert "--mission-index 2" in page.inner_text("#panel")
    assert page.locator("#panel img").count() == 0
    assert page.errors == []


def test_provenance_lists_every_run(page, site, tmp_path):
    _, out = site
    _open(page, out, "provenance.html")
    assert page.locator("#runs-table tbody tr").count() == 4
    assert page.locator("details.run").count() == 4
    _shot(page, tmp_path, "provenance")
    assert page.errors == []
