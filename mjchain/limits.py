"""Bounds on a run's wall time: what ends a run that would otherwise never end.

`run_limit` is the wall-clock limit of one mode of a run (``--run-timeout SECONDS`` on every
command that runs scenarios, ``run_timeout=`` in the API; default `DEFAULT_RUN_TIMEOUT`): a
mode still running after it ends with status ``timeout`` (`RunTimeout`), the run's other modes
and a suite's or sweep's other runs go on. In this process it is a `signal.setitimer` alarm
(the main thread only: a run elsewhere, e.g. in a thread of a notebook, is not bounded here),
repeated every `REPEAT` s until the mode has ended, so a plugin that catches the first
`RunTimeout` gets another. A worker process (`mjchain.jobs.run_pool`) is also killed by its
parent when a call outlives its limit by `GRACE` s (a plugin stuck where no signal reaches).

`MAX_PHYSICS_STEPS` bounds the work of one mujoco run before it starts: control ticks × physics
steps per tick (a robot with ``timestep 1e-7`` at 100 Hz takes 10⁵ steps a tick), and the same
for ``check-robot``'s open-loop validation (`MAX_CHECK_STEPS`, a check is interactive);
beyond it the run is refused with the count.

`memory_limit` is what a run, a sweep or a batch may take of this machine's memory (half of
it); `check_run_memory` and `check_sweep_memory` refuse, before anything is built, work whose
estimate (ticks × modes, points × runs: the `*_BYTES` figures, measured) exceeds it
(`ResourceError`, with the estimate); `batch_runs` is how many runs of a batch fit (a sweep's
chunks shrink to it: the rows are streamed to disk chunk by chunk).
"""

from __future__ import annotations

import math
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import MSG_ARGUMENT, ArgumentError, MjchainError

__all__ = [
    "DEFAULT_RUN_TIMEOUT",
    "GRACE",
    "MAX_CHECK_STEPS",
    "MAX_PHYSICS_STEPS",
    "REPEAT",
    "ResourceError",
    "RunTimeout",
    "batch_runs",
    "check_run_memory",
    "check_run_timeout",
    "check_sweep_memory",
    "memory_limit",
    "run_limit",
]

DEFAULT_RUN_TIMEOUT = 3600.0  # s per mode of a run: generous (a 10⁷-tick mujoco run is ~5 min)
REPEAT = 1.0  # s between alarms once the limit is reached
GRACE = 30.0  # s a worker gets beyond its calls' limits before its parent kills it
MAX_PHYSICS_STEPS = 10**8  # per run: 10⁷ ticks of 10 steps (the default robot takes 5 at 100 Hz)
MAX_CHECK_STEPS = 4 * 10**6  # check-robot's validation (the default robot takes 10⁴)

# bytes, measured (peak resident memory over a run's length): a single run's mode keeps its
# ticks as Python rows while it runs (6.7 KB a tick of the sampled mode at 2·10⁵ ticks), the
# modes before it their arrays (0.5 KB a tick); a batch 6 float arrays per run and tick; a
# sweep a scenario per grid point (5.3 KB: 10⁶ points grew to 5.3 GB) and a row per run
RUN_BYTES_PER_TICK = 7_000
KEPT_BYTES_PER_TICK = 600
BATCH_BYTES_PER_RUN_TICK = 64
POINT_BYTES = 6_000
ROW_BYTES = 2_000
MEMORY_FRACTION = 0.5  # of the machine's physical memory
MEMORY_VARIABLE = "MJCHAIN_MEMORY_LIMIT"  # bytes, instead

MSG_TIMEOUT = (
    "timeout: still running after the run's wall-clock limit of {limit:g} s (--run-timeout)"
)


class RunTimeout(BaseException):
    """A mode ran past its wall-clock limit (a `BaseException`, so that a plugin's ``except
    Exception`` does not turn it into its own error)."""

    status = "timeout"

    def __init__(self, limit: float) -> None:
        super().__init__(MSG_TIMEOUT.format(limit=limit))
        self.limit = limit


def check_run_timeout(value) -> float | None:
    """``value`` (s) if it is a number > 0 (``math.inf`` or None: no limit); else
    `ArgumentError`."""
    if value is None:
        return None
    ok = isinstance(value, int | float) and not isinstance(value, bool) and value > 0
    if not ok or math.isnan(value):
        raise ArgumentError(
            MSG_ARGUMENT.format(
                name="run_timeout", expected="a number of seconds > 0", got=repr(value)
            )
        )
    return None if math.isinf(value) else float(value)


@contextmanager
def run_limit(seconds: float | None) -> Iterator[None]:
    """Within the block, `RunTimeout` is raised once ``seconds`` have passed (then every
    `REPEAT` s), if this is the main thread and ``seconds`` is not None."""
    usable = (
        seconds is not None
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return
    live = [True]

    def on_alarm(signum, frame) -> None:
        if live[0]:
            raise RunTimeout(seconds)

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds, REPEAT)
    try:
        yield
    finally:
        live[0] = False
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


class ResourceError(MjchainError):
    """Work refused before it starts: its estimated memory exceeds `memory_limit`."""


def memory_limit() -> int:
    """Bytes a run, a sweep or a batch may use: ``MJCHAIN_MEMORY_LIMIT`` (bytes) if set, else
    `MEMORY_FRACTION` of the physical memory (8 GB where the system does not say)."""
    given = os.environ.get(MEMORY_VARIABLE)
    if given:
        try:
            return max(int(float(given)), 1)
        except ValueError:
            raise ArgumentError(
                MSG_ARGUMENT.format(
                    name=MEMORY_VARIABLE, expected="a number of bytes", got=repr(given)
                )
            ) from None
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 16 * 10**9
    return int(MEMORY_FRACTION * total)


def _whose() -> str:
    return MEMORY_VARIABLE if os.environ.get(MEMORY_VARIABLE) else "half of this machine's memory"


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_run_memory(label: str, ticks: int, modes: int) -> None:
    """Refuse a run of ``ticks`` control ticks in ``modes`` modes whose memory would exceed
    `memory_limit` (`ResourceError` naming ``label``, its estimate and the limit)."""
    need = ticks * (RUN_BYTES_PER_TICK + max(modes - 1, 0) * KEPT_BYTES_PER_TICK)
    limit = memory_limit()
    if need > limit:
        raise ResourceError(
            f"{label}: duration × control_rate: expected a run that fits in {_gb(limit)} "
            f"({_whose()}), got {ticks} ticks × {modes} mode(s): about "
            f"{_gb(need)} ({RUN_BYTES_PER_TICK / 1e3:g} KB a tick)"
        )


def check_sweep_memory(label: str, points: int, runs: int) -> None:
    """Refuse a sweep of ``points`` grid points and ``runs`` rows whose scenarios and rows
    would exceed `memory_limit`, before any point is built."""
    need = points * POINT_BYTES + runs * ROW_BYTES
    limit = memory_limit()
    if need > limit:
        raise ResourceError(
            f"{label}: expected a sweep that fits in {_gb(limit)} ({_whose()}), got "
            f"{points} grid points and {runs} runs: about {_gb(need)} "
            f"({POINT_BYTES / 1e3:g} KB a point, {ROW_BYTES / 1e3:g} KB a row)"
        )


def batch_runs(label: str, ticks: int, wanted: int) -> int:
    """How many runs of ``ticks`` ticks a batch may hold (at most ``wanted``, at least 1);
    `ResourceError` if not even one fits."""
    per_run = (ticks + 1) * BATCH_BYTES_PER_RUN_TICK
    fit = memory_limit() // per_run
    if fit < 1:
        raise ResourceError(
            f"{label}: expected a run that fits in {_gb(memory_limit())} ({_whose()}), got "
            f"{ticks} ticks: about {_gb(per_run)} a run in a batch"
        )
    return max(1, min(wanted, fit))
