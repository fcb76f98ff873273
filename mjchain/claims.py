"""The paper's claims, checked per mode from the runs' logs (README "The paper's claims").

``claims_table(paper_dir, peaking_dir)`` reads the runs of the paper suite (``results/paper``)
and, for the peaking claim, of the peaking study (``results/peaking``), and returns one row per
claim: what the paper says, the criterion mjchain applies, and what each mode measured, with a
verdict computed from the numbers (never written by hand).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CLAIMS", "MODES", "claims_markdown", "claims_table", "decay_rate", "fit_start",
           "write_claims"]

MODES = ("ideal", "sampled", "mujoco")
RATE_RTOL = 0.05  # the fitted decay rate of V may fall short of 2 k1 by at most 5 %


def decay_rate(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> float:
    """Least-squares exponential decay rate of ``v`` over ``[t0, t1]`` (1/s; positive decays)."""
    sel = (t >= t0) & (t <= t1) & np.isfinite(v) & (v > 0)
    if sel.sum() < 2:
        return float("nan")
    return float(-np.polyfit(t[sel], np.log(v[sel]), 1)[0])


def fit_start(series, settle_time: float) -> float:
    """Where the decay-rate fit starts: after the settle time and 1 s after the last tick at a
    wheel-speed limit (V̇ = −2 k1 V holds only while the commands are delivered)."""
    if "saturated" not in series:
        return settle_time
    sat = np.flatnonzero(np.asarray(series["saturated"]) > 0)
    return max(settle_time, float(series["t"][sat[-1]]) + 1.0) if sat.size else settle_time


@dataclass
class _Run:
    summary: dict[str, Any]
    series: dict[str, Any]  # mode -> TimeSeries (empty when the log is absent)


def _load(run_dir: Path) -> _Run | None:
    from .log import LOG_NAME, read_run

    path = run_dir / "summary.json"
    if not path.is_file():
        return None
    summary = json.loads(path.read_text())
    log = run_dir / LOG_NAME
    series = read_run(log).modes if log.is_file() else {}
    return _Run(summary, series)


def _fmt(v: float | None, spec: str = ".3g") -> str:
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def _exp_convergence(runs: dict[str, _Run], mode: str, names: tuple[str, ...]) -> tuple[str, bool]:
    cells, ok = [], True
    for n in names:
        r = runs.get(n)
        if r is None or mode not in r.summary["modes"] or mode not in r.series:
            return "not run", False
        ts, m = r.series[mode], r.summary["modes"][mode]
        k1 = r.summary["controller"]["k1"]
        t0 = fit_start(ts, r.summary["analysis"]["settle_time"])
        rate = decay_rate(ts["t"], ts["V"], t0, float(ts["t"][-1]))
        good = m["status"] == "ok" and rate >= (1 - RATE_RTOL) * 2 * k1
        ok &= good
        since = "" if t0 == r.summary["analysis"]["settle_time"] else f" from {t0:.1f} s"
        cells.append(f"{n.removeprefix('paper-')}: {rate:.3f}/s{since}, "
                     f"{m['final_position_error']:.3g} m")
    return "; ".join(cells), ok


def _peaking_fig2(runs: dict[str, _Run], peaking: dict[str, _Run], mode: str
                  ) -> tuple[str, bool]:
    r = runs.get("paper-fig2-circle-kexp")
    if r is None or mode not in r.summary["modes"]:
        return "not run", False
    onset30 = r.summary["modes"][mode].get("peaking_onset")
    text = f"30 s: {'none' if onset30 is None else f'{onset30:.2f} s'}"
    seen = onset30 is not None
    p = peaking.get("peaking-circle-dynamics")
    if p is not None and mode in p.summary["modes"]:
        m = p.summary["modes"][mode]
        o = m.get("peaking_onset")
        text += f"; 90 s: {'none' if o is None else f'{o:.2f} s'}"
        if m["status"] != "ok":
            text += f" ({m['status']} at {m['end_time']:.1f} s)"
        seen |= o is not None
    if mode == "mujoco":
        f = peaking.get("peaking-circle-full")
        if f is not None:
            o = f.summary["modes"]["mujoco"].get("peaking_onset")
            text += f"; with noise and latency: {'none' if o is None else f'{o:.2f} s'}"
    return text, seen


def _per_scenario(runs: dict[str, _Run], mode: str, names: tuple[str, ...],
                  cell: Callable[[_Run, dict[str, Any]], tuple[str, bool]]) -> tuple[str, bool]:
    """``cell(run, mode summary)`` → (text, holds) for each scenario; holds if all hold."""
    cells, ok = [], True
    for n in names:
        r = runs.get(n)
        if r is None or mode not in r.summary["modes"]:
            return "not run", False
        text, holds = cell(r, r.summary["modes"][mode])
        ok &= holds
        cells.append(f"{n.removeprefix('paper-')}: {text}")
    return "; ".join(cells), ok


def _no_peaking(runs: dict[str, _Run], mode: str, names: tuple[str, ...]) -> tuple[str, bool]:
    def cell(r: _Run, m: dict[str, Any]) -> tuple[str, bool]:
        onset = m.get("peaking_onset")
        return (f"onset {'none' if onset is None else onset}, "
                f"max rate {_fmt(m.get('max_oscillator_rate'))} rad/s",
                onset is None and m["status"] == "ok")

    return _per_scenario(runs, mode, names, cell)


def _error_bound(runs: dict[str, _Run], mode: str, names: tuple[str, ...]) -> tuple[str, bool]:
    def cell(r: _Run, m: dict[str, Any]) -> tuple[str, bool]:
        xe = float(np.linalg.norm(m["final_chained_error"]))
        return (f"‖Xe‖ {xe:.3g}, position {m['final_position_error']:.3g} m",
                xe <= r.summary["controller"]["delta"])

    return _per_scenario(runs, mode, names, cell)


def _v_not_vr(runs: dict[str, _Run], mode: str) -> tuple[str, bool]:
    out, holds = [], True
    for n, expect_offset in (("paper-fig4-circle-practical", True),
                             ("paper-fig2-circle-kexp", False)):
        r = runs.get(n)
        if r is None or mode not in r.series:
            return "not run", False
        ts = r.series[mode]
        last = ts["t"] >= ts["t"][-1] - 5.0
        gap = float(np.mean(np.abs(ts["v"][last] - ts["vr"][last])))
        holds &= (gap > 0.01) if expect_offset else True
        out.append(f"{n.removeprefix('paper-')}: mean \\|v − vr\\| {gap:.3g} m/s")
    return "; ".join(out), holds


@dataclass(frozen=True)
class Claim:
    claim: str
    source: str
    criterion: str
    check: Callable[[dict[str, _Run], dict[str, _Run], str], tuple[str, bool]]


EXP = ("paper-line-exp", "paper-circle-exp", "paper-point-exp")
KEXP = ("paper-fig1-line-kexp", "paper-fig2-circle-kexp", "paper-point-kexp")
PRACTICAL = ("paper-fig3-line-practical", "paper-fig4-circle-practical",
             "paper-point-practical")

CLAIMS = (
    Claim("Exponential convergence of the universal exponential regulator", "§2.1",
          f"status ok, and V decays at least at the guaranteed rate: its fitted exponential "
          f"rate after the settle time (and after wheel saturation) ≥ {1 - RATE_RTOL:.2f} × "
          f"2 k1 = {0.4 * (1 - RATE_RTOL):.2f} /s; final position error shown",
          lambda r, p, m: _exp_convergence(r, m, EXP)),
    Claim("K-exponential stability (line, circle, point)", "Theorem 1, Figs. 1–2",
          "as above",
          lambda r, p, m: _exp_convergence(r, m, KEXP)),
    Claim("Severe peaking at about 27 s on the circle", "Fig. 2",
          "a peaking onset is detected (30 s, and the 90 s peaking study)",
          lambda r, p, m: _peaking_fig2(r, p, m)),
    Claim("No peaking under the practical controller", "Theorem 2, Figs. 3–4",
          "no peaking onset and status ok",
          lambda r, p, m: _no_peaking(r, m, PRACTICAL)),
    Claim("Error bound δ = 0.1 under the practical controller", "Theorem 2",
          "final ‖Xe‖ (chained coordinates) ≤ δ",
          lambda r, p, m: _error_bound(r, m, PRACTICAL[:2])),
    Claim("v does not converge to vr on the circle under the practical controller", "§3.3",
          "mean \\|v − vr\\| over the last 5 s > 0.01 m/s (K-exponential shown for contrast)",
          lambda r, p, m: _v_not_vr(r, m)),
)


def _runs(folder: Path | None) -> dict[str, _Run]:
    out: dict[str, _Run] = {}
    if folder is None or not (folder / "runs").is_dir():
        return out
    for d in sorted((folder / "runs").iterdir()):
        r = _load(d)
        if r is not None:
            out[d.name] = r
    return out


def claims_table(paper_dir: Path | str, peaking_dir: Path | str | None = None
                 ) -> list[dict[str, Any]]:
    """One row per claim: ``claim, source, criterion`` and per mode ``(text, holds)``."""
    runs = _runs(Path(paper_dir))
    peaking = _runs(Path(peaking_dir)) if peaking_dir is not None else {}
    rows = []
    for c in CLAIMS:
        row: dict[str, Any] = {"claim": c.claim, "source": c.source, "criterion": c.criterion}
        for mode in MODES:
            row[mode] = c.check(runs, peaking, mode)
        rows.append(row)
    return rows


def claims_markdown(rows: list[dict[str, Any]]) -> str:
    head = ["paper's claim", "where", "mjchain's criterion", *MODES]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in rows:
        cells = [r["claim"], r["source"], r["criterion"]]
        for mode in MODES:
            text, holds = r[mode]
            cells.append(("✅ " if holds else "❌ ") + text)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_claims(paper_dir: Path | str, peaking_dir: Path | str | None, out: Path | str) -> Path:
    out = Path(out)
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(claims_markdown(claims_table(paper_dir, peaking_dir)))
    tmp.replace(out)
    return out

