"""The digital controller shared by the ``sampled`` and ``mujoco`` modes (SPEC §6).

It runs at ``control_rate``: at each tick it reads a pose, evaluates the law, holds the
resulting ``(v, ω)`` until the next tick, and advances its own introduced state ``x2d`` by
forward Euler, ``x2d ← x2d + ẋ2d / control_rate``.

`DigitalController.tick` is written on floats for speed: the transform of `mjchain.transform`
and `mjchain.tracking.evaluate` written out around the one `mjchain.controllers.control_law`,
with the reference read from a block of `TABLE_TICKS` ticks (`Reference.at` on an array of
tick times: the same doubles as ``reference.at(k * dt)``). ``tests/test_digital.py`` asserts
that it gives, bit for bit, what `mjchain.tracking.evaluate` and `mjchain.tracking.row` give.
"""

from __future__ import annotations

from math import cos, sin

import numpy as np

from .controllers import UniversalController, control_law
from .references import Reference
from .transform import nearest_angle

__all__ = ["TABLE_TICKS", "ContinuousHeading", "DigitalController"]

TABLE_TICKS = 256  # reference samples computed at a time by `DigitalController.tick`


class ContinuousHeading:
    """The initial continuous heading every digital controller starts from (SPEC §1), shared
    by `DigitalController` and `mjchain.baselines.BaselineDigitalController`: needs
    ``reference``."""

    __slots__ = ()

    def initial_heading(self, theta0: float) -> float:
        """The representative of ``theta0 mod 2π`` nearest ``θr(0)`` (SPEC §1)."""
        return nearest_angle(theta0, self.reference.at(0.0).theta)


class DigitalController(ContinuousHeading):
    """Stateful zero-order-hold controller.

    Args:
        controller: the universal controller.
        reference: the closed-form reference.
        dt: control period (s).
    """

    __slots__ = ("_gains", "_k0", "_k1", "_refs", "controller", "dt", "reference", "x2d")

    def __init__(self, controller: UniversalController, reference: Reference, dt: float):
        self.controller = controller
        self.reference = reference
        self.dt = dt
        self.x2d: float | None = None
        self._gains = controller.gains
        self._k0 = self._k1 = 0  # the reference table holds ticks k0 ≤ k < k1
        self._refs: list[tuple] = []

    def tick(self, k: int, x: float, y: float, theta: float, pose: tuple | None = None) -> tuple:
        """Control tick ``k`` (``t = k dt``) with pose ``(x m, y m, theta rad, continuous)``.

        Returns the row of `mjchain.result.CHANNELS`; its last two values are the held command
        ``(v m/s, ω rad/s)``. ``x2d`` is initialised at the first tick by the controller's rule
        and advanced by Euler after every tick. ``pose``, if given, is the ``(x, y, theta)`` the
        row records instead (the mujoco mode records the true pose, the law sees the measured
        one).
        """
        if not self._k0 <= k < self._k1:
            self._k0, self._k1 = k, k + TABLE_TICKS
            times = np.arange(k, k + TABLE_TICKS, dtype=np.int64) * self.dt  # = k * dt exactly
            sample = self.reference.at(times)  # constant fields are floats
            n = TABLE_TICKS
            columns = (a.tolist() if isinstance(a, np.ndarray) else [a] * n for a in sample)
            self._refs = list(zip(*columns, strict=False))  # (equal lengths; strict costs 20 %)
        xr, yr, thetar, vr, omegar, x1r, x2r, x3r, u1r, u2r = self._refs[k - self._k0]
        c, s = cos(theta), sin(theta)  # to_chained(x, y, theta), written out
        x2, x3 = x * c + y * s, x * s - y * c
        x1e, x2e, x3e = theta - x1r, x2 - x2r, x3 - x3r
        x2d = self.x2d
        if x2d is None:
            x2d = self.controller.initial_x2d(x1e, x2e, x3e)
        u1, u2, x2d_dot, V, W, z, e2, rate = control_law(
            x1e, x2e, x3e, x2r, u1r, u2r, x2d, self._gains
        )
        dt = self.dt
        self.x2d = x2d + x2d_dot * dt
        x1 = theta
        if pose is not None:
            x, y, theta = pose
        return (  # v, omega = unicycle_inputs(u1, u2, x3), written out
            k * dt,
            x,
            y,
            theta,
            xr,
            yr,
            thetar,
            vr,
            omegar,
            x1,
            x2,
            x3,
            x1r,
            x2r,
            x3r,
            x1e,
            x2e,
            x3e,
            x2d,
            V,
            W,
            z,
            e2,
            rate,
            u1,
            u2,
            u1r,
            u2r,
            u2 + u1 * x3,
            u1,
        )
