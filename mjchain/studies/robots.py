"""The robots study: how far kinematics is from dynamics on each kind of robot
(``mjchain robots-study``; the findings in ``results/robots/README.md``).

For every robot (`mjchain.studies.leaderboard.robot_scales`: the bundled ones by default), on the
leaderboard's tasks scaled to it (docs/leaderboard.md, "Tasks that fit every robot"):

* **the gap**: the circle and the point with every controller of the leaderboard's roster, in the
  sampled and the mujoco modes (a suite, `mjchain.suite.run_suite`): the position and heading
  difference between the two modes' paths (the summary's ``comparison.mujoco_vs_sampled``), the
  final errors and the saturated ticks of each;
* **peaking in the full setting**: the peaking study's full circle (``peaking/circle-full.yaml``:
  K-exponential, 90 s, mujoco at 100 Hz with pose noise and one tick of latency), scaled to the
  robot, over ``seeds`` noise seeds (a batched sweep, `mjchain.sweep.run_sweep`): the onset of
  each seed, the share that peaks, the saturated ticks;
* **the skid-steer's track**: the effective track of each robot measured by a spin in place
  (`mjchain.robots.spin`), beside the geometric one the wheel mapping uses.

`run_study` writes the expanded inputs and the runs under ``OUT/work/`` (regenerated, not
committed), then `write_study` the tables ``gap.csv``, ``peaking.csv``, ``summary.md`` and the
figure ``robots.png``.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..assets import bundled_scenarios
from ..errors import MjchainError
from .leaderboard import (
    LEADERBOARD_FILE,
    ORDER_FILE,
    Leaderboard,
    RobotScale,
    load_leaderboard,
    robot_scales,
    scale_task,
    write_scenarios,
)

__all__ = ["FULL_SETTING", "GAP_TASKS", "StudyError", "run_study", "write_study"]

GAP_TASKS = ("circle", "point")  # the leaderboard tasks of the gap
GAP_MODES = ("sampled", "mujoco")
FULL_SETTING = bundled_scenarios("peaking") / "circle-full.yaml"  # the peaking study's full circle
WORK = "work"  # OUT/work/: the expanded inputs and the runs (not committed)


class StudyError(MjchainError):
    """The study cannot run as asked (``str(err)`` says why; exit 2)."""


def _gap_leaderboard(board: Leaderboard) -> Leaderboard:
    missing = [t for t in GAP_TASKS if t not in board.tasks]
    if missing:
        raise StudyError(f"{board.path}: tasks: expected {', '.join(GAP_TASKS)}, got no {missing}")
    return Leaderboard(board.path, {t: board.tasks[t] for t in GAP_TASKS}, board.controllers)


def _full_setting(robot: RobotScale, path: Path) -> dict[str, Any]:
    """The full-setting scenario scaled to ``robot``, as a mapping."""
    import yaml

    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    data = scale_task(data, robot, str(path))
    data["name"] = f"robots-full-{robot.name}"
    data["description"] = f"{data.get('description', '')} (scaled to {robot.name})".strip()
    return data


def write_inputs(
    work: Path,
    robots: list[RobotScale],
    seeds: int,
    leaderboard: Path = LEADERBOARD_FILE,
    full_setting: Path = FULL_SETTING,
) -> tuple[list[Path], dict[str, Path]]:
    """The gap's scenario files (``work/gap/scenarios/``) and one sweep file per robot
    (``work/peaking/<robot>.sweep.yaml``, its scaled base beside it)."""
    import yaml

    gap = write_scenarios(
        _gap_leaderboard(load_leaderboard(leaderboard)), work / "gap" / "scenarios", robots
    )
    sweeps = {}
    folder = work / "peaking"
    folder.mkdir(parents=True, exist_ok=True)
    for r in robots:
        base = folder / f"{r.name}.yaml"
        base.write_text(
            yaml.safe_dump(_full_setting(r, full_setting), sort_keys=False, allow_unicode=True)
        )
        sweep = {
            "name": f"robots-peaking-{r.name}",
            "description": f"peaking onset over {seeds} noise seeds, full setting, {r.name}",
            "base": base.name,
            "modes": ["mujoco"],
            "seeds": seeds,
        }
        sweeps[r.name] = folder / f"{r.name}.sweep.yaml"
        sweeps[r.name].write_text(yaml.safe_dump(sweep, sort_keys=False))
    return gap, sweeps


def run_study(
    out: Path,
    *,
    robot: str | None = "all",
    seeds: int = 20,
    jobs: int | None = None,
    resume: bool = False,
    leaderboard: Path | None = None,
    full_setting: Path | None = None,
    progress: bool = True,
    allow_import: tuple[str, ...] = (),
) -> dict[str, Path]:
    """Run the study into ``out`` (``robot``: a name, a file or ``"all"``, as
    `mjchain.studies.leaderboard.robot_scales`; ``seeds`` per robot for the peaking onset) and write
    its tables (`write_study`). ``resume`` keeps what ``out/work/`` already holds; without it
    the work folder is replaced. Returns the files written."""
    from ..outputs import output_lock
    from ..suite import run_suite
    from ..sweep import load_sweep, run_sweep

    if not isinstance(seeds, int) or seeds < 1:
        raise StudyError(f"seeds: expected a whole number ≥ 1, got {seeds!r}")
    out = Path(out)
    robots = robot_scales(robot)
    work = out / WORK
    with output_lock(out):
        if work.exists() and not resume:
            shutil.rmtree(work)
        gap, sweeps = write_inputs(
            work,
            robots,
            seeds,
            Path(leaderboard or LEADERBOARD_FILE),
            Path(full_setting or FULL_SETTING),
        )
        result = run_suite(
            gap,
            work / "gap",
            jobs=jobs,
            modes=GAP_MODES,
            plot=False,
            progress=progress,
            resume=resume,
            strict=True,
            allow_import=allow_import,
        )
        if result.interrupted or result.failed:
            raise StudyError(
                f"{work / 'gap'}: the gap's suite did not finish; --resume runs the rest"
            )
        for name, f in sweeps.items():
            r = run_sweep(
                load_sweep(f, allow_import),
                work / "peaking" / name,
                jobs=jobs,
                resume=resume,
                progress=progress,
                allow_import=allow_import,
            )
            if r.interrupted:
                raise StudyError(f"{work / 'peaking' / name}: interrupted; --resume runs the rest")
        return write_study(out, robots)


# --------------------------------------------------------------------------- the tables

GAP_COLUMNS = (
    "robot",
    "task",
    "controller",
    "gap_position_rms",
    "gap_position_max",
    "gap_heading_rms",
    "sampled_final_error",
    "mujoco_final_error",
    "sampled_rms_error",
    "mujoco_rms_error",
    "sampled_saturated_ticks",
    "mujoco_saturated_ticks",
    "ticks",
    "sampled_status",
    "mujoco_status",
)
PEAKING_COLUMNS = (
    "robot",
    "seeds",
    "peaked",
    "onset_min",
    "onset_median",
    "onset_max",
    "saturated_ticks_median",
    "ticks",
    "final_error_median",
    "statuses",
)


def gap_rows(work: Path) -> list[dict[str, Any]]:
    """One row per robot × task × controller of the gap's suite (`GAP_COLUMNS`; m, rad)."""
    order = json.loads((work / "gap" / ORDER_FILE).read_text())
    rows = []
    for name, robot in order["runs"].items():
        s = json.loads((work / "gap" / "runs" / name / "summary.json").read_text())
        gap = s["comparison"].get("mujoco_vs_sampled", {})
        m = s["modes"]
        rows.append(
            {
                "robot": robot,
                "task": s["benchmark"]["task"],
                "controller": s["benchmark"]["controller"],
                "gap_position_rms": gap.get("position_rms"),
                "gap_position_max": gap.get("position_max"),
                "gap_heading_rms": gap.get("heading_rms"),
                **{f"{k}_final_error": m[k].get("final_position_error") for k in GAP_MODES},
                **{f"{k}_rms_error": m[k].get("rms_position_error") for k in GAP_MODES},
                **{f"{k}_saturated_ticks": m[k].get("over_limit_ticks") for k in GAP_MODES},
                "ticks": gap.get("ticks"),
                **{f"{k}_status": m[k]["status"] for k in GAP_MODES},
            }
        )
    return rows


def peaking_rows(work: Path, robots: list[str]) -> list[dict[str, Any]]:
    """One row per robot of the full-setting sweeps (`PEAKING_COLUMNS`; s, m)."""
    rows = []
    for name in robots:
        with open(work / "peaking" / name / "runs.csv", newline="") as f:
            runs = [r for r in csv.DictReader(f) if r["mode"] == "mujoco"]
        onsets = [float(r["peaking_onset"]) for r in runs if r["peaking_onset"]]
        sat = [float(r["over_limit_ticks"]) for r in runs if r["over_limit_ticks"]]
        final = [float(r["final_position_error"]) for r in runs if r["final_position_error"]]
        statuses: dict[str, int] = {}
        for r in runs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        ticks = round(max(float(r["end_time"]) for r in runs) * 100) + 1 if runs else None
        rows.append(
            {
                "robot": name,
                "seeds": len(runs),
                "peaked": len(onsets),
                "onset_min": min(onsets) if onsets else None,
                "onset_median": float(np.median(onsets)) if onsets else None,
                "onset_max": max(onsets) if onsets else None,
                "saturated_ticks_median": float(np.median(sat)) if sat else None,
                "ticks": ticks,
                "final_error_median": float(np.median(final)) if final else None,
                "statuses": " ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
                "_onsets": onsets,
            }
        )
    return rows


def _write_csv(path: Path, columns, rows) -> None:
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def _g(v: Any, fmt: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return format(v, fmt) if isinstance(v, float) else str(v)


def _markdown(
    gap, peaking, robots: list[RobotScale], tracks: dict[str, tuple[float, float]]
) -> str:
    lines = [
        "# The robots study: kinematics against dynamics per robot",
        "",
        "Made by `mjchain robots-study` (mjchain.studies.robots). Every robot runs the "
        "leaderboard's tasks scaled to its top speed and track (docs/leaderboard.md).",
        "",
        "| robot | speeds × | lengths × | geometric track | effective track (spin) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for r in robots:
        b, eff = tracks[r.name]
        lines.append(
            f"| {r.name} | {r.speed:.4g} | {r.length:.4g} | {b:.4g} m | "
            f"{eff:.4g} m ({eff / b:.3g} ×) |"
        )
    lines += [
        "",
        "## The gap: mujoco against sampled (circle and point)",
        "",
        "Position RMS / max difference between the two modes' paths (m; RMS also in the "
        "robot's tracks, the scaled tasks' unit of length), heading RMS (rad), final position "
        "errors (m), saturated ticks (commands beyond the wheel-speed limit) sampled / mujoco, "
        "of 3001.",
        "",
        "| robot | task | controller | gap RMS | in tracks | gap max | heading RMS "
        "| final error sampled | final error mujoco | saturated sampled / mujoco |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in gap:
        b = tracks[r["robot"]][0]
        rms = r["gap_position_rms"]
        lines.append(
            f"| {r['robot']} | {r['task']} | {r['controller']} | {_g(rms)} | "
            f"{_g(None if rms is None else rms / b)} | "
            f"{_g(r['gap_position_max'])} | {_g(r['gap_heading_rms'])} | "
            f"{_g(r['sampled_final_error'])} | {_g(r['mujoco_final_error'])} | "
            f"{_g(r['sampled_saturated_ticks'])} / {_g(r['mujoco_saturated_ticks'])} |"
        )
    lines += [
        "",
        "## Peaking in the full setting (K-exponential circle, 90 s, noise and latency)",
        "",
        "| robot | seeds | peaked | onset min / median / max (s) | saturated ticks (median) "
        "| final error (median, m) | statuses |",
        "| --- | ---: | ---: | --- | ---: | ---: | --- |",
    ]
    for p in peaking:
        lines.append(
            f"| {p['robot']} | {p['seeds']} | {p['peaked']} | {_g(p['onset_min'])} / "
            f"{_g(p['onset_median'])} / {_g(p['onset_max'])} | "
            f"{_g(p['saturated_ticks_median'])} of {p['ticks']} | {_g(p['final_error_median'])} | "
            f"{p['statuses']} |"
        )
    return "\n".join(lines) + "\n"


def write_study(out: Path, robots: list[RobotScale]) -> dict[str, Path]:
    """From ``out/work/``: ``gap.csv``, ``peaking.csv``, ``summary.md`` and ``robots.png``."""
    from ..robot import DiffDriveRobot
    from ..robots import resolve, spin

    out, work = Path(out), Path(out) / WORK
    gap = gap_rows(work)
    peaking = peaking_rows(work, [r.name for r in robots])
    tracks = {}
    for r in robots:
        s = spin(DiffDriveRobot(resolve(r.model or r.name)))
        tracks[r.name] = (r.track, s.effective_track)
    written = {"gap": out / "gap.csv", "peaking": out / "peaking.csv"}
    _write_csv(written["gap"], GAP_COLUMNS, gap)
    _write_csv(written["peaking"], PEAKING_COLUMNS, peaking)
    written["table"] = out / "summary.md"
    written["table"].write_text(_markdown(gap, peaking, robots, tracks))
    written["figure"] = out / "robots.png"
    _figure(gap, peaking, {r.name: r.track for r in robots}, written["figure"])
    return written


def _figure(gap, peaking, tracks: dict[str, float], path: Path, dpi: int = 80) -> None:
    """Left two panels: the gap (position RMS in the robot's tracks, log) per controller and
    robot, circle and point; right: each seed's peaking onset per robot (the share that
    peaked in the label, the median final error where none did)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    robots = list(tracks)
    controllers = list(dict.fromkeys(r["controller"] for r in gap))
    fig = Figure(figsize=(11.0, 3.6))
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.2, 1.2, 1.0]})
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.24, top=0.86, wspace=0.3)
    colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd")
    width = 0.8 / max(len(robots), 1)
    for ax, task in zip(axes[:2], GAP_TASKS, strict=True):
        for i, robot in enumerate(robots):
            by = {r["controller"]: r for r in gap if r["robot"] == robot and r["task"] == task}
            vals = [
                max((by[c]["gap_position_rms"] or 0.0) / tracks[robot], 1e-9) if c in by else np.nan
                for c in controllers
            ]
            x = np.arange(len(controllers)) + (i - (len(robots) - 1) / 2) * width
            ax.bar(x, vals, width, color=colors[i % len(colors)], label=robot)
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(controllers)), controllers, rotation=30, fontsize=8)
        ax.set_title(f"{task}: mujoco vs sampled, position RMS (tracks)", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    ax = axes[2]
    for i, p in enumerate(peaking):
        on = p["_onsets"]
        jitter = (np.arange(len(on)) % 7 - 3) * 0.04
        ax.plot(np.full(len(on), i) + jitter, on, "o", ms=3, color=colors[i % len(colors)])
        if not on:
            ax.text(
                i,
                0.5,
                f"none peaked\n(final error\n{_g(p['final_error_median'])} m)",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="center",
                fontsize=8,
                color=colors[i % len(colors)],
            )
    ax.set_xlim(-0.5, len(peaking) - 0.5)
    ax.set_xticks(
        range(len(peaking)),
        [f"{p['robot']}\n{p['peaked']}/{p['seeds']} peak" for p in peaking],
        fontsize=8,
    )
    ax.set_ylabel("onset (s)")
    ax.set_title("full setting: peaking onset per seed", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(
        "How far kinematics is from dynamics, per robot (tasks scaled to each robot)", fontsize=10
    )
    tmp = path.with_name(path.name + ".part")
    fig.savefig(tmp, format="png", dpi=dpi)
    tmp.replace(path)
