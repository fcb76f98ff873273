"""Reduce time series to the summary's figures (pure functions of arrays).

The same functions serve a live run and a run read back from its MCAP log, so that
``mjchain compare`` recomputes the summary from the log alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .transform import wrap_angle

__all__ = [
    "DEVIATION_THRESHOLDS",
    "compare_series",
    "first_exceedance",
    "mode_metrics",
    "peaking_onset",
]

DEVIATION_THRESHOLDS = (0.01, 0.1)  # m: first time the position deviation exceeds these


def first_exceedance(t: np.ndarray, values: np.ndarray, threshold: float) -> float | None:
    """The first ``t`` at which ``values > threshold``; None if never."""
    idx = np.flatnonzero(values > threshold)
    return float(t[idx[0]]) if idx.size else None


def control_deviation(series) -> np.ndarray:
    """``max(|u1 − u1r|, |u2 − u2r|)`` per tick."""
    return np.maximum(np.abs(series["u1"] - series["u1r"]), np.abs(series["u2"] - series["u2r"]))


def peaking_onset(series, settle_time: float, threshold: float) -> float | None:
    """First tick ``t ≥ settle_time`` with ``max(|u1 − u1r|, |u2 − u2r|) > threshold`` (s)."""
    t = series["t"]
    after = t >= settle_time
    return first_exceedance(t[after], control_deviation(series)[after], threshold)


def _max_after(t: np.ndarray, values: np.ndarray, settle_time: float) -> float | None:
    sel = values[t >= settle_time]
    return float(np.max(sel)) if sel.size else None


def mode_metrics(series, settle_time: float, peak_threshold: float) -> dict[str, Any]:
    """The per-mode figures of ``summary.json`` (SI units; angles in rad)."""
    if series.n == 0:
        return {}
    t = series["t"]
    last = -1
    theta = float(series["theta"][last])
    ex = float(series["x"][last] - series["xr"][last])
    ey = float(series["y"][last] - series["yr"][last])
    return {
        "final_pose": {
            "x": float(series["x"][last]),
            "y": float(series["y"][last]),
            "theta": float(wrap_angle(theta)),
        },
        "final_chained_error": [float(series[c][last]) for c in ("x1e", "x2e", "x3e")],
        "final_position_error": float(np.hypot(ex, ey)),
        "final_heading_error": float(wrap_angle(theta - float(series["thetar"][last]))),
        "lyapunov": {"initial": float(series["V"][0]), "final": float(series["V"][last])},
        "peaking_onset": peaking_onset(series, settle_time, peak_threshold),
        "max_control_deviation": _max_after(t, control_deviation(series), settle_time),
        "max_oscillator_rate": _max_after(t, np.abs(series["rate"]), settle_time),
    }


def compare_series(a, b) -> dict[str, Any]:
    """Deviation of run ``a`` from run ``b`` over their common ticks (m, rad, s)."""
    n = min(a.n, b.n)
    if n == 0:
        return {}
    t = a["t"][:n]
    if not np.allclose(t, b["t"][:n], rtol=0, atol=1e-9):
        raise ValueError("the two runs are not on the same control ticks")
    dpos = np.hypot(a["x"][:n] - b["x"][:n], a["y"][:n] - b["y"][:n])
    dth = wrap_angle(a["theta"][:n] - b["theta"][:n])
    out: dict[str, Any] = {
        "ticks": int(n),
        "position_rms": float(np.sqrt(np.mean(dpos**2))),
        "position_max": float(np.max(dpos)),
        "heading_rms": float(np.sqrt(np.mean(dth**2))),
    }
    for thr in DEVIATION_THRESHOLDS:
        out[f"first_exceeds_{round(thr * 100)}cm"] = first_exceedance(t, dpos, thr)
    return out
