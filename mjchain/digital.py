"""The digital controller shared by the ``sampled`` and ``mujoco`` modes (SPEC §6).

It runs at ``control_rate``: at each tick it reads a pose, evaluates the law (the same
`mjchain.tracking.evaluate` the ideal mode integrates), holds the resulting ``(v, ω)`` until the
next tick, and advances its own introduced state ``x2d`` by forward Euler,
``x2d ← x2d + ẋ2d / control_rate``.

`DigitalController.tick` is the reference implementation, written through
`mjchain.tracking.evaluate` and `mjchain.tracking.row`; `DigitalController.step` is the per-tick
fast path the modes run: the same transform and the same `mjchain.controllers.control_law`, the
same floating-point operations in the same order, without the intermediate named tuples, and
with the reference read from a table of `TABLE_TICKS` ticks (`Line.table`, `Circle.table`,
`Point.table`: the same doubles as ``reference.at(k * dt)``) filled a block at a time, so it
gives the same numbers bit for bit (``tests/test_digital.py`` asserts it over real runs).
"""

from __future__ import annotations

from math import cos, sin

from .controllers import UniversalController, control_law
from .references import Reference
from .tracking import TrackingEval, evaluate, row
from .transform import nearest_angle, unwrap_step

__all__ = ["TABLE_TICKS", "ContinuousHeading", "DigitalController"]

TABLE_TICKS = 256  # reference samples computed at a time by `DigitalController.step`


class ContinuousHeading:
    """The continuous heading a digital controller keeps (SPEC §1), shared by every digital
    controller (`DigitalController`, `mjchain.baselines.BaselineDigitalController`): needs
    ``reference`` and ``theta`` (the last continuous heading, rad, None before the first
    tick)."""

    __slots__ = ()

    def initial_heading(self, theta0: float) -> float:
        """The representative of ``theta0 mod 2π`` nearest ``θr(0)`` (SPEC §1)."""
        return nearest_angle(theta0, self.reference.at(0.0).theta)

    def unwrap(self, theta_measured: float) -> float:
        """Continue the heading from the last tick (rad)."""
        if self.theta is None:
            self.theta = self.initial_heading(theta_measured)
        else:
            self.theta = unwrap_step(self.theta, theta_measured)
        return self.theta


class DigitalController(ContinuousHeading):
    """Stateful zero-order-hold controller.

    Args:
        controller: the universal controller.
        reference: the closed-form reference.
        dt: control period (s).
    """

    __slots__ = ("_gains", "_k0", "_k1", "_refs", "controller", "dt", "reference", "theta", "x2d")

    def __init__(self, controller: UniversalController, reference: Reference, dt: float):
        self.controller = controller
        self.reference = reference
        self.dt = dt
        self.x2d: float | None = None
        self.theta: float | None = None  # last continuous heading (rad)
        self._gains = controller.gains
        self._k0 = self._k1 = 0  # `step`'s reference table holds ticks k0 ≤ k < k1
        self._refs: list[tuple] = []

    def tick(self, t: float, x: float, y: float, theta: float) -> tuple[TrackingEval, tuple]:
        """One control tick at time ``t`` (s) with pose ``(x, y, theta continuous)``.

        Returns the evaluation (its ``v``, ``omega`` are the held command) and the time-series
        row of `mjchain.result.CHANNELS`. ``x2d`` is initialised at the first tick by the
        controller's rule and advanced by Euler afterwards.
        """
        ref = self.reference.at(t)
        if self.x2d is None:
            x1e = theta - ref.x1
            ev0 = evaluate(self.controller, ref, x, y, theta, 0.0)
            self.x2d = self.controller.initial_x2d(x1e, ev0.x2e, ev0.x3e)
        x2d = self.x2d
        ev = evaluate(self.controller, ref, x, y, theta, x2d)
        self.x2d = x2d + ev.law.x2d_dot * self.dt
        return ev, row(t, x, y, theta, x2d, ref, ev)

    def step(self, k: int, x: float, y: float, theta: float, pose: tuple | None = None) -> tuple:
        """`tick`'s row at tick ``k`` (``t = k dt``), by the fast path (floats only; the same
        numbers bit for bit as ``tick(k * dt, x, y, theta)``).

        Returns the row of `mjchain.result.CHANNELS` for pose ``(x m, y m, theta rad,
        continuous)``; its last two values are the held command ``(v m/s, ω rad/s)``. ``pose``,
        if given, is the ``(x, y, theta)`` the row records instead (the mujoco mode records
        the true pose, the law sees the measured one).
        """
        if not self._k0 <= k < self._k1:
            self._k0, self._k1 = k, k + TABLE_TICKS
            self._refs = self.reference.table(k, k + TABLE_TICKS, self.dt)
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
