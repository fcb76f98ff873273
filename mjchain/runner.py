"""Run a scenario's modes, log them, and write the run folder.

`run_scenario` is the one loop over a scenario's modes: each mode runs with a `RunawayCheck` on
its recorded ticks, its result is bounded (`bound_runaway`) and handed to the log (if any) as
soon as it ends. `execute` wraps it in a run folder ``DIR/`` holding ``summary.json`` and
``run.mcap``: built under a temporary name and renamed into place when complete, so a folder
that exists is a finished one; an existing folder is replaced only with ``force``. Both return
the run as a `mjchain.run_result.RunResult` (its modes' results, its summary, its folder).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterable
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from .limits import DEFAULT_RUN_TIMEOUT, check_run_memory, run_limit
from .log import LOG_NAME, RunLog
from .metrics import initial_error, runaway, runaway_message
from .modes import STREAMING_MODES, get_mode
from .outputs import OutputError, check_replaceable, clean_stale, write_json
from .result import ModeResult, TimeSeries, empty_series, series_of
from .run_result import RunResult
from .scenario import Scenario
from .signals import InterruptGate
from .summary import SUMMARY_FORMAT, build_summary
from .version import __version__

if TYPE_CHECKING:
    from .live import LiveView

__all__ = [
    "SUMMARY_FORMAT",
    "OutputError",
    "RunResult",
    "RunawayCheck",
    "bound_runaway",
    "default_out_dir",
    "execute",
    "run_scenario",
    "versions",
]


RECORDED = (
    "numpy",
    "scipy",
    "mujoco",
    "mcap",
    "foxglove-sdk",
    "orjson",
    "matplotlib",
    "pydantic",
    "pyyaml",
)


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
    message = runaway_message(err, d, bound, t)
    return ModeResult(
        result.mode, "diverged", t, series, info=info, message=message, wall_time=result.wall_time
    )


class RunawayCheck:
    """The sink a digital mode hands its recorded blocks to (`mjchain.result.Recorder`).

    Each block is checked for a runaway (`mjchain.metrics.runaway`, against the position error
    of the mode's first tick): the mode stops at the first runaway tick instead of simulating
    past it; `bound_runaway` then gives the result its status and message. The blocks kept are
    the series of a mode interrupted between two blocks (``series()``). ``then(channels,
    rows)``, if given, gets each block's rows kept (a live view).
    """

    def __init__(self, scenario: Scenario, then: Callable | None = None) -> None:
        self.diverge_error = scenario.spec.analysis.diverge_error
        self.e0: float | None = None
        self.channels: tuple[str, ...] = ()
        self.blocks: list = []
        self.then = then

    def __call__(self, channels: tuple[str, ...], table) -> int:
        if len(table) == 0:
            return 0
        cols = {c: table[:, i] for i, c in enumerate(channels) if c in ("t", "x", "y", "xr", "yr")}
        if self.e0 is None:
            self.channels, self.e0 = channels, initial_error(cols)
        hit = runaway(cols, self.diverge_error, self.e0)
        keep = len(table) if hit is None else hit[0] + 1
        self.blocks.append(table[:keep])
        if self.then is not None:
            self.then(channels, table[:keep])
        return keep

    def series(self) -> TimeSeries:
        """The ticks checked so far."""
        return series_of(self.channels, self.blocks) if self.blocks else empty_series()


def run_scenario(
    scenario: Scenario,
    modes: Iterable[str] | None = None,
    *,
    log: RunLog | None = None,
    gate: InterruptGate | None = None,
    should_stop: Callable[[], bool] | None = None,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
    live: LiveView | None = None,
) -> RunResult:
    """Run ``scenario`` in ``modes`` (default: the scenario's own list), in order.

    Each mode's result passes `bound_runaway` and goes to ``log`` as soon as the mode ends. A
    `KeyboardInterrupt` (inside ``gate.interruptible()`` when a gate is given: a signal) ends the
    mode ``interrupted`` and the run after it; so does ``should_stop()``, checked before each
    mode. A mode running longer than ``run_timeout`` s (`mjchain.limits.run_limit`) ends
    ``timeout``; what a plugin raises past the adapter (``SystemExit``, ``GeneratorExit``, a
    ``KeyboardInterrupt`` no signal caused, …) and the arithmetic its numbers break
    (``OverflowError``, ``math domain error``) end its mode ``error``; the next modes run.
    Any other exception is mjchain's own and propagates. With ``live``
    (`mjchain.live.LiveView`) each mode is shown as it records its ticks, and what it did not
    show while running (the ideal mode's ticks) when it ends; an interrupt while it shows a
    finished mode keeps that mode's result and ends the run after it (the next mode, if any,
    is recorded ``interrupted`` with no tick); a mode's ``wall_time`` excludes the time its
    view took (`mjchain.live.LiveView.unshown`). The `RunResult` holds the modes' results and
    the summary (`build_summary`; nothing is written: its ``path`` is None). A scenario whose
    controller is not loaded yet is bound first (`Scenario.bind`, nothing allowed beyond the
    rule: bind it to allow more).
    """
    modes = tuple(modes if modes is not None else scenario.modes)
    label = str(scenario.path) if scenario.path is not None else scenario.name
    check_run_memory(label, scenario.n_ticks + 1, len(modes))  # before anything is built
    scenario = scenario.bind()
    results: dict[str, ModeResult] = {}
    names = modes
    for i, name in enumerate(names):
        check = RunawayCheck(scenario, partial(live.block, name) if live is not None else None)
        ran, stop = None, False
        t0 = time.perf_counter()
        try:
            with gate.interruptible() if gate is not None else nullcontext():
                if should_stop is not None and should_stop():
                    raise KeyboardInterrupt("stop requested")
                mode = get_mode(name)
                with run_limit(run_timeout):
                    ran = mode(scenario, sink=check) if name in STREAMING_MODES else mode(scenario)
                if live is not None:
                    ran = live.unshown(ran)
                    live.end_mode(bound_runaway(scenario, ran))
        except KeyboardInterrupt as exc:
            if _stopped(gate, should_stop):
                stop = True
            elif ran is None:  # the plugin's own
                ran = _failed(name, "error", check, exc, t0)
        except (ArithmeticError, ValueError) as exc:  # a plugin's numbers (10**400, cos(inf))
            ran = _failed(name, "error", check, exc, t0)
        except Exception:  # mjchain's own error: the run folder is not written
            raise
        except BaseException as exc:  # a plugin's SystemExit, GeneratorExit, …: this mode's
            ran = _failed(name, getattr(exc, "status", "error"), check, exc, t0)
        if ran is None:
            ran = ModeResult(name, "interrupted", 0.0, check.series(), message="interrupted")
        elif ran.status == "interrupted" and not _stopped(gate, should_stop):
            why = "KeyboardInterrupt raised with no signal received (by the controller?)"
            ran = dataclasses.replace(ran, status="error", message=why)
        result = bound_runaway(scenario, ran)
        results[name] = result
        if log is not None:
            log.add_mode(result)
        if stop and result.status != "interrupted" and i + 1 < len(names):
            # stopped while the view showed a finished mode: the next one is recorded as
            # stopped before it started (as by ``should_stop``), so the run reads interrupted
            skipped = ModeResult(
                names[i + 1], "interrupted", 0.0, empty_series(), message="interrupted"
            )
            results[skipped.mode] = skipped
            if log is not None:
                log.add_mode(skipped)
        if stop or result.status == "interrupted":
            break
    return RunResult(scenario, results, build_summary(scenario, results))


def _stopped(gate: InterruptGate | None, should_stop) -> bool:
    """Whether a `KeyboardInterrupt` is a stop (a signal, or a stop request): without a gate
    (a caller's own Ctrl-C) it is."""
    if gate is None or gate.received is not None:
        return True
    return should_stop is not None and bool(should_stop())


def _failed(name: str, status: str, check: RunawayCheck, exc: BaseException, t0: float):
    """The result of mode ``name`` that ended by ``exc`` (a signal: ``interrupted``; its
    `mjchain.limits.RunTimeout`: ``timeout``; anything else a plugin raised past the adapter,
    ``error``): the ticks recorded before it, and its message."""
    from .processes import describe_error

    series = check.series()
    end = float(series["t"][-1]) if len(series["t"]) else 0.0
    message = "interrupted" if status == "interrupted" else describe_error(exc)
    return ModeResult(
        name, status, end, series, message=message, wall_time=time.perf_counter() - t0
    )


def default_out_dir(scenario: Scenario) -> Path:
    """``results/runs/<name>/`` under the current folder."""
    return Path("results") / "runs" / scenario.name


def prepare_out_dir(out_dir: Path, force: bool) -> Path:
    """Check ``out_dir`` can be (re)placed and return a fresh temporary sibling to fill."""
    out_dir = Path(out_dir)
    clean_stale(out_dir)  # what a killed run of it left (its PID dead)
    if out_dir.exists() and not force:
        raise OutputError(f"{out_dir}: output folder exists; pass --force to replace it")
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: expected a folder, got a file")
    check_replaceable(out_dir)  # --force replaces only a folder mjchain made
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


def execute(
    scenario: Scenario,
    modes: Iterable[str],
    out_dir: Path,
    *,
    force: bool = False,
    log: bool = True,
    should_stop: Callable[[], bool] | None = None,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
    live: LiveView | None = None,
) -> RunResult:
    """Run ``scenario`` (`run_scenario`) and write its run folder ``out_dir`` atomically; the
    `RunResult` has the summary written (with ``versions``) and ``path`` ``out_dir``.

    The folder (``summary.json`` and, with ``log``, the MCAP log ``run.mcap``) is built in a
    temporary sibling and renamed into place when complete. It is checked before anything runs
    (exists without ``force``: `OutputError`). Each mode is logged as soon as it ends.

    SIGINT and SIGTERM stop the current mode, which ends ``interrupted`` with its partial
    series; one arriving while a mode's log is written stops the run before the next mode.
    Either way the run folder is completed (summary and finalized log of what ran). A real
    error removes the temporary folder (its log is finalized first) and propagates.
    ``should_stop()`` (a suite's stop request) ends the run the same way; ``run_timeout``:
    each mode's wall-clock limit (s, `run_scenario`). ``live``: the run is shown as it runs
    (`run_scenario`), the log written all the same.
    """
    out_dir = Path(out_dir)
    modes = tuple(modes)
    scenario = scenario.bind()  # a refused controller: before the folder is touched
    tmp = prepare_out_dir(out_dir, force)
    writer: RunLog | None = None
    try:
        with InterruptGate() as gate:
            vers = versions()
            for name in modes:  # imported (or refused) before the log is opened
                get_mode(name)
            if log:
                writer = RunLog(tmp / LOG_NAME, scenario, vers, modes)
            run = run_scenario(
                scenario,
                modes,
                log=writer,
                gate=gate,
                should_stop=should_stop,
                run_timeout=run_timeout,
                live=live,
            )
            summary = {**run.summary, "versions": vers}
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
    return dataclasses.replace(run, summary=summary, path=out_dir)
