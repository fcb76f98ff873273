"""Scenario suites: many scenarios, headless, in parallel worker processes.

``run_suite`` runs every scenario of the given files/folders (each in its own run folder
``DIR/runs/<name>/`` with ``summary.json``, ``run.mcap`` and ``figure.png``) and writes
``DIR/summary.csv`` and ``DIR/summary.md``: one row per scenario × mode. One failing scenario
does not stop the others. Rows are in input order whatever order the workers finish in, so a
parallel suite writes the same tables as a serial one.
"""

from __future__ import annotations

import csv
import io
import json
import multiprocessing
import os
import signal
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .scenario import Scenario, ScenarioError, find_scenarios, load_scenario

__all__ = ["SUITE_COLUMNS", "SuiteResult", "run_suite"]

SUITE_COLUMNS = (
    "scenario", "controller", "reference", "mode", "status", "end_time",
    "final_position_error", "final_heading_error", "peaking_onset", "max_control_deviation",
    "max_oscillator_rate", "saturated_ticks", "vs_sampled_position_max", "vs_ideal_position_max",
    "wall_time", "run_dir", "message",
)


@dataclass
class ScenarioOutcome:
    """One scenario's outcome in a suite: its summary, or the error that stopped it."""

    file: str
    name: str
    summary: dict[str, Any] | None = None
    error: str | None = None
    wall_time: float = 0.0


@dataclass
class SuiteResult:
    outcomes: list[ScenarioOutcome] = field(default_factory=list)
    interrupted: bool = False

    @property
    def failed(self) -> list[ScenarioOutcome]:
        return [o for o in self.outcomes if o.error is not None]

    def rows(self, out_dir: Path) -> list[dict[str, Any]]:
        rows = []
        for o in self.outcomes:
            if o.summary is None:
                rows.append({"scenario": o.name, "status": "error", "message": o.error,
                             "run_dir": ""})
                continue
            s = o.summary
            for mode, m in s["modes"].items():
                cmp = s.get("comparison", {})
                row = {
                    "scenario": s["scenario"]["name"],
                    "controller": s["controller"]["kind"],
                    "reference": s["reference"]["kind"],
                    "mode": mode,
                    "status": m["status"],
                    "end_time": m["end_time"],
                    "final_position_error": m.get("final_position_error"),
                    "final_heading_error": m.get("final_heading_error"),
                    "peaking_onset": m.get("peaking_onset"),
                    "max_control_deviation": m.get("max_control_deviation"),
                    "max_oscillator_rate": m.get("max_oscillator_rate"),
                    "saturated_ticks": m.get("saturated_ticks"),
                    "wall_time": m.get("wall_time"),
                    "run_dir": str(Path("runs") / s["scenario"]["name"]),
                    "message": m.get("message", ""),
                }
                if mode == "mujoco":
                    row["vs_sampled_position_max"] = cmp.get("mujoco_vs_sampled", {}).get(
                        "position_max")
                    row["vs_ideal_position_max"] = cmp.get("mujoco_vs_ideal", {}).get(
                        "position_max")
                elif mode == "sampled":
                    row["vs_ideal_position_max"] = cmp.get("sampled_vs_ideal", {}).get(
                        "position_max")
                rows.append(row)
        return rows


def _run_one(file: str, out_dir: str, modes: tuple[str, ...] | None, plot: bool
             ) -> dict[str, Any]:
    """Worker: run one scenario file into ``out_dir`` (replacing it), plot, return summary."""
    from .runner import execute

    scenario = load_scenario(file)
    run, summary = execute(scenario, modes or scenario.modes, Path(out_dir), force=True)
    if plot and not run.interrupted:
        from .plots import plot_run, save_run_figure, title_for

        a = scenario.spec.analysis
        fig = plot_run({m: r.series for m, r in run.results.items()}, title=title_for(summary),
                       settle_time=a.settle_time, peak_threshold=a.peak_threshold)
        save_run_figure(fig, Path(out_dir) / "figure.png")
    return summary


def _worker_init() -> None:
    # The parent decides what an interrupt means; workers finish what they are told.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Progress:
    """One line per finished scenario; a live bar on a terminal."""

    def __init__(self, total: int, stream=sys.stderr) -> None:
        self.total, self.done, self.stream = total, 0, stream
        self.tty = getattr(stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()

    def update(self, name: str, status: str) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.t0
        width = 24
        filled = round(width * self.done / max(self.total, 1))
        bar = "#" * filled + "." * (width - filled)
        line = f"[{bar}] {self.done}/{self.total} {elapsed:6.1f}s  {name}: {status}"
        self.stream.write(("\r\x1b[2K" if self.tty else "") + line + ("" if self.tty else "\n"))
        if self.tty and self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def _status_of(summary: dict[str, Any]) -> str:
    return ", ".join(f"{m} {v['status']}" for m, v in summary["modes"].items())


def run_suite(
    paths: list[Path | str],
    out_dir: Path | str,
    *,
    jobs: int | None = None,
    modes: tuple[str, ...] | None = None,
    plot: bool = True,
    progress: bool = True,
) -> SuiteResult:
    """Run every scenario under ``paths`` into ``out_dir`` with ``jobs`` worker processes.

    ``jobs`` defaults to the number of cores; ``jobs=1`` runs in this process. Scenario files
    that do not load, duplicate scenario names and runs that raise are reported as errors (the
    others complete).
    """
    out_dir = Path(out_dir)
    files = find_scenarios(list(paths))
    outcomes: list[ScenarioOutcome] = []
    todo: list[tuple[int, Scenario]] = []
    seen: dict[str, str] = {}
    for f in files:
        try:
            s = load_scenario(f)
        except ScenarioError as exc:
            outcomes.append(ScenarioOutcome(str(f), Path(f).stem, error=str(exc)))
            continue
        if s.name in seen:
            outcomes.append(ScenarioOutcome(
                str(f), s.name,
                error=f"{f}: name: expected a name unique in the suite, got '{s.name}' "
                f"(also in {seen[s.name]})"))
            continue
        seen[s.name] = str(f)
        outcomes.append(ScenarioOutcome(str(f), s.name))
        todo.append((len(outcomes) - 1, s))

    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    bar = _Progress(len(todo)) if progress else None
    result = SuiteResult(outcomes)

    def finish(i: int, summary=None, error=None, wall=0.0) -> None:
        o = outcomes[i]
        o.summary, o.error, o.wall_time = summary, error, wall
        if bar:
            bar.update(o.name, _status_of(summary) if summary else f"error: {error}")

    jobs = jobs or os.cpu_count() or 1
    if jobs == 1:
        for i, s in todo:
            t0 = time.perf_counter()
            try:
                summary = _run_one(str(s.path), str(out_dir / "runs" / s.name), modes, plot)
                finish(i, summary=summary, wall=time.perf_counter() - t0)
            except Exception as exc:  # one failing scenario does not stop the others
                finish(i, error=_describe_error(exc))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx,
                                 initializer=_worker_init) as pool:
            futures: dict[Future, tuple[int, float]] = {}
            for i, s in todo:
                fut = pool.submit(_run_one, str(s.path), str(out_dir / "runs" / s.name),
                                  modes, plot)
                futures[fut] = (i, time.perf_counter())
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    i, t0 = futures[fut]
                    try:
                        finish(i, summary=fut.result(), wall=time.perf_counter() - t0)
                    except Exception as exc:
                        finish(i, error=_describe_error(exc))
    write_tables(result, out_dir)
    from .runner import versions

    _atomic_write(out_dir / "versions.json", json.dumps(versions(), indent=2) + "\n")
    return result


def _describe_error(exc: BaseException) -> str:
    if isinstance(exc, ScenarioError):
        return str(exc)
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" ({last[0].filename}:{last[0].lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_tables(result: SuiteResult, out_dir: Path) -> None:
    """``summary.csv`` (full precision) and ``summary.md`` (rounded) for the suite."""
    rows = result.rows(out_dir)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUITE_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in SUITE_COLUMNS})
    _atomic_write(out_dir / "summary.csv", buf.getvalue())
    _atomic_write(out_dir / "summary.md", markdown_table(rows))


MD_COLUMNS = (
    ("scenario", "scenario"), ("mode", "mode"), ("status", "status"),
    ("final_position_error", "pos. error (m)"), ("final_heading_error", "heading error (rad)"),
    ("peaking_onset", "peaking onset (s)"), ("max_control_deviation", "max abs(u − ur)"),
    ("vs_sampled_position_max", "max dev. vs sampled (m)"),
    ("vs_ideal_position_max", "max dev. vs ideal (m)"), ("wall_time", "wall (s)"),
)


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The suite's rows as a Markdown table (errors listed below it)."""
    head = "| " + " | ".join(h for _, h in MD_COLUMNS) + " |\n"
    head += "|" + "|".join(" --- " for _ in MD_COLUMNS) + "|\n"
    body = ""
    errors = []
    for r in rows:
        if r["status"] == "error":
            errors.append(f"- `{r['scenario']}`: {r['message']}")
        cells = []
        for key, _ in MD_COLUMNS:
            v = r.get(key)
            if key == "peaking_onset" and v is None and r["status"] != "error":
                cells.append("none")
            elif key == "wall_time" and isinstance(v, float):
                cells.append(f"{v:.2f}")
            else:
                cells.append(_cell(v).replace("|", "\\|"))
        body += "| " + " | ".join(cells) + " |\n"
    out = head + body
    if errors:
        out += "\nFailed:\n\n" + "\n".join(errors) + "\n"
    return out


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)
