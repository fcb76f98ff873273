"""Worker processes: they never outlive the process that started them, and one that dies
fails its own call only.

`run_workers` is the pool beneath `mjchain.jobs.run_pool`: each worker process
(`_worker_main`) runs one call at a time; one that ends mid-call (``os._exit``, a segfault,
the kernel's out-of-memory killer) or is killed past its call's limit is a `WorkerLost` of
that call alone (`status_of`: ``crashed`` or ``timeout``), and the calls after it go to a new
worker. A worker ends by ``os._exit``: threads a plugin left running do not keep it alive.

A suite's, a leaderboard's or a sweep's worker calls `die_with_parent` when it starts (the
pools' initializer). On Linux the kernel then kills it (SIGKILL) the moment its parent exits,
however the parent exits (``kill -9`` included): no orphan finishes a run into a folder nobody
owns any more, or waits forever for work. Elsewhere a daemon thread polls the parent's pid
and ends the worker within `POLL` s of its parent's death.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from .signals import InterruptGate

__all__ = [
    "MAX_WORKERS",
    "POLL",
    "RemoteError",
    "WorkerLost",
    "die_with_parent",
    "run_workers",
    "status_of",
]

POLL = 0.5  # s, the fallback's polling period
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent: int | None = None) -> None:
    """End this process when ``parent`` (default: the current parent) exits.

    Called in the child. If ``parent`` has already exited (it died before this call), the
    child exits at once.
    """
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux") and _pdeathsig():
        if os.getppid() != parent:  # the parent died before the signal was armed
            os._exit(1)
        return

    def watch() -> None:
        while os.getppid() == parent:
            threading.Event().wait(POLL)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="mjchain-parent-watch", daemon=True).start()


def _pdeathsig() -> bool:
    """Ask the Linux kernel for SIGKILL on the parent's death (prctl); False if it refused."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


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


# --------------------------------------------------------------------------- stops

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


def run_workers(ctx, calls, on_done, jobs: int, stop, limit) -> None:
    """`mjchain.jobs.run_pool` in ``jobs`` worker processes of the multiprocessing context
    ``ctx``: each runs one call at a time; one that dies, or is killed ``limit`` +
    `mjchain.limits.GRACE` s into a call, fails that call only (`WorkerLost`) and the next
    calls go to a new worker."""
    from multiprocessing.connection import wait as wait_for

    from .limits import GRACE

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
