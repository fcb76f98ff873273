"""A sweep's figure (``DIR/figure.png``, headless Agg): the shape follows the sweep's axes.

- seeds alone (no grid axis): a histogram of the peaking onset per mode, the runs that never
  peak counted beside it;
- one axis: the median onset (5–95 % band over the seeds) and the median final position error
  against the axis values, one line per mode;
- two axes (or more: the first two, the rest pooled): heatmaps of the median onset and of the
  median final error per mode, each cell's number sized to fit its cell (`cell_font_size`:
  dropped where it would be smaller than `CELL_FONT_MIN` pt).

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

__all__ = ["cell_font_size", "plot_sweep", "sweep_figure"]

DPI = 110
# A heatmap cell's number (`cell_font_size`): at most CELL_FONT_MAX pt, filling at most
# CELL_FILL of its cell; below CELL_FONT_MIN pt the numbers are dropped. LINE_HEIGHT: a line's
# height per pt of font size.
CELL_FONT_MAX = 7.0
CELL_FONT_MIN = 4.5
CELL_FILL = 0.9
LINE_HEIGHT = 1.2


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
    import matplotlib.pyplot as plt

    fig = sweep_figure(sweep, rows)
    out = Path(out)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def cell_font_size(width: float, height: float, text_width: float) -> float | None:
    """The font size (pt) of a heatmap cell's number: the largest up to `CELL_FONT_MAX` at
    which the widest number (``text_width`` pt at 1 pt) fills at most `CELL_FILL` of the cell's
    ``width`` and its line of the cell's ``height`` (pt); None below `CELL_FONT_MIN`: the
    numbers are dropped (the colours and the colour bar remain)."""
    size = min(CELL_FONT_MAX, CELL_FILL * width / text_width, CELL_FILL * height / LINE_HEIGHT)
    return size if size >= CELL_FONT_MIN else None


def _label_cells(fig, a, grid: np.ndarray, what: str) -> None:
    """Write each finite cell's number of heatmap ``a``, sized to fit its cell (laid out
    figure: `cell_font_size`), or none if they cannot be read."""
    cells = [(i, j) for i, j in zip(*np.nonzero(np.isfinite(grid)), strict=True)]
    if not cells:
        return
    texts = {ij: f"{grid[ij]:.1f}" if what == "onset" else f"{grid[ij]:.1e}" for ij in cells}
    renderer = fig.canvas.get_renderer()
    box = a.get_window_extent(renderer)  # px
    to_pt = 72.0 / fig.dpi
    rows, cols = grid.shape
    widest = max(texts.values(), key=len)
    probe = a.text(0, 0, widest, fontsize=1.0)
    text_width = probe.get_window_extent(renderer).width * to_pt  # pt at 1 pt
    probe.remove()
    size = cell_font_size(box.width * to_pt / cols, box.height * to_pt / rows, text_width)
    if size is None:
        return
    for (i, j), txt in texts.items():
        a.text(j, i, txt, ha="center", va="center", fontsize=size, color="w", gid="cell")


def sweep_figure(sweep, rows: list[dict[str, Any]]):
    """The matplotlib figure of ``rows`` of ``sweep`` (see the module)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = list(sweep.axes)
    modes = list(sweep.modes)
    by_point: dict[tuple[str, int], list[dict[str, Any]]] = {}  # (mode, point) -> rows
    for r in rows:
        by_point.setdefault((r["mode"], int(r["point"])), []).append(r)
    title = f"{sweep.spec.name}: {sweep.spec.description}".strip(": ")
    heatmaps: list = []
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
                heatmaps.append((a, grid, what))
                fig.colorbar(im, ax=a)
    width = fig.get_size_inches()[0]
    fig.suptitle(textwrap.fill(title, int(width * 12)), fontsize=9)
    fig.set_dpi(DPI)
    fig.tight_layout()
    for a, grid, what in heatmaps:  # once laid out: the cells' sizes are known
        _label_cells(fig, a, grid, what)
    return fig
