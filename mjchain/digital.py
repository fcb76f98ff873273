"""The digital controller shared by the ``sampled`` and ``mujoco`` modes (SPEC §6).

It runs at ``control_rate``: at each tick it reads a pose, evaluates the law (the same
`mjchain.tracking.evaluate` the ideal mode integrates), holds the resulting ``(v, ω)`` until the
next tick, and advances its own introduced state ``x2d`` by forward Euler,
``x2d ← x2d + ẋ2d / control_rate``.
"""

from __future__ import annotations

from .controllers import UniversalController
from .references import Reference
from .tracking import TrackingEval, evaluate, row
from .transform import nearest_angle, unwrap_step

__all__ = ["DigitalController"]


class DigitalController:
    """Stateful zero-order-hold controller.

    Args:
        controller: the universal controller.
        reference: the closed-form reference.
        dt: control period (s).
    """

    def __init__(self, controller: UniversalController, reference: Reference, dt: float):
        self.controller = controller
        self.reference = reference
        self.dt = dt
        self.x2d: float | None = None
        self.theta: float | None = None  # last continuous heading (rad)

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
