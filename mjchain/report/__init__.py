"""``mjchain report``: one static HTML page for a results folder.

`make_report` reads a folder (a run, a suite, a leaderboard, a sweep, a study:
`mjchain.report.folders.folder_kind`) into a `mjchain.report.page.Page` and fills the Jinja2
template ``templates/report.html.j2`` with it: one self-contained file (styles, the sorting
script, matplotlib's SVG figures and the folder's pictures inline) that opens from
``file://`` and makes no network request (its Content-Security-Policy allows none).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ArgumentError, check_path
from .folders import ReportError, folder_kind

__all__ = ["REPORT_NAME", "ReportError", "make_report", "render_page"]

REPORT_NAME = "report.html"


def render_page(page) -> str:
    """The HTML text of ``page`` (the one place where markup is made: the templates)."""
    from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape

    env = Environment(
        loader=PackageLoader("mjchain.report", "templates"),
        autoescape=select_autoescape(["html", "j2"], default_for_string=True),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    return env.get_template("report.html.j2").render(page=page)


def make_report(
    folder: Path | str,
    output: Path | str | None = None,
    *,
    runs: list[str] | None = None,
    command: str | None = None,
) -> Path:
    """Write the report of results folder ``folder`` and return its path.

    Args:
        folder: a results folder (a run, suite, leaderboard, sweep or study).
        output: the HTML file to write (default ``folder/report.html``); written whole or not
            at all.
        runs: a leaderboard's runs to draw mode by mode from their logs, by run name (default:
            per task the roster's first controller and the best in mujoco).
        command: the command line recorded in the page's provenance.

    Raises:
        ReportError: ``folder`` is not a results folder, or a file in it cannot be read.
        OutputError: ``output`` cannot be written (checked before any work).
    """
    from ..outputs import check_output_file, write_atomic
    from .boards import board_page
    from .folders import run_page, suite_page
    from .studies import study_page, sweep_page

    folder = check_path("folder", folder)
    if runs is not None and not all(isinstance(r, str) for r in runs):
        raise ArgumentError("runs: expected a list of run names (str), got another value")
    kind = folder_kind(folder)
    out = Path(output) if output is not None else folder / REPORT_NAME
    check_output_file(out)
    out_dir = out.parent
    if kind == "run":
        page = run_page(folder, out_dir, command)
    elif kind == "suite":
        page = suite_page(folder, out_dir, command)
    elif kind == "leaderboard":
        page = board_page(folder, out_dir, command, runs)
    elif kind == "sweep":
        page = sweep_page(folder, out_dir, command)
    else:
        page = study_page(folder, out_dir, command)
    write_atomic(out, render_page(page))
    return out
