"""Many runs at once: the one orchestration of suites, leaderboards and sweeps.

A suite (`mjchain.suite`; a leaderboard runs as one) and a sweep (`mjchain.sweep`) differ in
what a piece of work is (a scenario's run folder, a chunk of a sweep's rows) and share how the
work is done:

- `stopping` is the one signal path: SIGINT/SIGTERM/SIGHUP in the orchestrating process are
  held by an `mjchain.signals.InterruptGate` for the whole of the work. Work done in this
  process runs inside ``interruptible()`` (a sweep's batches) or inside a gate of its own (a
  run), which hands the signal on when it ends; nothing already finished is lost, the tables
  are written.
- `run_pool` is the one pool: the calls in this process (``jobs=1``) or in ``jobs`` worker
  processes, forked when that is safe (`pool_context`). Each worker dies with
  its parent (`mjchain.processes.die_with_parent`: no orphan after ``kill -9``), ignores SIGINT
  (a terminal's Ctrl-C reaches the whole process group: the parent decides), and turns the
  parent's stop into a SIGTERM to itself, so that the run it is doing ends ``interrupted``
  (its own gate) and a queued one does not start (`stop_requested`). A worker runs one call at
  a time: one that dies (``os._exit``, a segfault; `WorkerLost`, ``crashed``) or outlives its
  call's wall-clock limit (killed: ``timeout``) fails that call only, the next calls go to a
  new worker; there are never more workers than calls or `MAX_WORKERS`.
- `Progress` is the one display: a bar with the work done and an ETA on a terminal, a line
  per finished piece (or per tenth of the work) elsewhere.
- `plan_chunks` and `run_chunks` are the one way many runs are done: the runs a batched engine
  takes (`mjchain.batch.not_batched`) grouped by batch key into chunks run in this process
  (`mjchain.batch.run_batch`), every other run a chunk of its own in the pool (`run_chunk`).
  A sweep's grid points and a leaderboard's instances go through them.
- `FINISHED` and `keeps` are the one resume rule: a result on disk is kept when it was written
  in this version's format for the same input (its hashes) and every status in it is a finished
  one; anything else runs again. A piece never run reads `not_run` (`MSG_NOT_RUN`).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .limits import DEFAULT_RUN_TIMEOUT, batch_runs
from .processes import (
    MAX_WORKERS,
    WorkerLost,
    describe_error,
    run_workers,
    status_of,
    stop_requested,
    stopping,
)
from .signals import InterruptGate

__all__ = [
    "CHUNK_RUNS",
    "FINISHED",
    "MAX_WORKERS",
    "MSG_NOT_RUN",
    "Chunk",
    "Progress",
    "WorkerLost",
    "call_in_worker",
    "describe_error",
    "fork_is_safe",
    "keeps",
    "not_run",
    "plan_chunks",
    "pool_context",
    "run_chunk",
    "run_chunks",
    "run_pool",
    "status_of",
    "stop_requested",
    "stopping",
    "with_seed",
]

FINISHED = ("ok", "diverged", "stalled")  # a run's statuses that are results (not interrupted)
MSG_NOT_RUN = "not run: interrupted (rerun with --resume)"
RUN_MODULES = ("mjchain.runner", "mjchain.modes.ideal", "mjchain.modes.sampled")
RUN_MODULES += ("mjchain.modes.mujoco_mode", "mjchain.log", "mjchain.batch")


def not_run() -> dict[str, Any]:
    """The outcome of a mode an interruption kept from running."""
    return {"status": "interrupted", "end_time": 0.0, "message": MSG_NOT_RUN}


def keeps(on_disk: Mapping[str, Any], identity: Mapping[str, Any], statuses: Iterable) -> bool:
    """Whether a resumed suite or sweep keeps a result on disk instead of running it again.

    ``on_disk`` is what the result says it is of (its format and input hashes), ``identity``
    what this run would write: every key of ``identity`` must be equal; ``statuses`` (the
    result's modes' or row's) must all be `FINISHED`, and there must be at least one.
    """
    statuses = list(statuses)
    return (
        all(on_disk.get(k) == v for k, v in identity.items())
        and bool(statuses)
        and all(s in FINISHED for s in statuses)
    )


# --------------------------------------------------------------------------- the pool


def fork_is_safe() -> bool:
    """Whether this process may fork a Python child: Linux, main thread, no other Python
    thread (a lock another thread held at the fork would stay held in the child). The native
    thread pools of OpenBLAS are fork-safe (they re-initialise in the child)."""
    return (
        sys.platform == "linux"
        and hasattr(os, "fork")
        and threading.current_thread() is threading.main_thread()
        and threading.active_count() == 1
    )


def pool_context(warm: Iterable[str] = ()):
    """The workers' start method: forked from this process on Linux, spawned elsewhere.

    A spawned worker re-imports scipy, mujoco, pydantic and numpy before its first run (about
    1.5 CPU-s each, as long as a paper scenario's three modes), so a pool of two was slower
    than one process on short suites. Forking after importing here what a run needs
    (`RUN_MODULES` and ``warm``) starts a worker in milliseconds. It is done only when
    `fork_is_safe`; the pool forks its workers before it starts its own threads. Elsewhere
    (other platforms, threads, e.g. a notebook kernel) workers are spawned.
    """
    if not fork_is_safe():
        return multiprocessing.get_context("spawn")
    import importlib

    for name in (*RUN_MODULES, *warm):
        importlib.import_module(name)
    return multiprocessing.get_context("fork")


Done = Callable[..., None]  # on_done(key, value, error, wall): see `run_pool`


def run_pool(
    calls: Iterable[tuple[Any, Callable, tuple]],
    on_done: Done,
    *,
    jobs: int,
    stop: InterruptGate,
    warm: Iterable[str] = (),
    progress: Progress | None = None,
    limit: float | None = None,
) -> None:
    """Run ``calls`` (``(key, fn, args)``; ``fn`` and ``args`` picklable) until all are done
    or ``stop`` receives a signal; ``on_done`` is called in this process, in the order the
    calls finish, as ``on_done(key, value, error, wall)``:

    - a call that returned: its ``value`` and its wall time (s);
    - a call that raised: ``error``, the exception (the others go on);
    - a call whose worker process died, or was killed past ``limit`` (s, a call's own
      wall-clock limit) + `mjchain.limits.GRACE`: ``error`` a `WorkerLost` (`status_of`:
      ``crashed`` or ``timeout``); the calls after it run in a new worker;
    - a call a stop kept from starting: ``value`` and ``error`` None.

    ``jobs=1`` runs the calls in this process, one after the other; else ``min(jobs, calls,
    MAX_WORKERS)`` worker processes (`pool_context`, with ``warm`` imported first) do, each
    one call at a time. On a stop, running calls end early (a worker is sent SIGTERM, which
    its run's gate turns into ``interrupted``; one that has not answered within `STOP_GRACE`
    s is killed) and queued ones are not started. An exception of ``on_done`` kills the
    workers and propagates.
    """
    calls = list(calls)
    if jobs == 1:
        for key, fn, args in calls:
            if stop.received is not None:
                on_done(key, None, None, 0.0)
                continue
            t0 = time.perf_counter()
            try:
                value = fn(*args)
            except KeyboardInterrupt:
                raise
            except BaseException as exc:  # a plugin's SystemExit too: its call's error only
                on_done(key, None, exc, time.perf_counter() - t0)
                continue
            on_done(key, value, None, time.perf_counter() - t0)
        return
    if calls:
        workers = min(jobs, len(calls), MAX_WORKERS)
        run_workers(pool_context(warm), calls, on_done, workers, stop, limit)


def call_in_worker(fn: Callable, args: tuple, *, limit: float | None) -> Any:
    """``fn(*args)`` in a worker process of its own: its value, or what it raised (a
    `RemoteError` for anything but an `mjchain.MjchainError`); a `WorkerLost` if the process
    died or was still running after ``limit`` s (+ `mjchain.limits.GRACE`). A signal here
    stops it and raises `KeyboardInterrupt`."""
    got: dict[str, Any] = {}

    def done(key, value, error, wall) -> None:
        got.update(value=value, error=error)

    with stopping() as stop:
        run_workers(pool_context(), [(0, fn, args)], done, 1, stop, limit)
    if stop.received is not None or not got:
        raise KeyboardInterrupt(f"signal {stop.received}")
    if got["error"] is not None:
        raise got["error"]
    return got["value"]


# --------------------------------------------------------------------------- progress


class Progress:
    """The work done as a bar with an ETA, on stderr: a live line on a terminal (redrawn at
    most every 0.2 s, but always when a piece finishes), elsewhere a line per finished piece
    (``advance``) or per tenth of the work (``show``). ``unit`` names what is counted."""

    def __init__(self, total: int, unit: str = "", stream=None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.total, self.unit, self.done = total, unit, 0.0
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = self.last = time.perf_counter()
        self.tenth = 0

    def advance(self, n: float = 1, label: str = "") -> None:
        """``n`` more pieces finished (``label``: which, and how they ended)."""
        self.show(self.done + n, label, force=True)

    def show(self, done: float, label: str = "", force: bool = False) -> None:
        """``done`` pieces of the total so far (fractions: a batch under way)."""
        self.done = done
        now = time.perf_counter()
        frac = done / max(self.total, 1)
        tenth = int(10 * frac)
        if not force and (now - self.last < 0.2 if self.tty else tenth <= self.tenth):
            return
        self.tenth, self.last = max(self.tenth, tenth), now
        elapsed = now - self.t0
        eta = f"ETA {elapsed * (1 - frac) / frac:6.1f}s" if frac > 0 else "ETA    ...s"
        filled = round(24 * min(frac, 1.0))
        bar = "#" * filled + "." * (24 - filled)
        unit = f" {self.unit}" if self.unit else ""
        line = f"[{bar}] {done:.0f}/{self.total}{unit}  {elapsed:6.1f}s  {eta}"
        self._line(line + (f"  {label}" if label else ""), end=not self.tty)

    def note(self, text: str) -> None:
        """A line of its own (above the bar on a terminal)."""
        self._line(text, end=True)

    def close(self) -> None:
        if self.tty and self.done > 0:
            self.stream.write("\n")
            self.stream.flush()

    def _line(self, text: str, end: bool) -> None:
        self.stream.write(("\r\x1b[2K" if self.tty else "") + text + ("\n" if end else ""))
        self.stream.flush()


# --------------------------------------------------------------------------- runs, batched

# Runs per batch: enough to amortise the per-tick Python over the array (sampled) or over the
# physics (mujoco); bounded so that a batch's six per-tick quantities stay small
# (6 × 8 bytes × ticks × runs: 288 MB for 2,000 runs of 30 s at 100 Hz).
CHUNK_RUNS = {"sampled": 2000, "mujoco": 256, "ideal": 1}


@dataclass
class Chunk:
    """Runs of one mode done together: ``runs`` (``(scenario, seed)`` pairs) of one batch key
    (`mjchain.batch.batch_key`), or one single run; ``items`` says what each run is to the
    caller (a sweep's ``(run, point, seed)``, a leaderboard's cell and instance)."""

    mode: str
    items: list[Any]
    runs: list[tuple[Any, int]]
    batched: bool = True  # False: single runs (`plan_chunks`' min_batch)

    def payload(self) -> list[tuple[Any, int]]:
        return self.runs

    @property
    def single(self) -> bool:
        """A chunk of one single run (ideal, or what no batched engine implements)."""
        from .batch import not_batched

        return not self.batched or not_batched(self.runs[0][0], self.mode) is not None


def plan_chunks(
    entries: Iterable[tuple[Any, str, Any, int]],
    chunk_runs: Mapping[str, int] | None = None,
    min_batch: int = 1,
) -> list[Chunk]:
    """``entries`` (``(item, mode, scenario, seed)``) grouped into chunks: the runs a batched
    engine takes (`mjchain.batch.not_batched`) by mode and `mjchain.batch.batch_key`, at most
    ``chunk_runs[mode]`` (`CHUNK_RUNS`) a chunk, in the order first met; every other run, and
    every run of a key fewer than ``min_batch`` runs share, a chunk of its own (a single run:
    a batch pays its per-tick Python once per controller class, which a few runs do not
    amortise)."""
    from .batch import batch_key, not_batched

    sizes = chunk_runs or CHUNK_RUNS
    groups: dict[tuple[str, str], list] = {}
    for n, (item, mode, scenario, seed) in enumerate(entries):
        if not_batched(scenario, mode) is None:
            key = (mode, batch_key(scenario, mode))
        else:
            key = (mode, f"single {n}")
        groups.setdefault(key, []).append((item, scenario, seed))
    chunks: list[Chunk] = []
    for (mode, key), members in groups.items():
        batched = not key.startswith("single ") and len(members) >= min_batch
        s = members[0][1]  # a batch as large as fits in memory (`mjchain.limits.batch_runs`)
        size = batch_runs(s.name, s.n_ticks, sizes[mode]) if batched else 1
        for i in range(0, len(members), size):
            part = members[i : i + size]
            chunks.append(Chunk(mode, [m[0] for m in part], [(m[1], m[2]) for m in part], batched))
    return chunks


def with_seed(scenario, seed: int):
    """``scenario`` with its ``seed`` set to ``seed`` (itself if it has it already)."""
    if scenario.spec.seed == seed:
        return scenario
    from .scenario import Scenario
    from .yamlsafe import load_yaml

    data = load_yaml(scenario.text, str(scenario.path))
    data["seed"] = seed
    new = Scenario.from_data(data, scenario.path, str(scenario.path), scenario.allow_import)
    if scenario.pending:
        return new
    # the same controller block: the controller already bound, not loaded again
    return dataclasses.replace(
        new, entry=scenario.entry, params=scenario.params, warnings=scenario.warnings
    )


def run_chunk(
    mode: str,
    runs: list[tuple[Any, int]],
    nthread: int = 1,
    single: bool = False,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
    progress=None,
):
    """Run one chunk (runs of one batch key, or, ``single`` or not batched, single runs): the
    outcomes (``status``, ``end_time``, ``message`` and `mjchain.summary.FLAT_FIGURES`) and
    the chunk's own wall time (s). Picklable: what a process or a Dask worker executes.

    ``run_timeout`` (s): a single run's wall-clock limit, a batch's that many times its runs
    (`mjchain.limits.run_limit`); past it the chunk's runs end ``timeout``. What a plugin
    raises out of a batch (``SystemExit`` included) and the arithmetic its numbers break end
    the batch's runs ``error``; ``progress(done, total)``: a batch's ticks so far."""
    from .batch import not_batched, run_batch
    from .limits import RunTimeout, run_limit

    if single or any(not_batched(s, mode) for s, _ in runs):
        return _run_single(mode, runs, run_timeout)
    t0 = time.perf_counter()
    try:
        with run_limit(None if run_timeout is None else run_timeout * len(runs)):
            return run_batch(mode, runs, nthread=nthread, progress=progress)
    except KeyboardInterrupt:
        raise
    except RunTimeout:
        why = (
            f"timeout: its batch of {len(runs)} run(s) still running after {len(runs)} × "
            f"{run_timeout:g} s (--run-timeout)"
        )
        return failed_rows(len(runs), "timeout", why), time.perf_counter() - t0
    except Exception as exc:
        if not isinstance(exc, ArithmeticError | ValueError):  # mjchain's own error
            raise
        return failed_rows(len(runs), "error", describe_error(exc)), time.perf_counter() - t0
    except BaseException as exc:  # a plugin's: the chunk's rows say it, the others go on
        rows = failed_rows(len(runs), status_of(exc), describe_error(exc))
        return rows, time.perf_counter() - t0


def failed_rows(n: int, status: str, message: str) -> list[dict[str, Any]]:
    """The outcomes of ``n`` runs that ended ``status`` before any figure (None each)."""
    from .summary import flat_figures

    row = {"status": status, "end_time": 0.0, "message": message, **flat_figures({})}
    return [dict(row) for _ in range(n)]


def _run_single(mode: str, runs, run_timeout=None) -> tuple[list[dict[str, Any]], float]:
    """``runs`` one by one as single runs (`run_scenario`) in ``mode``: their rows. A signal
    (or a stop of the orchestration, `stop_requested`) ends the run going and the rest
    ``interrupted``."""
    from .runner import run_scenario
    from .summary import flat_figures

    t0 = time.perf_counter()
    out = []
    with InterruptGate() as gate:
        results = []
        for scenario, seed in runs:
            s = with_seed(scenario, seed)
            stop = lambda: gate.received is not None or stop_requested()  # noqa: E731
            results.append(
                run_scenario(s, (mode,), gate=gate, should_stop=stop, run_timeout=run_timeout)
            )
    for res in results:
        m = res.summary["modes"][mode]
        out.append(
            {
                "status": m["status"],
                "end_time": m["end_time"],
                "message": m.get("message", ""),
                **flat_figures(m),
            }
        )
    return out, time.perf_counter() - t0


def run_chunks(
    chunks: list[Chunk],
    record: Callable[[Chunk, list[dict[str, Any]], float], None],
    *,
    jobs: int,
    stop: InterruptGate,
    bar: Progress | None = None,
    finished: list[int] | None = None,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
) -> None:
    """The batched chunks in this process (the mujoco physics on ``jobs`` threads), then the
    single runs (ideal, and what no batched engine implements) in a pool of ``jobs`` processes
    (`run_pool`), until done or ``stop`` receives a signal; ``record(chunk, outcomes, wall)``
    is called in this process as each chunk finishes. ``finished[0]`` counts the runs recorded
    (the bar's progress within a batch is drawn from it). ``run_timeout``: a run's wall-clock
    limit (`run_chunk`); a single run whose worker dies or is killed past it ends ``crashed``
    or ``timeout`` (`WorkerLost`), the others go on."""

    finished = finished if finished is not None else [0]
    for chunk in (c for c in chunks if not c.single):
        if stop.received is not None:
            return
        base, n = finished[0], len(chunk.items)

        def tick(done, total, base=base, n=n):
            if bar:
                bar.show(base + n * done / total)

        try:
            with stop.interruptible():  # a signal ends the batch's runs going interrupted
                outcomes, wall = run_chunk(
                    chunk.mode, chunk.payload(), jobs, False, run_timeout, progress=tick
                )
        except KeyboardInterrupt:  # received while the last rows were written
            return
        record(chunk, outcomes, wall)

    def done(chunk: Chunk, value, error, wall: float) -> None:
        if isinstance(error, WorkerLost):  # its worker died, or was killed past its limit
            value = (failed_rows(len(chunk.items), error.status, str(error)), wall)
        elif error is not None:
            raise error
        if value is not None:  # (None: not started)
            record(chunk, *value)

    single = [
        (c, run_chunk, (c.mode, c.payload(), 1, True, run_timeout)) for c in chunks if c.single
    ]
    if single and stop.received is None:
        run_pool(single, done, jobs=jobs, stop=stop, progress=bar, limit=run_timeout)
