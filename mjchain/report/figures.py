"""The report's figures: matplotlib drawn to SVG text, inlined in the page.

Three kinds, each a function of plain rows or time series (no file access here):

- `strip`: per group (a controller) and mode, the values of a figure over instances (seeds,
  drawn instances), one point each, with a box where there are at least five;
- `against`: a figure against a sweep parameter, per mode and group, with the median line;
- `traces`: one logged run, modes overlaid: the path over the reference, the position error
  against time, and the oscillator rate ``|k3 z / W|`` where the controller records it.

Every SVG gets its own ``svg.hashsalt`` (the page inlines many: their clip-path and marker
ids must not collide) and no date, so the same data draw the same text. Text stays text
(``svg.fonttype: none``): smaller, and searchable in the page.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..metrics import RATE_THRESHOLD
from ..plots import MODE_STYLE
from .page import Figure

__all__ = ["MAX_POINTS", "against", "strip", "svg", "traces"]

MAX_POINTS = 1200  # a trace is drawn through at most this many of its ticks (every k-th)
_MARKERS = {"ideal": "o", "sampled": "s", "mujoco": "^"}
_PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
_HEAD = re.compile(r"\A.*?(?=<svg)", re.S)  # the XML declaration and DOCTYPE before <svg


def _figure(width: float, height: float, rows: int = 1):
    """A figure with fixed margins (a layout engine would draw it twice: half the time)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(width, height))
    fig.subplots_adjust(
        left=0.85 / width,
        right=1 - 0.2 / width,
        bottom=0.55 / height,
        top=1 - 0.45 / height,
        hspace=0.45 if rows > 1 else 0.2,
        wspace=0.32,
    )
    return fig


def svg(fig, salt: str, alt: str, caption: str = "") -> Figure:
    """``fig`` as a `Figure` of inline SVG markup (``salt`` unique within the page)."""
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": salt, "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return Figure(_HEAD.sub("", buf.getvalue(), count=1), alt, caption)


def _mode_color(mode: str) -> str:
    return MODE_STYLE.get(mode, {"color": "#555555"})["color"]


def _finite(values) -> np.ndarray:
    a = np.array([np.nan if v is None else v for v in values], dtype=float)
    return a[np.isfinite(a)]


def strip(
    rows: Sequence[Mapping[str, Any]],
    *,
    group: str,
    groups: Sequence[str],
    modes: Sequence[str],
    figures: Sequence[tuple[str, str, bool]],
    title: str,
):
    """Per figure a panel: x the groups (``rows[i][group]``), per mode one column of points
    (one per row: an instance), a box over them where a cell has ≥ 5. ``figures``:
    (key, label with unit, log scale). Rows lacking a figure (None, non-finite) are left out;
    a panel with nothing to show says so."""
    import matplotlib.pyplot as plt  # noqa: F401  (registers the box and scatter artists)

    fig = _figure(
        max(6.0, 0.8 * len(groups) * max(1, len(modes))), 2.6 * len(figures), len(figures)
    )
    axes = fig.subplots(len(figures), 1, squeeze=False)[:, 0]
    width = 0.8 / max(1, len(modes))
    rng = np.random.default_rng(0)  # the jitter only: the same points every time
    for ax, (key, label, log) in zip(axes, figures, strict=True):
        drawn = 0
        for gi, g in enumerate(groups):
            for mi, mode in enumerate(modes):
                vals = _finite(r.get(key) for r in rows if r[group] == g and r["mode"] == mode)
                if log:
                    vals = vals[vals > 0]
                if not len(vals):
                    continue
                x0 = gi - 0.4 + width * (mi + 0.5)
                if len(vals) >= 5:
                    ax.boxplot(
                        vals,
                        positions=[x0],
                        widths=width * 0.8,
                        showfliers=False,
                        medianprops={"color": _mode_color(mode)},
                        manage_ticks=False,
                    )
                jitter = rng.uniform(-width / 4, width / 4, len(vals)) if len(vals) > 1 else 0
                ax.scatter(
                    x0 + jitter,
                    vals,
                    s=10 if len(vals) > 20 else 22,
                    alpha=0.6 if len(vals) > 20 else 0.9,
                    color=_mode_color(mode),
                    marker=_MARKERS.get(mode, "o"),
                    label=mode if gi == 0 or drawn == 0 else None,
                    linewidths=0,
                )
                drawn += len(vals)
        if log and drawn:
            ax.set_yscale("log")
        ax.set_xticks(range(len(groups)), list(groups), rotation=15 if len(groups) > 4 else 0)
        ax.set_xlim(-0.6, len(groups) - 0.4)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
        if not drawn:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
        handles, labels = ax.get_legend_handles_labels()
        if handles:
            uniq = dict(zip(labels, handles, strict=True))
            ax.legend(uniq.values(), uniq.keys(), fontsize=8, loc="best")
    axes[0].set_title(title)
    return fig


def against(
    rows: Sequence[Mapping[str, Any]],
    *,
    x: str,
    x_label: str,
    group: str | None,
    groups: Sequence[str],
    modes: Sequence[str],
    figures: Sequence[tuple[str, str, bool]],
    title: str,
):
    """Per figure a panel of the figure against parameter ``x``: the runs as points (colour:
    the group, marker: the mode) and the median over the runs at each value of ``x``."""
    fig = _figure(7.0, 2.4 * len(figures), len(figures))
    axes = fig.subplots(len(figures), 1, squeeze=False, sharex=True)[:, 0]
    for ax, (key, label, log) in zip(axes, figures, strict=True):
        drawn = 0
        for gi, g in enumerate(groups):
            color = _PALETTE[gi % len(_PALETTE)]
            for mode in modes:
                sel = [r for r in rows if r["mode"] == mode and (group is None or r[group] == g)]
                pts = np.array(
                    [(r.get(x), r.get(key)) for r in sel if _ok(r.get(x)) and _ok(r.get(key))],
                    dtype=float,
                ).reshape(-1, 2)
                if log:
                    pts = pts[pts[:, 1] > 0]
                if not len(pts):
                    continue
                name = mode if group is None else f"{g}, {mode}"
                ax.scatter(
                    pts[:, 0],
                    pts[:, 1],
                    s=8,
                    alpha=0.45,
                    color=color if group is not None else _mode_color(mode),
                    marker=_MARKERS.get(mode, "o"),
                    linewidths=0,
                )
                xs = np.unique(pts[:, 0])
                if len(xs) <= 40:  # a grid axis: the median at each of its values
                    med = [np.median(pts[pts[:, 0] == v, 1]) for v in xs]
                    ax.plot(
                        xs,
                        med,
                        color=color if group is not None else _mode_color(mode),
                        ls="-" if mode != "sampled" else "--",
                        lw=1.3,
                        label=f"{name} (median)",
                    )
                else:
                    ax.scatter([], [], color=color, marker=_MARKERS.get(mode, "o"), label=name)
                drawn += len(pts)
        if log and drawn:
            ax.set_yscale("log")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if not drawn:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
        elif ax is axes[0]:
            ax.legend(fontsize=7, loc="best", ncols=2 if len(groups) * len(modes) > 4 else 1)
    axes[-1].set_xlabel(x_label)
    axes[0].set_title(title)
    return fig


def _ok(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _every(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / MAX_POINTS)))


def traces(modes: Mapping[str, Mapping[str, np.ndarray]], *, title: str):
    """One run, its modes overlaid: (left) the path over the reference, (middle) the
    position error against time (m, log), (right) the oscillator rate ``|k3 z / W|``
    (rad/s, log) with the peaking threshold, only when some mode recorded it (a finite
    ``rate``): a baseline records none."""
    with np.errstate(invalid="ignore"):
        rated = {
            m: ts
            for m, ts in modes.items()
            if "rate" in ts and np.isfinite(np.asarray(ts["rate"], dtype=float)).any()
        }
    panels = 3 if rated else 2
    fig = _figure(4.2 * panels, 3.8)
    axes = fig.subplots(1, panels)
    locus, error = axes[0], axes[1]
    first = next(iter(modes.values()), None)
    if first is not None:
        k = _every(len(first["t"]))
        locus.plot(first["xr"][k], first["yr"][k], color="k", ls=":", lw=1.2, label="reference")
    for mode, ts in modes.items():
        st = MODE_STYLE.get(mode, {"color": "#555555", "ls": "-", "lw": 1.0})
        k = _every(len(ts["t"]))
        t = np.asarray(ts["t"], dtype=float)[k]
        x, y = np.asarray(ts["x"], dtype=float)[k], np.asarray(ts["y"], dtype=float)[k]
        locus.plot(x, y, label=mode, **st)
        with np.errstate(invalid="ignore", over="ignore"):
            err = np.hypot(x - np.asarray(ts["xr"])[k], y - np.asarray(ts["yr"])[k])
        error.semilogy(t, np.maximum(err, 1e-12), label=mode, **st)
        if mode in rated:
            rate = np.abs(np.asarray(ts["rate"], dtype=float)[k])
            axes[2].semilogy(t, np.maximum(rate, 1e-12), label=mode, **st)
    locus.set_aspect("equal", adjustable="datalim")
    locus.set(xlabel="x (m)", ylabel="y (m)", title="path")
    error.set(xlabel="t (s)", ylabel="position error (m)", title="error against time")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    if rated:
        axes[2].axhline(RATE_THRESHOLD, color="r", lw=0.8, ls="--", label="peaking threshold")
        axes[2].set(xlabel="t (s)", ylabel="|k3 z / W| (rad/s)", title="oscillator rate")
        axes[2].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    return fig
