"""Reduce time series to the summary's figures (pure functions of arrays; design §10).

The same functions serve a live run and a run read back from its MCAP log, so that
``mjchain verify`` recomputes the summary from the log alone.

Non-finite samples (a diverged run's last rows) never reach the summary as NaN or infinity,
which strict JSON cannot hold: maxima, RMS values and exceedance times are taken over the finite
samples only, and a figure with no finite sample (e.g. the final pose of a run whose state
became non-finite) is ``None`` (``null`` in ``summary.json``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .transform import wrap_angle

__all__ = [
    "DEVIATION_THRESHOLDS",
    "DIVERGE_FACTOR",
    "RATE_THRESHOLD",
    "SPEED_GAP_WINDOW",
    "Ticks",
    "compare_series",
    "control_spike_onset",
    "decay_rate",
    "decay_rates",
    "divergence_bound",
    "final_figures",
    "final_speed_gap",
    "first_exceedance",
    "fit_start",
    "initial_error",
    "max_after",
    "maxima_after",
    "mode_metrics",
    "motion_figures",
    "motion_metrics",
    "onset_after",
    "onsets",
    "peaking_onset",
    "position_error",
    "runaway",
    "runaway_message",
    "speed_gaps",
    "tracking_figures",
]

RATE_THRESHOLD = 5.0  # rad/s on |k3 z / W|: the default peaking threshold (analysis.rate_threshold)
DEVIATION_THRESHOLDS = (0.01, 0.1)  # m: first time the position deviation exceeds these
DIVERGE_FACTOR = 10.0  # a run whose position error exceeds this × its initial error ran away


def _finite(v: float) -> float | None:
    """``v`` as a float, or None if it is NaN or infinite."""
    v = float(v)
    return v if np.isfinite(v) else None


def position_error(series) -> np.ndarray:
    """``|(x, y) − (xr, yr)|`` per tick (m)."""
    return np.hypot(series["x"] - series["xr"], series["y"] - series["yr"])


def divergence_bound(initial_error, diverge_error):
    """The runaway bound (m): ``max(DIVERGE_FACTOR × initial_error, diverge_error)``; on
    numpy arrays (of runs), elementwise (NaN where ``diverge_error`` is NaN)."""
    if isinstance(initial_error, np.ndarray) or isinstance(diverge_error, np.ndarray):
        return np.maximum(DIVERGE_FACTOR * initial_error, diverge_error)
    return max(DIVERGE_FACTOR * initial_error, diverge_error)


def runaway_message(error: float, diverge_error: float | None, bound: float, t: float) -> str:
    """Why a run ended at its runaway tick (`runaway`): the error and the bound (m) at ``t`` (s);
    the one text of a single run's result and of a batched run's row."""
    return (
        f"runaway: position error {error:.4g} m above max({DIVERGE_FACTOR:g} × initial error, "
        f"analysis.diverge_error {diverge_error:g} m) = {bound:.4g} m at t = {t:.6g} s"
    )


def initial_error(series) -> float:
    """The position error of the first tick (m; 0 if it is not finite): `runaway`'s base."""
    e = position_error({c: series[c][:1] for c in ("x", "y", "xr", "yr")})
    return float(e[0]) if np.isfinite(e[0]) else 0.0


def runaway(
    series, diverge_error: float | None, e0: float | None = None
) -> tuple[int, float, float] | None:
    """The first tick whose position error exceeds `divergence_bound` (index, error m, bound m).

    ``e0`` is the run's `initial_error` (default: that of ``series``, which then starts at the
    run's first tick; pass it to check a later part of a run). None if no tick exceeds it, if
    ``diverge_error`` is None (no check), or if there is no tick. Non-finite errors are not
    counted here (the modes stop on a non-finite state themselves).
    """
    if diverge_error is None or len(series["t"]) == 0:
        return None
    e = position_error(series)
    if e0 is None:
        e0 = initial_error(series)
    bound = divergence_bound(e0, diverge_error)
    idx = np.flatnonzero(np.isfinite(e) & (e > bound))
    return (int(idx[0]), float(e[idx[0]]), bound) if idx.size else None


def first_exceedance(t: np.ndarray, values: np.ndarray, threshold: float) -> float | None:
    """The first ``t`` at which ``values > threshold``; None if never (NaN never exceeds)."""
    idx = np.flatnonzero(values > threshold)
    return float(t[idx[0]]) if idx.size else None


def control_deviation(series) -> np.ndarray:
    """``max(|u1 − u1r|, |u2 − u2r|)`` per tick."""
    return np.maximum(np.abs(series["u1"] - series["u1r"]), np.abs(series["u2"] - series["u2r"]))


# --------------------------------------------------------------------------- figures of runs
#
# Each figure is defined once, on `Ticks`: runs of equal length as (runs, ticks) arrays, one
# row per run. A single run is one row (`mode_metrics`, `motion_metrics`); the batched engines
# hand the runs that ended on the same tick as one block (`mjchain.batch`). numpy reduces each
# row on its own (pairwise sums along a row), so a run's figures do not depend on the rows
# beside it: a batched run's figures are bit for bit its single run's.


@dataclass(frozen=True)
class Ticks:
    """The per-tick quantities the figures are made of, for ``m`` runs of ``L`` ticks.

    ``t`` (L,) s; (m, L) arrays: ``V`` the controller's Lyapunov function (NaN if it records
    none), ``rate`` the oscillator rate ``|k3 z / W|`` (rad/s), ``dev`` the control deviation
    (`control_deviation`), ``v``, ``omega`` the command (m/s, rad/s), ``err`` the position
    error (m); ``vr`` the reference speed, (L,) or (m, L) m/s.
    """

    t: np.ndarray
    V: np.ndarray
    rate: np.ndarray
    dev: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    vr: np.ndarray
    err: np.ndarray

    @classmethod
    def of_series(cls, series) -> Ticks:
        """The one row of a run's `mjchain.result.TimeSeries` (views where they can be)."""
        return cls(
            series["t"],
            series["V"][None],
            np.abs(series["rate"])[None],
            control_deviation(series)[None],
            series["v"][None],
            series["omega"][None],
            series["vr"],
            position_error(series)[None],
        )


def _start(t: np.ndarray, time: float) -> int:
    """The first tick at or after ``time`` (``t`` increasing): ``t[i:]`` is ``t[t >= time]``."""
    return int(np.searchsorted(t, time, side="left"))


def _or_none(values: np.ndarray) -> list[float | None]:
    """Per row: the float, or None where it is not finite (what ``summary.json`` holds)."""
    return [v if v - v == 0.0 else None for v in values.tolist()]


def _per_row(values: np.ndarray, reduce, of=None) -> np.ndarray:
    """``reduce`` (a row-wise numpy reduction, ``axis=1``) of ``of(values)`` (default the values)
    over the finite values of each row; NaN for a row without any. Rows that are finite
    throughout (the common case) are reduced as one block; each other row over its finite
    values alone."""
    out = np.full(len(values), np.nan)
    if values.shape[1] == 0:
        return out
    f = of if of is not None else (lambda a: a)
    finite = np.isfinite(values)
    whole = finite.all(axis=1)
    if whole.all():
        return reduce(f(values), axis=1)
    if whole.any():
        out[whole] = reduce(f(values[whole]), axis=1)
    for i in np.flatnonzero(~whole).tolist():
        row = values[i][finite[i]]
        if row.size:
            out[i] = reduce(f(row[None]), axis=1)[0]
    return out


def onsets(t: np.ndarray, values: np.ndarray, settle_time: float, threshold: float) -> np.ndarray:
    """Per row, the first ``t ≥ settle_time`` at which ``values > threshold`` (s); NaN if never
    (NaN never exceeds)."""
    s0 = _start(t, settle_time)
    if s0 >= t.size:
        return np.full(len(values), np.nan)
    hit = values[:, s0:] > threshold
    return np.where(hit.any(axis=1), t[s0:][hit.argmax(axis=1)], np.nan)


def maxima_after(t: np.ndarray, values: np.ndarray, settle_time: float) -> np.ndarray:
    """Per row, the maximum over the finite samples at ``t ≥ settle_time``; NaN if none."""
    return _per_row(values[:, _start(t, settle_time) :], np.max)


def decay_rates(t: np.ndarray, V: np.ndarray, t0: np.ndarray, t1: float) -> np.ndarray:
    """Per row, the least-squares exponential decay rate of ``V`` over ``[t0, t1]`` (1/s;
    positive decays): minus the slope of the straight line through ``(t, ln V)`` at the finite,
    positive samples there (centred sums); NaN with fewer than two. ``t0``: one per row."""
    with np.errstate(divide="ignore", invalid="ignore"):
        sel = (t >= np.reshape(t0, (-1, 1))) & (t <= t1) & np.isfinite(V) & (V > 0)
        count = sel.sum(axis=1)
        y = np.log(np.where(sel, V, 1.0))  # 0 where not selected
        tm = np.where(sel, t, 0.0).sum(axis=1) / count
        ym = y.sum(axis=1) / count
        dt = np.where(sel, t - tm[:, None], 0.0)
        slope = (dt * (y - ym[:, None])).sum(axis=1) / (dt * dt).sum(axis=1)
    return np.where(count >= 2, -slope, np.nan)


SPEED_GAP_WINDOW = 5.0  # s: final_speed_gap is the mean |v − vr| over the run's last 5 s


def speed_gaps(t: np.ndarray, v: np.ndarray, vr: np.ndarray) -> np.ndarray:
    """Per row, the mean ``|v − vr|`` over the finite samples of the last `SPEED_GAP_WINDOW`
    seconds (m/s); NaN if none."""
    w0 = _start(t, t[-1] - SPEED_GAP_WINDOW) if t.size else 0
    gap = np.abs(v[:, w0:] - vr[..., w0:])
    with np.errstate(over="ignore"):  # the mean may overflow
        return _per_row(gap, np.mean)


def tracking_figures(
    ticks: Ticks,
    settle_time: float,
    peak_threshold: float,
    rate_threshold: float,
    fit_from: np.ndarray,
) -> dict[str, list]:
    """The tracking figures of each row (lists over the rows; None where not finite):
    ``lyapunov_initial``, ``lyapunov_final``, ``decay_rate`` (fitted from ``fit_from``, one per
    row, to the end), ``final_speed_gap``, ``peaking_onset`` (``rate > rate_threshold``),
    ``control_spike_onset`` (``dev > peak_threshold``), ``max_control_deviation`` and
    ``max_oscillator_rate`` (after the settle time)."""
    t, V = ticks.t, ticks.V
    end = float(t[-1])
    return {
        "lyapunov_initial": _or_none(V[:, 0]),
        "lyapunov_final": _or_none(V[:, -1]),
        "decay_rate": _or_none(decay_rates(t, V, fit_from, end)),
        "final_speed_gap": _or_none(speed_gaps(t, ticks.v, ticks.vr)),
        "peaking_onset": _or_none(onsets(t, ticks.rate, settle_time, rate_threshold)),
        "control_spike_onset": _or_none(onsets(t, ticks.dev, settle_time, peak_threshold)),
        "max_control_deviation": _or_none(maxima_after(t, ticks.dev, settle_time)),
        "max_oscillator_rate": _or_none(maxima_after(t, ticks.rate, settle_time)),
    }


def fit_start(series, settle_time: float) -> float:
    """Where the decay-rate fit of V starts: at the settle time, or 1 s after the last tick at a
    wheel-speed limit if later (V̇ = −2 k1 V holds only while the commands are delivered)."""
    if "saturated" not in series:
        return settle_time
    sat = np.flatnonzero(np.asarray(series["saturated"]) > 0)
    return fit_after(settle_time, float(series["t"][sat[-1]]) if sat.size else None)


def fit_after(settle_time: float, last_saturated: float | None) -> float:
    """`fit_start` from the time of the last saturated tick (s; None: none)."""
    return settle_time if last_saturated is None else max(settle_time, last_saturated + 1.0)


# the one-run forms of the row figures (the study code's and the tests')


def decay_rate(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> float | None:
    """`decay_rates` of one run: its rate over ``[t0, t1]`` (1/s), or None."""
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    return _or_none(decay_rates(t, v[None], np.array([t0]), t1))[0]


def onset_after(
    t: np.ndarray, values: np.ndarray, settle_time: float, threshold: float
) -> float | None:
    """`onsets` of one run: the first ``t ≥ settle_time`` with ``values > threshold``, or None."""
    return _or_none(onsets(t, np.asarray(values)[None], settle_time, threshold))[0]


def max_after(t: np.ndarray, values: np.ndarray, settle_time: float) -> float | None:
    """`maxima_after` of one run, or None."""
    return _or_none(maxima_after(t, np.asarray(values)[None], settle_time))[0]


def peaking_onset(
    series, settle_time: float, rate_threshold: float = RATE_THRESHOLD
) -> float | None:
    """First tick ``t ≥ settle_time`` with oscillator rate ``|k3 z / W| > rate_threshold`` (s).

    Peaking is the runaway of the rate of the ``(x1e, x2d)`` oscillator (design §4): in a healthy
    run it stays O(1) rad/s (it follows the reference's turning and the decaying transient);
    when V shrinks faster than z it jumps by an order of magnitude within a fraction of a
    second, and the controls oscillate at that rate. A threshold on the rate finds that moment
    whatever the size of the control spike that follows (which `control_spike_onset` reports)
    and is not fooled by a slow, large transient such as a saturated start.
    """
    return onset_after(series["t"], np.abs(series["rate"]), settle_time, rate_threshold)


def control_spike_onset(series, settle_time: float, threshold: float) -> float | None:
    """First tick ``t ≥ settle_time`` with ``max(|u1 − u1r|, |u2 − u2r|) > threshold`` (s)."""
    return onset_after(series["t"], control_deviation(series), settle_time, threshold)


def final_speed_gap(series) -> float | None:
    """Mean ``|v − vr|`` over the last `SPEED_GAP_WINDOW` seconds (m/s, finite samples)."""
    return _or_none(speed_gaps(series["t"], series["v"][None], series["vr"]))[0]


def mode_metrics(
    series, settle_time: float, peak_threshold: float, rate_threshold: float = RATE_THRESHOLD
) -> dict[str, Any]:
    """The per-mode figures of ``summary.json`` (SI units; angles in rad): `tracking_figures`
    of the run's one row, and its final pose and errors.

    The final figures are those of the last tick; any that is not finite is None.
    """
    if series.n == 0:
        return {}
    last = -1
    fit_from = fit_start(series, settle_time)
    fig = {
        k: v[0]
        for k, v in tracking_figures(
            Ticks.of_series(series), settle_time, peak_threshold, rate_threshold,
            np.array([fit_from]),
        ).items()
    }  # fmt: skip
    final = final_figures(
        *(float(series[c][last]) for c in ("x", "y", "theta", "xr", "yr", "thetar"))
    )
    return {
        "final_pose": {"x": final["final_x"], "y": final["final_y"], "theta": final["final_theta"]},
        "final_chained_error": [_finite(series[c][last]) for c in ("x1e", "x2e", "x3e")],
        "final_position_error": final["final_position_error"],
        "final_heading_error": final["final_heading_error"],
        "lyapunov": {
            "initial": fig["lyapunov_initial"],
            "final": fig["lyapunov_final"],
            # fitted exponential rate of V (1/s) from fit_from to the end: 2 k1 in theory
            "decay_rate": fig["decay_rate"],
            "fit_from": fit_from,
        },
        **{k: fig[k] for k in TRACKING_FLAT},
    }


def final_figures(x: float, y: float, theta: float, xr: float, yr: float, thetar: float):
    """The figures of a run's last tick, from its pose and the reference's there (m, rad):
    ``final_position_error``, ``final_heading_error`` (wrapped), ``final_x``, ``final_y``,
    ``final_theta`` (wrapped); None where not finite."""
    ok = math.isfinite(theta)  # (`wrap_angle` of a float needs a finite one)
    return {
        "final_position_error": _finite(np.hypot(x - xr, y - yr)),
        "final_heading_error": _finite(wrap_angle(theta - thetar))
        if ok and math.isfinite(thetar)
        else None,
        "final_x": _finite(x),
        "final_y": _finite(y),
        "final_theta": _finite(wrap_angle(theta)) if ok else None,
    }


FINAL_CHANNELS = ("x", "y", "theta", "xr", "yr", "thetar")  # the arguments of `final_figures`


# the figures of `tracking_figures` that a mode's summary holds under their own names
TRACKING_FLAT = (
    "final_speed_gap",
    "peaking_onset",
    "control_spike_onset",
    "max_control_deviation",
    "max_oscillator_rate",
)


def compare_series(a, b) -> dict[str, Any]:
    """Deviation of run ``a`` from run ``b`` over their common ticks (m, rad, s).

    RMS and maximum over the ticks where both are finite (None if there is none).
    """
    n = min(a.n, b.n)
    if n == 0:
        return {}
    t = a["t"][:n]
    if not np.allclose(t, b["t"][:n], rtol=0, atol=1e-9):
        raise ValueError("the two runs are not on the same control ticks")
    dpos = np.hypot(a["x"][:n] - b["x"][:n], a["y"][:n] - b["y"][:n])
    dth = wrap_angle(a["theta"][:n] - b["theta"][:n])
    fpos, fth = dpos[np.isfinite(dpos)], dth[np.isfinite(dth)]
    out: dict[str, Any] = {
        "ticks": int(n),
        "position_rms": _finite(np.sqrt(np.mean(fpos**2))) if fpos.size else None,
        "position_max": _finite(np.max(fpos)) if fpos.size else None,
        "heading_rms": _finite(np.sqrt(np.mean(fth**2))) if fth.size else None,
    }
    for thr in DEVIATION_THRESHOLDS:
        out[f"first_exceeds_{round(thr * 100)}cm"] = first_exceedance(t, dpos, thr)
    return out


# --------------------------------------------------------------------------- motion figures

EFFORT_UNITS = "m²/s"  # control_effort = ∫ (v² + (ω b/2)²) dt = ½ ∫ (vL² + vR²) dt


def motion_figures(
    ticks: Ticks, settle_time: float, wheel_radius, track_width, wheel_speed_limit
) -> dict[str, list]:
    """The figures every run gets, whatever its controller, per row (SI units; lists over the
    rows, None where not finite; the robot's ``wheel_radius`` m, ``track_width`` m and
    ``wheel_speed_limit`` rad/s: floats, or one per row):

    - ``rms_position_error``: RMS of the position error over ``t ≥ settle_time`` (m);
    - ``max_speed``, ``max_turn_rate``: largest commanded ``|v|`` (m/s) and ``|ω|`` (rad/s);
    - ``control_effort``: ``∫ (v² + (ω b/2)²) dt`` over the held commands (ticks × period),
      ``b`` the track width: half the integral of the squared wheel rim speeds, in m²/s
      (`EFFORT_UNITS`);
    - ``over_limit_ticks``: ticks whose command asks a wheel speed beyond the limit
      (rad/s; the ticks the mujoco mode saturates; a kinematic mode delivers them anyway).
    """
    t, v, w = ticks.t, ticks.v, ticks.omega
    r, b, limit = (np.reshape(a, (-1, 1)) for a in (wheel_radius, track_width, wheel_speed_limit))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        half = 0.5 * b * w
        ms = _per_row(ticks.err[:, _start(t, settle_time) :], np.mean, np.square)
        effort = _per_row(v[:, :-1] ** 2 + half[:, :-1] ** 2, np.sum)
        over = (np.abs(v - half) / r > limit) | (np.abs(v + half) / r > limit)
        return {
            "rms_position_error": _or_none(np.sqrt(ms)),
            "max_speed": _or_none(maxima_after(t, np.abs(v), -np.inf)),
            "max_turn_rate": _or_none(maxima_after(t, np.abs(w), -np.inf)),
            # (no finite held command: no effort)
            "control_effort": _or_none(np.where(np.isnan(effort), 0.0, effort) * dt),
            "control_effort_units": [EFFORT_UNITS] * len(v),
            "over_limit_ticks": over.sum(axis=1).tolist(),
        }


def motion_metrics(
    series, settle_time: float, wheel_radius: float, track_width: float, wheel_speed_limit: float
) -> dict[str, Any]:
    """`motion_figures` of one run (its series)."""
    if series.n == 0:
        return {}
    fig = motion_figures(
        Ticks.of_series(series), settle_time, wheel_radius, track_width, wheel_speed_limit
    )
    return {k: v[0] for k, v in fig.items()}
