"""The unicycle ↔ 3-D chained-form transform (design §1, paper eq. 21 with its typo corrected).

Unicycle: ``ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω`` (m, rad, m/s, rad/s).
Chained form: ``ẋ1 = u1, ẋ2 = u2, ẋ3 = x2 u1``.

The transform is global and exact::

    x1 = θ
    x2 = x cos θ + y sin θ
    x3 = x sin θ − y cos θ
    u1 = ω
    u2 = v − ω x3            (so v = u2 + u1 x3)

``θ`` must be continuous (unwrapped): a 2π jump in ``x1`` is a fake error of 2π.

Every function here is pure and works on Python floats (the fast path, used every control
tick) and on numpy arrays of any shape alike.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "chained_inputs",
    "cos_sin",
    "nearest_angle",
    "to_chained",
    "to_unicycle",
    "unicycle_inputs",
    "unwrap_step",
    "wrap_angle",
]

_TWO_PI = 2.0 * math.pi


def cos_sin(theta):
    """``(cos θ, sin θ)``: by `math` for a float (the per-tick case), by numpy for arrays."""
    if type(theta) is float or isinstance(theta, float | int):  # the per-tick case first
        return math.cos(theta), math.sin(theta)
    return np.cos(theta), np.sin(theta)


def to_chained(x, y, theta):
    """Unicycle pose ``(x m, y m, θ rad)`` → chained state ``(x1 rad, x2 m, x3 m)``."""
    c, s = cos_sin(theta)
    return theta, x * c + y * s, x * s - y * c


def to_unicycle(x1, x2, x3):
    """Chained state ``(x1, x2, x3)`` → unicycle pose ``(x, y, θ)``; inverse of `to_chained`."""
    c, s = cos_sin(x1)
    return x2 * c + x3 * s, x2 * s - x3 * c, x1


def chained_inputs(v, omega, x3):
    """Unicycle inputs ``(v m/s, ω rad/s)`` at chained state ``x3`` (m) → ``(u1, u2)``."""
    return omega, v - omega * x3


def unicycle_inputs(u1, u2, x3):
    """Chained inputs ``(u1, u2)`` at chained state ``x3`` (m) → ``(v m/s, ω rad/s)``."""
    return u2 + u1 * x3, u1


def wrap_angle(a):
    """Wrap an angle (rad) to ``(−π, π]``."""
    if isinstance(a, float | int):
        w = math.remainder(a, _TWO_PI)  # in [−π, π]
        return math.pi if w == -math.pi else w
    w = np.remainder(np.asarray(a, dtype=float) + np.pi, _TWO_PI) - np.pi  # in [−π, π)
    return np.where(w == -np.pi, np.pi, w)


def nearest_angle(a: float, target: float) -> float:
    """The representative of ``a mod 2π`` nearest ``target`` (rad).

    design §1: the robot's initial heading is taken as the representative of ``θ(0) mod 2π``
    nearest the reference heading ``θr(0)``.
    """
    return target + wrap_angle(a - target)


def unwrap_step(previous, measured):
    """Continue a continuous angle: the value ``≡ measured (mod 2π)`` nearest ``previous`` (rad).

    ``nearest_angle(measured, previous)``, written out for floats (it runs twice per tick). On
    numpy arrays (``measured`` an array), each element on its own, to the same doubles: the
    IEEE remainder by ``fmod`` (exact) and the one exact correction into (−π, π].
    """
    if isinstance(measured, np.ndarray):
        w = np.fmod(measured - previous, _TWO_PI)
        return previous + np.where(w > np.pi, w - _TWO_PI, np.where(w <= -np.pi, w + _TWO_PI, w))
    w = math.remainder(measured - previous, _TWO_PI)
    return previous + (math.pi if w == -math.pi else w)
