"""Scenario suites: many scenarios, headless, in parallel worker processes.

``run_suite`` runs every scenario of the given files/folders (each in its own run folder
``DIR/runs/<name>/`` with ``summary.json``, ``run.mcap`` and ``figure.png``) and writes
``DIR/summary.csv`` and ``DIR/summary.md``: one row per scenario × mode. One failing scenario
does not stop the others. Rows are in input order whatever order the workers finish in, so a
parallel suite writes the same tables as a serial one.

SIGINT or SIGTERM stops a suite: scenarios not started are not started, running ones stop at
once (their modes end ``interrupted``; each worker completes its run folder, finalized MCAP
included, through `mjchain.signals.InterruptGate`), and the tables are written with every unfinished
row ``interrupted``. ``resume=True`` keeps the run folders that are complete (`is_complete`) and
runs only the rest; the tables then cover all. The pool, the signal path, the progress display
and the resume rule are those of every orchestration (`mjchain.jobs`), a sweep's too.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import MSG_ARGUMENT, ArgumentError, check_int, check_modules, check_path
from .jobs import Progress, describe_error, keeps, not_run, run_pool, stopping
from .jobs import stop_requested as _stop_requested
from .outputs import md_cell, output_lock, write_atomic, write_csv, write_json
from .scenario import MODE_NAMES, Scenario, find_scenarios, load_scenario
from .summary import flat_figures
from .yamlsafe import MSG_FIELD, ScenarioError

__all__ = ["SUITE_COLUMNS", "SuiteResult", "is_complete", "plan_suite", "run_suite"]

RUNS = "runs"  # DIR/runs/<name>/: one run folder per scenario
FIGURE = "figure.png"
MSG_INTERRUPTED = "interrupted before it finished (rerun with --resume)"
FIGURE_ERROR = "figure_error"  # in a worker's returned summary only (never in summary.json)

SUITE_COLUMNS = (
    "scenario",
    "controller",
    "reference",
    "mode",
    "status",
    "end_time",
    "final_position_error",
    "final_heading_error",
    "peaking_onset",
    "max_control_deviation",
    "max_oscillator_rate",
    "saturated_ticks",
    "rms_position_error",  # the figures every run gets
    "max_speed",
    "max_turn_rate",
    "control_effort",
    "vs_sampled_position_max",
    "vs_ideal_position_max",
    "wall_time",
    "run_dir",
    "message",
)


@dataclass
class ScenarioOutcome:
    """One scenario's outcome in a suite: its summary, or the error that stopped it.

    ``scenario`` and ``modes`` are set for a scenario that loaded (what was to run);
    ``kept`` marks a complete run folder a resumed suite did not run again.
    """

    file: str
    name: str
    summary: dict[str, Any] | None = None
    error: str | None = None
    wall_time: float = 0.0
    scenario: Scenario | None = None
    modes: tuple[str, ...] = ()
    kept: bool = False
    figure_error: str | None = None  # the run finished (its rows stand), its figure did not

    @property
    def interrupted(self) -> bool:
        """Loaded, no error, and not finished: not run, or a mode left ``interrupted``."""
        if self.error is not None or self.scenario is None:
            return False
        if self.summary is None:
            return True
        ran = self.summary["modes"]
        return any(m not in ran or ran[m]["status"] == "interrupted" for m in self.modes)


@dataclass
class SuiteResult:
    outcomes: list[ScenarioOutcome] = field(default_factory=list)
    interrupted: bool = False

    @property
    def failed(self) -> list[ScenarioOutcome]:
        return [o for o in self.outcomes if o.error is not None]

    @property
    def figure_failed(self) -> list[ScenarioOutcome]:
        """Scenarios that ran but whose figure could not be drawn (their rows are kept)."""
        return [o for o in self.outcomes if o.figure_error is not None]

    @property
    def unfinished(self) -> list[ScenarioOutcome]:
        """Scenarios an interruption left unfinished (`ScenarioOutcome.interrupted`)."""
        return [o for o in self.outcomes if o.interrupted]

    def rows(self, out_dir: Path) -> list[dict[str, Any]]:
        rows = []
        for o in self.outcomes:
            if o.error is not None or (o.summary is None and o.scenario is None):
                rows.append(
                    {"scenario": o.name, "status": "error", "message": o.error, "run_dir": ""}
                )
                continue
            s = o.summary
            if s is None:  # never started
                sc = o.scenario
                s = {
                    "scenario": {"name": sc.name},
                    "controller": {"kind": sc.spec.controller.kind},
                    "reference": {"kind": sc.spec.reference.kind},
                    "modes": {},
                }
            modes = dict(s["modes"])
            for mode in o.modes:  # modes an interruption kept from running
                if mode not in modes:
                    modes[mode] = not_run()
            for mode, m in modes.items():
                cmp = s.get("comparison", {})
                row = {
                    "scenario": s["scenario"]["name"],
                    "controller": s["controller"]["kind"],
                    "reference": s["reference"]["kind"],
                    "mode": mode,
                    "status": m["status"],
                    "end_time": m["end_time"],
                    **flat_figures(m),  # (the csv keeps `SUITE_COLUMNS` of them)
                    "wall_time": m.get("wall_time"),
                    "run_dir": str(Path(RUNS) / s["scenario"]["name"]) if o.summary else "",
                    "message": m.get("message", ""),
                }
                if mode == "mujoco":
                    row["vs_sampled_position_max"] = cmp.get("mujoco_vs_sampled", {}).get(
                        "position_max"
                    )
                    row["vs_ideal_position_max"] = cmp.get("mujoco_vs_ideal", {}).get(
                        "position_max"
                    )
                elif mode == "sampled":
                    row["vs_ideal_position_max"] = cmp.get("sampled_vs_ideal", {}).get(
                        "position_max"
                    )
                rows.append(row)
        return rows


# --------------------------------------------------------------------------- one run


def _run_one(
    file: str,
    out_dir: str,
    modes: tuple[str, ...] | None,
    plot: bool,
    allow_import: tuple[str, ...] = (),
) -> dict[str, Any] | None:
    """Run one scenario file into ``out_dir`` (replacing it), plot, return its summary (in a
    worker process, or in the suite's own).

    None: a stop (`mjchain.jobs.stop_requested`) before it started (nothing written). A stop
    while it runs ends it ``interrupted`` (its run folder complete, no figure).
    """
    from .runner import execute

    if _stop_requested():
        return None
    scenario = load_scenario(file, allow_import).bind()
    run = execute(
        scenario,
        modes or scenario.modes,
        Path(out_dir),
        force=True,
        should_stop=_stop_requested,
    )
    summary = run.summary
    if plot and not run.interrupted:
        from .plots import plot_run, save_run_figure, title_for

        a = scenario.spec.analysis
        try:
            fig = plot_run(
                run.modes,
                title=title_for(summary),
                settle_time=a.settle_time,
                peak_threshold=a.peak_threshold,
                rate_threshold=a.rate_threshold,
            )
            save_run_figure(fig, Path(out_dir) / FIGURE)
        except Exception as exc:  # the run folder is complete: its modes' statuses stand
            return {**summary, FIGURE_ERROR: describe_error(exc)}
    return summary


def _status_of(summary: dict[str, Any]) -> str:
    return ", ".join(f"{m} {v['status']}" for m, v in summary["modes"].items())


# --------------------------------------------------------------------------- planning


def is_complete(
    run_dir: Path, scenario: Scenario, modes: tuple[str, ...], plot: bool
) -> dict[str, Any] | None:
    """The summary of ``run_dir`` if it is a complete run of ``scenario`` in ``modes``.

    Complete (the resume rule, `mjchain.jobs.keeps`): ``summary.json`` reads, is of this
    version's format (`SUMMARY_FORMAT`: the figures' definitions), names the same scenario text
    (its SHA-256), holds exactly ``modes``, each finished (`mjchain.jobs.FINISHED`); the log
    ``run.mcap`` is there, and so is the figure when ``plot``. Anything else (None) is run
    again by a resumed suite.
    """
    from .log import LOG_NAME
    from .summary import SUMMARY_FORMAT

    try:
        summary = json.loads((run_dir / "summary.json").read_text())
        ran = summary["modes"]
        on_disk = {"format": summary.get("format"), "sha256": summary["scenario"]["sha256"]}
        identity = {"format": SUMMARY_FORMAT, "sha256": scenario.sha256}
        if list(ran) != list(modes) or not keeps(
            on_disk, identity, (m["status"] for m in ran.values())
        ):
            return None
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not (run_dir / LOG_NAME).is_file() or (plot and not (run_dir / FIGURE).is_file()):
        return None
    return summary


def plan_suite(
    paths: list[Path | str],
    modes: tuple[str, ...] | None = None,
    allow_import: tuple[str, ...] = (),
) -> list[ScenarioOutcome]:
    """Load every scenario under ``paths``: one outcome each, in input order.

    A file that does not load, or whose name another file of the suite already has, gets its
    ``error``; the others their ``scenario`` (bound for the run: `Scenario.bind` with
    ``allow_import``) and the ``modes`` to run (``modes`` or the scenario's own), checked for
    what they need (`Scenario.check_mujoco`).
    """
    outcomes: list[ScenarioOutcome] = []
    seen: dict[str, str] = {}
    for f in find_scenarios(list(paths)):
        try:
            s = load_scenario(f, allow_import).bind()
            todo = tuple(modes) if modes else s.modes
            s.check_mujoco(todo)
        except ScenarioError as exc:
            outcomes.append(ScenarioOutcome(str(f), Path(f).stem, error=str(exc)))
            continue
        if s.name in seen:
            outcomes.append(
                ScenarioOutcome(
                    str(f),
                    s.name,
                    error=MSG_FIELD.format(
                        file=f,
                        field="name",
                        where="",
                        expected="a name unique in the suite",
                        got=f"'{s.name}' (also in {seen[s.name]})",
                    ),
                )
            )
            continue
        seen[s.name] = str(f)
        outcomes.append(ScenarioOutcome(str(f), s.name, scenario=s, modes=todo))
    return outcomes


def prepare_suite_dir(out_dir: Path) -> None:
    """Create ``out_dir/runs/`` and check it can be written (`OutputError` if not)."""
    from .runner import OutputError

    runs = out_dir / RUNS
    try:
        if out_dir.exists() and not out_dir.is_dir():
            raise OutputError(f"{out_dir}: expected a folder, got a file")
        runs.mkdir(parents=True, exist_ok=True)
        probe = runs / f".probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"{out_dir}: cannot be written: {exc.strerror or exc}") from None
    # the run folders a killed suite was building: no process writes them (the folder is
    # locked by this one), and a resumed suite runs their scenarios again
    for stale in runs.glob(".*.tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)


# --------------------------------------------------------------------------- the suite


def run_suite(
    paths: list[Path | str],
    out_dir: Path | str,
    *,
    jobs: int | None = None,
    modes: tuple[str, ...] | None = None,
    plot: bool = True,
    progress: bool = True,
    resume: bool = False,
    strict: bool = False,
    allow_import: Iterable[str] = (),
) -> SuiteResult:
    """Run every scenario under ``paths`` into ``out_dir`` with ``jobs`` worker processes.

    ``jobs`` defaults to the number of cores; ``jobs=1`` runs in this process. Scenario files
    that do not load, duplicate scenario names and runs that raise are reported as errors (the
    others complete); with ``strict`` a file that does not load raises `ScenarioError` (every
    such message, one per line) before anything is written. ``resume`` keeps complete run
    folders (`is_complete`). SIGINT/SIGTERM stop the suite (see the module docstring):
    ``SuiteResult.interrupted`` is then True and the tables are still written. An output folder
    that cannot be written raises `mjchain.runner.OutputError`. ``allow_import``: the modules
    whose controllers the runs may import beyond the rule of docs/controllers.md.
    """
    out_dir = check_path("out_dir", out_dir)
    if isinstance(paths, str | os.PathLike) or not isinstance(paths, list | tuple):
        raise ArgumentError(
            MSG_ARGUMENT.format(name="paths", expected="a list of paths", got=repr(paths))
        )
    for p in paths:
        check_path("paths", p)
    if jobs is not None:
        check_int("jobs", jobs, minimum=1)
    if modes is not None and (
        isinstance(modes, str) or not all(m in MODE_NAMES for m in modes) or not modes
    ):
        raise ArgumentError(
            MSG_ARGUMENT.format(
                name="modes", expected=f"a tuple of {', '.join(MODE_NAMES)}", got=repr(modes)
            )
        )
    allowed = check_modules("allow_import", allow_import)
    with output_lock(out_dir):
        return _run_suite(paths, out_dir, jobs, modes, plot, progress, resume, strict, allowed)


def _run_suite(
    paths, out_dir: Path, jobs, modes, plot, progress, resume, strict, allowed
) -> SuiteResult:
    """`run_suite`, its output folder locked."""
    outcomes = plan_suite(paths, modes, allowed)
    if strict and any(o.error for o in outcomes):
        raise ScenarioError("\n".join(o.error for o in outcomes if o.error))
    prepare_suite_dir(out_dir)
    result = SuiteResult(outcomes)
    todo: list[int] = []
    for i, o in enumerate(outcomes):
        if o.scenario is None:
            continue
        kept = is_complete(out_dir / RUNS / o.name, o.scenario, o.modes, plot) if resume else None
        if kept is not None:
            o.summary, o.kept = kept, True
        else:
            todo.append(i)
    bar = Progress(len(todo), "runs") if progress else None
    if bar and resume:
        bar.note(f"resuming: {len(outcomes) - len(todo)} complete run(s) kept, {len(todo)} to run")

    def finish(i: int, summary, error, wall: float) -> None:
        o = outcomes[i]
        if summary is not None and FIGURE_ERROR in summary:
            summary = dict(summary)
            o.figure_error = summary.pop(FIGURE_ERROR)
        o.summary, o.wall_time = summary, wall
        o.error = describe_error(error) if error is not None else None
        if bar:  # one failing scenario does not stop the others
            status = (
                _status_of(summary)
                if summary
                else f"error: {o.error}"
                if error
                else "interrupted (not started)"
            )
            bar.advance(label=f"{o.name}: {status}")

    calls = []
    for i in todo:
        o = outcomes[i]
        args = (str(o.scenario.path), str(out_dir / RUNS / o.name), o.modes, plot, allowed)
        calls.append((i, _run_one, args))
    warm = ("mjchain.plots", "matplotlib.backends.backend_agg") if plot else ()
    jobs = jobs or os.cpu_count() or 1
    with stopping() as stop:
        run_pool(calls, finish, jobs=jobs, stop=stop, warm=warm, progress=bar)
    result.interrupted = stop.received is not None or bool(result.unfinished)
    write_tables(result, out_dir)
    from .runner import versions

    write_json(out_dir / "versions.json", versions())
    return result


def write_tables(result: SuiteResult, out_dir: Path) -> None:
    """``summary.csv`` (full precision) and ``summary.md`` (rounded) for the suite."""
    rows = result.rows(out_dir)
    write_csv(out_dir / "summary.csv", SUITE_COLUMNS, rows)
    write_atomic(out_dir / "summary.md", markdown_table(rows))


MD_COLUMNS = (
    ("scenario", "scenario"),
    ("mode", "mode"),
    ("status", "status"),
    ("final_position_error", "pos. error (m)"),
    ("final_heading_error", "heading error (rad)"),
    ("peaking_onset", "peaking onset (s)"),
    ("max_control_deviation", "max abs(u − ur)"),
    ("rms_position_error", "RMS error (m)"),
    ("control_effort", "effort (m²/s)"),  # ∫ (v² + (ω b/2)²) dt
    ("vs_sampled_position_max", "max dev. vs sampled (m)"),
    ("vs_ideal_position_max", "max dev. vs ideal (m)"),
    ("wall_time", "wall (s)"),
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
            if key == "peaking_onset" and v is None and r.get("end_time") is not None:
                cells.append("none")
            elif key == "wall_time" and isinstance(v, float):
                cells.append(f"{v:.2f}")
            else:
                cells.append(md_cell(v))
        body += "| " + " | ".join(cells) + " |\n"
    out = head + body
    if errors:
        out += "\nFailed:\n\n" + "\n".join(errors) + "\n"
    return out
