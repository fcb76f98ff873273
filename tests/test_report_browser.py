"""The report as a person sees it: the page opened from file:// in the system's headless
Chromium (Debian's ``chromium``, driven by Playwright, no browser download).

Asserted per page: no console error, no failed request and no request to anything but a
file: or data: URL; every img decodes (naturalWidth > 0) and every inline SVG has a drawn
box (getBBox); a title, table headers and alt texts; and clicking a column's header sorts the
rows by that column's numbers (ascending, then descending on a second click). A screenshot of
each page is kept in ``test-artifacts/`` (untracked). CI (``CI`` set) fails without Chromium;
elsewhere the test skips, saying why.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from report_fixtures import families_board, logged_run

from mjchain.report import make_report

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = ROOT / "test-artifacts"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _missing(what: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{what}: the browser test must run in CI (.ci/run installs chromium)")
    pytest.skip(
        f"BROWSER TEST NOT RUN: {what} (apt-get install -y chromium; pip install playwright)"
    )


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.is_file():
        _missing(f"{CHROMIUM} is missing")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("the playwright package is missing")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """Reports of the committed leaderboard and paper suite, of a task-families board and of
    a logged run."""
    tmp = tmp_path_factory.mktemp("pages")
    return {
        "leaderboard": make_report(ROOT / "results" / "leaderboard", tmp / "leaderboard.html"),
        "paper": make_report(ROOT / "results" / "paper", tmp / "paper.html"),
        "families": make_report(families_board(tmp / "families")),
        "run": make_report(logged_run(tmp / "run")),
    }


def _open(browser, path: Path):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    seen = {"errors": [], "failed": [], "requests": []}
    page.on("console", lambda m: seen["errors"].append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: seen["errors"].append(str(e)))
    page.on("requestfailed", lambda r: seen["failed"].append(r.url))
    page.on("request", lambda r: seen["requests"].append(r.url))
    page.goto(path.resolve().as_uri(), wait_until="load")
    return page, seen


def _column(page, table_id: str, col: int) -> list[float | None]:
    keys = page.eval_on_selector_all(
        f"#{table_id} tbody tr",
        f"rows => rows.map(r => r.cells[{col}].getAttribute('data-sort'))",
    )
    return [float(k) if k else None for k in keys]


def _check_sorts(page, table_id: str, header: str) -> None:
    headers = page.eval_on_selector_all(
        f"#{table_id} thead th", "ths => ths.map(t => t.textContent.trim())"
    )
    col = headers.index(header)
    before = _column(page, table_id, col)
    page.click(f"#{table_id} thead th:nth-child({col + 1}) button")
    up = _column(page, table_id, col)
    values = [v for v in up if v is not None]
    assert values == sorted(values), f"{table_id}/{header}: not ascending"
    assert up[len(values) :] == [None] * (len(up) - len(values)), "no-value cells not last"
    assert sorted(values) == sorted(v for v in before if v is not None)  # the same rows
    assert up != before or values == sorted(before), "the click reordered nothing"
    page.click(f"#{table_id} thead th:nth-child({col + 1}) button")
    down = [v for v in _column(page, table_id, col) if v is not None]
    assert down == sorted(values, reverse=True), f"{table_id}/{header}: not descending"
    assert page.get_attribute(f"#{table_id} thead th:nth-child({col + 1})", "aria-sort") == (
        "descending"
    )


def _check_page(page, seen, name: str) -> None:
    assert seen["errors"] == [], seen["errors"]
    assert seen["failed"] == [], seen["failed"]
    foreign = [u for u in seen["requests"] if not u.startswith(("file:", "data:"))]
    assert foreign == [], foreign
    assert page.title().startswith("mjchain ")
    assert page.locator("table thead th").count() > 0
    widths = page.eval_on_selector_all(
        "img", "imgs => imgs.map(i => i.complete ? i.naturalWidth : 0)"
    )
    assert all(w > 0 for w in widths), widths
    alts = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.getAttribute('alt'))")
    assert all(a and a.strip() for a in alts)
    boxes = page.eval_on_selector_all(
        "figure.svg svg",
        "svgs => svgs.map(s => { const b = s.getBBox(); return b.width * b.height; })",
    )
    assert all(math.isfinite(b) and b > 0 for b in boxes), boxes
    labels = page.eval_on_selector_all(
        "figure.svg [role=img]", "els => els.map(e => e.getAttribute('aria-label'))"
    )
    assert len(labels) == len(boxes) and all(label and label.strip() for label in labels)
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"report-{name}.png"))


def test_committed_leaderboard_page(browser, pages):
    page, seen = _open(browser, pages["leaderboard"])
    _check_page(page, seen, "leaderboard")
    # a board over task families: a strip figure per task over its instances, no pictures
    assert page.locator("figure.picture img").count() == 0
    assert page.locator("figure.svg svg").count() == 6
    _check_sorts(page, "board", "score [95 % interval]")
    _check_sorts(page, "overall", "rank")
    page.close()


def test_families_page_sorts_by_score_and_rank(browser, pages):
    page, seen = _open(browser, pages["families"])
    _check_page(page, seen, "families")
    _check_sorts(page, "board", "score [95 % interval]")
    _check_sorts(page, "overall", "rank")
    page.close()


def test_paper_suite_page(browser, pages):
    page, seen = _open(browser, pages["paper"])
    _check_page(page, seen, "paper")
    assert page.locator("article.run").count() == 11
    assert page.locator("figure.picture img").count() == 4  # the committed Figs. 1-4
    _check_sorts(page, "suite", "final error (m)")
    page.close()


def test_logged_run_page(browser, pages):
    page, seen = _open(browser, pages["run"])
    _check_page(page, seen, "run")
    assert page.locator("figure.svg svg").count() == 1  # drawn from run.mcap
    href = page.get_attribute("p.log a", "href")
    assert href == "run.mcap"
    page.close()


def test_screenshots_are_untracked():
    assert "/test-artifacts/" in (ROOT / ".gitignore").read_text().splitlines()
