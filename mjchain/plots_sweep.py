"""A sweep's figure (``DIR/figure.png``, headless Agg): the shape follows the sweep's axes.

- seeds alone (no grid axis): a histogram of the peaking onset per mode, the runs that never
  peak counted beside it;
- one axis: the median onset (5–95 % band over the seeds) and the median final position error
  against the axis values, one line per mode;
- two axes (or more: the first two, the rest pooled): heatmaps of the median onset and of the
  median final error per mode.

Every axes carries a ``gid`` naming its panel (``hist-<mode>``, ``onset``, ``error``,
``onset-<mode>``, ``error-<mode>``).
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from .plots import MODE_STYLE

__all__ = ["plot_sweep"]

DPI = 110


def _num(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def _label(v: Any) -> str:
    if isinstance(v, dict) and isinstance(v.get("kind"), str):
        return v["kind"]  # a whole block such as `controller`
    if isinstance(v, dict | list):
        text = json.dumps(v)
        return text if len(text) <= 24 else text[:23] + "…"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _ticks(values: list[Any], step: int) -> list[str]:
    """Tick labels of every ``step``-th value; their indices (``#i``) if the labels are long
    and many (a list of start poses, say), which would overlap."""
    labels = [_label(v) for v in values[::step]]
    if len(labels) > 6 and max(len(t) for t in labels) > 10:
        return [f"#{i}" for i in range(0, len(values), step)]
    return labels


def _key(v: Any) -> Any:
    """A hashable stand-in for an axis value (whole blocks are mappings)."""
    return json.dumps(v, sort_keys=True) if isinstance(v, dict | list) else v


def plot_sweep(sweep, rows: list[dict[str, Any]], out: Path) -> Path:
    """Draw ``rows`` (`mjchain.sweep.run_sweep`'s) of ``sweep`` into the PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = list(sweep.axes)
    modes = list(sweep.modes)
    by_point: dict[tuple[str, int], list[dict[str, Any]]] = {}  # (mode, point) -> rows
    for r in rows:
        by_point.setdefault((r["mode"], int(r["point"])), []).append(r)
    title = f"{sweep.spec.name}: {sweep.spec.description}".strip(": ")
    if not axes:
        fig, ax = plt.subplots(
            1, len(modes), figsize=(max(6.5, 5.0 * len(modes)), 3.8), squeeze=False
        )
        for a, mode in zip(ax[0], modes, strict=True):
            on = np.array([_num(r["peaking_onset"]) for r in rows if r["mode"] == mode])
            never = int(np.sum(np.isnan(on)))
            fin = on[np.isfinite(on)]
            a.set_gid(f"hist-{mode}")
            if fin.size:
                a.hist(fin, bins=min(30, max(5, fin.size // 5)), color=MODE_STYLE[mode]["color"])
                q5, q50, q95 = np.percentile(fin, [5, 50, 95])
                a.axvline(q50, color="k", lw=1)
                a.axvspan(q5, q95, color="k", alpha=0.08)
                a.set_title(
                    f"{mode}: median {q50:.2f} s, 5–95 % {q5:.2f}–{q95:.2f} s\n"
                    f"{fin.size} peaked, {never} never",
                    fontsize=9,
                )
            else:
                a.set_title(f"{mode}: no run peaked ({never} runs)", fontsize=9)
            a.set_xlabel("peaking onset (s)")
            a.set_ylabel("runs")
    elif len(axes) == 1:
        axis = axes[0]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 3.8))
        a1.set_gid("onset")
        a2.set_gid("error")
        values = [p.values[axis] for p in sweep.points]
        xs = np.array([_num(v) for v in values])
        categorical = not np.all(np.isfinite(xs))
        if categorical:
            xs = np.arange(len(values), dtype=float)
        for mode in modes:
            st = MODE_STYLE[mode]
            med, lo, hi, err = [], [], [], []
            for p in sweep.points:
                mine = by_point.get((mode, p.index), [])
                on = np.array([_num(r["peaking_onset"]) for r in mine])
                fe = np.array([_num(r["final_position_error"]) for r in mine])
                fin = on[np.isfinite(on)]
                q = np.percentile(fin, [5, 50, 95]) if fin.size else [np.nan] * 3
                lo.append(q[0])
                med.append(q[1])
                hi.append(q[2])
                fe = fe[np.isfinite(fe)]
                err.append(np.median(fe) if fe.size else np.nan)
            a1.plot(xs, med, marker="o", color=st["color"], label=mode)
            a1.fill_between(xs, lo, hi, color=st["color"], alpha=0.15)
            a2.plot(xs, err, marker="o", color=st["color"], label=mode)
        for a, ylab in (
            (a1, "peaking onset (s), median, 5–95 %"),
            (a2, "final position error (m)"),
        ):
            a.set_xlabel(axis)
            a.set_ylabel(ylab, fontsize=8)
            if categorical:
                a.set_xticks(xs, [_label(v) for v in values], fontsize=7)
            a.legend(fontsize=8)
        a2.set_yscale("log")
    else:
        ax0, ax1 = axes[0], axes[1]
        k0 = list(dict.fromkeys(_key(p.values[ax0]) for p in sweep.points))
        k1 = list(dict.fromkeys(_key(p.values[ax1]) for p in sweep.points))
        first = {}
        for p in sweep.points:
            first.setdefault((0, _key(p.values[ax0])), p.values[ax0])
            first.setdefault((1, _key(p.values[ax1])), p.values[ax1])
        v0 = [first[(0, k)] for k in k0]
        v1 = [first[(1, k)] for k in k1]
        fig, ax = plt.subplots(len(modes), 2, figsize=(10.0, 3.6 * len(modes)), squeeze=False)
        for row_ax, mode in zip(ax, modes, strict=True):
            for a, key, what in (
                (row_ax[0], "peaking_onset", "onset"),
                (row_ax[1], "final_position_error", "error"),
            ):
                cells: dict[tuple[int, int], list[float]] = {}
                for p in sweep.points:  # further axes, if any, are pooled
                    ij = (k0.index(_key(p.values[ax0])), k1.index(_key(p.values[ax1])))
                    cell = cells.setdefault(ij, [])
                    cell += [_num(r[key]) for r in by_point.get((mode, p.index), [])]
                grid = np.full((len(v0), len(v1)), np.nan)
                for (i, j), vals in cells.items():
                    vals = np.array(vals)
                    vals = vals[np.isfinite(vals)]
                    if vals.size:
                        grid[i, j] = np.median(vals)
                data = np.log10(grid) if what == "error" else grid
                im = a.imshow(data, origin="lower", aspect="auto", cmap="viridis")
                a.set_gid(f"{what}-{mode}")
                step1, step0 = max(1, len(v1) // 12), max(1, len(v0) // 12)
                l1, l0 = _ticks(v1, step1), _ticks(v0, step0)
                a.set_xticks(range(0, len(v1), step1), l1, fontsize=7)
                a.set_yticks(range(0, len(v0), step0), l0, fontsize=7)
                a.set_xlabel(ax1 + (" (index)" if l1 and l1[0].startswith("#") else ""))
                a.set_ylabel(ax0 + (" (index)" if l0 and l0[0].startswith("#") else ""))
                a.set_title(
                    f"{mode}: median "
                    + (
                        "peaking onset (s; blank: none)"
                        if what == "onset"
                        else "log10 final error (m)"
                    ),
                    fontsize=9,
                )
                for i in range(len(v0) if grid.size <= 400 else 0):  # labels if they fit
                    for j in range(len(v1)):
                        if np.isfinite(grid[i, j]):
                            txt = f"{grid[i, j]:.1f}" if what == "onset" else f"{grid[i, j]:.1e}"
                            a.text(j, i, txt, ha="center", va="center", fontsize=6, color="w")
                fig.colorbar(im, ax=a)
    width = fig.get_size_inches()[0]
    fig.suptitle(textwrap.fill(title, int(width * 12)), fontsize=9)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out
