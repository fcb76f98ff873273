"""The run log written by a child process while the modes run.

Encoding a mode's ticks as JSON and compressing them costs about as much CPU as a third of the
MuJoCo physics (``docs/log.md``). `LogProcess` moves that work to a child process, forked at
the first run and serving this process's runs one after another: the modes hand it their
recorded blocks as they fill
(`mjchain.result.Recorder.flush`), the child encodes and writes them with the same
`mjchain.log.RunLogWriter` while the parent simulates on, and at the end of the run only the
last block and the file's summary section are left to wait for. The file holds the messages
the in-process writer writes, in the same order with the same values (a test asserts it; only
the padding of fixed-width numbers can differ, as the ticks come in other blocks).

The child ignores SIGINT and SIGTERM: the parent turns them into an interrupted run and
finalizes the log through the pipe (a block being sent when the signal comes is sent whole
first, `mjchain.log.InterruptGate.deferred`). If the parent dies, the child reads the end of the
pipe and finalizes what it received, whole blocks, without a summary, and renames it: a killed
run leaves a readable ``run.mcap`` in its temporary folder. A second signal that cuts a message
off in the middle breaks the pipe: the child finalizes what it received and the run fails
(`LogError`). The parent waits for the child's "done" before it returns. A failed child is
waited for, and the next run forks another; at exit the child is stopped and waited for.

`open_log` picks the child process where forking is safe (Linux, the main thread, no other
Python thread; `fork_is_safe`) and the in-process writer elsewhere; both have the same methods.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
import traceback
import warnings
from multiprocessing import Pipe
from pathlib import Path
from typing import Any

import numpy as np

from . import log as log_module
from .log import ENCODE_TICKS, LogError, RunLogWriter
from .result import ModeResult, TimeSeries

__all__ = ["LogProcess", "fork_is_safe", "open_log", "reap", "stop_servers"]

PIPE_BYTES = 1 << 20  # the pipe's buffer (Linux F_SETPIPE_SZ, best effort): blocks in flight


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


_EXITING: list[int] = []  # children that have finished their file and are exiting


def _wait(pid: int, flags: int) -> bool:
    """``waitpid``; whether the child is gone."""
    try:
        return os.waitpid(pid, flags)[0] == pid
    except ChildProcessError:  # reaped elsewhere
        return True


def reap(block: bool = False) -> None:
    """Collect the log children that have exited (all of them, waiting, with ``block``)."""
    flags = 0 if block else os.WNOHANG
    _EXITING[:] = [pid for pid in _EXITING if not _wait(pid, flags)]


atexit.register(reap, True)


class _Outcome:
    """A finished mode without its series: what `RunLogWriter.end_mode` records."""

    def __init__(self, result: ModeResult) -> None:
        self.mode, self.status, self.message = result.mode, result.status, result.message
        self.end_time, self.wall_time, self.info = result.end_time, result.wall_time, result.info
        self.n = result.series.n

    @property
    def series(self) -> Any:  # end_mode reads ``series.n`` only
        return self


MAX_BATCH_TICKS = 4096  # blocks already waiting in the pipe are encoded together, up to this


def _serve(
    conn,
    back,
    path: Path,
    scenario,
    versions: dict[str, str],
    modes: tuple[str, ...],
    options: dict[str, Any],
) -> bool:
    """One run's log: a `RunLogWriter` driven by the messages on ``conn`` until "finish" or
    "abort" (True: the server may take the next run) or the end of the pipe (False).

    Blocks that are already waiting when one is read (the mode runs faster than the child
    encodes, e.g. ``sampled``) are encoded together: a block has a fixed cost of about 2 ms."""
    writer = RunLogWriter(path, scenario, versions, modes, **options)
    try:
        back.send(("opened", None))
    except OSError:  # the parent has closed its end already: finalize what comes
        pass

    def table(shape) -> np.ndarray:  # the table's bytes follow its header as one message
        return np.frombuffer(conn.recv_bytes(), dtype=float).reshape(shape)

    ahead = None  # a message read while looking for more blocks
    try:
        while True:
            op, tables = None, []
            try:
                op, *args = ahead if ahead is not None else conn.recv()
                ahead = None
                if op == "table":
                    m, shape = args
                    tables = [table(shape)]
                    ticks = shape[0]
                    while ticks < MAX_BATCH_TICKS and conn.poll():
                        ahead = conn.recv()
                        if ahead[0] != "table" or ahead[1] != m:
                            break
                        tables.append(table(ahead[2]))
                        ticks += ahead[2][0]
                        ahead = None
                    writer.add_table(m, np.concatenate(tables) if len(tables) > 1 else tables[0])
                    continue
            except (EOFError, OSError):  # the parent is gone (maybe mid-message): keep what came
                if tables:
                    writer.add_table(m, np.concatenate(tables))
                return False
            if op == "begin":
                writer.begin_mode(*args)
            elif op == "end":
                writer.end_mode(*args)
            elif op == "finish":
                writer.finish(*args)
                back.send(("done", None))
                return True
            elif op == "abort":  # the run failed: finalize what came, without a summary
                writer.close()
                back.send(("closed", None))
                return True
            else:  # pragma: no cover - the parent sends only the above
                raise LogError(f"log process: unknown request {op!r}")
    finally:
        writer.close()


def _serve_forever(conn, back) -> None:
    """The server: one run after another (each opened by an "open" message), until the end
    of the pipe."""
    while True:
        try:
            op, *args = conn.recv()
        except (EOFError, OSError):
            return
        if op != "open":  # pragma: no cover - the parent opens every run first
            raise LogError(f"log process: expected a run to open, got {op!r}")
        if not _serve(conn, back, *args):
            return


def _set_pipe_size(fd: int) -> None:
    try:
        import fcntl

        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ", 1031), PIPE_BYTES)
    except (OSError, ImportError):  # not Linux, or above /proc/sys/fs/pipe-max-size
        pass


POLL_S = 0.5  # s between the checks that a child being waited for is still alive


class _Server:
    """The log child of this process: forked on first use, it writes one run's log after
    another (`_serve_forever`), so that a process running many scenarios (a one-worker suite,
    the benchmarks) pays for the fork and its copy-on-write pages once."""

    def __init__(self) -> None:
        recv, send = Pipe(duplex=False)
        back_recv, back_send = Pipe(duplex=False)
        _set_pipe_size(send.fileno())
        with warnings.catch_warnings():
            # Python ≥ 3.12 warns about forking a process with other OS threads. `open_log`
            # forks only without other Python threads (`fork_is_safe`); the native ones are
            # OpenBLAS's pool, which re-initialises in the child (pthread_atfork) and which
            # the child does not use.
            warnings.filterwarnings(
                "ignore", r"This process .* is multi-threaded", DeprecationWarning
            )
            pid = os.fork()
        if pid == 0:  # pragma: no cover - the child (coverage does not follow os.fork)
            code = 1
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
                send.close()  # (other servers' pipe ends: closed by _forget_servers at the fork)
                back_recv.close()
                try:
                    _serve_forever(recv, back_send)
                finally:
                    recv.close()  # a parent blocked on a full pipe gets EPIPE, not a hang
                code = 0
            except BaseException as exc:
                try:
                    text = (
                        str(exc)
                        if isinstance(exc, LogError | OSError)
                        else "".join(traceback.format_exception(exc))
                    )
                    back_send.send(("error", text))
                except BaseException:
                    pass
            finally:
                os._exit(code)
        recv.close()
        back_send.close()
        self.owner = os.getpid()
        self.pid: int | None = pid
        self.conn, self.back = send, back_recv
        self.busy = False
        _SERVERS.append(self)

    @property
    def usable(self) -> bool:
        return self.pid is not None and self.owner == os.getpid() and not self.busy

    def receive(self) -> tuple[str, str | None]:
        """The child's next word; ``("error", …)`` if it is gone without one."""
        try:
            while not self.back.poll(POLL_S):
                if self.pid is None or _wait(self.pid, os.WNOHANG):  # died without a word
                    if not self.back.poll():
                        self.pid = None
                        return "error", "the log process died"
            return self.back.recv()
        except (EOFError, OSError):
            return "error", None

    def stop(self, wait: bool = True) -> None:
        """Close the pipe (the child finalizes the run it has, then exits) and wait for it."""
        if self in _SERVERS:
            _SERVERS.remove(self)
        if self.pid is None:
            return
        if self.owner != os.getpid():  # inherited: not ours to wait for
            self.pid = None
            self.conn.close()
            self.back.close()
            return
        pid, self.pid = self.pid, None
        self.conn.close()
        self.back.close()
        _EXITING.append(pid)
        reap(block=wait)


_SERVERS: list[_Server] = []  # the first one usable is the shared one


def _forget_servers() -> None:
    """In a forked child (a suite worker, a new server, any fork): close the inherited ends of
    this process's server pipes, so that a server sees EOF when its own parent closes or dies,
    and forget them (they are not this process's children)."""
    for srv in _SERVERS:
        srv.pid = None
        srv.conn.close()
        srv.back.close()
    _SERVERS.clear()
    _EXITING.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_servers)


def _server() -> _Server:
    """A server free for a run: the shared one if it is alive and idle (nothing unread on its
    pipe), or a new one (then shared if none was)."""
    for srv in list(_SERVERS):
        if not srv.usable:
            continue
        if srv.back.poll() or _wait(srv.pid, os.WNOHANG):  # a stale word or EOF, or dead
            srv.stop()
            continue
        return srv
    return _Server()


@atexit.register
def stop_servers() -> None:
    """Stop this process's log servers and wait for them (at exit; or to have their CPU time
    counted, `resource.RUSAGE_CHILDREN`)."""
    for srv in list(_SERVERS):
        srv.stop()


class LogProcess:
    """`RunLogWriter`'s methods for one run, carried out by this process's log server (a forked
    child, see the module).

    Errors of the child (e.g. the disk is full) come back as `LogError` from the next call (the
    server is then gone; the next run forks another). A message cut off while it is sent (a
    second signal) breaks the pipe: the child finalizes what it received and later calls raise
    `LogError`. ``close()`` ends the run without a summary and waits until its file is
    finalized (idempotent).
    """

    def __init__(
        self,
        path: Path | str,
        scenario,
        versions: dict[str, str],
        modes: tuple[str, ...] = (),
        **options: Any,
    ) -> None:
        self.path = Path(path)
        self._error: str | None = None
        self._ready = False  # the server's "opened" (this run's file is open) not yet read
        # the server keeps the working directory and module defaults of its fork: resolve here
        options = {
            "compression": log_module.COMPRESSION,
            "chunk_size": log_module.CHUNK_SIZE,
            **options,
        }
        self.server: _Server | None = _server()
        self.server.busy = True
        try:
            self._send("open", self.path.absolute(), scenario, versions, tuple(modes), options)
        except BaseException:
            self._abandon()
            raise

    @property
    def pid(self) -> int | None:
        """The server's process id while this run is open."""
        return self.server.pid if self.server is not None else None

    def _expect(self, what: str) -> None:
        """Wait for the child's ``what`` (`LogError` with its message if it failed)."""
        if not self._ready:
            self._ready = True
            self._expect("opened")
        op, text = self.server.receive()
        if op != what:
            self._fail(text)

    def _fail(self, text: str | None = None):
        """Stop the server, and raise `LogError` with its report (read here if not given)."""
        srv = self.server
        try:  # the child's own report, if it could send one (after its "opened", if any)
            while text is None and srv.pid is not None and srv.back.poll(1.0):
                _, text = srv.back.recv()
        except (EOFError, OSError):
            pass
        self._error = text or "the log process ended without a report"
        self._abandon()
        raise LogError(f"{self.path}: writing the log failed: {self._error}")

    def _abandon(self) -> None:
        """Stop the server (it finalizes what it received) and wait for it."""
        if self.server is not None:
            srv, self.server = self.server, None
            srv.stop()

    def _send(self, *message: Any, data: memoryview | None = None) -> None:
        """Send ``message`` (pickled), then ``data`` as raw bytes if given."""
        srv = self.server
        if srv is None or srv.pid is None:
            raise LogError(
                f"{self.path}: the log is closed" + (f" ({self._error})" if self._error else "")
            )
        if not self._ready and srv.back.poll():  # the server's first word: opened or failed
            self._ready = True
            self._expect("opened")
        try:
            srv.conn.send(message)
            if data is not None:
                srv.conn.send_bytes(data)
        except OSError:  # the child died (BrokenPipeError)
            self._fail()
        except BaseException:  # cut off mid-message (a second signal): the pipe is unusable
            self._error = "a message to the log process was cut off (a second signal)"
            self._abandon()
            raise

    def begin_mode(self, m: str, channels: tuple[str, ...], dtypes: dict[str, str]) -> None:
        self._send("begin", m, tuple(channels), dict(dtypes))

    def add_table(self, m: str, table: np.ndarray) -> None:
        table = np.ascontiguousarray(table, dtype=float)
        self._send("table", m, table.shape, data=memoryview(table).cast("B"))

    def end_mode(self, result: ModeResult) -> None:
        self._send("end", _Outcome(result))

    def add_mode(self, result: ModeResult) -> None:
        """A finished mode (its whole series, in `ENCODE_TICKS` pieces; the child encodes it
        while the run goes on)."""
        series: TimeSeries = result.series
        names = tuple(series)
        self.begin_mode(result.mode, names, {c: str(series[c].dtype) for c in names})
        for lo in range(0, series.n, ENCODE_TICKS):
            self.add_table(
                result.mode,
                np.stack([series[c][lo : lo + ENCODE_TICKS] for c in names], axis=1).astype(float),
            )
        self.end_mode(result)

    def _end(self, request: str, answer: str, summary: Any = None) -> None:
        try:
            self._send(request, *(() if request == "abort" else (summary,)))
            self._expect(answer)
        except LogError:
            raise
        except BaseException:  # interrupted while the server may still be busy: not reusable
            self._abandon()
            raise
        self.server.busy = False  # free for the next run
        self.server = None

    def finish(self, summary: dict[str, Any] | None = None) -> Path:
        """Send the summary and wait until the child has finalized and renamed the file."""
        self._end("finish", "done", summary)
        return self.path

    def close(self) -> None:
        """End the run without a summary (after an error) and wait until the child has
        finalized the file; does nothing once finished."""
        if self.server is None:
            return
        try:
            self._end("abort", "closed")
        except LogError:  # the server is gone: what it wrote is finalized or lost with it
            self._abandon()
        except BaseException:  # this wait was cut short (a signal)
            self._abandon()
            raise

    def __enter__(self) -> LogProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_log(
    path: Path | str,
    scenario,
    versions: dict[str, str],
    modes: tuple[str, ...] = (),
    *,
    process: bool | None = None,
    **options: Any,
) -> LogProcess | RunLogWriter:
    """The run's log writer: a `LogProcess` if ``process`` (default: where `fork_is_safe`),
    else the in-process `RunLogWriter`."""
    if process is None:
        process = fork_is_safe()
    cls = LogProcess if process else RunLogWriter
    return cls(path, scenario, versions, modes, **options)
