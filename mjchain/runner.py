"""Run a scenario in its modes, build the summary, and write the run folder.

A run folder ``DIR/`` holds ``summary.json`` (and, with the logger, ``run.mcap``). It is written
under a temporary name and renamed into place when complete, so a folder that exists is a
finished one; an existing folder is replaced only with ``force``.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import __version__
from .leaderboard import run_figures, scenario_extras  # issue 14
from .log import LOG_NAME, InterruptGate, RunLogWriter
from .log_process import LogProcess, open_log
from .metrics import DIVERGE_FACTOR, compare_series, initial_error, mode_metrics, runaway
from .modes import STREAMING_MODES, get_mode
from .result import ModeResult, TimeSeries, channel_dtype, empty_series, series_of
from .scenario import Scenario

__all__ = [
    "ModeStream",
    "OutputError",
    "RunResult",
    "bound_runaway",
    "default_out_dir",
    "execute",
    "run_scenario",
    "versions",
]

PROJECT_ROOT = Path(__file__).resolve().parent.parent


# The summary's layout and the definitions of its figures; a resumed suite re-runs runs of
# another format. 2: peaking onset by the oscillator rate, V's decay rate, final |v − vr|.
# 3 (issue 14): rms error, max speed and turn rate, control effort, over-limit ticks,
# switches, disturbances.
SUMMARY_FORMAT = 3


class OutputError(Exception):
    """The output folder cannot be used (exists without --force, or cannot be written)."""

    exit_code = 2


RECORDED = ("numpy", "scipy", "mujoco", "mcap", "matplotlib", "pydantic", "pyyaml")


def versions() -> dict[str, str]:
    """Exact versions of mjchain, Python and every runtime dependency (recorded with every
    result; the lock, constraints.txt, pins the same)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"mjchain": __version__, "python": sys.version.split()[0]}
    for lib in RECORDED:
        try:
            out[lib] = version(lib)
        except PackageNotFoundError:  # pragma: no cover - all are hard dependencies
            out[lib] = "not installed"
    return out


@dataclass
class RunResult:
    """A scenario's results, one `ModeResult` per mode that ran."""

    scenario: Scenario
    results: dict[str, ModeResult] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The content of ``summary.json``."""
        return build_summary(self.scenario, self.results)

    @property
    def interrupted(self) -> bool:
        return any(r.status == "interrupted" for r in self.results.values())


def controller_summary(scenario: Scenario) -> dict[str, Any]:
    spec = scenario.spec.controller.model_dump(exclude_none=True)
    if hasattr(scenario.controller, "gains"):  # issue 14: a baseline has no K
        spec["K"] = scenario.controller.gains.K
    return spec


def build_summary(scenario: Scenario, results: dict[str, ModeResult]) -> dict[str, Any]:
    """Summary of a run from its scenario and mode results (shared by run and compare)."""
    a = scenario.spec.analysis
    modes: dict[str, Any] = {}
    for name, r in results.items():
        entry: dict[str, Any] = {"status": r.status, "end_time": r.end_time}
        if r.message:
            entry["message"] = r.message
        entry.update(mode_metrics(r.series, a.settle_time, a.peak_threshold, a.rate_threshold))
        entry.update(run_figures(scenario, r))  # issue 14: motion, switches, disturbances
        entry.update({k: v for k, v in r.info.items() if k in _SUMMARY_INFO})
        entry["wall_time"] = r.wall_time
        entry["info"] = {k: v for k, v in r.info.items() if k not in _SUMMARY_INFO}
        modes[name] = entry
    out: dict[str, Any] = {
        "format": SUMMARY_FORMAT,
        "scenario": {
            "name": scenario.name,
            "file": str(scenario.path) if scenario.path is not None else None,
            "sha256": scenario.sha256,
            "duration": scenario.spec.duration,
            "control_rate": scenario.spec.control_rate,
        },
        "controller": controller_summary(scenario),
        "reference": scenario.spec.reference.model_dump(),
        "seed": scenario.spec.seed,
        "analysis": a.model_dump(),
        "warnings": list(scenario.warnings),
        "modes": modes,
    }
    out.update(scenario_extras(scenario))  # issue 14: disturbances, benchmark cell
    comparison = {}
    for other in ("sampled", "ideal"):
        if "mujoco" in results and other in results:
            comparison[f"mujoco_vs_{other}"] = compare_series(
                results["mujoco"].series, results[other].series
            )
    if "sampled" in results and "ideal" in results:
        comparison["sampled_vs_ideal"] = compare_series(
            results["sampled"].series, results["ideal"].series
        )
    out["comparison"] = comparison
    return out


_SUMMARY_INFO = ("saturated_ticks",)


def bound_runaway(scenario: Scenario, result: ModeResult) -> ModeResult:
    """``result`` ended at its first runaway tick, if it has one (`mjchain.metrics.runaway`).

    A position error above ``max(10 × initial error, analysis.diverge_error)`` means the run
    ran away: the result becomes ``diverged`` at that tick, its series ends there (the tick
    included) and ``message`` says when and by how much. Other results come back unchanged.
    """
    d = scenario.spec.analysis.diverge_error
    hit = runaway(result.series, d)
    if hit is None:
        return result
    i, err, bound = hit
    series = TimeSeries({c: v[: i + 1].copy() for c, v in result.series.items()})
    t = float(series["t"][i])
    info = dict(result.info)
    if "saturated" in series and "saturated_ticks" in info:
        info["saturated_ticks"] = int(series["saturated"].sum())
    message = (
        f"runaway: position error {err:.4g} m above max({DIVERGE_FACTOR:g} × initial error, "
        f"analysis.diverge_error {d:g} m) = {bound:.4g} m at t = {t:.6g} s"
    )
    return ModeResult(
        result.mode, "diverged", t, series, info=info, message=message, wall_time=result.wall_time
    )


class ModeStream:
    """The sink a streaming mode hands its recorded blocks to (`mjchain.result.Recorder`).

    Each block is checked for a runaway (`mjchain.metrics.runaway`, against the position error
    of the mode's first tick): the run ends at the first runaway tick, so the mode stops
    simulating past it and the log never holds ticks beyond it; `bound_runaway` then gives
    the result its status and message, as for a mode that is not streamed. If ``log`` is a
    `LogProcess`, the kept rows go on to it, signals deferred while they are handed over
    (``gate``). ``finish(result)`` logs the mode's outcome, or its whole result if nothing was
    sent (a mode that does not stream, or a log written in this process).
    """

    def __init__(
        self,
        scenario: Scenario,
        mode: str,
        log: LogProcess | RunLogWriter | None = None,
        gate: InterruptGate | None = None,
    ) -> None:
        self.mode, self.log, self.gate = mode, log, gate
        self.diverge_error = scenario.spec.analysis.diverge_error
        self.e0: float | None = None
        self.channels: tuple[str, ...] = ()
        self.blocks: list = []
        # blocks go to the log as they come only if a child process writes it: in this
        # process, encoding the whole series at the end costs less (fewer, larger blocks)
        self.streams = isinstance(log, LogProcess)
        self.sent = False

    def __call__(self, channels: tuple[str, ...], table) -> int:
        keep = len(table)
        if keep == 0:
            return 0
        cols = {c: table[:, i] for i, c in enumerate(channels) if c in ("t", "x", "y", "xr", "yr")}
        if self.e0 is None:
            self.channels, self.e0 = channels, initial_error(cols)
        hit = runaway(cols, self.diverge_error, self.e0)
        if hit is not None:
            keep = hit[0] + 1
            table = table[:keep]
        if self.streams:
            if self.gate is not None:
                with self.gate.deferred():  # a signal raises after the block is sent and kept
                    self._log(channels, table)
            else:
                self._log(channels, table)
        else:
            self.blocks.append(table)
        return keep

    def _log(self, channels, table) -> None:
        if not self.sent:
            dtypes = {c: channel_dtype(c) for c in channels}
            self.log.begin_mode(self.mode, channels, dtypes)
            self.sent = True
        self.log.add_table(self.mode, table)
        self.blocks.append(table)  # exactly the blocks the log received

    def series(self) -> TimeSeries:
        """What was streamed so far (the series of a mode cut off between its blocks)."""
        return series_of(self.channels, self.blocks) if self.blocks else empty_series()

    def run(self, scenario: Scenario) -> ModeResult:
        """Run the mode, through this sink if it streams."""
        run = get_mode(self.mode)
        return run(scenario, sink=self) if self.mode in STREAMING_MODES else run(scenario)

    def logged(self, result: ModeResult) -> ModeResult:
        """``result`` with the series the log received, where a signal made them differ (it
        arrived while a block was handed over: the mode kept one block more or fewer)."""
        if not self.sent:
            return result
        series = self.series()
        if series.n == result.series.n:
            return result
        t = float(series["t"][-1]) if series.n else 0.0
        return ModeResult(
            result.mode,
            result.status,
            t,
            series,
            info=result.info,
            message=result.message,
            wall_time=result.wall_time,
        )

    def finish(self, result: ModeResult) -> None:
        """Log the mode's outcome (and its whole series if it streamed none)."""
        if self.log is None:
            return
        if self.sent:
            self.log.end_mode(result)
        else:
            self.log.add_mode(result)


def run_scenario(scenario: Scenario, modes: Iterable[str] | None = None) -> RunResult:
    """Run ``scenario`` in ``modes`` (default: the scenario's own list), in order."""
    run = RunResult(scenario)
    for name in modes if modes is not None else scenario.modes:
        stream = ModeStream(scenario, name)
        try:
            result = bound_runaway(scenario, stream.run(scenario))
        except KeyboardInterrupt:
            result = ModeResult(name, "interrupted", 0.0, stream.series(), message="interrupted")
        run.results[name] = result
        if result.status == "interrupted":
            break
    return run


def default_out_dir(scenario: Scenario) -> Path:
    """``results/runs/<name>/`` under the current folder."""
    return Path("results") / "runs" / scenario.name


def prepare_out_dir(out_dir: Path, force: bool) -> Path:
    """Check ``out_dir`` can be (re)placed and return a fresh temporary sibling to fill."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not force:
        raise OutputError(f"{out_dir}: output folder exists; pass --force to replace it")
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: expected a folder, got a file")
    tmp = out_dir.with_name(f".{out_dir.name}.tmp-{os.getpid()}-{time.monotonic_ns()}")
    try:
        tmp.mkdir(parents=True)
    except OSError as exc:
        raise OutputError(f"{out_dir}: cannot be written: {exc.strerror}") from None
    return tmp


def commit_out_dir(tmp: Path, out_dir: Path) -> None:
    """Move the completed ``tmp`` into place, replacing ``out_dir`` only after it is complete."""
    old = None
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}-{time.monotonic_ns()}")
        out_dir.rename(old)
    tmp.rename(out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


def execute(
    scenario: Scenario,
    modes: Iterable[str],
    out_dir: Path,
    *,
    force: bool = False,
    log: bool = True,
    should_stop: Callable[[], bool] | None = None,
    log_process: bool | None = None,
) -> tuple[RunResult, dict[str, Any]]:
    """Run ``scenario`` and write its run folder ``out_dir`` atomically.

    The folder (``summary.json`` and, with ``log``, the MCAP log ``run.mcap``) is built in a
    temporary sibling and renamed into place when complete. It is checked before anything runs
    (exists without ``force``: `OutputError`). Each mode is logged as soon as it ends.

    SIGINT and SIGTERM stop the current mode, which ends ``interrupted`` with its partial
    series; one arriving while a mode's log is written stops the run before the next mode.
    Either way the run folder is completed (summary and finalized log of what ran). A real
    error removes the temporary folder (its log is finalized first) and propagates.
    ``should_stop()`` (a suite's stop request), checked before each mode inside the gate, ends
    the run the same way. Each mode's result passes `bound_runaway` before it is logged.

    The log is written while the modes run, by a child process where forking is safe
    (``log_process``: None = `mjchain.log_process.fork_is_safe`; False = in this process).
    """
    out_dir = Path(out_dir)
    modes = tuple(modes)
    tmp = prepare_out_dir(out_dir, force)
    writer: LogProcess | RunLogWriter | None = None
    try:
        with InterruptGate() as gate:
            vers = versions()
            for name in modes:  # imports: before the log (a child process) starts
                get_mode(name)
            if log:
                writer = open_log(tmp / LOG_NAME, scenario, vers, modes, process=log_process)
            run = RunResult(scenario)
            for name in modes:
                stream = ModeStream(scenario, name, writer, gate)
                try:
                    with gate.interruptible():
                        if should_stop is not None and should_stop():
                            raise KeyboardInterrupt("stop requested")
                        result = stream.run(scenario)
                except KeyboardInterrupt:
                    result = ModeResult(
                        name, "interrupted", 0.0, stream.series(), message="interrupted"
                    )
                result = bound_runaway(scenario, stream.logged(result))
                run.results[name] = result
                stream.finish(result)
                if result.status == "interrupted":
                    break
            summary = run.summary()
            summary["versions"] = vers
            write_json(tmp / "summary.json", summary)
            if writer is not None:
                writer.finish(summary)
            commit_out_dir(tmp, out_dir)
    except BaseException:
        if writer is not None:
            try:
                writer.close()
            except BaseException:  # the original error matters more
                pass
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return run, summary
