"""Unicycle kinematics: the continuous right-hand side and the exact zero-order-hold step."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["arc_step", "unicycle_rhs"]


def unicycle_rhs(theta: float, v: float, omega: float) -> tuple[float, float, float]:
    """``(ẋ, ẏ, θ̇) = (v cos θ, v sin θ, ω)`` (m/s, m/s, rad/s)."""
    return v * math.cos(theta), v * math.sin(theta), omega


def arc_step(x, y, theta, v, omega, h: float):
    """Exact unicycle motion over ``h`` s under constant ``(v m/s, ω rad/s)``: a closed-form arc.

    Written through the chord ``2 sin(ωh/2)/ω = h sinc(ωh/2)`` so that it stays exact and
    well-conditioned as ``ω → 0`` (a straight segment).

    On numpy arrays (``omega`` an array; the others arrays of its shape or floats), each run
    is stepped on its own by the same arc and the same series below ``|ω h / 2| = 1e-6``.
    """
    if isinstance(omega, np.ndarray):
        return _arc_step_arrays(x, y, theta, v, omega, h)
    half = 0.5 * omega * h
    if abs(half) > 1e-6:
        chord = h * math.sin(half) / half
    else:  # series of sin(a)/a, error < 1e-25
        chord = h * (1.0 - half * half / 6.0)
    mid = theta + half
    return x + v * chord * math.cos(mid), y + v * chord * math.sin(mid), theta + omega * h


def _arc_step_arrays(x, y, theta, v, omega: np.ndarray, h: float):
    half = 0.5 * omega * h
    small = np.abs(half) <= 1e-6
    if small.any():  # (sin(a)/a where |a| > 1e-6, its series elsewhere: no 0/0 computed)
        safe = np.where(small, 1.0, half)
        chord = h * np.sin(safe) / safe
        hs = half[small]
        chord[small] = h * (1.0 - hs * hs / 6.0)
    else:
        chord = h * np.sin(half) / half
    mid = theta + half
    return x + v * chord * np.cos(mid), y + v * chord * np.sin(mid), theta + omega * h
