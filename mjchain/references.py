"""Reference trajectories in closed form (SPEC §2).

A reference is a unicycle trajectory with known ``(xr, yr, θr, vr, ωr)(t)``; it maps to chained
form through the same transform as the robot (`mjchain.transform`): ``u1r = ωr``,
``u2r = vr − ωr x3r``. Evaluation works on a float ``t`` (s) and on numpy arrays of times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .transform import chained_inputs, to_chained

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


def _sample(x, y, theta, v, omega) -> ReferenceSample:
    x1, x2, x3 = to_chained(x, y, theta)
    u1, u2 = chained_inputs(v, omega, x3)
    return ReferenceSample(x, y, theta, v, omega, x1, x2, x3, u1, u2)


def _is_scalar(t) -> bool:
    return isinstance(t, float | int)


def _ticks(k0: int, k1: int, dt: float) -> np.ndarray:
    """``[k * dt for k in range(k0, k1)]`` as an array: the same doubles (an exact int → float
    conversion, then one rounded product)."""
    return np.arange(k0, k1, dtype=np.int64) * dt


def _table(x, y, theta, v, omega, c, s) -> list[tuple]:
    """Rows of `_sample` from arrays (or floats, broadcast) of the pose and inputs, with
    ``c, s = cos θ, sin θ`` already evaluated by `math` (elementwise + − × only below, which
    numpy rounds exactly as Python floats do)."""
    x2, x3 = x * c + y * s, x * s - y * c
    u2 = v - omega * x3
    n = len(x2)
    x, y, theta, v, omega, x2, x3, u2 = (
        a.tolist() if isinstance(a, np.ndarray) else [a] * n
        for a in (x, y, theta, v, omega, x2, x3, u2)
    )
    return list(zip(x, y, theta, v, omega, theta, x2, x3, omega, u2, strict=True))


@dataclass(frozen=True)
class Line:
    """Straight line from pose ``(x0 m, y0 m, theta0 rad)`` at speed ``speed`` (m/s), ``ωr = 0``."""

    x0: float
    y0: float
    theta0: float
    speed: float

    kind = "line"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array)."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        if _is_scalar(t):
            d = self.speed * t
            return _sample(self.x0 + d * c, self.y0 + d * s, self.theta0, self.speed, 0.0)
        t = np.asarray(t, dtype=float)
        d = self.speed * t
        full = np.full_like(t, 1.0)
        return _sample(
            self.x0 + d * c, self.y0 + d * s, self.theta0 * full, self.speed * full, 0.0 * full
        )

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``, bit for bit, vectorised."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        d = self.speed * _ticks(k0, k1, dt)
        return _table(self.x0 + d * c, self.y0 + d * s, self.theta0, self.speed, 0.0, c, s)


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
        """Evaluate at time ``t`` (s, float or array)."""
        r = self.radius
        w = self.speed / r
        if _is_scalar(t):
            th = self.theta0 + w * t
            sin, cos = math.sin, math.cos
            v, om = self.speed, w
        else:
            t = np.asarray(t, dtype=float)
            th = self.theta0 + w * t
            sin, cos = np.sin, np.cos
            v, om = np.full_like(t, self.speed), np.full_like(t, w)
        x = self.x0 + r * (sin(th) - math.sin(self.theta0))
        y = self.y0 - r * (cos(th) - math.cos(self.theta0))
        return _sample(x, y, th, v, om)

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``, bit for bit, vectorised (the sines
        and cosines by `math`, numpy's may differ in the last bit)."""
        r = self.radius
        w = self.speed / r
        th = self.theta0 + w * _ticks(k0, k1, dt)
        angles, n = th.tolist(), len(th)
        sin = np.fromiter(map(math.sin, angles), float, n)
        cos = np.fromiter(map(math.cos, angles), float, n)
        x = self.x0 + r * (sin - math.sin(self.theta0))
        y = self.y0 - r * (cos - math.cos(self.theta0))
        return _table(x, y, th, self.speed, w, cos, sin)


@dataclass(frozen=True)
class Point:
    """A fixed pose ``(x0, y0, theta0)``: ``vr = ωr = 0`` (point stabilization)."""

    x0: float
    y0: float
    theta0: float

    kind = "point"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array)."""
        if _is_scalar(t):
            return _sample(self.x0, self.y0, self.theta0, 0.0, 0.0)
        full = np.ones_like(np.asarray(t, dtype=float))
        return _sample(self.x0 * full, self.y0 * full, self.theta0 * full, 0 * full, 0 * full)

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``: one constant row."""
        return [tuple(self.at(0.0))] * max(0, k1 - k0)


Reference = Line | Circle | Point
