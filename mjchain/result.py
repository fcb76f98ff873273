"""Run results: per-tick time series and the outcome of one mode.

A `TimeSeries` holds one numpy array per channel, one row per control tick (``t`` = 0, dt, …).
The MCAP logger and the plots consume it; `mjchain.metrics` reduces it to the summary.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = [
    "CHANNELS",
    "CHANNEL_UNITS",
    "MUJOCO_CHANNELS",
    "ModeResult",
    "Recorder",
    "Status",
    "TimeSeries",
    "empty_series",
]

Status = Literal["ok", "stalled", "diverged", "interrupted"]

# Channels every mode records at every control tick, with units.
CHANNEL_UNITS: dict[str, str] = {
    "t": "s",
    # robot pose (theta continuous, unwrapped)
    "x": "m", "y": "m", "theta": "rad",
    # reference pose and inputs
    "xr": "m", "yr": "m", "thetar": "rad", "vr": "m/s", "omegar": "rad/s",
    # chained state of the robot, of the reference, and the errors xi - xir
    "x1": "rad", "x2": "m", "x3": "m",
    "x1r": "rad", "x2r": "m", "x3r": "m",
    "x1e": "rad", "x2e": "m", "x3e": "m",
    # controller internals
    "x2d": "1", "V": "1", "W": "1", "z": "m", "e2": "m", "rate": "rad/s",
    # controls: chained, reference chained, unicycle
    "u1": "rad/s", "u2": "m/s", "u1r": "rad/s", "u2r": "m/s", "v": "m/s", "omega": "rad/s",
}
CHANNELS: tuple[str, ...] = tuple(CHANNEL_UNITS)

# Extra channels of the mujoco mode.
MUJOCO_CHANNEL_UNITS: dict[str, str] = {
    "wheel_l_cmd": "rad/s", "wheel_r_cmd": "rad/s",  # commanded, after saturation
    "wheel_l": "rad/s", "wheel_r": "rad/s",  # measured joint speeds
    "saturated": "bool",
    "roll": "rad", "pitch": "rad",
    # the pose the controller saw (true pose + seeded noise); x, y, theta are the true pose
    "x_meas": "m", "y_meas": "m", "theta_meas": "rad",
}
MUJOCO_CHANNELS: tuple[str, ...] = tuple(MUJOCO_CHANNEL_UNITS)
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


class Recorder:
    """Collects one row (a tuple in ``channels`` order) per tick; cheap in the control loop."""

    def __init__(self, channels: tuple[str, ...]) -> None:
        self.channels = channels
        self.rows: list[tuple] = []
        self.append = self.rows.append

    def series(self) -> TimeSeries:
        """The recorded series."""
        if not self.rows:
            return empty_series(self.channels)
        table = np.array(self.rows, dtype=float).reshape(-1, len(self.channels))
        data = {c: table[:, i].copy() for i, c in enumerate(self.channels)}
        if "saturated" in data:
            data["saturated"] = data["saturated"].astype(bool)
        return TimeSeries(data)


def empty_series(channels: tuple[str, ...] = CHANNELS) -> TimeSeries:
    """A series with no ticks."""
    return TimeSeries({c: np.empty(0) for c in channels})


@dataclass
class ModeResult:
    """What one simulation mode produced.

    Attributes:
        mode: ``ideal`` | ``sampled`` | ``mujoco``.
        status: ``ok``, ``stalled`` (work bound reached), ``diverged`` (non-finite or unstable
            state, solver failure) or ``interrupted``.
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
