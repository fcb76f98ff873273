"""The single-run leaderboard tables: tasks × controllers (one table per mode, one figure per
task) of a folder of complete scenario files with ``leaderboard:`` blocks
(``mjchain leaderboard --scenarios DIR``), run as a suite (`mjchain.suite`).

`write_leaderboard` reads the run folders' ``summary.json`` (whose figures every run gets:
`mjchain.summary.run_figures`) and logs and writes ``leaderboard.md``, ``leaderboard.csv``
and ``task-<task>.png``; `write_scenarios` expands a leaderboard file into such a folder
(one scenario per task × controller, its nominal task). The run names keep their ``bench-``
prefix and a run's ``summary.json`` its ``benchmark`` entry: they name the runs and the
summary format.

The leaderboard over task families (``mjchain leaderboard``: instances drawn from a seed,
scored, with intervals) is `mjchain.studies.board`; the file, its expansion and the robot
scaling are `mjchain.studies.tasks` (re-exported here).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..assets import DEFAULT_ROBOT, bundled_robots
from ..summary import flat_figures
from .tasks import (  # the leaderboard's definition, re-exported
    ALL_ROBOTS,
    LEADERBOARD_FILE,
    ORDER_FILE,
    Leaderboard,
    LeaderboardError,
    RobotScale,
    leaderboard_scenario,
    load_leaderboard,
    robot_scale,
    robot_scales,
    scale_task,
    write_scenarios,
)

__all__ = [
    "ALL_ROBOTS",
    "COLUMNS",
    "LEADERBOARD_FIGURES",
    "LEADERBOARD_FILE",
    "ORDER_FILE",
    "Leaderboard",
    "LeaderboardError",
    "RobotScale",
    "check_entries",
    "leaderboard_rows",
    "leaderboard_scenario",
    "load_leaderboard",
    "records_rate",
    "robot_scale",
    "robot_scales",
    "scale_task",
    "write_leaderboard",
    "write_scenarios",
]

# (row key, heading, unit) of each leaderboard figure; `_best` says which value of a row is best
LEADERBOARD_FIGURES = (
    ("final_position_error", "final error", "m"),
    ("final_heading_error", "final heading error", "rad"),
    ("rms_position_error", "RMS error", "m"),
    ("error_before", "error before the disturbance", "m"),
    ("disturbance_peak_error", "peak error after the disturbance", "m"),
    ("recovery_time", "recovery", "s"),
    ("peaking_onset", "onset", "s"),
    ("over_limit_ticks", "saturated ticks", ""),
)
# figures of a controller that records the oscillator rate (the universal law: its
# `records` name "rate", `records_rate`): another's is "n/a" and it is not ranked on them
UNIVERSAL_ONLY = frozenset({"peaking_onset"})
COLUMNS = (
    "robot",
    "task",
    "controller",
    "mode",
    "scenario",
    "status",
    "end_time",
    "final_position_error",
    "final_heading_error",
    "rms_position_error",
    "error_before",
    "disturbance_peak_error",
    "recovery_time",
    "left_band",
    "settled_before",
    "peaking_onset",
    "control_spike_onset",
    "over_limit_ticks",
    "saturated_ticks",
    "max_speed",
    "max_turn_rate",
    "control_effort",
    "switches",
)


# --------------------------------------------------------------------------- the table


def records_rate(kind: str | None) -> bool:
    """Whether controller ``kind`` records the oscillator rate (``"rate"`` in its class's
    ``records``): the peaking onset applies to it. Reading results imports no module
    (`mjchain.registry.loaded`): False for a kind that cannot be found, or whose module is
    neither mjchain's nor imported by this process (the run that made the results)."""
    from ..registry import loaded

    entry = loaded(kind) if kind else None
    return entry is not None and "rate" in tuple(getattr(entry.cls, "records", ()) or ())


def _recovery(m: dict[str, Any]) -> float | None:
    """The largest recovery time of a mode's applied disturbances (None if none applied;
    ``inf`` if one did not recover within its window)."""
    recs = [d for d in m.get("disturbances", []) if d["applied"]]
    if not recs:
        return None
    times = [d["recovery_time"] for d in recs]
    return math.inf if any(t is None for t in times) else max(times)


def _largest(m: dict[str, Any], key: str) -> float | None:
    """The largest ``key`` of a mode's applied disturbances (None if none applied or none has
    it)."""
    vals = [d.get(key) for d in m.get("disturbances", []) if d["applied"]]
    vals = [v for v in vals if v is not None]
    return max(vals) if vals else None


def _settled(m: dict[str, Any]) -> bool | None:
    """Whether the error was within ``analysis.recovered_error`` before every applied
    disturbance (None if none applied)."""
    recs = [d for d in m.get("disturbances", []) if d["applied"]]
    return all(d.get("settled_before") for d in recs) if recs else None


def _left_band(m: dict[str, Any]) -> bool | None:
    """Whether any applied disturbance moved the error out of its recovery band."""
    recs = [d for d in m.get("disturbances", []) if d["applied"] and "left_band" in d]
    return any(d["left_band"] for d in recs) if recs else None


MSG_NO_ENTRY = "a leaderboard: {task, controller} block (every scenario of a leaderboard has one)"


def scenario_robot(scenario) -> str:
    """The robot a scenario runs on, as the leaderboard names it: its ``mujoco.model`` (a
    bundled name, or an MJCF file's stem), or the default robot."""
    m = scenario.spec.mujoco.model
    if m is None:
        return DEFAULT_ROBOT
    return m if m in bundled_robots() else Path(m).stem


def check_entries(paths: list[Path], allow_import: tuple[str, ...] = ()) -> dict[str, str]:
    """Every scenario under ``paths`` has its ``leaderboard:`` block, and no two the same
    robot, task and controller: else `ScenarioError` (every such file, one per line), before
    anything runs. (A scenario without one would leave a blank cell.) Returns each
    scenario's robot by scenario name (`scenario_robot`)."""
    from ..scenario import find_scenarios, load_scenario
    from ..yamlsafe import MSG_FIELD, ScenarioError

    problems, seen, robots = [], {}, {}
    for f in find_scenarios(list(paths)):
        try:
            scenario = load_scenario(f, allow_import)
        except ScenarioError as exc:
            problems.append(str(exc))
            continue
        b = scenario.spec.leaderboard
        robot = robots[scenario.name] = scenario_robot(scenario)
        if b is None:
            problems.append(
                MSG_FIELD.format(
                    file=f, field="leaderboard", where="", expected=MSG_NO_ENTRY, got="nothing"
                )
            )
        elif (robot, b.task, b.controller) in seen:
            other = seen[robot, b.task, b.controller]
            problems.append(
                MSG_FIELD.format(
                    file=f,
                    field="leaderboard",
                    where="",
                    expected="a robot, task and controller no other scenario of the "
                    "leaderboard has",
                    got=f"robot {robot}, task {b.task}, controller {b.controller} "
                    f"(also in {other})",
                )
            )
        else:
            seen[robot, b.task, b.controller] = f
    if problems:
        raise ScenarioError("\n".join(problems))
    return robots


def _run_robot(s: dict[str, Any], robots: dict[str, str]) -> str:
    """A run's robot: from ``robots`` (scenario name → robot), else its mujoco mode's model
    (``bundled:<name>.xml``), else the default robot."""
    name = s["scenario"]["name"]
    if name in robots:
        return robots[name]
    model = s["modes"].get("mujoco", {}).get("info", {}).get("model")
    if model:
        return Path(model.removeprefix("bundled:")).stem
    return DEFAULT_ROBOT


def leaderboard_rows(
    run_dirs: list[Path], robots: dict[str, str] | None = None
) -> list[dict[str, Any]]:
    """One row per leaderboard run folder and mode (`COLUMNS`), from its ``summary.json``;
    ``robots`` maps scenario names to robots (`check_entries`, `write_scenarios`).

    A run without a ``benchmark`` entry (the summary's record of the scenario's
    ``leaderboard:`` block) is a `ResultsError` (not a row silently left out)."""
    from ..diff import ResultsError

    rows = []
    for d in run_dirs:
        s = json.loads((d / "summary.json").read_text())
        if "benchmark" not in s:
            raise ResultsError(f"{d}/summary.json: benchmark: expected {MSG_NO_ENTRY}, got nothing")
        universal = records_rate(s.get("controller", {}).get("kind"))
        robot = _run_robot(s, robots or {})
        for mode, m in s["modes"].items():
            rec = _recovery(m)
            f = flat_figures(m)
            rows.append(
                {
                    "robot": robot,
                    "task": s["benchmark"]["task"],
                    "controller": s["benchmark"]["controller"],
                    "universal": universal,
                    "mode": mode,
                    "scenario": s["scenario"]["name"],
                    "status": m["status"],
                    "end_time": m["end_time"],
                    **{k: f[k] for k in COLUMNS if k in f},
                    "final_heading_error": _abs(f["final_heading_error"]),
                    "error_before": _largest(m, "error_before"),
                    "disturbance_peak_error": _largest(m, "peak_position_error"),
                    "recovery_time": rec,
                    "left_band": _left_band(m),
                    "settled_before": _settled(m),
                    "peaking_onset": f["peaking_onset"] if universal else None,
                    "switches": _switches(m),
                    "_disturbances": m.get("disturbances", []),
                }
            )
    return rows


def _switches(m: dict[str, Any]) -> int | None:
    """The number of switches a mode's controller reports (its own figures), None if none."""
    from ..summary import mode_controller_figures

    own = mode_controller_figures(m).get("switches")
    return len(own) if isinstance(own, list) else None


def _abs(v: float | None) -> float | None:
    return None if v is None else abs(v)


def _fmt(v: Any, unit: str) -> str:
    if v is None:
        return "—"
    if isinstance(v, float) and math.isinf(v):
        return "never"
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    return f"{v:.3g}"


def _cell(r: dict[str, Any], key: str, unit: str) -> str:
    """A row's value of ``key`` as the table shows it: "n/a" for a baseline on a universal-only
    figure, "0 (stayed)" for a recovery from an error that never left its band, "†" on a
    recovery from an error that had not settled before the disturbance."""
    if key in UNIVERSAL_ONLY and not r["universal"]:
        return "n/a"
    text = _fmt(r[key], unit)
    if key == "recovery_time" and r[key] == 0.0 and r.get("left_band") is False:
        text = "0 (stayed)"
    if key == "recovery_time" and r.get("settled_before") is False:
        text += " †"
    return text


def _best(cells: dict[str, Any], key: str) -> set[str]:
    """The controllers with the best value of ``key`` among ``cells`` (controller → value;
    the caller leaves out what is not ranked: runs that did not end ok, baselines on a
    universal-only figure). Smallest is best, with ties (within 1e-9 relative) all marked;
    None ("—": nothing to rank) and ``inf`` ("never") are never best. For the peaking onset
    the latest is best and None (no peaking) the best of all, but nothing is marked when no
    controller of the row peaks."""
    if key == "peaking_onset":
        vals = {c: (math.inf if v is None else v) for c, v in cells.items()}
        if not vals or all(v == math.inf for v in vals.values()):
            return set()  # no controller peaks: nothing to mark
        top = max(vals.values())
        return {c for c, v in vals.items() if v == top}
    vals = {c: v for c, v in cells.items() if v is not None and not math.isinf(v)}
    if not vals:
        return set()
    low = min(vals.values())
    return {c for c, v in vals.items() if v <= low * (1 + 1e-9) + 1e-15}


def _ranked(r: dict[str, Any], key: str) -> bool:
    """Whether a row takes part in the ranking of ``key``: it ended ok, the figure applies to
    its controller, and, for the recovery, the error had settled before the disturbance."""
    if key == "recovery_time" and r.get("settled_before") is False:
        return False
    return r["status"] == "ok" and (key not in UNIVERSAL_ONLY or r["universal"])


LEGEND = (
    "Made by `mjchain leaderboard` from `scenarios/leaderboard/leaderboard.yaml` (each task "
    "once, the controllers in one roster; one run per task × controller). Per mode, each "
    "figure is a table: rows task, columns controller; **bold** "
    "marks the best of a row among the runs that ended ok (smallest error, |heading error|, "
    "recovery time and saturated ticks; the latest peaking onset, '—' = none: no peaking). "
    "Units: m, s; 'saturated ticks' are the control ticks whose command asks a wheel speed "
    "beyond the limit (the ticks the mujoco mode saturates). 'error before the disturbance' is "
    "the position error at the tick before it, 'peak error after' the largest in its window "
    "(until the next disturbance or the end). 'recovery' is a settling time: from the "
    "disturbance until the position error is back within `analysis.recovered_error` (0.05 m) "
    "of its error before the disturbance and stays there for the rest of the window (at least "
    "1 s); the longest over the task's applied disturbances; '0 (stayed)' = the error never "
    "left that band, 'never' = not back in it within the window, '—' = no disturbance applies "
    "in that mode; '†' = the error had not settled (was above `recovered_error`) before the "
    "disturbance: the band is then relative to an unconverged error, whose size a "
    "displacement can leave nearly unchanged, so the figure is shown but not ranked. The "
    "peaking onset belongs to the universal law (the oscillator rate |k3 z / W|): 'n/a' for a "
    "baseline, which is not ranked on it. A status other than ok is noted beside the value, "
    "and such a run is not ranked."
)


def _robot(r: dict[str, Any]) -> str:
    return r.get("robot") or DEFAULT_ROBOT


def _robots_text(names: list[str], scales: dict[str, dict[str, Any]]) -> str:
    """The paragraph that names the leaderboard's robots and how their tasks were scaled."""
    parts = []
    for n in names:
        k = scales.get(n)
        if k is None:
            parts.append(f"`{n}`")
        elif k.get("model") is None:
            parts.append(f"`{n}` (the default robot: the tasks as written)")
        else:
            parts.append(
                f"`{n}` (top speed {k['top_speed']:.4g} m/s, track {k['track']:.4g} m: speeds × "
                f"{k['speed']:.4g}, lengths × {k['length']:.4g}, turn rates × "
                f"{k['speed'] / k['length']:.4g}, push forces × {k['force']:.4g}, slip friction "
                f"× {k['friction']:.4g})"
            )
    what = "Robot" if len(names) == 1 else "Robots"
    return (
        f"{what}: {', '.join(parts)}. A robot other than the default runs the tasks scaled to "
        'its top speed and track (docs/leaderboard.md, "Tasks that fit every robot").'
    )


def _markdown(
    rows: list[dict[str, Any]],
    tasks: list[str],
    controllers: list[str],
    robots: dict[str, dict[str, Any]] | None = None,
) -> str:
    """The leaderboard's tables: per robot and mode, one table per figure (rows task, columns
    controller); ``robots`` is each robot's `RobotScale` as a mapping (by name, in order)."""
    robots = robots or {}
    names = _order([_robot(r) for r in rows], list(robots))
    lines = ["# Leaderboard", "", LEGEND, "", _robots_text(names, robots), ""]
    by = {(_robot(r), r["task"], r["controller"], r["mode"]): r for r in rows}
    modes = [m for m in ("ideal", "sampled", "mujoco") if any(r["mode"] == m for r in rows)]
    for robot in names:
        for mode in modes:
            _mode_tables(lines, by, robot, mode, tasks, controllers, several=len(names) > 1)
    return "\n".join(lines)


def _mode_tables(lines, by, robot, mode, tasks, controllers, several: bool) -> None:
    """Append one robot's and mode's tables to ``lines``."""
    if not any(k[0] == robot and k[3] == mode for k in by):
        return
    lines += [f"## {robot}: {mode}" if several else f"## {mode}", ""]
    for key, heading, unit in LEADERBOARD_FIGURES:
        lines += [f"### {heading}" + (f" ({unit})" if unit else ""), ""]
        lines.append("| task | " + " | ".join(controllers) + " |")
        lines.append("| --- |" + " ---: |" * len(controllers))
        for task in tasks:
            present = {
                c: by[(robot, task, c, mode)] for c in controllers if (robot, task, c, mode) in by
            }
            best = _best({c: r[key] for c, r in present.items() if _ranked(r, key)}, key)
            out = []
            for c in controllers:
                r = present.get(c)
                if r is None:
                    out.append("")
                    continue
                text = _cell(r, key, unit)
                if c in best:
                    text = f"**{text}**"
                if r["status"] != "ok":
                    text += f" ({r['status']} {r['end_time']:.4g} s)"
                out.append(text)
            lines.append(f"| {task} | " + " | ".join(out) + " |")
        lines.append("")


def _order(values: list[str], preferred: list[str]) -> list[str]:
    seen = list(dict.fromkeys(values))
    return [v for v in preferred if v in seen] + sorted(v for v in seen if v not in preferred)


def write_leaderboard(
    out: Path, dpi: int = 72, robots: dict[str, str] | None = None
) -> dict[str, Path]:
    """From a leaderboard suite folder ``out`` (``out/runs/<name>/``): ``leaderboard.md``,
    ``leaderboard.csv`` (full precision, every robot and mode, plus each disturbance's
    figures as ``disturbances`` JSON) and one ``task-<task>.png`` per task (paths and
    position errors of the controllers overlaid, one column per mode; another robot's
    ``task-<task>-<robot>.png``), read from the runs' logs. Each run's robot comes from
    ``robots`` (scenario name → robot, `check_entries`) or ``leaderboard.json``
    (`write_scenarios`), else `leaderboard_rows` finds it."""
    out = Path(out)
    runs = sorted(p for p in (out / "runs").iterdir() if (p / "summary.json").is_file())
    if (out / "summary.csv").is_file():  # only this suite's runs (not leftovers of another)
        with open(out / "summary.csv", newline="") as f:
            names = {r["scenario"] for r in csv.DictReader(f)}
        runs = [p for p in runs if p.name in names]
    order = json.loads((out / ORDER_FILE).read_text()) if (out / ORDER_FILE).is_file() else {}
    rows = leaderboard_rows(runs, {**order.get("runs", {}), **(robots or {})})
    tasks = _order([r["task"] for r in rows], order.get("tasks", []))
    controllers = _order([r["controller"] for r in rows], order.get("controllers", []))
    scales = order.get("robots", {})
    names = _order([_robot(r) for r in rows], [DEFAULT_ROBOT, *scales])
    written = {"table": out / "leaderboard.md", "csv": out / "leaderboard.csv"}
    written["table"].write_text(_markdown(rows, tasks, controllers, scales) + "\n")
    with open(written["csv"], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[*COLUMNS, "disturbances"])
        w.writeheader()
        for r in sorted(
            rows,
            key=lambda r: (
                names.index(_robot(r)),
                tasks.index(r["task"]),
                controllers.index(r["controller"]),
            ),
        ):
            row = {k: r[k] for k in COLUMNS}
            row["disturbances"] = json.dumps(r["_disturbances"]) if r["_disturbances"] else ""
            w.writerow(row)
    for robot in names:
        for task in tasks:
            runs_of = {
                r["controller"]: r["scenario"]
                for r in rows
                if r["task"] == task and _robot(r) == robot
            }
            if not runs_of:
                continue
            key = f"task-{task}" + ("" if robot == DEFAULT_ROBOT else f"-{robot}")
            title = task if robot == DEFAULT_ROBOT else f"{task}' on '{robot}"
            _task_figure(out, title, runs_of, controllers, out / f"{key}.png", dpi)
            written[key] = out / f"{key}.png"
    return written


_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")
# a line style per controller, and later ones drawn thinner on top, so that identical curves
# (switching is Kanayama on the circle, the point and the kidnap) both stay visible
_STYLES = ("-", "--", "-.", (0, (1, 1.2)), (0, (7, 2, 1, 2, 1, 2)), (0, (4, 1, 1, 1)))


def _style(i: int) -> dict[str, Any]:
    """Colour, line style and width of the ``i``-th controller's curves."""
    return {
        "color": _COLORS[i % len(_COLORS)],
        "ls": _STYLES[i % len(_STYLES)],
        "lw": max(2.0 - 0.3 * i, 0.8),
    }


def _task_figure(out: Path, task, names: dict[str, str], controllers, path: Path, dpi) -> None:
    """Paths (top) and position errors (bottom, log scale) of every controller, per mode."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..log import LOG_NAME, read_run
    from ..metrics import position_error

    logs = {c: read_run(out / "runs" / names[c] / LOG_NAME) for c in controllers if c in names}
    modes = [m for m in ("ideal", "sampled", "mujoco") if any(m in r.modes for r in logs.values())]
    fig = Figure(figsize=(4.2 * len(modes), 7.0))
    axes = fig.subplots(2, len(modes), squeeze=False)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.9, wspace=0.25, hspace=0.3)
    for j, mode in enumerate(modes):
        top, bottom = axes[0, j], axes[1, j]
        ref_drawn = False
        for i, c in enumerate(controllers):
            run = logs.get(c)
            if run is None or mode not in run.modes or run.modes[mode].n == 0:
                continue
            s = run.modes[mode]
            style = _style(i)
            if not ref_drawn:
                top.plot(
                    s["xr"], s["yr"], color="0.6", ls="-", lw=3.0, alpha=0.5, label="reference"
                )
                ref_drawn = True
            top.plot(s["x"], s["y"], label=c, **style)
            err = position_error(s)
            bottom.semilogy(s["t"], np.maximum(err, 1e-6), label=c, **style)
        top.set_title(f"{mode}: paths")
        top.set_xlabel("x (m)")
        top.set_ylabel("y (m)")
        top.set_aspect("equal", adjustable="datalim")
        top.grid(True, alpha=0.3)
        bottom.set_title(f"{mode}: position error")
        bottom.set_xlabel("t (s)")
        bottom.set_ylabel("m (floored at 1e-6)")
        bottom.grid(True, alpha=0.3)
        if j == 0:
            top.legend(fontsize=7, loc="best")
    fig.suptitle(f"leaderboard task '{task}': controllers overlaid")
    tmp = path.with_name(path.name + ".part")
    fig.savefig(tmp, format="png", dpi=dpi)
    tmp.replace(path)
