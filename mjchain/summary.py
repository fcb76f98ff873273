"""A run's ``summary.json``: its figures, from the scenario and the modes' results.

`build_summary` is shared by the run (`mjchain.runner`) and by ``mjchain compare``, which
recomputes it from the log alone (`mjchain.log.LoggedRun.recompute_summary`).
"""

from __future__ import annotations

from typing import Any

from .metrics import compare_series, mode_metrics
from .result import ModeResult

__all__ = ["SUMMARY_FORMAT", "build_summary", "controller_summary"]

# The summary's layout and the definitions of its figures; a resumed suite re-runs runs of
# another format. 2: peaking onset by the oscillator rate, V's decay rate, final |v − vr|.
SUMMARY_FORMAT = 2
_SUMMARY_INFO = ("saturated_ticks",)  # mode info promoted to the mode's own figures


def controller_summary(scenario) -> dict[str, Any]:
    spec = scenario.spec.controller.model_dump(exclude_none=True)
    spec["K"] = scenario.controller.gains.K
    return spec


def build_summary(scenario, results: dict[str, ModeResult]) -> dict[str, Any]:
    """Summary of a run from its `mjchain.scenario.Scenario` and mode results."""
    a = scenario.spec.analysis
    modes: dict[str, Any] = {}
    for name, r in results.items():
        entry: dict[str, Any] = {"status": r.status, "end_time": r.end_time}
        if r.message:
            entry["message"] = r.message
        entry.update(mode_metrics(r.series, a.settle_time, a.peak_threshold, a.rate_threshold))
        entry.update({k: v for k, v in r.info.items() if k in _SUMMARY_INFO})
        entry["wall_time"] = r.wall_time
        entry["info"] = {k: v for k, v in r.info.items() if k not in _SUMMARY_INFO}
        modes[name] = entry
    out: dict[str, Any] = {
        "format": SUMMARY_FORMAT,
        "scenario": {
            "name": scenario.name,
            "file": str(scenario.path) if scenario.path is not None else None,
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
