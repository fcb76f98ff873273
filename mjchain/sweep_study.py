"""The sweeps' science (``results/sweeps/``): the onset over noise seeds, and the onset law.

- `seed_statistics`: the peaking onset over a sweep's seeds (median, 5–95 %, share before a
  time) — the paper's "about 27 s" on the Fig. 2 circle is one draw of this distribution;
- `fit_onset_law`: the onset against ``k1`` and the control rate. With ``V(t) = V(0)
  e^(−2 k1 t)`` (SPEC §3) and peaking when ``V`` falls to a level ``V*`` where the oscillator
  rate ``k3 z / V`` crosses the threshold, ``onset ≈ ln(V(0) / V*) / (2 k1)``. ``ln V*`` is
  fitted per mode and control rate (least squares on the onsets: the mean of
  ``ln V(0) − 2 k1 onset``), and the residuals ``onset − ln(V(0) / V*) / (2 k1)`` are shown.

    python -m mjchain.sweep_study results/sweeps

reads ``results/sweeps/peaking-seeds/`` and ``results/sweeps/onset-k1-rate/`` (made by
``mjchain sweep scenarios/sweeps/peaking-seeds.yaml`` and ``…/onset-k1-rate.yaml``) and writes
``results/sweeps/summary.md``, ``law.csv`` and ``law.png``.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["fit_onset_law", "read_rows", "seed_statistics", "write_study"]

K1, RATE = "controller.k1", "control_rate"


def read_rows(folder: Path) -> list[dict[str, Any]]:
    """A sweep folder's ``runs.csv`` with numbers as floats (empty cells None)."""
    with open(Path(folder) / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d: dict[str, Any] = {}
        for k, v in r.items():
            if v == "":
                d[k] = None
                continue
            try:
                d[k] = float(v)
            except ValueError:
                d[k] = v
        out.append(d)
    return out


def seed_statistics(rows: list[dict[str, Any]], mode: str, before: float = 30.0) -> dict:
    """The onset over the rows of ``mode``: runs, how many peaked, median, 5–95 %, and the share
    of all runs that peaked before ``before`` s."""
    mine = [r for r in rows if r["mode"] == mode]
    on = np.array([r["peaking_onset"] for r in mine if r["peaking_onset"] is not None])
    out = {"mode": mode, "runs": len(mine), "peaked": int(on.size)}
    if on.size:
        q5, q50, q95 = np.percentile(on, [5, 50, 95])
        out.update(
            median=float(q50),
            p5=float(q5),
            p95=float(q95),
            min=float(on.min()),
            max=float(on.max()),
            share_before=float(np.sum(on < before) / len(mine)),
            before=before,
        )
    return out


def fit_onset_law(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per mode and control rate: ``ln V*`` fitted, ``V*``, the residuals' RMS and maximum (s),
    and ``k1 × onset`` (mean, std), over the runs that peaked; one dict per group, with its
    runs' ``k1``, onset, prediction and residual in ``points``."""
    groups: dict[tuple[str, float], list[dict]] = {}
    for r in rows:
        if r["peaking_onset"] is None or r.get("lyapunov_initial") is None:
            continue
        groups.setdefault((r["mode"], r[RATE]), []).append(r)
    out = []
    for (mode, rate), rs in sorted(groups.items()):
        k1 = np.array([r[K1] for r in rs])
        onset = np.array([r["peaking_onset"] for r in rs])
        v0 = np.array([r["lyapunov_initial"] for r in rs])
        ln_vstar = float(np.mean(np.log(v0) - 2.0 * k1 * onset))
        pred = (np.log(v0) - ln_vstar) / (2.0 * k1)
        res = onset - pred
        kt = k1 * onset
        out.append(
            {
                "mode": mode,
                "control_rate": rate,
                "runs": len(rs),
                "ln_vstar": ln_vstar,
                "vstar": math.exp(ln_vstar),
                "residual_rms": float(np.sqrt(np.mean(res**2))),
                "residual_max": float(np.max(np.abs(res))),
                "k1_onset_mean": float(np.mean(kt)),
                "k1_onset_std": float(np.std(kt)),
                "points": [
                    {"k1": float(a), "onset": float(b), "predicted": float(c), "residual": float(d)}
                    for a, b, c, d in zip(k1, onset, pred, res, strict=True)
                ],
            }
        )
    return out


def _never(rows, mode) -> dict[tuple[float, float], int]:
    out: dict[tuple[float, float], int] = {}
    for r in rows:
        if r["mode"] == mode:
            key = (r[RATE], r[K1])
            out[key] = out.get(key, 0) + (r["peaking_onset"] is None)
    return out


def plot_law(rows, fits, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = sorted({f["mode"] for f in fits})
    fig, ax = plt.subplots(2, len(modes), figsize=(5.2 * len(modes), 6.4), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for c, mode in enumerate(modes):
        top, bottom = ax[0][c], ax[1][c]
        top.set_gid(f"law-{mode}")
        bottom.set_gid(f"residuals-{mode}")
        for i, f in enumerate(f for f in fits if f["mode"] == mode):
            col = colors[i % len(colors)]
            k1 = np.array([p["k1"] for p in f["points"]])
            on = np.array([p["onset"] for p in f["points"]])
            res = np.array([p["residual"] for p in f["points"]])
            jitter = (np.arange(k1.size) % 7 - 3) * 0.002
            top.plot(k1 + jitter, on, "o", ms=3, color=col, alpha=0.6)
            v0 = float(np.median([r["lyapunov_initial"] for r in rows if r["mode"] == mode]))
            ks = np.linspace(k1.min() * 0.9, k1.max() * 1.05, 100)
            top.plot(
                ks,
                (math.log(v0) - f["ln_vstar"]) / (2 * ks),
                color=col,
                label=f"{f['control_rate']:g} Hz: V* = {f['vstar']:.2e}",
            )
            bottom.plot(k1 + jitter, res, "o", ms=3, color=col, label=f"{f['control_rate']:g} Hz")
        top.set_title(f"{mode}: onset vs k1, fit ln(V(0)/V*)/(2 k1)", fontsize=9)
        top.set_xlabel("k1")
        top.set_ylabel("peaking onset (s)")
        top.legend(fontsize=7)
        bottom.axhline(0, color="k", lw=0.8)
        bottom.set_xlabel("k1")
        bottom.set_ylabel("residual (s)")
        bottom.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_study(folder: Path) -> dict[str, Path]:
    """Write ``summary.md``, ``law.csv`` and ``law.png`` into ``folder`` from its sweeps."""
    folder = Path(folder)
    lines = ["# Sweeps: results", ""]
    written: dict[str, Path] = {}
    seeds_dir = folder / "peaking-seeds"
    if (seeds_dir / "runs.csv").is_file():
        rows = read_rows(seeds_dir)
        lines += [
            "## Peaking onset over 200 noise seeds (Fig. 2 circle, full setting)",
            "",
            "`mjchain sweep scenarios/sweeps/peaking-seeds.yaml --out results/sweeps/"
            "peaking-seeds`: mujoco, 1 mm / 1 mrad pose noise, 10 ms latency, 90 s, seeds "
            "0–199.",
            "",
            "| mode | runs | peaked | median (s) | 5–95 % (s) | range (s) | peaked before 30 s |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for mode in sorted({r["mode"] for r in rows}):
            s = seed_statistics(rows, mode)
            if s["peaked"]:
                lines.append(
                    f"| {mode} | {s['runs']} | {s['peaked']} | {s['median']:.2f} | "
                    f"{s['p5']:.2f}–{s['p95']:.2f} | {s['min']:.2f}–{s['max']:.2f} | "
                    f"{100 * s['share_before']:.1f} % |"
                )
            else:
                lines.append(f"| {mode} | {s['runs']} | 0 | | | | 0 % |")
        lines += ["", "![onset histogram](peaking-seeds/figure.png)", ""]
    law_dir = folder / "onset-k1-rate"
    if (law_dir / "runs.csv").is_file():
        rows = read_rows(law_dir)
        fits = fit_onset_law(rows)
        lines += [
            "## Onset against k1 × control rate, and the law ln(V(0)/V*)/(2 k1)",
            "",
            "`mjchain sweep scenarios/sweeps/onset-k1-rate.yaml --out results/sweeps/"
            "onset-k1-rate`: the same setting, k1 ∈ {0.1, 0.15, 0.2, 0.3, 0.4}, control rate "
            "∈ {25, 50, 100, 250} Hz, 10 seeds each, sampled and mujoco. ln V* is fitted per "
            "mode and rate over the runs that peaked.",
            "",
            "| mode | rate (Hz) | peaked | V* | k1 × onset (mean ± std) | residual RMS (s) | "
            "max abs residual (s) |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for f in fits:
            lines.append(
                f"| {f['mode']} | {f['control_rate']:g} | {f['runs']} | {f['vstar']:.3g} | "
                f"{f['k1_onset_mean']:.2f} ± {f['k1_onset_std']:.2f} | "
                f"{f['residual_rms']:.2f} | {f['residual_max']:.2f} |"
            )
        modes = sorted({r["mode"] for r in rows})
        for mode in modes:
            never = {k: n for k, n in _never(rows, mode).items() if n}
            if never:
                text = ", ".join(f"{r:g} Hz k1 {k:g}: {n}" for (r, k), n in sorted(never.items()))
                lines.append(f"\n{mode}: runs that never peaked within 90 s: {text}.")
        lines += ["", "![law](law.png)", "", "![heatmaps](onset-k1-rate/figure.png)", ""]
        buf = ["mode,control_rate,runs,ln_vstar,vstar,k1_onset_mean,k1_onset_std,residual_rms"]
        for f in fits:
            buf.append(
                f"{f['mode']},{f['control_rate']:g},{f['runs']},{f['ln_vstar']!r},"
                f"{f['vstar']!r},{f['k1_onset_mean']!r},{f['k1_onset_std']!r},"
                f"{f['residual_rms']!r}"
            )
        (folder / "law.csv").write_text("\n".join(buf) + "\n")
        written["law_csv"] = folder / "law.csv"
        if fits:
            written["law_png"] = plot_law(rows, fits, folder / "law.png")
    (folder / "summary.md").write_text("\n".join(lines) + "\n")
    written["summary"] = folder / "summary.md"
    return written


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "results/sweeps")
    for path in write_study(folder).values():
        print(f"wrote {path}")
