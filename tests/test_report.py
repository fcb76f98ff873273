"""`mjchain report`: a page for every kind of results folder, read from the files alone.

The page is checked as a person sees it in tests/test_report_browser.py (Chromium); here its
content: the kinds, the ranks and ties, the intervals, the figures, the links and the
provenance, and the errors."""

from __future__ import annotations

import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
from report_fixtures import families_board, logged_run

from mjchain.cli import main
from mjchain.report import ReportError, make_report
from mjchain.report.boards import MSG_NO_RUN, competition_ranks
from mjchain.report.folders import MSG_NOT_RESULTS, folder_kind
from mjchain.report.markdown import leading_number

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"


class _Page(HTMLParser):
    """The page's tables (headers and rows of cell texts and sort keys), resource
    attributes (src, href of link/script) and the accessible names of its pictures."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict] = {}
        self.resources: list[str] = []
        self.links: list[str] = []
        self.alts: list[str | None] = []
        self.labels: list[str | None] = []
        self.svgs = 0
        self.title = ""
        self._table = None
        self._cell = None
        self._in_title = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table" and "sortable" in (a.get("class") or ""):
            self._table = self.tables.setdefault(a["id"], {"headers": [], "rows": []})
        elif tag == "tr" and self._table is not None:
            self._table["rows"].append([])
        elif tag in ("td", "th") and self._table is not None:
            self._cell = [a.get("data-sort"), ""]
        elif tag == "img":
            self.alts.append(a.get("alt"))
            self.resources.append(a.get("src") or "")
        elif tag in ("script", "link", "iframe", "source", "video", "audio") and (
            a.get("src") or a.get("href")
        ):
            self.resources.append(a.get("src") or a.get("href"))
        elif tag == "a":
            self.links.append(a.get("href") or "")
        elif tag == "svg":
            self.svgs += 1
        elif a.get("role") == "img":
            self.labels.append(a.get("aria-label"))
        elif tag == "title":
            self._in_title = True

    def handle_endtag(self, tag):
        if tag == "table":
            self._table = None
        elif tag in ("td", "th") and self._table is not None and self._cell is not None:
            rows = self._table["rows"]
            if tag == "th" and len(rows) == 1:
                self._table["headers"].append(self._cell[1].strip())
            else:
                rows[-1].append((self._cell[1].strip(), self._cell[0]))
            self._cell = None
        elif tag == "title":
            self._in_title = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data
        if self._in_title:
            self.title += data


def parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    for t in p.tables.values():
        t["rows"] = [r for r in t["rows"] if r]
    return p


def column(table: dict, header: str) -> list[tuple[str, str]]:
    i = table["headers"].index(header)
    return [r[i] for r in table["rows"]]


def offline(page: _Page) -> None:
    """No resource the page would fetch: every picture a data URI, no external script."""
    assert all(r.startswith("data:") for r in page.resources), page.resources[:3]
    assert all(a for a in page.alts), "an img without alt text"
    assert all(label for label in page.labels), "a figure without its accessible name"
    assert page.title.strip()


# --------------------------------------------------------------------------- kinds

COMMITTED = [
    ("paper", "suite"),
    ("peaking", "suite"),
    ("leaderboard", "leaderboard"),
    ("sweeps", "study"),
    ("sweeps/peaking-seeds", "sweep"),
    ("robots", "study"),
    ("paper/runs/paper-fig2-circle-kexp", "run"),
]


@pytest.mark.parametrize(("folder", "kind"), COMMITTED)
def test_every_committed_folder_makes_a_page(folder, kind, tmp_path):
    assert folder_kind(RESULTS / folder) == kind
    out = make_report(RESULTS / folder, tmp_path / "r.html", command="mjchain report X")
    page = parse(out)
    offline(page)
    assert page.tables, "no sortable table"
    assert page.svgs + len(page.alts) > 0, "no figure"
    assert kind in page.title


def test_the_committed_leaderboard_shows_its_scores_intervals_and_tied_ranks(tmp_path):
    """The committed board over task families (results/leaderboard: scores.csv)."""
    page = parse(make_report(RESULTS / "leaderboard", tmp_path / "lb.html"))
    cells = {(r[0][0], r[1][0], r[2][0]): r for r in page.tables["board"]["rows"]}
    # circle, mujoco: kanayama and switching identical (tied first), k_exponential third
    assert cells["circle", "kanayama", "mujoco"][7][0] == "1 (tie)"
    assert cells["circle", "switching", "mujoco"][7][0] == "1 (tie)"
    assert cells["circle", "k_exponential", "mujoco"][7][0] == "3 (tie)"
    assert cells["circle", "kanayama", "mujoco"][4][0] == "50"
    assert float(cells["circle", "kanayama", "mujoco"][5][1]) == pytest.approx(0.988, abs=5e-4)
    # push and slip run in mujoco only: 4 tasks × 5 controllers × 3 modes + 2 × 5
    assert len(page.tables["board"]["rows"]) == 4 * 5 * 3 + 2 * 5
    overall = {(r[1][0], r[2][0]): r for r in page.tables["overall"]["rows"]}
    assert overall["kanayama", "mujoco"][5][0] == "0.638 [0.624, 0.649]"
    assert overall["polar", "mujoco"][7][0] == "5"


def test_a_single_run_leaderboard_draws_its_chosen_runs_from_their_logs(tmp_path, capsys):
    """A leaderboard of single runs (``mjchain leaderboard --scenarios``: ``runs/`` and
    ``leaderboard.csv``) draws the runs that have a log; ``--run`` chooses."""
    board = tmp_path / "lb"
    cells = tmp_path / "cells"
    cells.mkdir()
    for c in ("kanayama", "polar"):
        (cells / f"{c}.yaml").write_text(
            f"name: bench-line-{c}\nduration: 2.0\ncontrol_rate: 100.0\n"
            f"leaderboard: {{task: line, controller: {c}}}\n"
            "robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}\n"
            "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"
            f"controller: {{kind: {c}}}\nmodes: [sampled]\n"
        )
    assert main(["leaderboard", "--scenarios", str(cells), "--out", str(board), "--quiet"]) == 0
    capsys.readouterr()
    page = parse(make_report(board, tmp_path / "lb.html"))
    assert "lb/runs/bench-line-kanayama/run.mcap" in page.links
    # a name that is not a run of the board is refused in one line
    assert main(["report", str(board), "-o", str(tmp_path / "x.html"), "--run", "nope"]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == "mjchain: error: "
        + MSG_NO_RUN.format(name="nope", path=board / "runs" / "nope" / "summary.json")
        + "\n"
    )
    assert not (tmp_path / "x.html").exists()


def test_competition_ranks_share_ties_and_skip():
    got = competition_ranks({"a": 0.5, "b": 0.5 * (1 + 1e-12), "c": 0.7, "d": 0.1})
    assert got == {"d": (1, False), "a": (2, True), "b": (2, True), "c": (4, False)}


# --------------------------------------------------------------------------- task families


def test_a_families_board_shows_scores_intervals_ranks_and_ties(tmp_path):
    board = families_board(tmp_path / "board")
    page = parse(make_report(board))
    offline(page)
    overall = page.tables["overall"]
    assert overall["headers"] == [
        "task",
        "controller",
        "mode",
        "robot",
        "instances",
        "score [95 % interval]",
        "success rate [95 % interval]",
        "rank",
    ]
    assert len(overall["rows"]) == 6  # 3 controllers × 2 modes
    per_task = page.tables["board"]
    cells = {(r[0][0], r[1][0], r[2][0]): r for r in per_task["rows"]}
    # circle, kanayama: scores 0.90..0.95, mean 0.925, interval ± 0.02 (scores.csv)
    score = cells["circle", "kanayama", "mujoco"][5]
    assert score[0] == "0.925 [0.905, 0.945]"
    assert float(score[1]) == pytest.approx(0.925, abs=1e-12)  # sorted by the mean
    assert cells["circle", "kanayama", "mujoco"][6][0] == "100 % [61, 100]"
    assert cells["circle", "kanayama", "mujoco"][7][0] == "1"
    # the point: kanayama and polar have the same mean, the same rank: a tie
    assert cells["point", "kanayama", "sampled"][7][0] == "2 (tie)"
    assert cells["point", "polar", "sampled"][7][0] == "2 (tie)"
    assert cells["point", "k_exponential", "sampled"][7][0] == "1"
    # overall: k_exponential and kanayama tie at 0.625
    ranks = {(r[1][0], r[2][0]): r[7][0] for r in overall["rows"]}
    assert ranks["kanayama", "mujoco"] == ranks["k_exponential", "mujoco"] == "1 (tie)"
    assert ranks["polar", "mujoco"] == "3"
    # one strip figure per task over its instances (score and final error)
    assert page.svgs == 2
    text = board.joinpath("report.html").read_text()
    assert "circle: 6 instance(s) per controller and mode" in text
    # provenance from submission.json, every entry
    assert "diffdrive:score-1:tasks-1:seed-0" in text and "Test CPU 9000" in text


def test_controller_figures_are_read_from_their_namespace(tmp_path):
    import json

    run = tmp_path / "run"
    shutil.copytree(RESULTS / "paper" / "runs" / "paper-fig2-circle-kexp", run)
    data = json.loads((run / "summary.json").read_text())
    data["modes"]["mujoco"]["controller_figures"] = {"switches": 3, "bad": {"nested": 1}}
    (run / "summary.json").write_text(json.dumps(data))
    page = parse(make_report(run))
    fig = page.tables["fig-run"]
    assert fig["headers"] == ["figure", "ideal", "sampled", "mujoco"]
    row = next(r for r in fig["rows"] if r[0][0] == "controller: switches")
    assert row[3] == ("3", "3.0")
    assert not any(r[0][0] == "controller: bad" for r in fig["rows"])
    # or at the summary's top level, by mode
    del data["modes"]["mujoco"]["controller_figures"]
    data["controller_figures"] = {"sampled": {"switches": 2, "flag": True}}
    (run / "summary.json").write_text(json.dumps(data))
    fig = parse(make_report(run)).tables["fig-run"]
    row = next(r for r in fig["rows"] if r[0][0] == "controller: switches")
    assert [c[0] for c in row[1:]] == ["—", "2", "—"]
    assert not any(r[0][0] == "controller: flag" for r in fig["rows"])


def test_a_logged_run_is_drawn_from_its_log_and_linked(tmp_path):
    run = logged_run(tmp_path / "run")
    (tmp_path / "pages").mkdir()
    out = make_report(run, tmp_path / "pages" / "run.html")
    page = parse(out)
    offline(page)
    assert "../run/run.mcap" in page.links  # relative to the page, wherever it is written
    assert page.svgs == 1
    text = out.read_text()
    assert "oscillator rate" in text  # the K-exponential controller records it
    assert "Import from file" in text and "mjchain-layout.json" in text


def test_a_sweep_draws_each_figure_against_its_parameters(tmp_path):
    out = make_report(RESULTS / "sweeps" / "onset-k1-rate", tmp_path / "s.html")
    page = parse(out)
    text = out.read_text()
    assert "the figures against controller.k1" in text
    assert "the figures against control_rate" in text
    summary = page.tables["sweep-summary"]
    # 200 runs per mode: 5 k1 × 4 rates × 10 seeds (sweep.json)
    assert [r[2][0] for r in summary["rows"]] == ["200", "200"]
    assert len(page.tables["sweep-runs"]["rows"]) == 400


# --------------------------------------------------------------------------- markdown


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("25.32 s", 25.32),
        ("≤ 0.1", 0.1),  # a prefix of up to three characters is skipped
        ("about 27 s", None),
        ("14.2 (diverged 42.34 s)", 14.2),
        ("1.96e-05", 1.96e-05),
        ("none", None),
        ("—", None),
        ("-0.5", -0.5),
    ],
)
def test_leading_number(text, value):
    assert leading_number(text) == value


# --------------------------------------------------------------------------- errors


def test_not_a_results_folder_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert (
        err == "mjchain: error: " + MSG_NOT_RESULTS.format(folder=tmp_path, got="notes.txt") + "\n"
    )
    assert not (tmp_path / "report.html").exists()
    with pytest.raises(ReportError):
        make_report(tmp_path / "missing")


def test_an_output_that_cannot_be_written_is_refused_before_work(tmp_path, capsys):
    out = tmp_path / "no" / "such" / "r.html"
    assert main(["report", str(RESULTS / "robots"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjchain: error: ") and err.count("\n") == 1
    assert not out.parent.exists()


def test_a_broken_file_names_itself(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{not json")
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert re.match(
        rf"mjchain: error: {re.escape(str(run / 'summary.json'))}: expected a JSON", err
    )


def test_cli_writes_the_default_report_and_records_its_command(tmp_path, capsys, monkeypatch):
    board = families_board(tmp_path / "b")
    monkeypatch.setattr("sys.argv", ["mjchain", "report", str(board)])
    assert main(["report", str(board)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {board / 'report.html'} (")
    assert f"mjchain report {board}" in (board / "report.html").read_text()
