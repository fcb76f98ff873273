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
  processes, forked when that is safe (`pool_context`). Each worker (`_worker_init`) dies with
  its parent (`mjchain.processes.die_with_parent`: no orphan after ``kill -9``), ignores SIGINT
  (a terminal's Ctrl-C reaches the whole process group: the parent decides), and turns the
  parent's stop into a SIGTERM to itself, so that the run it is doing ends ``interrupted``
  (its own gate) and a queued one does not start (`stop_requested`). A worker runs one call at
  a time: one that dies (``os._exit``, a segfault; `WorkerLost`, ``crashed``) or outlives its
  call's wall-clock limit (killed: ``timeout``) fails that call only, the next calls go to a
  new worker; there are never more workers than calls or `MAX_WORKERS`.
- `Progress` is the one display: a bar with the work done and an ETA on a terminal, a line
  per finished piece (or per tenth of the work) elsewhere.
- `FINISHED` and `keeps` are the one resume rule: a result on disk is kept when it was written
  in this version's format for the same input (its hashes) and every status in it is a finished
  one; anything else runs again. A piece never run reads `not_run` (`MSG_NOT_RUN`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from .processes import die_with_parent
from .signals import InterruptGate

__all__ = [
    "FINISHED",
    "MSG_NOT_RUN",
    "Progress",
    "WorkerLost",
    "call_in_worker",
    "describe_error",
    "fork_is_safe",
    "keeps",
    "not_run",
    "pool_context",
    "run_pool",
    "status_of",
    "stop_requested",
    "stopping",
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


# --------------------------------------------------------------------------- signals

_STOP: list[InterruptGate] = []  # this process's orchestration gate (a worker's: for life)


@contextmanager
def stopping() -> Iterator[InterruptGate]:
    """Within the block, SIGINT and SIGTERM request a stop (``gate.received``) and never raise
    outside ``gate.interruptible()``; `stop_requested` reads it."""
    with InterruptGate(escape=False) as gate:
        _STOP.append(gate)
        try:
            yield gate
        finally:
            _STOP.remove(gate)


def stop_requested() -> bool:
    """Whether this process's orchestration was asked to stop (a signal, or, in a worker, its
    parent's stop)."""
    return bool(_STOP) and _STOP[-1].received is not None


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


def _worker_init(stop, parent: int) -> None:
    """Worker start-up: it dies with ``parent``, SIGINT is the parent's to handle, SIGTERM
    (sent by the watcher below when the parent sets ``stop``) requests a stop: a run going
    ends ``interrupted`` through its own gate, a queued call does not start."""
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "SIGHUP"):  # (a closed terminal's: the parent's to handle, as SIGINT)
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
    gate = InterruptGate(escape=False).__enter__()  # for the worker's life
    _STOP.append(gate)

    def watch() -> None:
        stop.wait()
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="mjchain-stop", daemon=True).start()


def _call(fn: Callable, args: tuple) -> tuple[bool, Any]:
    """In a worker: ``(False, None)`` if a stop came before the call started, else
    ``(True, fn(*args))``."""
    if stop_requested():
        return False, None
    return True, fn(*args)


class WorkerLost(Exception):
    """The worker process running a call ended (``os._exit``, a signal, a segfault, the
    kernel's out-of-memory killer: `status` ``crashed``) or was killed by its parent, the call
    having outlived its wall-clock limit (``timeout``) before returning. Only that call fails:
    the others go on in a new worker."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status

    @classmethod
    def died(cls, exitcode: int | None) -> WorkerLost:
        if exitcode is not None and exitcode < 0:
            try:
                how = f"signal {-exitcode} ({signal.Signals(-exitcode).name})"
            except ValueError:
                how = f"signal {-exitcode}"
        else:
            how = f"exit code {exitcode}"
        return cls("crashed", f"crashed: its worker process ended ({how}) while running it")

    @classmethod
    def killed(cls, limit: float) -> WorkerLost:
        return cls(
            "timeout",
            f"timeout: its worker process was killed, the run still going {limit:g} s past "
            "its wall-clock limit (--run-timeout)",
        )


class RemoteError(Exception):
    """An error a worker's call raised, as described there (`describe_error`: its type,
    message and where it was raised) and with its `status_of`."""

    def __init__(self, message: str, status: str = "error") -> None:
        super().__init__(message)
        self.status = status


def _described(exc: BaseException) -> BaseException:
    """``exc`` to send to the parent: itself for a user's mistake (an `MjchainError`: the
    parent raises or reports it as is), else a `RemoteError` describing it."""
    from .errors import MjchainError

    if isinstance(exc, MjchainError):
        try:
            import pickle

            pickle.dumps(exc)
            return exc
        except Exception:
            pass
    return RemoteError(describe_error(exc), status_of(exc))


def status_of(error: BaseException) -> str:
    """The status of a run that ended in ``error``: ``crashed`` or ``timeout`` for a
    `WorkerLost` (or a `mjchain.limits.RunTimeout`), else ``error``."""
    return getattr(error, "status", None) or "error"


def _worker_main(conn, stop, parent: int) -> None:
    """A worker's life: calls ``(fn, args)`` received on ``conn`` one at a time, each answered
    by ``(True, (ran, value))`` or ``(False, error)``, until None or the parent's end. It ends
    by ``os._exit``: threads a plugin left running do not keep it alive."""
    _worker_init(stop, parent)
    code = 0
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                break
            if msg is None:
                break
            fn, args = msg
            try:
                out: tuple = (True, _call(fn, args))
            except BaseException as exc:  # whatever a plugin raises is its call's error only
                out = (False, _described(exc))
            try:
                conn.send(out)
            except Exception as exc:  # a value or an error that does not pickle
                conn.send((False, _described(exc)))
    except BaseException:
        code = 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:
                pass
        os._exit(code)


MAX_WORKERS = 64  # worker processes at most, whatever --jobs asks (and never more than calls)
STOP_GRACE = 10.0  # s a worker gets to end its run interrupted after a stop, before it is killed


class _Worker:
    """One worker process and the call it is running (``key`` None: idle)."""

    def __init__(self, ctx, stop, parent: int) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=_worker_main, args=(child, stop, parent), name="mjchain-worker"
        )
        self.process.start()
        child.close()
        self.key: Any = None
        self.t0 = 0.0

    def give(self, key: Any, fn: Callable, args: tuple) -> bool:
        """Send it a call; False if it is gone (it died idle)."""
        self.key, self.t0 = key, time.perf_counter()
        try:
            self.conn.send((fn, args))
        except (BrokenPipeError, ConnectionResetError):
            self.key = None
            return False
        return True

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5.0)
        self.conn.close()

    def close(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.process.join(5.0)
        self.kill()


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
        _run_workers(calls, on_done, min(jobs, len(calls), MAX_WORKERS), stop, warm, limit)


def call_in_worker(fn: Callable, args: tuple, *, limit: float | None) -> Any:
    """``fn(*args)`` in a worker process of its own: its value, or what it raised (a
    `RemoteError` for anything but an `mjchain.MjchainError`); a `WorkerLost` if the process
    died or was still running after ``limit`` s (+ `mjchain.limits.GRACE`). A signal here
    stops it and raises `KeyboardInterrupt`."""
    got: dict[str, Any] = {}

    def done(key, value, error, wall) -> None:
        got.update(value=value, error=error)

    with stopping() as stop:
        _run_workers([(0, fn, args)], done, 1, stop, (), limit)
    if stop.received is not None or not got:
        raise KeyboardInterrupt(f"signal {stop.received}")
    if got["error"] is not None:
        raise got["error"]
    return got["value"]


def _run_workers(calls, on_done: Done, jobs: int, stop, warm, limit) -> None:
    """`run_pool` in ``jobs`` worker processes."""
    from multiprocessing.connection import wait as wait_for

    from .limits import GRACE

    ctx = pool_context(warm)
    event = ctx.Event()
    queue = list(reversed(calls))  # popped from the end: in order
    workers: list[_Worker] = []
    stopped_at: float | None = None
    try:
        while queue or any(w.key is not None for w in workers):
            if stop.received is not None and stopped_at is None:
                stopped_at = time.perf_counter()
                event.set()  # workers: a running call stops, a queued one does not start
                while queue:
                    on_done(queue.pop()[0], None, None, 0.0)
            busy = [w for w in workers if w.key is not None]
            idle = [w for w in workers if w.key is None]
            while queue and (idle or len(workers) < jobs):
                w = idle.pop() if idle else _Worker(ctx, event, os.getpid())
                if w not in workers:
                    workers.append(w)
                if not w.give(*queue[-1]):
                    workers.remove(w)
                    w.kill()
                    continue
                queue.pop()
                busy.append(w)
            for w in idle:  # nothing left for it
                workers.remove(w)
                w.close()
            ready = set(wait_for([w.conn for w in busy] + [w.process.sentinel for w in busy], 0.1))
            now = time.perf_counter()
            for w in busy:
                key, wall = w.key, now - w.t0
                if w.conn in ready or w.process.sentinel in ready:
                    try:
                        answered, out = w.conn.recv() if w.conn.poll() else (None, None)
                    except (EOFError, OSError):
                        answered = None
                    if answered is None:  # it died with the call
                        w.process.join(5.0)
                        workers.remove(w)
                        w.kill()
                        lost = None if stopped_at else WorkerLost.died(w.process.exitcode)
                        on_done(key, None, lost, wall)
                        continue
                    w.key = None
                    if answered:
                        ran, value = out
                        on_done(key, value if ran else None, None, wall)
                    else:
                        on_done(key, None, out, wall)
                elif (limit is not None and wall > limit + GRACE) or (
                    stopped_at is not None and now - stopped_at > STOP_GRACE
                ):
                    workers.remove(w)
                    w.kill()
                    on_done(key, None, None if stopped_at else WorkerLost.killed(GRACE), wall)
    except BaseException:
        event.set()
        for w in workers:
            w.kill()
        raise
    for w in workers:
        w.close()


def describe_error(exc: BaseException) -> str:
    """One line for an error a run raised: a user's mistake (an `mjchain.MjchainError`) by its
    message, anything else by its type, message and where it was raised."""
    from .errors import MjchainError
    from .limits import RunTimeout

    if isinstance(exc, MjchainError | WorkerLost | RemoteError | RunTimeout):
        return str(exc)
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" ({last[0].filename}:{last[0].lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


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
