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
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import MSG_ARGUMENT, ArgumentError

__all__ = [
    "DEFAULT_RUN_TIMEOUT",
    "GRACE",
    "MAX_CHECK_STEPS",
    "MAX_PHYSICS_STEPS",
    "REPEAT",
    "RunTimeout",
    "check_run_timeout",
    "run_limit",
]

DEFAULT_RUN_TIMEOUT = 3600.0  # s per mode of a run: generous (a 10⁷-tick mujoco run is ~5 min)
REPEAT = 1.0  # s between alarms once the limit is reached
GRACE = 30.0  # s a worker gets beyond its calls' limits before its parent kills it
MAX_PHYSICS_STEPS = 10**8  # per run: 10⁷ ticks of 10 steps (the default robot takes 5 at 100 Hz)
MAX_CHECK_STEPS = 4 * 10**6  # check-robot's validation (the default robot takes 10⁴)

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
