"""Figures in the paper's layout, modes overlaid, plus a peaking panel (headless, Agg, PNG).

(a) tracking errors ``x1e, x2e, x3e`` over time; (b) controls ``v, ω`` over time with the
reference's dashed; (c) the locus: each mode's path over the reference path; (d) peaking:
``max(|u1 − u1r|, |u2 − u2r|)`` and the oscillator rate ``|k3 z / W|`` on log scales, with the
detected onset marked. Every axes carries a ``gid`` naming its panel (tests check them).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .metrics import RATE_THRESHOLD, control_deviation, peaking_onset

__all__ = [
    "MECHANISM_PANELS",
    "MODE_STYLE",
    "PANELS",
    "plot_mechanism",
    "plot_run",
    "save_run_figure",
]

MODE_STYLE = {
    "ideal": {"color": "#1f77b4", "ls": "-", "lw": 1.6},
    "sampled": {"color": "#ff7f0e", "ls": "--", "lw": 1.3},
    "mujoco": {"color": "#2ca02c", "ls": "-", "lw": 1.1},
}
PANELS = (
    "a-x1e",
    "a-x2e",
    "a-x3e",
    "b-v",
    "b-omega",
    "d-deviation",
    "c-locus",
    "d-rate",
)
MECHANISM_PANELS = ("m-lyapunov", "m-rate", "m-deviation", "m-error")
_TINY = 1e-18  # floor for log-scale panels
_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


DRAW_LIMIT = 1e100  # |values| beyond (and non-finite ones) are not drawn: axis limits overflow


def _drawable(y) -> np.ndarray:
    """``y`` as floats, NaN (a gap in the line) where it is non-finite or beyond `DRAW_LIMIT`."""
    y = np.asarray(y, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(y) & (np.abs(y) <= DRAW_LIMIT), y, np.nan)


def _undrawn(modes: Mapping[str, Mapping[str, np.ndarray]], channels) -> list[str]:
    """Per mode, how many ticks hold a value `_drawable` leaves out (for the figure's note)."""
    out = []
    for mode, ts in modes.items():
        bad = np.zeros(len(ts["t"]), dtype=bool)
        for c in channels:
            if c in ts:
                bad |= np.isnan(_drawable(ts[c]))
        if bad.any():
            first = float(np.asarray(ts["t"], dtype=float)[np.argmax(bad)])
            out.append(f"{mode}: {int(bad.sum())} tick(s) from t = {first:.4g} s")
    return out


def _style(mode: str) -> dict[str, Any]:
    return MODE_STYLE.get(mode, {"color": "k", "ls": ":", "lw": 1.0})


def plot_run(
    modes: Mapping[str, Mapping[str, np.ndarray]],
    *,
    title: str,
    settle_time: float,
    peak_threshold: float,
    rate_threshold: float = RATE_THRESHOLD,
):
    """Build the figure for one run.

    Args:
        modes: mode name → time series (channels of `mjchain.result.CHANNELS`).
        title: the scenario's name and controller.
        settle_time: s; peak_threshold: on ``|u − ur|`` (a line on panel d);
        rate_threshold: rad/s, on ``|k3 z / W|``, the peaking onset (marked on both d panels).

    Returns:
        a matplotlib ``Figure``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 9.5))
    gs = fig.add_gridspec(
        3, 3, left=0.06, right=0.985, bottom=0.06, top=0.92, wspace=0.25, hspace=0.32
    )
    ax = {
        "a-x1e": fig.add_subplot(gs[0, 0]),
        "b-v": fig.add_subplot(gs[0, 1]),
        "c-locus": fig.add_subplot(gs[0:2, 2]),
    }
    ax["a-x2e"] = fig.add_subplot(gs[1, 0], sharex=ax["a-x1e"])
    ax["a-x3e"] = fig.add_subplot(gs[2, 0], sharex=ax["a-x1e"])
    ax["b-omega"] = fig.add_subplot(gs[1, 1], sharex=ax["b-v"])
    # a controller that records no oscillator rate (NaN in every mode) has no onset panel:
    # the deviation panel takes its place
    rated = any(np.isfinite(np.asarray(ts["rate"], dtype=float)).any() for ts in modes.values())
    ax["d-deviation"] = fig.add_subplot(gs[2, 1] if rated else gs[2, 1:], sharex=ax["b-v"])
    if rated:
        ax["d-rate"] = fig.add_subplot(gs[2, 2], sharex=ax["b-v"])
    for gid, a in ax.items():
        a.set_gid(gid)
        a.grid(True, alpha=0.3)

    first = next(iter(modes.values()), None)
    d = _drawable
    for mode, ts in modes.items():
        st = _style(mode)
        t = d(ts["t"])
        for ch, unit in (("x1e", "rad"), ("x2e", "m"), ("x3e", "m")):
            ax[f"a-{ch}"].plot(t, d(ts[ch]), label=mode, **st)
            ax[f"a-{ch}"].set_ylabel(f"{ch} ({unit})")
        ax["b-v"].plot(t, d(ts["v"]), label=mode, **st)
        ax["b-omega"].plot(t, d(ts["omega"]), label=mode, **st)
        ax["c-locus"].plot(d(ts["x"]), d(ts["y"]), label=mode, **st)
        with np.errstate(invalid="ignore", over="ignore"):
            dev = control_deviation(ts)
        ax["d-deviation"].semilogy(t, np.maximum(d(dev), _TINY), label=mode, **st)
        if rated:
            ax["d-rate"].semilogy(t, np.maximum(np.abs(d(ts["rate"])), _TINY), label=mode, **st)
        onset = peaking_onset(ts, settle_time, rate_threshold) if rated else None
        if onset is not None:
            for key in ("d-deviation", "d-rate"):
                ax[key].axvline(onset, color=st["color"], ls=":", lw=1.5)
            ax["d-rate"].annotate(
                f"{mode} onset {onset:.2f} s",
                (onset, rate_threshold),
                textcoords="offset points",
                xytext=(4, 6),
                color=st["color"],
                fontsize=8,
            )
    if first is not None:
        t = d(first["t"])
        ax["b-v"].plot(t, d(first["vr"]), color="k", ls=":", lw=1.0, label="reference")
        ax["b-omega"].plot(t, d(first["omegar"]), color="k", ls=":", lw=1.0, label="reference")
        xr, yr = d(first["xr"]), d(first["yr"])
        ax["c-locus"].plot(xr, yr, color="k", ls=":", lw=1.2, label="reference")
        ax["c-locus"].plot(d(first["x"][:1]), d(first["y"][:1]), "ko", ms=4, label="robot start")
        ax["c-locus"].plot(xr[:1], yr[:1], "ks", ms=4, mfc="none", label="reference start")
    channels = ("t", "x", "y", "v", "omega", "x1e", "x2e", "x3e", *(("rate",) if rated else ()))
    undrawn = _undrawn(modes, channels)
    if undrawn:
        fig.text(
            0.5,
            0.005,
            f"not drawn (non-finite, or beyond ±{DRAW_LIMIT:g}): " + "; ".join(undrawn),
            ha="center",
            va="bottom",
            fontsize=8,
            color="#d62728",
        )
    ax["d-deviation"].axhline(peak_threshold, color="r", lw=0.8, ls="--", label="spike threshold")
    d_panels = ("d-deviation", "d-rate") if rated else ("d-deviation",)
    if rated:
        ax["d-rate"].axhline(rate_threshold, color="r", lw=0.8, ls="--", label="peaking threshold")
    for key in d_panels:
        ax[key].axvspan(0, settle_time, color="0.9", zorder=0)

    ax["a-x1e"].set_title("(a) tracking errors")
    ax["b-v"].set_title("(b) controls")
    ax["c-locus"].set_title("(c) locus")
    ax["d-deviation"].set_title(
        "(d) peaking: control deviation"
        + ("" if rated else " (the controller records no oscillator rate: no onset)")
    )
    ax["b-v"].set_ylabel("v (m/s)")
    ax["b-omega"].set_ylabel("ω (rad/s)")
    ax["d-deviation"].set_ylabel("max|u − ur|")
    if rated:
        ax["d-rate"].set_title("(d) peaking: oscillator rate")
        ax["d-rate"].set_ylabel("|k3 z / W| (rad/s)")
    for key in ("a-x3e", *d_panels):
        ax[key].set_xlabel("t (s)")
    ax["c-locus"].set_xlabel("x (m)")
    ax["c-locus"].set_ylabel("y (m)")
    ax["c-locus"].set_aspect("equal", adjustable="datalim")
    for key in ("a-x1e", "b-v", "c-locus", *d_panels):
        ax[key].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    return fig


def save_run_figure(fig, path: Path | str, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG, whole or not at all (`mjchain.outputs.atomic_path`)."""
    from .outputs import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


def title_for(summary: Mapping[str, Any]) -> str:
    """``name — controller on reference`` from a run summary."""
    c, r = summary["controller"], summary["reference"]
    return f"{summary['scenario']['name']} — {c['kind']} controller, {r['kind']} reference"


def _envelope(t: np.ndarray, y: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Maximum of ``y`` over consecutive windows of ``width`` seconds, at the windows' centres
    (an oscillating |z| is then readable on a log scale)."""
    if t.size < 2:
        return t, y
    per = max(1, round(width / float(t[1] - t[0])))
    n = (t.size // per) * per
    if n == 0:
        return t, y
    with np.errstate(invalid="ignore"):
        return t[:n].reshape(-1, per).mean(axis=1), y[:n].reshape(-1, per).max(axis=1)


def plot_mechanism(
    runs: Mapping[str, Mapping[str, np.ndarray]],
    *,
    title: str,
    settle_time: float,
    rate_threshold: float,
    k3: float,
):
    """The peaking mechanism of design §4, one line per run (log scales, shared time axis).

    (a) V and |z|: V decays as e^(−2 k1 t) while z stalls at a floor; (b) the oscillator rate
    |k3 z / W|, which then grows (with the threshold and each run's onset marked); (c) the
    control deviation max|u − ur| it drives; (d) the position error.

    Args:
        runs: label → time series (channels of `mjchain.result.CHANNELS`).
        settle_time: s; rate_threshold: rad/s, on |k3 z / W|; k3: the gain (for the caption).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 12))
    axes = fig.subplots(4, 1, sharex=True, gridspec_kw={"hspace": 0.12})
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.05, top=0.94)
    ax = dict(zip(MECHANISM_PANELS, axes, strict=True))
    for gid, a in ax.items():
        a.set_gid(gid)
        a.grid(True, alpha=0.3)
        a.set_yscale("log")
        a.axvspan(0, settle_time, color="0.92", zorder=0)
    for i, (label, ts) in enumerate(runs.items()):
        color = _PALETTE[i % len(_PALETTE)]
        t = _drawable(ts["t"])
        ax["m-lyapunov"].plot(
            t, np.maximum(_drawable(ts["V"]), _TINY), color=color, lw=1.2, label=f"{label}: V"
        )
        tz, zmax = _envelope(t, np.abs(_drawable(ts["z"])), 1.0)
        ax["m-lyapunov"].plot(
            tz,
            np.maximum(zmax, _TINY),
            color=color,
            lw=0.9,
            ls="--",
            label=f"{label}: max |z| per s",
        )
        rate = np.abs(_drawable(ts["rate"]))
        ax["m-rate"].plot(t, np.maximum(rate, _TINY), color=color, lw=1.0, label=label)
        with np.errstate(invalid="ignore", over="ignore"):
            dev = _drawable(control_deviation(ts))
            err = _drawable(np.hypot(ts["x"] - ts["xr"], ts["y"] - ts["yr"]))
        ax["m-deviation"].plot(t, np.maximum(dev, _TINY), color=color, lw=1.0, label=label)
        ax["m-error"].plot(t, np.maximum(err, _TINY), color=color, lw=1.0, label=label)
        onset = peaking_onset(ts, settle_time, rate_threshold)
        if onset is not None:
            for a in axes:
                a.axvline(onset, color=color, ls=":", lw=1.4)
            ax["m-rate"].annotate(
                f"{label}: onset {onset:.2f} s",
                (onset, rate_threshold),
                textcoords="offset points",
                xytext=(4, 8 + 10 * i),
                color=color,
                fontsize=8,
            )
    ax["m-rate"].axhline(
        rate_threshold, color="r", lw=0.8, ls="--", label=f"threshold {rate_threshold:g} rad/s"
    )
    ax["m-lyapunov"].set_title(
        "(a) V = ½(x1e² + x2d²) (solid) and |z|, its maximum per second (dashed)"
    )
    ax["m-rate"].set_title(f"(b) oscillator rate |k3 z / W|, k3 = {k3:g}")
    ax["m-deviation"].set_title("(c) control deviation max(|u1 − u1r|, |u2 − u2r|)")
    ax["m-error"].set_title("(d) position error")
    ax["m-lyapunov"].set_ylabel("V, |z| (m²-like, chained units)")
    ax["m-rate"].set_ylabel("rad/s")
    ax["m-deviation"].set_ylabel("max|u − ur|")
    ax["m-error"].set_ylabel("m")
    ax["m-error"].set_xlabel("t (s)")
    ax["m-lyapunov"].legend(fontsize=7, ncol=2, loc="lower left")
    ax["m-rate"].legend(fontsize=8, loc="upper left")
    fig.suptitle(title)
    return fig
