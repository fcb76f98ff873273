"""A run's ``summary.json``: its figures, from the scenario and the modes' results.

`build_summary` is shared by the run (`mjchain.runner`) and by ``mjchain verify``, which
recomputes it from the log alone (`mjchain.log.LoggedRun.recompute_summary`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from .disturbances import disturbance_summary
from .metrics import compare_series, mode_metrics, motion_metrics
from .result import ModeResult

__all__ = [
    "CONTROLLER_FIGURES",
    "FLAT_FIGURES",
    "SUMMARY_FORMAT",
    "build_summary",
    "controller_summary",
    "current_mode",
    "flat_figures",
    "mode_controller_figures",
    "run_figures",
    "run_row",
    "scenario_extras",
    "wheel_geometry",
]

# The summary's layout and the definitions of its figures; a resumed suite re-runs runs of
# another format. 2: peaking onset by the oscillator rate, V's decay rate, final |v − vr|.
# 3: rms error, max speed and turn rate, control effort, over-limit ticks,
# switches, disturbances. 4: a controller's own figures (its ``figures(series)``) under the
# mode's ``controller_figures``, apart from mjchain's (`mode_controller_figures` reads both).
SUMMARY_FORMAT = 4
CONTROLLER_FIGURES = "controller_figures"  # a mode's key of the controller's own figures
_SUMMARY_INFO = ("saturated_ticks",)  # mode info promoted to the mode's own figures


def controller_summary(scenario) -> dict[str, Any]:
    """The summary's ``controller``: its ``kind`` and validated parameters (defaults filled;
    the universal law's also its constant ``K``). A scenario whose controller is not loaded
    (`mjchain.scenario.Scenario.pending`: read from a log) gives its block as written."""
    from .registry import dump_params

    c = scenario.spec.controller
    if scenario.pending:
        return {"kind": c.kind, **c.block}
    return {"kind": c.kind, **dump_params(scenario.params)}


_OLD_CONTROLLER_FIGURES = ("switches",)  # before format 4: a controller's, beside mjchain's


def current_mode(mode_summary: dict[str, Any]) -> dict[str, Any]:
    """A mode's summary in this format's layout: an older one's controller figures (the
    built-in controllers' ``switches``, beside mjchain's) moved under `CONTROLLER_FIGURES`."""
    if CONTROLLER_FIGURES in mode_summary:
        return mode_summary
    old = {k: mode_summary[k] for k in _OLD_CONTROLLER_FIGURES if k in mode_summary}
    if not old:
        return mode_summary
    out = {k: v for k, v in mode_summary.items() if k not in old}
    out[CONTROLLER_FIGURES] = old
    return out


def mode_controller_figures(mode_summary: dict[str, Any]) -> dict[str, Any]:
    """The controller's own figures of a mode's summary (`CONTROLLER_FIGURES`; an older
    summary's as `current_mode` reads them)."""
    return dict(current_mode(mode_summary).get(CONTROLLER_FIGURES) or {})


def controller_figures(scenario, series) -> dict[str, Any] | None:
    """The figures the controller adds to a mode's summary (its optional ``figures(series)``
    hook, called on a new instance: a switching controller's ``switches``), kept under the
    mode's `CONTROLLER_FIGURES`, never among mjchain's own. A hook that raises gives
    ``controller_figures_error``, its message. None: the class has no hook, or is not loaded
    (`mjchain.scenario.Scenario.pending`)."""
    if scenario.pending:
        return None
    hook = getattr(scenario.entry.cls, "figures", None)
    if hook is None:
        return None
    from .plugin import ControllerFailure

    try:
        out = scenario.make_controller().instance.figures(series)
        return dict(out) if out else {}
    except (ControllerFailure, Exception) as exc:
        return {"controller_figures_error": f"{type(exc).__name__}: {exc}"}


@functools.lru_cache(maxsize=8)
def _wheels(model: str | None, wheel_speed_limit: float | None) -> tuple[float, float, float]:
    """``(r m, b m, limit rad/s)`` of the scenario's MJCF robot (read from the model)."""
    from .robot import DEFAULT_MODEL, DiffDriveRobot

    geo = DiffDriveRobot(model or DEFAULT_MODEL, wheel_speed_limit=wheel_speed_limit).geometry
    return geo.wheel_radius, geo.track_width, geo.wheel_speed_limit


def wheel_geometry(scenario) -> tuple[float, float, float]:
    """``(wheel radius m, track width m, wheel-speed limit rad/s)`` of the scenario's robot:
    the geometry of `mjchain.metrics.motion_metrics` (and of the batched engines' copy of
    its figures)."""
    path = scenario.model_path()
    return _wheels(str(path) if path is not None else None, scenario.spec.mujoco.wheel_speed_limit)


def run_figures(scenario, result: ModeResult) -> dict[str, Any]:
    """The figures every run gets beyond `mjchain.metrics.mode_metrics`: the
    `mjchain.metrics.motion_metrics` (``rms_position_error``, ``max_speed``,
    ``max_turn_rate``, ``control_effort`` in m²/s, ``over_limit_ticks``, with the wheel radius,
    track width and limit of the scenario's robot), the controller's own figures
    (`controller_figures`: a switching controller's ``switches``), and ``disturbances``
    (`mjchain.disturbances.disturbance_summary`) when the scenario has any."""
    if result.series.n == 0:
        return {}
    r, b, limit = wheel_geometry(scenario)
    out = motion_metrics(result.series, scenario.spec.analysis.settle_time, r, b, limit)
    own = controller_figures(scenario, result.series)
    if own is not None:
        out[CONTROLLER_FIGURES] = own
    if scenario.spec.disturbances:
        out["disturbances"] = disturbance_summary(scenario, result)
    return out


# A mode's figures as flat columns (units: s, m, rad, rad/s, m²/s): what `flat_figures` returns,
# the rows of a sweep (`mjchain.sweep.RUN_COLUMNS`), a suite and the leaderboard read.
FLAT_FIGURES = (  # in the order of a sweep's columns (`mjchain.sweep.RUN_COLUMNS`)
    "final_position_error",
    "final_heading_error",
    "peaking_onset",
    "control_spike_onset",
    "max_control_deviation",
    "max_oscillator_rate",
    "lyapunov_initial",
    "lyapunov_final",
    "decay_rate",
    "final_speed_gap",
    "saturated_ticks",
    "final_x",
    "final_y",
    "final_theta",
    "rms_position_error",
    "max_speed",
    "max_turn_rate",
    "control_effort",
    "over_limit_ticks",
)


def flat_figures(mode_summary: dict[str, Any]) -> dict[str, Any]:
    """One mode's entry of ``summary.json`` (``modes.<mode>``) as the flat `FLAT_FIGURES`
    (None where the summary has none: a mode that never ticked, a figure a mode lacks)."""
    m = mode_summary
    lyap, pose = m.get("lyapunov") or {}, m.get("final_pose") or {}
    out = {k: m.get(k) for k in FLAT_FIGURES}
    out.update(
        final_x=pose.get("x"),
        final_y=pose.get("y"),
        final_theta=pose.get("theta"),
        lyapunov_initial=lyap.get("initial"),
        lyapunov_final=lyap.get("final"),
        decay_rate=lyap.get("decay_rate"),
    )
    return out


# a mode's entry of summary.json beyond its row (`run_row`): the sources of the flat figures,
# its wall time, its info and a unit
_NOT_IN_ROW = frozenset({"lyapunov", "final_pose", "wall_time", "info", "control_effort_units"})


def run_row(mode_summary: dict[str, Any]) -> dict[str, Any]:
    """A run of one mode as a row: ``status``, ``end_time``, ``message`` (empty for none), the
    `flat_figures` and its other figures (``final_chained_error``, ``disturbances``, the
    controller's own): what a batched run reports (`mjchain.batch.run_batch`)."""
    m = mode_summary
    row = {"status": m["status"], "end_time": m["end_time"], "message": m.get("message", "")}
    row.update(flat_figures(m))
    row.update({k: v for k, v in m.items() if k not in row and k not in _NOT_IN_ROW})
    return row


def scenario_extras(scenario) -> dict[str, Any]:
    """The summary's top-level ``disturbances`` and ``benchmark`` entries, where present
    (``benchmark``: the leaderboard cell, under its name in the summary format)."""
    out: dict[str, Any] = {}
    if scenario.spec.disturbances:
        out["disturbances"] = [d.model_dump() for d in scenario.spec.disturbances]
    if scenario.spec.leaderboard is not None:
        out["benchmark"] = scenario.spec.leaderboard.model_dump()
    return out


def build_summary(scenario, results: dict[str, ModeResult]) -> dict[str, Any]:
    """Summary of a run from its `mjchain.scenario.Scenario` and mode results."""
    a = scenario.spec.analysis
    modes: dict[str, Any] = {}
    for name, r in results.items():
        entry: dict[str, Any] = {"status": r.status, "end_time": r.end_time}
        if r.message:
            entry["message"] = r.message
        entry.update(mode_metrics(r.series, a.settle_time, a.peak_threshold, a.rate_threshold))
        entry.update(run_figures(scenario, r))  # motion, switches, disturbances
        entry.update({k: v for k, v in r.info.items() if k in _SUMMARY_INFO})
        entry["wall_time"] = r.wall_time
        entry["info"] = {k: v for k, v in r.info.items() if k not in _SUMMARY_INFO}
        modes[name] = entry
    out: dict[str, Any] = {
        "format": SUMMARY_FORMAT,
        "scenario": {
            "name": scenario.name,
            "file": _portable(scenario.path),
            "sha256": scenario.sha256,
            "duration": scenario.spec.duration,
            "control_rate": scenario.spec.control_rate,
        },
        "controller": controller_summary(scenario),
        "reference": scenario.spec.reference.model_dump(),
        "seed": scenario.spec.seed,
        "analysis": a.model_dump(),
        "warnings": list(scenario.warnings),
        "modes": modes,
    }
    out.update(scenario_extras(scenario))  # disturbances, the leaderboard cell (key "benchmark")
    comparison = {}
    for other in ("sampled", "ideal"):
        if "mujoco" in results and other in results:
            comparison[f"mujoco_vs_{other}"] = compare_series(
                results["mujoco"].series, results[other].series
            )
    if "sampled" in results and "ideal" in results:
        comparison["sampled_vs_ideal"] = compare_series(
            results["sampled"].series, results["ideal"].series
        )
    out["comparison"] = comparison
    return out


def _portable(path: Path | None) -> str | None:
    """A scenario file as a summary records it: relative to the working folder when inside it
    (a checkout's ``scenarios/...``), so that a summary holds no path of the making machine."""
    if path is None:
        return None
    p, here = Path(path).resolve(), Path.cwd().resolve()
    return p.relative_to(here).as_posix() if p.is_relative_to(here) else str(path)
