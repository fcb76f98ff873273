"""The leaderboard's statistics table (``scores.csv``) and its Markdown (``leaderboard.md``),
made from the rows of ``instances.csv`` as read back from the file (docs/leaderboard.md,
"Statistics"): whatever the board says recomputes from that file alone.

One row of ``scores.csv`` per robot × mode × task × controller: ``n`` runs, the success rate
with its Wilson 95 % interval (`mjchain.stats.wilson`), the mean score with its 95 % bootstrap
interval over the instances (`mjchain.stats.bootstrap_mean`, seed `BOOTSTRAP_SEED`), the rank
among the controllers of that robot, mode and task (`mjchain.stats.ranks`: paired Wilcoxon
over the same instances at 5 %), and the median, 5 % and 95 % of each `SPREAD_FIGURES` figure
(of |final_heading_error|). Rows with task ``all`` are a controller's overall score: the mean
of its task scores, its interval by the stratified bootstrap
(`mjchain.stats.bootstrap_mean_of_means`, the tasks in order), its success rate over all its
runs, its rank by the paired test over every (task, instance).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from typing import Any

from ..stats import (
    bootstrap_mean,
    bootstrap_mean_of_means,
    paired_p,
    ranks,
    spread,
    wilson,
)

__all__ = ["ALL", "SCORE_COLUMNS", "SPREAD_FIGURES", "score_rows", "scores_markdown"]

ALL = "all"  # the task of a controller's overall row
SPREAD_FIGURES = (
    "final_position_error",
    "final_heading_error",  # of its absolute value
    "rms_position_error",
    "over_limit_ticks",
    "max_speed",
    "control_effort",
)
SCORE_COLUMNS = (
    "robot",
    "mode",
    "task",
    "controller",
    "n",
    "success_rate",
    "success_lo",
    "success_hi",
    "score_mean",
    "score_lo",
    "score_hi",
    "rank",
    *(f"{f}_{q}" for f in SPREAD_FIGURES for q in ("median", "p05", "p95")),
)


def _float(v: Any) -> float | None:
    if v is None or v == "":
        return None
    return float(v)


def _order(values: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(values))


def score_rows(rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """The rows of ``scores.csv`` from the rows of ``instances.csv`` (strings, as read), in
    the order their robots, modes, tasks and controllers first appear."""
    out: list[dict[str, Any]] = []
    for robot in _order(r["robot"] for r in rows):
        mine = [r for r in rows if r["robot"] == robot]
        for mode in _order(r["mode"] for r in mine):
            cell = [r for r in mine if r["mode"] == mode]
            tasks = _order(r["task"] for r in cell)
            controllers = _order(r["controller"] for r in cell)
            scores: dict[tuple[str, str], dict[int, float]] = {}
            for r in cell:
                key = (r["task"], r["controller"])
                scores.setdefault(key, {})[int(r["instance"])] = float(r["score"])
            for task in tasks:
                of = [c for c in controllers if (task, c) in scores]
                rank = _ranks({c: scores[task, c] for c in of})
                for c in of:
                    runs = [r for r in cell if r["task"] == task and r["controller"] == c]
                    values = list(scores[task, c].values())
                    out.append(
                        {
                            "robot": robot,
                            "mode": mode,
                            "task": task,
                            "controller": c,
                            **_rates(runs, values, bootstrap_mean(values)),
                            "rank": rank[c],
                            **_spreads(runs),
                        }
                    )
            out += _overall(robot, mode, cell, tasks, controllers, scores)
    return out


def _rates(runs, values: list[float], interval: tuple[float, float]) -> dict[str, Any]:
    n = len(runs)
    k = sum(1 for r in runs if r["success"] == "true")
    lo, hi = wilson(k, n)
    return {
        "n": n,
        "success_rate": k / n if n else math.nan,
        "success_lo": lo,
        "success_hi": hi,
        "score_mean": sum(values) / len(values) if values else math.nan,
        "score_lo": interval[0],
        "score_hi": interval[1],
    }


def _spreads(runs) -> dict[str, float]:
    out = {}
    for f in SPREAD_FIGURES:
        vals = [_float(r.get(f)) for r in runs]
        if f == "final_heading_error":
            vals = [None if v is None else abs(v) for v in vals]
        med, p05, p95 = spread(vals)
        out.update({f"{f}_median": med, f"{f}_p05": p05, f"{f}_p95": p95})
    return out


def _ranks(scores: dict[str, dict[int, float]]) -> dict[str, int]:
    """Ranks of controllers by their mean score, two tied unless the Wilcoxon test over their
    common instances separates them at 5 %."""
    means = {c: sum(s.values()) / len(s) for c, s in scores.items() if s}

    def p(a: str, b: str) -> float:
        common = sorted(set(scores[a]) & set(scores[b]))
        return paired_p([scores[a][i] for i in common], [scores[b][i] for i in common])

    return ranks(means, p)


def _overall(robot, mode, cell, tasks, controllers, scores) -> list[dict[str, Any]]:
    pairs: dict[str, dict[tuple[str, int], float]] = {}
    rows = []
    for c in controllers:
        mine = [t for t in tasks if (t, c) in scores]
        pairs[c] = {(t, i): s for t in mine for i, s in scores[t, c].items()}
        groups = [list(scores[t, c].values()) for t in mine]
        runs = [r for r in cell if r["controller"] == c]
        row = {"robot": robot, "mode": mode, "task": ALL, "controller": c}
        row.update(_rates(runs, [], bootstrap_mean_of_means(groups)))
        row["score_mean"] = sum(sum(g) / len(g) for g in groups) / len(groups)
        row.update({f"{f}_{q}": None for f in SPREAD_FIGURES for q in ("median", "p05", "p95")})
        rows.append(row)
    means = {r["controller"]: r["score_mean"] for r in rows}

    def p(a: str, b: str) -> float:
        common = sorted(set(pairs[a]) & set(pairs[b]))
        return paired_p([pairs[a][k] for k in common], [pairs[b][k] for k in common])

    rank = ranks(means, p)
    for r in rows:
        r["rank"] = rank[r["controller"]]
    return rows


# --------------------------------------------------------------------------- Markdown


def _pct(v: float) -> str:
    return "—" if v is None or math.isnan(v) else f"{100 * v:.0f}"


def _num(v: float | None) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"


def _spread_cell(r: dict[str, Any], f: str) -> str:
    med = r[f"{f}_median"]
    if med is None or math.isnan(med):
        return "—"
    return f"{_num(med)} ({_num(r[f'{f}_p05'])}–{_num(r[f'{f}_p95'])})"


def scores_markdown(
    scores: Sequence[dict[str, Any]], legend: str, descriptions: dict[str, str]
) -> str:
    """``leaderboard.md``: ``legend``, then per robot and mode the overall table and one table
    per task (controllers by rank, then mean score)."""
    lines = ["# Leaderboard", "", legend, ""]
    robots = _order(r["robot"] for r in scores)
    for robot in robots:
        for mode in _order(r["mode"] for r in scores if r["robot"] == robot):
            cell = [r for r in scores if r["robot"] == robot and r["mode"] == mode]
            lines += [f"## {robot}: {mode}" if len(robots) > 1 else f"## {mode}", ""]
            lines += ["### overall (the mean of the task scores)", ""]
            lines += ["| controller | rank | score [95 % CI] | success % [95 % CI] | runs |"]
            lines += ["| --- | ---: | ---: | ---: | ---: |"]
            for r in _ranked([r for r in cell if r["task"] == ALL]):
                lines.append(
                    f"| {r['controller']} | {r['rank']} | {_interval(r, 'score')} | "
                    f"{_pct_interval(r)} | {r['n']} |"
                )
            lines.append("")
            for task in _order(r["task"] for r in cell if r["task"] != ALL):
                lines += [f"### {task}: {descriptions.get(task, task)}", ""]
                lines.append(
                    "| controller | rank | score [95 % CI] | success % [95 % CI] | final error "
                    "(m) | final \\|heading error\\| (rad) | RMS error (m) | over-limit ticks |"
                )
                lines.append("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
                for r in _ranked([r for r in cell if r["task"] == task]):
                    figs = " | ".join(
                        _spread_cell(r, f)
                        for f in (
                            "final_position_error",
                            "final_heading_error",
                            "rms_position_error",
                            "over_limit_ticks",
                        )
                    )
                    lines.append(
                        f"| {r['controller']} | {r['rank']} | {_interval(r, 'score')} | "
                        f"{_pct_interval(r)} | {figs} |"
                    )
                lines.append("")
    return "\n".join(lines)


def _ranked(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(rows, key=lambda r: (r["rank"], -r["score_mean"]))


def _interval(r: dict[str, Any], what: str) -> str:
    return f"{r[f'{what}_mean']:.3f} [{r[f'{what}_lo']:.3f}, {r[f'{what}_hi']:.3f}]"


def _pct_interval(r: dict[str, Any]) -> str:
    return f"{_pct(r['success_rate'])} [{_pct(r['success_lo'])}, {_pct(r['success_hi'])}]"


def csv_text(columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> str:
    """``rows`` as CSV text (`mjchain.outputs.csv_cell`: floats at full precision)."""
    from ..outputs import csv_cell

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: csv_cell(r.get(k)) for k in columns})
    return buf.getvalue()
