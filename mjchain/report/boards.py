"""A leaderboard folder as a page: the sortable ranking, per task the figures over instances,
the committed task pictures, and the chosen runs drawn from their logs.

Two formats are read. Task families (``scores.csv``, ``instances.csv``, ``submission.json``:
docs/leaderboard.md) give per controller × task × mode × robot the success rate and the mean
score with their 95 % intervals and a rank (rows of task ``all``: the overall score); tied
ranks are shown as ties. A board of one run per cell (``leaderboard.csv``) has no score: its
rank is by final position error among the runs that ended ok, ties within 1e-9 relative (the
rule by which ``leaderboard.md`` bolds the best).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import figures as fg
from .folders import (
    LOG_NAME,
    ReportError,
    other_files,
    provenance,
    read_csv,
    read_json,
    run_card,
)
from .page import Cell, Page, Section, Table, Text, cell, image_file, number

__all__ = ["MSG_NO_RUN", "TIE_RTOL", "board_page", "competition_ranks"]

MSG_NO_RUN = "--run {name}: expected a run of this leaderboard ({path}), got none"

TIE_RTOL = 1e-9  # equal final errors within this relative tolerance tie (leaderboard.md's rule)
GROUP = ("task", "mode", "robot")


def competition_ranks(values: dict[str, float]) -> dict[str, tuple[int, bool]]:
    """Key → (rank, tied) for the smallest-is-best ``values``: equal values (within
    `TIE_RTOL`) share the better rank and the next rank skips (1, 1, 3)."""
    order = sorted(values, key=lambda k: values[k])
    out: dict[str, tuple[int, bool]] = {}
    for i, k in enumerate(order):
        v = values[k]
        prev = order[i - 1] if i else None
        if prev is not None and v <= values[prev] * (1 + TIE_RTOL) + 1e-15:
            out[k] = (out[prev][0], True)
            out[prev] = (out[prev][0], True)
        else:
            out[k] = (i + 1, False)
    return out


def _rank_cell(rank: float | None, tied: bool) -> Cell:
    if rank is None:
        return Cell("not ranked", None, note="the run did not end ok")
    text = f"{int(rank)}" + (" (tie)" if tied else "")
    note = "tied: no paired test over the same instances separates them" if tied else ""
    return Cell(text, float(rank), rank == 1, note)


def _interval(mean: Any, lo: Any, hi: Any, percent: bool) -> Cell:
    m, a, b = number(mean), number(lo), number(hi)
    if m is None or math.isnan(m):
        return Cell("—", None)
    f = 100.0 if percent else 1.0
    unit = " %" if percent else ""
    text = f"{m * f:.3g}{unit}"
    if a is not None and b is not None:
        text += f" [{a * f:.3g}, {b * f:.3g}]"
    return Cell(text, m)


def _families_table(rows: list[dict[str, Any]], tid: str, caption: str) -> Table:
    tied = defaultdict(int)
    for r in rows:
        tied[(*(r.get(k) for k in GROUP), r.get("rank"))] += 1
    body = []
    for r in rows:
        rank = number(r.get("rank"))
        body.append(
            (
                cell(r.get("task")),
                cell(r.get("controller")),
                cell(r.get("mode")),
                cell(r.get("robot")),
                cell(r.get("n")),
                _interval(r.get("score_mean"), r.get("score_lo"), r.get("score_hi"), False),
                _interval(r.get("success_rate"), r.get("success_lo"), r.get("success_hi"), True),
                _rank_cell(rank, tied[(*(r.get(k) for k in GROUP), r.get("rank"))] > 1),
            )
        )
    headers = (
        "task",
        "controller",
        "mode",
        "robot",
        "instances",
        "score [95 % interval]",
        "success rate [95 % interval]",
        "rank",
    )
    numeric = (False, False, False, False, True, True, True, True)
    return Table(tid, caption, headers, tuple(body), numeric)


LEGACY_COLUMNS = (
    ("final_position_error", "final error (m)"),
    ("final_heading_error", "final heading error (rad)"),
    ("rms_position_error", "RMS error (m)"),
    ("recovery_time", "recovery (s)"),
    ("peaking_onset", "peaking onset (s)"),
    ("over_limit_ticks", "saturated ticks"),
)


def _legacy_ranks(rows: list[dict[str, Any]]) -> dict[int, tuple[int, bool]]:
    groups: dict[tuple, dict[str, float]] = defaultdict(dict)
    for i, r in enumerate(rows):
        v = number(r.get("final_position_error"))
        if r.get("status") == "ok" and v is not None and math.isfinite(v):
            groups[tuple(r.get(k) for k in GROUP)][str(i)] = v
    out: dict[int, tuple[int, bool]] = {}
    for values in groups.values():
        out.update({int(k): v for k, v in competition_ranks(values).items()})
    return out


def _legacy_table(rows: list[dict[str, Any]]) -> Table:
    ranks = _legacy_ranks(rows)
    body = []
    for i, r in enumerate(rows):
        rank, tied = ranks.get(i, (None, False))
        heading = number(r.get("final_heading_error"))
        figs = [
            cell(
                abs(heading) if key == "final_heading_error" and heading is not None else r.get(key)
            )
            for key, _ in LEGACY_COLUMNS
        ]
        body.append(
            (
                cell(r.get("task")),
                cell(r.get("controller")),
                cell(r.get("mode")),
                cell(r.get("robot")),
                cell(r.get("status")),
                *figs,
                _rank_cell(rank, tied),
            )
        )
    headers = (
        "task",
        "controller",
        "mode",
        "robot",
        "status",
        *(h for _, h in LEGACY_COLUMNS),
        "rank by final error",
    )
    numeric = (False,) * 5 + (True,) * len(LEGACY_COLUMNS) + (True,)
    return Table(
        "board", "every task × controller × mode (leaderboard.csv)", headers, tuple(body), numeric
    )


def _order(values: Sequence[Any], preferred: Sequence[str] = ()) -> list[str]:
    seen = list(dict.fromkeys(str(v) for v in values if v is not None))
    first = [v for v in preferred if v in seen]
    return first + [v for v in seen if v not in first]


MODES = ("ideal", "sampled", "mujoco")


def _chosen(rows: list[dict[str, Any]], task: str, controllers: list[str], score: str) -> list[str]:
    """The runs of ``task`` drawn by default: the roster's first controller (the universal
    law) and the best of the mujoco mode by ``score`` (smallest)."""
    mine = [r for r in rows if r.get("task") == task and r.get("scenario")]
    names = [str(r["scenario"]) for r in mine if r.get("controller") == controllers[0]][:1]
    ranked = [
        r
        for r in mine
        if r.get("mode") == "mujoco"
        and r.get("status") == "ok"
        and number(r.get(score)) is not None
    ]
    if ranked:
        names.append(str(min(ranked, key=lambda r: number(r.get(score)))["scenario"]))
    return list(dict.fromkeys(names))


def _task_section(
    folder: Path,
    out_dir: Path,
    task: str,
    rows: list[dict[str, Any]],
    controllers: list[str],
    figs: tuple[tuple[str, str, bool], ...],
    chosen: list[str] | None,
    i: int,
) -> Section:
    mine = [r for r in rows if r.get("task") == task]
    modes = _order([r.get("mode") for r in mine], MODES)
    robots = _order([r.get("robot") for r in mine])
    # one group per controller (and robot, on a board of several robots)
    several = len(robots) > 1
    for r in mine:
        r["who"] = f"{r.get('controller')} ({r.get('robot')})" if several else r.get("controller")
    who = [f"{c} ({b})" for c in controllers for b in robots] if several else list(controllers)
    who = [w for w in who if any(r["who"] == w for r in mine)]
    n = max(
        (sum(1 for r in mine if r["who"] == w and r.get("mode") == m) for w in who for m in modes),
        default=0,
    )
    blocks: list[Any] = []
    if mine:
        fig = fg.strip(
            mine,
            group="who",
            groups=who,
            modes=modes,
            figures=figs,
            title=f"{task}: {n} instance(s) per controller and mode",
        )
        blocks.append(
            fg.svg(
                fig,
                f"task{i}",
                f"{task}: "
                + " and ".join(label for _, label, _ in figs)
                + " of each controller per mode, one point per instance",
            )
        )
    for pic in sorted(folder.glob(f"task-{task}*.png")):
        blocks.append(
            image_file(pic, f"{task}: the controllers' runs overlaid ({pic.name})", pic.name)
        )
    if chosen is None:
        names = _chosen(mine, task, controllers, figs[0][0])
    else:
        names = [n for n in chosen if _run_task(folder / "runs" / n, mine) == task]
    for j, name in enumerate(names):
        run_dir = folder / "runs" / name
        if (run_dir / LOG_NAME).is_file() and (run_dir / "summary.json").is_file():
            blocks.append(
                run_card(run_dir, read_json(run_dir / "summary.json"), out_dir, f"t{i}r{j}")
            )
    if not any(getattr(b, "kind", "") == "run" for b in blocks) and (folder / "runs").is_dir():
        blocks.append(
            Text(
                "The runs' logs (run.mcap) are not in this folder (logs are not committed): "
                "rerun the leaderboard and make the report again to draw the chosen runs mode "
                "by mode."
            )
        )
    return Section(f"task-{task}", f"Task: {task}", tuple(blocks))


def _run_task(run_dir: Path, rows: list[dict[str, Any]]) -> str | None:
    """The task of a leaderboard's run: its row's, or its summary's leaderboard cell."""
    for r in rows:
        if r.get("scenario") == run_dir.name:
            return r.get("task")
    cell_ = read_json(run_dir / "summary.json").get("benchmark")
    return cell_.get("task") if isinstance(cell_, dict) else None


def board_page(folder: Path, out_dir: Path, command: str | None, runs: list[str] | None) -> Page:
    for name in runs or ():
        if not (folder / "runs" / name / "summary.json").is_file():
            raise ReportError(
                MSG_NO_RUN.format(name=name, path=folder / "runs" / name / "summary.json")
            )
    sections: list[Section] = []
    skip = {"leaderboard.md", "summary.md"}
    if (folder / "scores.csv").is_file():
        scores = read_csv(folder / "scores.csv")
        overall = [r for r in scores if r.get("task") == "all"]
        per_task = [r for r in scores if r.get("task") != "all"]
        if overall:
            sections.append(
                Section(
                    "overall",
                    "Overall score",
                    (
                        _families_table(
                            overall,
                            "overall",
                            "the overall score: the mean of each controller's task scores",
                        ),
                    ),
                    "Click a column's header to sort by it.",
                )
            )
        sections.append(
            Section(
                "board",
                "Per task",
                (
                    _families_table(
                        per_task, "board", "per controller × task × mode × robot (scores.csv)"
                    ),
                ),
            )
        )
        instances = (
            read_csv(folder / "instances.csv") if (folder / "instances.csv").is_file() else []
        )
        figs = (
            ("score", "score", False),
            ("final_position_error", "final position error (m)", True),
        )
        rows, ranked = instances, per_task
        fmt = "task families"
    else:
        rows = read_csv(folder / "leaderboard.csv")
        sections.append(
            Section(
                "board",
                "Leaderboard",
                (_legacy_table(rows),),
                "One run per task × controller × mode: no score or interval; ranked by final "
                "position error among the runs that ended ok. Click a column's header to sort "
                "by it.",
            )
        )
        figs = (
            ("final_position_error", "final position error (m)", True),
            ("rms_position_error", "RMS position error (m)", True),
        )
        ranked = rows
        fmt = "one run per cell"
    order = (
        read_json(folder / "leaderboard.json") if (folder / "leaderboard.json").is_file() else {}
    )
    tasks = _order([r.get("task") for r in ranked], order.get("tasks") or ())
    controllers = _order([r.get("controller") for r in ranked], order.get("controllers") or ())
    for i, task in enumerate(tasks):
        sections.append(_task_section(folder, out_dir, task, rows, controllers, figs, runs, i))
    sections += other_files(
        folder, out_dir, skip=skip | {p.name for p in folder.glob("task-*.png")}
    )
    extra = [("format", fmt)]
    return Page(
        title=f"mjchain leaderboard: {folder.name}",
        kind="leaderboard",
        folder=str(folder),
        summary=f"{len(tasks)} tasks × {len(controllers)} controllers ({fmt}).",
        sections=tuple(sections),
        provenance=provenance(folder, "leaderboard", command, extra),
        foxglove=True,
    )
