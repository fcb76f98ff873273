"""The leaderboard's per-run verdict: ``success`` by a task's criteria and a ``score`` in [0, 1]
(docs/leaderboard.md, "The score"). Pure functions of one row of ``instances.csv``.

A run succeeds when it ended ``ok`` (no divergence, no stall) and its final position error is
below the task's position tolerance and its final |heading error| below the task's heading
tolerance. The tolerances are written per task in ``leaderboard.yaml`` (``success:``), the
position one in units of the robot's track (so it scales with the robot), and stored in the
row (``position_tolerance`` m, ``heading_tolerance`` rad) beside the run's control ``ticks``.
A disturbance task's final errors are read at the end of the disturbance's window (the run's
end): a run that has not recovered by then fails.

The score (version `SCORE_VERSION`) is BARN's form, ``success · T_opt / clip(T, T_opt, 8 T_opt)``,
with the RMS position error after the settle time in place of the time to the goal (it is
small only when the goal is reached soon and then held) and the tolerance as its optimum,
times a saturation factor::

    score = success · e_tol / clip(e_rms, e_tol, 8 e_tol) · (1 − f_sat / 2)

with ``e_rms`` = ``rms_position_error`` (m), ``e_tol`` = ``position_tolerance`` (m), ``f_sat``
= ``over_limit_ticks / ticks`` (the fraction of control ticks whose command asked a wheel speed
beyond the limit, at most 1). A successful run scores in [1/16, 1]; a failed one 0. Changing the
formula or the success rule bumps `SCORE_VERSION`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["RMS_CLIP", "SCORE_VERSION", "run_score", "run_success"]

SCORE_VERSION = 1
RMS_CLIP = 8.0  # the clip's upper bound, in tolerances (BARN's 8 T_opt)


def _number(row: Mapping[str, Any], key: str) -> float | None:
    v = row.get(key)
    if v is None or v == "":
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def run_success(row: Mapping[str, Any]) -> bool:
    """Whether a run succeeded: status ``ok`` and both final errors within their tolerances
    (a missing or non-finite figure fails)."""
    if row.get("status") != "ok":
        return False
    e, h = _number(row, "final_position_error"), _number(row, "final_heading_error")
    tol_e, tol_h = _number(row, "position_tolerance"), _number(row, "heading_tolerance")
    if e is None or h is None or tol_e is None or tol_h is None:
        return False
    return e < tol_e and abs(h) < tol_h


def run_score(row: Mapping[str, Any]) -> float:
    """The run's score in [0, 1] (module docstring; version `SCORE_VERSION`)."""
    if not run_success(row):
        return 0.0
    rms = _number(row, "rms_position_error")
    tol = float(row["position_tolerance"])
    ticks = int(row["ticks"])
    over = _number(row, "over_limit_ticks") or 0.0
    if rms is None:
        return 0.0
    accuracy = tol / min(max(rms, tol), RMS_CLIP * tol)
    saturation = min(over / ticks, 1.0) if ticks > 0 else 0.0
    return accuracy * (1.0 - saturation / 2.0)
