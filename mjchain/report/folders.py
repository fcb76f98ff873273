"""Read a results folder into a `Page`: what kind it is, its runs, its provenance.

The kinds, each recognised by the files its command writes:

- a **run** (``mjchain run``): ``summary.json`` (and ``run.mcap``);
- a **leaderboard** (``mjchain leaderboard``): ``scores.csv`` and ``instances.csv`` (task
  families), or ``leaderboard.csv`` (one run per cell): `mjchain.report.boards`;
- a **sweep** (``mjchain sweep``): ``sweep.json`` and ``runs.csv``: `mjchain.report.studies`;
- a **suite** (``mjchain suite``, ``mjchain peaking``): ``summary.csv`` and ``runs/``;
- a **study** (``robots-study``, ``sweep-study``, a folder of sweeps): Markdown tables,
  pictures and CSV files, and sweeps in its subfolders.

Nothing here runs or imports what a folder names: summaries and tables are read as data, and a
run's log (``run.mcap``) is read with `mjchain.log.read_run` when it is there.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import platform
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import MjchainError
from ..summary import flat_figures
from . import figures as fg
from .markdown import markdown_blocks
from .page import (
    PICTURE_TYPES,
    Cell,
    Page,
    Provenance,
    RunCard,
    Section,
    Table,
    Text,
    cell,
    image_file,
)

__all__ = [
    "MSG_NOT_RESULTS",
    "ReportError",
    "cpu_model",
    "folder_kind",
    "other_files",
    "provenance",
    "read_csv",
    "read_json",
    "run_card",
    "run_page",
    "suite_page",
]

MSG_NOT_RESULTS = (
    "{folder}: expected a results folder (a run's summary.json, a suite's summary.csv and "
    "runs/, a leaderboard's scores.csv or leaderboard.csv, a sweep's sweep.json and runs.csv, "
    "or a study's Markdown and pictures), got {got}"
)
MSG_BAD_FILE = "{path}: expected {expected}, got {got}"
LOG_NAME = "run.mcap"
MAX_TABLE_ROWS = 500  # a CSV of more rows is summarised, not listed


class ReportError(MjchainError):
    """A folder that is not a results folder, or a file in it that cannot be read."""


def read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        got = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ReportError(MSG_BAD_FILE.format(path=path, expected="a JSON file", got=got)) from None
    if not isinstance(data, dict):
        got = f"a JSON {type(data).__name__}"
        raise ReportError(MSG_BAD_FILE.format(path=path, expected="a JSON object", got=got))
    return data


def read_csv(path: Path) -> list[dict[str, Any]]:
    """The rows of a CSV file, numbers as floats, empty cells as None."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ReportError(
            MSG_BAD_FILE.format(path=path, expected="a CSV file", got=str(exc) or "unreadable")
        ) from None
    return [{k: _value(v) for k, v in r.items() if k is not None} for r in rows]


def _value(v: str | None) -> Any:
    if v is None or v == "":
        return None
    if v in ("True", "true", "False", "false"):
        return v in ("True", "true")
    try:
        return float(v)
    except ValueError:
        return v


def folder_kind(folder: Path) -> str:
    """``run``, ``leaderboard``, ``sweep``, ``suite`` or ``study`` (`ReportError` if none)."""
    if not folder.is_dir():
        got = "a file" if folder.exists() else "nothing there"
        raise ReportError(MSG_NOT_RESULTS.format(folder=folder, got=got))
    has = {p.name for p in folder.iterdir()}
    if "summary.json" in has:
        return "run"
    if has & {"scores.csv", "instances.csv", "leaderboard.csv"}:
        return "leaderboard"
    if {"sweep.json", "runs.csv"} <= has:
        return "sweep"
    if "summary.csv" in has and (folder / "runs").is_dir():
        return "suite"
    if any(n.endswith((".md", *PICTURE_TYPES)) for n in has) or any(
        (folder / n / "sweep.json").is_file() for n in has
    ):
        return "study"
    shown = ", ".join(sorted(has)[:5]) or "an empty folder"
    raise ReportError(MSG_NOT_RESULTS.format(folder=folder, got=shown))


# --------------------------------------------------------------------------- provenance


def cpu_model() -> str:
    """This machine's CPU model (``/proc/cpuinfo``; the platform's name elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _flat(data: Any, prefix: str = "") -> list[tuple[str, str]]:
    if isinstance(data, dict):
        out: list[tuple[str, str]] = []
        for k, v in data.items():
            out += _flat(v, f"{prefix}{k}.")
        return out
    if isinstance(data, list):
        return [(prefix[:-1], ", ".join(str(v) for v in data))]
    return [(prefix[:-1], str(data))]


def provenance(
    folder: Path, kind: str, command: str | None, extra: Sequence[tuple[str, str]] = ()
) -> Provenance:
    """What made the results and this page: versions (``versions.json``, a sweep's or a
    run's), the submission's benchmark ID, seed, CPU and wall time (``submission.json``, every
    entry as it is), and this report's command, date, machine and mjchain version."""
    from .. import __version__

    rows: list[tuple[str, str]] = [("results folder", str(folder)), ("kind", kind)]
    rows += list(extra)
    for md in sorted(folder.glob("*.md")):  # a study's notes name the command that made them
        made = re.search(r"Made (?:by|with) `([^`]+)`", md.read_text(encoding="utf-8"))
        if made and not any(label == "made by" for label, _ in rows):
            rows.append(("made by", f"{made.group(1)} (as {md.name} says)"))
    for name, prefix in (("versions.json", "versions"), ("submission.json", "submission")):
        path = folder / name
        if path.is_file():
            rows += [(f"{prefix}.{k}" if k else prefix, v) for k, v in _flat(read_json(path))]
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    rows += [
        ("report made by", command or "mjchain.report.make_report"),
        ("report made at", now),
        (
            "report made on",
            f"{cpu_model()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}",
        ),
        ("report's mjchain", __version__),
    ]
    return Provenance(tuple(rows))


# --------------------------------------------------------------------------- runs

STATUS_NOTE = {
    "ok": "ran to the horizon",
    "stalled": "the ideal solver used its work bound",
    "diverged": "non-finite, unstable or run away",
    "interrupted": "stopped by a signal, or never started",
}
RUN_FIGURES = (
    ("end_time", "end (s)"),
    ("final_position_error", "final error (m)"),
    ("final_heading_error", "final heading error (rad)"),
    ("rms_position_error", "RMS error (m)"),
    ("peaking_onset", "peaking onset (s)"),
    ("max_oscillator_rate", "max oscillator rate (rad/s)"),
    ("decay_rate", "V decay rate (1/s)"),
    ("saturated_ticks", "saturated ticks"),
    ("over_limit_ticks", "over-limit ticks"),
    ("max_speed", "max speed (m/s)"),
    ("control_effort", "control effort (m²/s)"),
)


def _controller_figures(summary: dict[str, Any], mode: str) -> dict[str, Any]:
    """A controller's own figures, in their own namespace ``controller_figures``: in the mode's
    entry, or at the summary's top level by mode; numbers only, anything else left out."""
    got = (summary.get("modes") or {}).get(mode, {}).get("controller_figures")
    top = summary.get("controller_figures")
    if not isinstance(got, dict) and isinstance(top, dict):
        got = top.get(mode)
    if not isinstance(got, dict):
        return {}
    return {
        str(k): v
        for k, v in got.items()
        if isinstance(v, int | float | None) and not isinstance(v, bool)
    }


def _relative(target: Path, base: Path) -> str:
    return Path(os.path.relpath(target.resolve(), base.resolve())).as_posix()


def run_card(run_dir: Path, summary: dict[str, Any], out_dir: Path, salt: str) -> RunCard:
    """A run's card: per mode its status, end and message; its figures in a table (a mode
    per column); the figure drawn from its log (`figures.traces`) or else its committed
    ``figure.png``; the path of its log from the page (``out_dir``)."""
    sc = summary.get("scenario") or {}
    name = str(sc.get("name") or run_dir.name)
    ctrl = (summary.get("controller") or {}).get("kind", "?")
    ref = (summary.get("reference") or {}).get("kind", "?")
    modes_in = summary.get("modes") or {}
    modes = {m: v for m, v in modes_in.items() if isinstance(v, dict)}
    mode_rows = tuple(
        {
            "mode": m,
            "status": str(v.get("status", "?")),
            "note": STATUS_NOTE.get(str(v.get("status")), ""),
            "end": cell(v.get("end_time"), suffix=" s").text,
            "message": str(v.get("message") or ""),
        }
        for m, v in modes.items()
    )
    flat = {m: {**flat_figures(v), "end_time": v.get("end_time")} for m, v in modes.items()}
    own = {m: _controller_figures(summary, m) for m in modes}
    rows = [
        (Cell(label, label), *(cell(flat[m].get(key)) for m in modes))
        for key, label in RUN_FIGURES
        if any(flat[m].get(key) is not None for m in modes)
    ]
    for key in sorted({k for o in own.values() for k in o}):
        rows.append((Cell(f"controller: {key}", key), *(cell(own[m].get(key)) for m in modes)))
    table = Table(
        f"fig-{salt}",
        f"{name}: figures per mode",
        ("figure", *modes),
        tuple(rows),
        (False, *(True for _ in modes)),
    )
    log = run_dir / LOG_NAME
    picture = None
    if log.is_file():
        from ..log import LogError, read_run

        try:
            series = read_run(log).modes
        except LogError as exc:
            picture = Text(f"{log}: not drawn: {exc}")
        else:
            fig = fg.traces(series, title=f"{name} ({ctrl} on {ref})")
            picture = fg.svg(
                fig,
                salt,
                f"{name}: the path of each mode over the reference, the position error against "
                "time, and the oscillator rate where the controller records it",
            )
    elif (run_dir / "figure.png").is_file():
        picture = image_file(
            run_dir / "figure.png",
            f"{name}: the paper-layout figure of the run, modes overlaid",
            "the run's committed figure (its log is not in this folder)",
        )
    return RunCard(
        name=name,
        title=f"{ctrl} on {ref}",
        modes=mode_rows,
        figures=table,
        log=_relative(log, out_dir) if log.is_file() else None,
        log_missing=_relative(log, out_dir),
        picture=picture,
        warnings=tuple(str(w) for w in summary.get("warnings") or ()),
    )


def run_page(folder: Path, out_dir: Path, command: str | None) -> Page:
    summary = read_json(folder / "summary.json")
    card = run_card(folder, summary, out_dir, "run")
    name = card.name
    return Page(
        title=f"mjchain run: {name}",
        kind="run",
        folder=str(folder),
        summary=f"{name}: {card.title}, modes {', '.join(r['mode'] for r in card.modes)}.",
        sections=(Section("run", name, (card,)),),
        provenance=provenance(folder, "run", command, _scenario_rows(summary)),
        foxglove=True,
    )


def _scenario_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    sc = summary.get("scenario") or {}
    rows = [("scenario", f"{sc.get('name')} ({sc.get('file')}, sha256 {sc.get('sha256')})")]
    if "seed" in summary:
        rows.append(("seed", str(summary["seed"])))
    rows += [(f"versions.{k}", str(v)) for k, v in (summary.get("versions") or {}).items()]
    return rows


SUITE_COLUMNS = (
    ("scenario", "scenario"),
    ("controller", "controller"),
    ("reference", "reference"),
    ("mode", "mode"),
    ("status", "status"),
    ("end_time", "end (s)"),
    ("final_position_error", "final error (m)"),
    ("final_heading_error", "final heading error (rad)"),
    ("peaking_onset", "peaking onset (s)"),
    ("max_oscillator_rate", "max oscillator rate (rad/s)"),
    ("saturated_ticks", "saturated ticks"),
    ("rms_position_error", "RMS error (m)"),
    ("vs_sampled_position_max", "max dev. vs sampled (m)"),
    ("message", "message"),
)


def _csv_table(tid: str, caption: str, rows, columns) -> Table:
    """A sortable table of CSV rows: a column is numeric when every value is a number or
    empty (a figure no run has, such as the peaking onset when nothing peaked, included);
    an empty cell shows '—' (none), the message column nothing."""
    numeric = tuple(
        k != "message" and all(r.get(k) is None or isinstance(r.get(k), float) for r in rows)
        for k, _ in columns
    )
    body = tuple(
        tuple(cell(r.get(k), none="" if k == "message" else "—") for k, _ in columns) for r in rows
    )
    return Table(tid, caption, tuple(h for _, h in columns), body, numeric)


def suite_page(folder: Path, out_dir: Path, command: str | None) -> Page:
    rows = read_csv(folder / "summary.csv")
    columns = [c for c in SUITE_COLUMNS if any(c[0] in r for r in rows)]
    table = _csv_table("suite", "every run and mode (summary.csv)", rows, columns)
    cards = []
    for i, run_dir in enumerate(sorted(p for p in (folder / "runs").iterdir() if p.is_dir())):
        if (run_dir / "summary.json").is_file():
            cards.append(run_card(run_dir, read_json(run_dir / "summary.json"), out_dir, f"r{i}"))
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[str(r.get("status"))] = statuses.get(str(r.get("status")), 0) + 1
    counts = ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()))
    logs = sum(c.log is not None for c in cards)
    sections = [
        Section("table", "Runs", (table,), "Click a column's header to sort by it."),
        Section(
            "runs",
            "Each run",
            tuple(cards),
            f"{len(cards)} runs, {logs} with their log in this folder."
            + (
                ""
                if logs
                else " Logs (run.mcap) are not committed: the suite's command "
                "writes them, and this page then draws each run from its log."
            ),
        ),
    ]
    sections += other_files(folder, out_dir, skip={"summary.md"})
    names = sorted({str(r.get("scenario")) for r in rows})
    return Page(
        title=f"mjchain suite: {folder.name}",
        kind="suite",
        folder=str(folder),
        summary=f"{len(names)} scenarios, {len(rows)} runs × modes ({counts}).",
        sections=tuple(sections),
        provenance=provenance(folder, "suite", command),
        foxglove=True,
    )


def other_files(folder: Path, out_dir: Path, skip: set[str] = frozenset()) -> list[Section]:
    """The folder's Markdown notes (tables sortable, pictures they name embedded) and the
    pictures none names, each its own section; ``skip``: names already shown."""
    sections, shown = [], set(skip)
    notes = sorted(
        (p for p in folder.glob("*.md") if p.name not in skip),
        key=lambda p: (p.name != "README.md", p.name != "summary.md", p.name),
    )
    for i, md in enumerate(notes):
        blocks, pictures = markdown_blocks(md, f"{folder.name}-{i}")
        shown |= {md.name, *pictures}
        sections.append(Section(f"note-{i}", md.name, tuple(blocks)))
    pics = [
        image_file(p, f"{p.stem} ({p.name}), a figure of this folder", p.name)
        for p in sorted(folder.iterdir())
        if p.suffix.lower() in PICTURE_TYPES and p.name not in shown
    ]
    if pics:
        sections.append(Section("pictures", "Pictures", tuple(pics)))
    return sections
