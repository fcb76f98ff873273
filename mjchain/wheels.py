"""Differential-drive wheel-speed mapping (pure functions, no state).

Conventions (SI units throughout):

* ``v``      forward speed of the axle midpoint, m/s;
* ``omega``  yaw rate, rad/s (counter-clockwise positive);
* ``omega_l``, ``omega_r``  wheel angular velocities, rad/s (positive rolls the robot forward);
* ``r``      wheel radius, m;
* ``b``      track width (distance between the wheel contact points), m.

The functions use plain arithmetic only, so they take python floats (the fast path used on
every control tick) and also work element-wise on numpy arrays (`saturate` by its own array
path, for the batched engines of `mjchain.batch`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["body_speeds", "saturate", "wheel_speeds"]


def wheel_speeds(v, omega, r, b):
    """Map body speeds to wheel speeds (inverse kinematics).

    ``omega_l = (v - omega * b / 2) / r`` and ``omega_r = (v + omega * b / 2) / r``.

    Args:
        v: forward speed of the axle midpoint, m/s.
        omega: yaw rate, rad/s.
        r: wheel radius, m (> 0).
        b: track width, m (> 0).

    Returns:
        ``(omega_l, omega_r)`` in rad/s.
    """
    half = 0.5 * omega * b
    return (v - half) / r, (v + half) / r


def body_speeds(omega_l, omega_r, r, b):
    """Map wheel speeds to body speeds (forward kinematics).

    ``v = r (omega_r + omega_l) / 2`` and ``omega = r (omega_r - omega_l) / b``.

    Args:
        omega_l: left wheel angular velocity, rad/s.
        omega_r: right wheel angular velocity, rad/s.
        r: wheel radius, m (> 0).
        b: track width, m (> 0).

    Returns:
        ``(v, omega)``: forward speed in m/s and yaw rate in rad/s.
    """
    return 0.5 * r * (omega_r + omega_l), r * (omega_r - omega_l) / b


def saturate(omega_l, omega_r, limit):
    """Scale a wheel-speed pair into ``[-limit, limit]``, preserving its ratio.

    If ``max(|omega_l|, |omega_r|) > limit`` BOTH speeds are multiplied by the same factor
    ``limit / max(|omega_l|, |omega_r|)``, so the ratio ``omega_r / omega_l`` -- i.e. the commanded
    path curvature ``omega / v`` -- is kept and only the speed along the path is reduced. The
    larger wheel speed then equals the limit exactly. Below the limit the inputs are returned
    unchanged.

    On numpy arrays of pairs (the same shape), each pair is saturated on its own, by the same
    rule and the same doubles; ``saturated`` is then a boolean array.

    Args:
        omega_l: left wheel angular velocity, rad/s.
        omega_r: right wheel angular velocity, rad/s.
        limit: wheel-speed limit, rad/s (> 0).

    Returns:
        ``(omega_l, omega_r, saturated)``: the (possibly scaled) speeds in rad/s and whether
        scaling was applied.

    Raises:
        ValueError: if ``limit`` is not positive (or is NaN).
    """
    if not limit > 0.0:
        raise ValueError(f"wheel-speed limit must be > 0 rad/s, got {limit!r}")
    if isinstance(omega_l, np.ndarray):
        return _saturate_arrays(omega_l, omega_r, limit)
    peak = max(abs(omega_l), abs(omega_r))
    if peak <= limit:
        return omega_l, omega_r, False
    scale = limit / peak
    sl = omega_l * scale
    sr = omega_r * scale
    # Make the capped wheel hit the limit exactly (scale * peak may round to limit +- 1 ulp).
    if abs(omega_l) == peak:
        sl = limit if omega_l > 0 else -limit
    if abs(omega_r) == peak:
        sr = limit if omega_r > 0 else -limit
    return sl, sr, True


def _saturate_arrays(wl: np.ndarray, wr: np.ndarray, limit: float):
    """`saturate` on arrays: the pairs above ``limit`` scaled by one factor each (the curvature
    kept), the larger wheel exactly at the limit."""
    al, ar = np.abs(wl), np.abs(wr)
    peak = np.maximum(al, ar)
    sat = peak > limit
    if not sat.any():
        return wl, wr, sat
    scale = np.where(sat, limit / np.where(sat, peak, 1.0), 1.0)
    sl, sr = np.where(sat, wl * scale, wl), np.where(sat, wr * scale, wr)
    sl = np.where(sat & (al == peak), np.copysign(limit, wl), sl)
    sr = np.where(sat & (ar == peak), np.copysign(limit, wr), sr)
    return sl, sr, sat
