"""The sweeps' science (``results/sweeps/``): the onset over noise seeds, and the onset law.

- `seed_statistics`: the peaking onset over a sweep's seeds (median, 5–95 %, share before a
  time) — the paper's "about 27 s" on the Fig. 2 circle is one draw of this distribution;
- `ring_starts`, `starts_sweep_text`, `start_statistics`, `write_starts_study`: every
  controller from 100 random starts on a 1.5 m ring around the reference's start pose, on the
  leaderboard's circle and point (``scenarios/sweeps/starts-{circle,point}.yaml``): success
  rate and the final-error distribution per task, mode and controller;
- `fit_onset_law`: the onset against ``k1`` and the control rate. With ``V(t) = V(0)
  e^(−2 k1 t)`` (design §3) and peaking when ``V`` falls to a level ``V*`` where the oscillator
  rate ``k3 z / V`` crosses the threshold, ``onset ≈ ln(V(0) / V*) / (2 k1)``. ``ln V*`` is
  fitted per mode and control rate (least squares on the onsets: the mean of
  ``ln V(0) − 2 k1 onset``), and the residuals ``onset − ln(V(0) / V*) / (2 k1)`` are shown.

    mjchain sweep-study law results/sweeps

reads ``results/sweeps/peaking-seeds/`` and ``results/sweeps/onset-k1-rate/`` (made by
``mjchain sweep scenarios/sweeps/peaking-seeds.yaml`` and ``…/onset-k1-rate.yaml``) and writes
``results/sweeps/summary.md``, ``law.csv`` and ``law.png``;

    mjchain sweep-study make-starts scenarios/sweeps    # the two sweep files
    mjchain sweep-study starts results/sweeps           # after the two sweeps

write ``scenarios/sweeps/starts-circle.yaml`` and ``starts-point.yaml`` (the starts from
`ring_starts` with seed `STARTS_SEED`, the controllers copied from the bundled leaderboard,
`mjchain.studies.leaderboard.LEADERBOARD_FILE`, which their ``base:`` names relative to the
folder), and, from ``results/sweeps/starts-circle/`` and ``starts-point/``,
``results/sweeps/starts/summary.md`` and ``starts.png``. Every folder is given (or the
command's default, relative to the working folder); nothing is found relative to a checkout.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .leaderboard import records_rate

__all__ = [
    "STARTS_SEED",
    "fit_onset_law",
    "make_starts",
    "read_rows",
    "ring_starts",
    "seed_statistics",
    "start_statistics",
    "starts_sweep_text",
    "write_starts_study",
    "write_study",
]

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


# --------------------------------------------------------------------------- random starts

STARTS_SEED = 15
STARTS_COUNT = 100
STARTS_RADIUS = 1.5  # m
STARTS_MODES = ("sampled", "mujoco")


def _roster() -> tuple[str, ...]:
    """The leaderboard's roster (`mjchain.studies.leaderboard.LEADERBOARD_FILE`), in its order."""
    from .leaderboard import LEADERBOARD_FILE, load_leaderboard

    return tuple(load_leaderboard(LEADERBOARD_FILE).controllers)


TASKS = ("circle", "point")
POSITION_TOL = 0.05  # m: success, final position error
HEADING_TOL = 0.1  # rad: success on the point, |final heading error|


def ring_starts(
    center: dict[str, float] | tuple[float, float],
    radius: float = STARTS_RADIUS,
    n: int = STARTS_COUNT,
    seed: int = STARTS_SEED,
) -> list[dict[str, float]]:
    """``n`` start poses ``{x, y, theta}`` on the circle of ``radius`` around ``center`` (a
    pose's ``x, y``): the angle on the ring and the heading each uniform in [−π, π), drawn by
    ``numpy.random.default_rng(seed)`` (first the ``n`` angles, then the ``n`` headings)."""
    if isinstance(center, dict):
        cx, cy = float(center["x"]), float(center["y"])
    else:
        cx, cy = float(center[0]), float(center[1])
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-math.pi, math.pi, n)
    theta = rng.uniform(-math.pi, math.pi, n)
    return [
        {"x": cx + radius * math.cos(a), "y": cy + radius * math.sin(a), "theta": float(h)}
        for a, h in zip(phi, theta, strict=True)
    ]


def _flow(v: Any) -> str:
    """A YAML flow form of a mapping of numbers, strings and mappings (floats in full)."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_flow(x)}" for k, x in v.items()) + "}"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def starts_sweep_text(task: str, folder: Path | str) -> str:
    """The sweep file ``starts-<task>.yaml`` to be written into ``folder`` (e.g. the
    checkout's ``scenarios/sweeps``): base the bundled leaderboard's ``<task>`` with
    ``k_exponential`` (its path relative to ``folder``), a ``controller`` axis with the
    roster's controllers exactly as in the leaderboard file and a ``robot.start`` axis of
    `ring_starts` around the reference's start pose."""
    from .leaderboard import LEADERBOARD_FILE, load_leaderboard

    board = load_leaderboard(LEADERBOARD_FILE)
    base = Path(os.path.relpath(LEADERBOARD_FILE.resolve(), Path(folder).resolve())).as_posix()
    blocks = [c["controller"] for c in board.controllers.values()]
    ref = board.tasks[task]["reference"]["start"]
    starts = ring_starts(ref)
    lines = [
        "# Made by `mjchain sweep-study make-starts scenarios/sweeps` (do not edit by",
        f"# hand): {STARTS_COUNT} starts on the ring of {STARTS_RADIUS} m around the "
        f"reference's start ({ref['x']:g}, {ref['y']:g}),",
        "# ring angle and heading each uniform in [-pi, pi), drawn by "
        f"numpy.random.default_rng({STARTS_SEED})",
        "# (`mjchain.studies.sweeps.ring_starts`); the controllers as in "
        "scenarios/leaderboard/leaderboard.yaml's roster.",
        "# The base's `leaderboard:` label stays k_exponential; the controller is the grid's.",
        f"name: starts-{task}",
        f"description: Every leaderboard controller from {STARTS_COUNT} random starts on a "
        f"{STARTS_RADIUS} m ring around the reference's start, {task} task, 30 s",
        f"base: {base}#{task}/k_exponential",
        f"modes: [{', '.join(STARTS_MODES)}]",
        "grid:",
        "  controller:",
        *[f"    - {_flow(b)}" for b in blocks],
        "  robot.start:",
        *[f"    - {_flow(p)}" for p in starts],
        "",
    ]
    return "\n".join(lines)


def _kind(v: Any) -> str:
    if isinstance(v, dict):
        return v["kind"]
    return json.loads(v)["kind"]


def _abs_or_none(v: Any) -> float | None:
    if v is None:
        return None
    f = abs(float(v))
    return f if math.isfinite(f) else None


def start_statistics(
    rows: list[dict[str, Any]],
    heading_tol: float | None = None,
    position_tol: float = POSITION_TOL,
) -> list[dict[str, Any]]:
    """Per mode and controller (``controller`` column's ``kind``), over its rows: ``runs``,
    ``success`` (share with status ok, final position error ≤ ``position_tol`` and, if
    ``heading_tol`` is given, |final heading error| ≤ ``heading_tol``), ``success_position``
    (the same without the heading), ``diverged`` and ``stalled`` (shares of those statuses),
    ``peaked`` (share with a peaking onset; None for a baseline, which has none),
    ``median`` and ``p90`` of the final position error and ``heading_median`` of |final heading
    error| (linear percentiles over the runs with a finite error; ``no_error`` counts the
    others)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["mode"], _kind(r["controller"])), []).append(r)
    order = {c: i for i, c in enumerate(_roster())}
    mode_order = {m: i for i, m in enumerate(("ideal", "sampled", "mujoco"))}
    out = []
    for (mode, kind), rs in sorted(
        groups.items(), key=lambda kv: (mode_order.get(kv[0][0], 9), order.get(kv[0][1], 99))
    ):
        n = len(rs)
        pos = [_abs_or_none(r["final_position_error"]) for r in rs]
        head = [_abs_or_none(r["final_heading_error"]) for r in rs]
        ok_pos = [
            r["status"] == "ok" and p is not None and p <= position_tol
            for r, p in zip(rs, pos, strict=True)
        ]
        ok = [
            o and (heading_tol is None or (h is not None and h <= heading_tol))
            for o, h in zip(ok_pos, head, strict=True)
        ]
        e = np.array([p for p in pos if p is not None])
        he = np.array([h for h in head if h is not None])
        out.append(
            {
                "mode": mode,
                "controller": kind,
                "runs": n,
                "success": sum(ok) / n,
                "success_position": sum(ok_pos) / n,
                "diverged": sum(r["status"] == "diverged" for r in rs) / n,
                "stalled": sum(r["status"] == "stalled" for r in rs) / n,
                "peaked": (
                    sum(r.get("peaking_onset") is not None for r in rs) / n
                    if records_rate(kind)
                    else None
                ),
                "median": float(np.median(e)) if e.size else None,
                "p90": float(np.percentile(e, 90)) if e.size else None,
                "heading_median": float(np.median(he)) if he.size else None,
                "no_error": n - int(e.size),
                "errors": [None if p is None else p for p in pos],
                "heading_errors": head,
                "ok": ok,
            }
        )
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _g(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def plot_starts(stats: dict[str, list[dict[str, Any]]], out: Path) -> Path:
    """Per task (position error; the point also |heading error|) and mode: the final errors per
    controller, log scale, a box over a strip of the runs (successes blue, the rest red), the
    success threshold dashed and the success rate above each controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = []
    for task, st in stats.items():
        panels.append((task, "position", st))
        if task == "point":
            panels.append((task, "heading", st))
    modes = [
        m
        for m in ("ideal", "sampled", "mujoco")
        if any(s["mode"] == m for st in stats.values() for s in st)
    ]
    fig, ax = plt.subplots(
        len(panels), len(modes), figsize=(5.4 * len(modes), 3.4 * len(panels)), squeeze=False
    )
    rng = np.random.default_rng(0)
    floor = 1e-16
    for r, (task, what, st) in enumerate(panels):
        for c, mode in enumerate(modes):
            a = ax[r][c]
            a.set_gid(f"{task}-{what}-{mode}")
            mine = [s for s in st if s["mode"] == mode]
            if not mine:
                a.set_title(f"{task}, {mode}: no runs", fontsize=9)
                continue
            data = []
            for i, s in enumerate(mine):
                errs = s["errors"] if what == "position" else s["heading_errors"]
                vals = np.array([np.nan if e is None else max(e, floor) for e in errs])
                good = np.array(s["ok"])
                x = i + rng.uniform(-0.18, 0.18, vals.size)
                a.plot(x[good], vals[good], "o", ms=2.5, color="tab:blue", alpha=0.5)
                a.plot(x[~good], vals[~good], "o", ms=2.5, color="tab:red", alpha=0.5)
                data.append(vals[np.isfinite(vals)])
                a.text(
                    i,
                    1.02,
                    _pct(s["success"]),
                    transform=a.get_xaxis_transform(),
                    ha="center",
                    fontsize=8,
                )
            a.boxplot(
                data,
                positions=range(len(mine)),
                widths=0.5,
                whis=(5, 95),
                showfliers=False,
                medianprops={"color": "k"},
            )
            a.set_yscale("log")
            a.axhline(
                POSITION_TOL if what == "position" else HEADING_TOL, color="k", ls="--", lw=0.8
            )
            a.set_xticks(range(len(mine)), [s["controller"] for s in mine], fontsize=8)
            unit = (
                "final position error (m)" if what == "position" else "|final heading error| (rad)"
            )
            a.set_ylabel(unit, fontsize=8)
            a.set_title(f"{task}, {mode}", fontsize=9, pad=14)
    fig.suptitle(
        f"{STARTS_COUNT} random starts on a {STARTS_RADIUS} m ring; box 25–75 %, whiskers 5–95 %; "
        "blue: success, red: not; % success above",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def write_starts_study(folder: Path) -> dict[str, Path]:
    """``folder/starts/summary.md`` and ``starts.png`` from ``folder/starts-circle/`` and
    ``folder/starts-point/`` (the runs of ``scenarios/sweeps/starts-<task>.yaml``)."""
    folder = Path(folder)
    out_dir = folder / "starts"
    out_dir.mkdir(parents=True, exist_ok=True)
    stats: dict[str, list[dict[str, Any]]] = {}
    lines = [
        "# Every controller from 100 random starts (circle and point)",
        "",
        "`mjchain sweep-study make-starts scenarios/sweeps` wrote "
        "`scenarios/sweeps/starts-{circle,point}.yaml`; `mjchain sweep "
        "scenarios/sweeps/starts-<task>.yaml --out results/sweeps/starts-<task>` ran them; "
        "`mjchain sweep-study starts results/sweeps` wrote this page. Starts: "
        f"{STARTS_COUNT} poses on the {STARTS_RADIUS} m ring around the reference's start "
        "(0, 0, −π/6), ring angle and heading uniform in [−π, π) "
        f"(`ring_starts`, `default_rng({STARTS_SEED})`); the same starts for both tasks. "
        "Controllers as in the roster of `scenarios/leaderboard/leaderboard.yaml`; 30 s, 100 Hz.",
        "",
    ]
    for task in TASKS:
        sweep_dir = folder / f"starts-{task}"
        if not (sweep_dir / "runs.csv").is_file():
            continue
        rows = read_rows(sweep_dir)
        tol = HEADING_TOL if task == "point" else None
        st = start_statistics(rows, heading_tol=tol)
        stats[task] = st
        crit = f"ok, pos ≤ {POSITION_TOL:g} m" + (f", \\|heading\\| ≤ {tol:g} rad" if tol else "")
        lines += [
            f"## {task}",
            "",
            f"| mode | controller | runs | success ({crit}) | position only (ok, pos ≤ "
            f"{POSITION_TOL:g} m) | median final pos. error (m) | 90th pct (m) | "
            "median \\|final heading error\\| (rad) | diverged | stalled | peaked (onset) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for s in st:
            lines.append(
                f"| {s['mode']} | {s['controller']} | {s['runs']} | {_pct(s['success'])} | "
                f"{_pct(s['success_position'])} | {_g(s['median'])} | {_g(s['p90'])} | "
                f"{_g(s['heading_median'])} | {_pct(s['diverged'])} | {_pct(s['stalled'])} | "
                f"{'n/a' if s['peaked'] is None else _pct(s['peaked'])} |"
            )
        for mode in dict.fromkeys(s["mode"] for s in st):
            mine = [s for s in st if s["mode"] == mode]
            top = max(s["success"] for s in mine)
            best = [s["controller"] for s in mine if s["success"] == top]
            lines.append(f"\n{mode}: most successful {', '.join(best)} ({_pct(top)}).")
        lines.append("")
    if stats:
        written_png = plot_starts(stats, out_dir / "starts.png")
        lines += ["![final errors per controller](starts.png)", ""]
    (out_dir / "summary.md").write_text("\n".join(lines) + "\n")
    written = {"summary": out_dir / "summary.md"}
    if stats:
        written["figure"] = written_png
    return written


def make_starts(folder: Path | str) -> list[Path]:
    """Write ``starts-circle.yaml`` and ``starts-point.yaml`` (`starts_sweep_text`) into
    ``folder``; returns them."""
    folder = Path(folder)
    written = []
    for task in TASKS:
        path = folder / f"starts-{task}.yaml"
        path.write_text(starts_sweep_text(task, folder))
        written.append(path)
    return written
