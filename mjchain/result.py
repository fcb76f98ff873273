"""Run results: per-tick time series and the outcome of one mode.

A `TimeSeries` holds one numpy array per channel, one row per control tick (``t`` = 0, dt, …).
The MCAP log (`mjchain.log`) and the plots consume it; `mjchain.metrics` reduces it to the
summary.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from itertools import chain
from typing import Any, Literal

import numpy as np

__all__ = [
    "BLOCK_TICKS",
    "BOOL_CHANNELS",
    "CHANNELS",
    "CHANNEL_UNITS",
    "MUJOCO_CHANNELS",
    "ModeResult",
    "Recorder",
    "Sink",
    "Status",
    "TimeSeries",
    "channel_dtype",
    "empty_series",
    "next_flush",
    "series_of",
]

Status = Literal["ok", "stalled", "diverged", "interrupted", "error", "timeout", "crashed"]

# Channels every mode records at every control tick, with units.
CHANNEL_UNITS: dict[str, str] = {
    "t": "s",
    # robot pose (theta continuous, unwrapped)
    "x": "m",
    "y": "m",
    "theta": "rad",
    # reference pose and inputs
    "xr": "m",
    "yr": "m",
    "thetar": "rad",
    "vr": "m/s",
    "omegar": "rad/s",
    # chained state of the robot, of the reference, and the errors xi - xir
    "x1": "rad",
    "x2": "m",
    "x3": "m",
    "x1r": "rad",
    "x2r": "m",
    "x3r": "m",
    "x1e": "rad",
    "x2e": "m",
    "x3e": "m",
    # controller internals
    "x2d": "1",
    "V": "1",
    "W": "1",
    "z": "m",
    "e2": "m",
    "rate": "rad/s",
    # controls: chained, reference chained, unicycle
    "u1": "rad/s",
    "u2": "m/s",
    "u1r": "rad/s",
    "u2r": "m/s",
    "v": "m/s",
    "omega": "rad/s",
}
CHANNELS: tuple[str, ...] = tuple(CHANNEL_UNITS)

# Extra channels of the mujoco mode.
MUJOCO_CHANNEL_UNITS: dict[str, str] = {
    "wheel_l_cmd": "rad/s",
    "wheel_r_cmd": "rad/s",  # commanded, after saturation
    "wheel_l": "rad/s",
    "wheel_r": "rad/s",  # measured joint speeds
    "saturated": "bool",
    "roll": "rad",
    "pitch": "rad",
    # the pose the controller saw (true pose + seeded noise); x, y, theta are the true pose
    "x_meas": "m",
    "y_meas": "m",
    "theta_meas": "rad",
}
MUJOCO_CHANNELS: tuple[str, ...] = tuple(MUJOCO_CHANNEL_UNITS)
BOOL_CHANNELS = frozenset({"saturated"})  # the channels that are not floats
CHANNEL_UNITS.update(MUJOCO_CHANNEL_UNITS)


@dataclass(frozen=True)
class TimeSeries(Mapping[str, np.ndarray]):
    """Channels of equal length, one row per control tick. ``ts["x"]`` or ``ts.x``."""

    data: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        lengths = {k: len(v) for k, v in self.data.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"channels of unequal length: {lengths}")

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    def __getattr__(self, key: str) -> np.ndarray:
        try:
            return self.__dict__["data"][key]
        except KeyError:
            raise AttributeError(key) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.data)

    def __len__(self) -> int:
        return len(self.data)

    @property
    def n(self) -> int:
        """Number of ticks recorded."""
        return len(self.data["t"]) if "t" in self.data else 0


# Ticks a digital mode records between two `Recorder.flush` calls: the granularity of the
# runaway check (`mjchain.runner.RunawayCheck`: a runaway mode stops at the end of the block)
# and of the mujoco mode's noise draws.
BLOCK_TICKS = 256
# The last block before the end of a run is cut short to this many ticks (when the blocks fed a
# streaming log, what it still had to write at the end; kept, since where a runaway mode stops
# decides which MuJoCo warnings its result reports).
TAIL_TICKS = 32


def next_flush(k: int, n: int) -> int:
    """The tick after which a mode flushes next, its last flush being after tick ``k`` (−1 at
    the start) in a run of ticks ``0 … n``: every `BLOCK_TICKS` ticks, and at ``n −
    TAIL_TICKS``."""
    nxt, tail = k + BLOCK_TICKS, n - TAIL_TICKS
    return tail if k < tail < nxt else nxt


# ``sink(channels, table) -> rows kept``: takes each flushed block (a float table, one row per
# tick, columns in ``channels`` order) and says how many of its rows the run keeps (all of them,
# or fewer to end the run at a tick of that block).
Sink = Callable[[tuple[str, ...], np.ndarray], int]


class Recorder:
    """Collects one row (a tuple in ``channels`` order) per tick; cheap in the control loop.

    ``append(row)`` is the list's own ``append``. ``flush()`` turns the rows collected since the
    last flush into a float table (a block), hands it to ``sink`` if there is one, and keeps it;
    modes call it after the ticks `next_flush` gives.
    A sink that keeps fewer rows than the block holds ends the run: ``flush()`` returns False
    and the rest of the block is dropped (``stopped`` is then True). ``series()`` flushes the
    rest.
    """

    def __init__(self, channels: tuple[str, ...], sink: Sink | None = None) -> None:
        self.channels = channels
        self.rows: list[tuple] = []
        self.append = self.rows.append
        self.sink = sink
        self.blocks: list[np.ndarray] = []
        self.stopped = False

    def flush(self) -> bool:
        """Move the pending rows into a block (through the sink); False if the run must stop."""
        if not self.rows or self.stopped:
            self.rows.clear()
            return not self.stopped
        nc = len(self.channels)
        table = np.fromiter(
            chain.from_iterable(self.rows), float, count=len(self.rows) * nc
        ).reshape(-1, nc)
        self.rows.clear()
        keep = len(table)
        try:
            if self.sink is not None:
                keep = self.sink(self.channels, table)
        finally:  # kept even if the sink raised (a signal): the caller reconciles with it
            if keep < len(table):
                table, self.stopped = table[:keep], True
            self.blocks.append(table)
        return not self.stopped

    def series(self) -> TimeSeries:
        """The recorded series (flushing the pending rows first)."""
        self.flush()
        return series_of(self.channels, self.blocks)


def series_of(channels: tuple[str, ...], blocks: list[np.ndarray]) -> TimeSeries:
    """The series of consecutive float tables (`Recorder` blocks) of ``channels``."""
    if not blocks:
        return empty_series(channels)
    table = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
    data = {c: table[:, i].astype(channel_dtype(c)) for i, c in enumerate(channels)}
    return TimeSeries(data)


def channel_dtype(channel: str) -> str:
    """The numpy dtype of a channel in a `TimeSeries` (the float tables hold every one)."""
    return "bool" if channel in BOOL_CHANNELS else "float64"


def empty_series(channels: tuple[str, ...] = CHANNELS) -> TimeSeries:
    """A series with no ticks."""
    return TimeSeries({c: np.empty(0) for c in channels})


@dataclass
class ModeResult:
    """What one simulation mode produced.

    Attributes:
        mode: ``ideal`` | ``sampled`` | ``mujoco``.
        status: ``ok``, ``stalled`` (work bound reached), ``diverged`` (non-finite or unstable
            state, solver failure), ``interrupted`` or ``error`` (the controller raised or
            returned something other than a pair of numbers; ``message`` says what),
            ``timeout`` (past its wall-clock limit, `mjchain.limits.run_limit`) or, in a suite
            or a sweep, ``crashed`` (its worker process died).
        end_time: simulated time reached (s).
        series: the per-tick time series up to ``end_time``.
        info: mode-specific facts (solver, tolerances, evaluations, saturated ticks, …).
        message: why a run did not end ``ok`` (empty otherwise).
        wall_time: s.
    """

    mode: str
    status: Status
    end_time: float
    series: TimeSeries
    info: dict[str, Any] = field(default_factory=dict)
    message: str = ""
    wall_time: float = 0.0
