"""Reference trajectories in closed form (SPEC §2).

A reference is a unicycle trajectory with known ``(xr, yr, θr, vr, ωr)(t)``; it maps to chained
form through the same transform as the robot (`mjchain.transform`): ``u1r = ωr``,
``u2r = vr − ωr x3r``. One method, ``at(t)``, evaluates a reference at a float ``t`` (s) or at
an array of times, with the same doubles either way; on an array, a field that does not vary
(a line's heading, a point's pose) is the float itself, which broadcasts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = ["Circle", "Line", "Point", "Reference", "ReferenceSample"]


class ReferenceSample(NamedTuple):
    """A reference evaluated at time(s) ``t``: pose, inputs, chained state and chained inputs.

    Units: x, y, x2, x3 in m; theta, x1 in rad; v in m/s; omega, u1 in rad/s; u2 in m/s.
    """

    x: float
    y: float
    theta: float
    v: float
    omega: float
    x1: float
    x2: float
    x3: float
    u1: float
    u2: float


def _sample(x, y, theta, v, omega, s, c) -> ReferenceSample:
    """The sample of pose ``(x, y, theta)`` (with ``s, c = sin θ, cos θ``) and inputs ``(v,
    omega)``, floats or arrays of times. The chained state and inputs are `to_chained` and
    `chained_inputs`, written out on ``s, c``."""
    x2, x3 = x * c + y * s, x * s - y * c
    return ReferenceSample(x, y, theta, v, omega, theta, x2, x3, omega, v - omega * x3)


def _sin_cos(a):
    """``(sin a, cos a)`` by `math`, elementwise for an array: the same doubles for a float and
    for the same float in an array (numpy's own may differ in the last bit). With this, the
    formulas below (+ − × only otherwise, which numpy rounds exactly as Python does) give a
    tick's reference bit for bit whether it is asked for alone or in a block."""
    if isinstance(a, float | int):
        return math.sin(a), math.cos(a)
    values = a.tolist()
    return (
        np.fromiter(map(math.sin, values), float, len(values)).reshape(a.shape),
        np.fromiter(map(math.cos, values), float, len(values)).reshape(a.shape),
    )


def _times(t):
    return t if isinstance(t, float | int) else np.asarray(t, dtype=float)


@dataclass(frozen=True)
class Line:
    """Straight line from pose ``(x0 m, y0 m, theta0 rad)`` at speed ``speed`` (m/s), ``ωr = 0``."""

    x0: float
    y0: float
    theta0: float
    speed: float

    kind = "line"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, a float or an array of times)."""
        t = _times(t)
        s, c = _sin_cos(self.theta0)
        d = self.speed * t
        return _sample(self.x0 + d * c, self.y0 + d * s, self.theta0, self.speed, 0.0, s, c)


@dataclass(frozen=True)
class Circle:
    """Circle from pose ``(x0, y0, theta0)`` at ``speed`` (m/s), signed ``radius`` (m, > 0 = CCW).

    ``ωr = vr / R``, ``θr = θ0 + ωr t``, ``xr = x0 + R (sin θr − sin θ0)``,
    ``yr = y0 − R (cos θr − cos θ0)``.
    """

    x0: float
    y0: float
    theta0: float
    speed: float
    radius: float

    kind = "circle"

    def __post_init__(self) -> None:
        if self.radius == 0.0:
            raise ValueError("circle radius must be nonzero")

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, a float or an array of times)."""
        t = _times(t)
        r = self.radius
        w = self.speed / r
        th = self.theta0 + w * t
        s, c = _sin_cos(th)
        s0, c0 = _sin_cos(self.theta0)
        return _sample(self.x0 + r * (s - s0), self.y0 - r * (c - c0), th, self.speed, w, s, c)


@dataclass(frozen=True)
class Point:
    """A fixed pose ``(x0, y0, theta0)``: ``vr = ωr = 0`` (point stabilization)."""

    x0: float
    y0: float
    theta0: float

    kind = "point"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, a float or an array of times)."""
        s, c = _sin_cos(self.theta0)
        return _sample(self.x0, self.y0, self.theta0, 0.0, 0.0, s, c)


Reference = Line | Circle | Point
