"""Baseline controllers on the unicycle pose (SPEC §7): what a practitioner would use instead.

- ``kanayama`` (Kanayama, Kimura, Miyazaki, Noguchi, ICRA 1990), trajectory tracking: with the
  errors in the robot frame ``xe = cosθ (xr−x) + sinθ (yr−y)``, ``ye = −sinθ (xr−x) +
  cosθ (yr−y)``, ``θe = wrap(θr − θ)``: ``v = vr cos θe + kx xe``,
  ``ω = ωr + vr (ky ye + kθ sin θe)``; ``kx > 0`` (1/s), ``ky > 0`` (1/m²), ``kθ > 0`` (1/m).
  Linearised about the reference, ``ye`` is second order with natural frequency ``vr √ky`` and
  damping ``kθ / (2 √ky)``. With ``vr = 0`` the lateral terms vanish: it cannot stabilize a point.
- ``polar`` (Aicardi et al. 1995; Siegwart & Nourbakhsh §3.6), point stabilization to the
  reference's current pose ``(xg, yg, θg)``: ``ρ = ‖(xg−x, yg−y)‖``, ``α = wrap(atan2(yg−y,
  xg−x) − θ)``, ``β = wrap(θg − θ − α)``, ``v = kρ ρ``, ``ω = kα α + kβ β``; ``kρ > 0``,
  ``kβ < 0``, ``kα − kρ > 0``. With ``reverse`` and the goal behind (``|α| > π/2``) it drives
  backward: ``v = −kρ ρ`` with ``α``, ``β`` taken for the reversed heading ``θ + π`` (and the
  reversed goal heading ``θg + π``, so ``β`` keeps its formula). No feedforward.
- ``switching``: ``kanayama`` while the reference moves (``|vr| > v_switch`` or
  ``|ωr| > v_switch / 1 m``), ``polar`` while it stands still.

The laws are pure functions of floats or numpy arrays (m, rad, m/s, rad/s). Every mode runs the
same law: the ideal mode through `evaluate` (its right-hand side and its output), the sampled and
mujoco modes through `BaselineDigitalController` (`digital_controller` picks the digital
controller of any scenario). A baseline has no introduced state: the universal-only channels
(``x2d, V, W, z, e2, rate``) are NaN, so their summary figures are null; ``u1, u2`` are the
chained inputs of the command (``u1 = ω``, ``u2 = v − ω x3``), so ``control_spike_onset`` applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import ControlOutput, UniversalController
from .digital import ContinuousHeading, DigitalController
from .references import ReferenceSample
from .tracking import TrackingEval, row
from .transform import chained_inputs, cos_sin, to_chained, wrap_angle

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = [
    "BASELINE_KINDS",
    "BaselineDigitalController",
    "Kanayama",
    "Polar",
    "Switching",
    "digital_controller",
    "evaluate",
    "kanayama",
    "polar",
    "stopped",
    "switch_events",
    "switching",
]

BASELINE_KINDS = ("kanayama", "polar", "switching")
NAN = math.nan


def _select(cond, a, b):
    """``a if cond else b``, elementwise for arrays."""
    if isinstance(cond, bool | np.bool_):
        return a if cond else b
    return np.where(cond, a, b)


def _atan2(y, x):
    return math.atan2(y, x) if isinstance(y, float) and isinstance(x, float) else np.arctan2(y, x)


def kanayama(x, y, theta, xr, yr, thetar, vr, omegar, kx, ky, ktheta):
    """Kanayama's tracking law: ``(v m/s, ω rad/s)`` at pose ``(x, y, θ)`` for reference pose
    ``(xr, yr, θr)`` moving at ``(vr, ωr)``; gains ``kx`` 1/s, ``ky`` 1/m², ``kθ`` 1/m."""
    c, s = cos_sin(theta)
    dx, dy = xr - x, yr - y
    xe = c * dx + s * dy
    ye = -s * dx + c * dy
    cos_the, sin_the = cos_sin(wrap_angle(thetar - theta))
    return vr * cos_the + kx * xe, omegar + vr * (ky * ye + ktheta * sin_the)


def polar(x, y, theta, xg, yg, thetag, k_rho, k_alpha, k_beta, reverse=True):
    """The polar-coordinate point-stabilization law: ``(v m/s, ω rad/s)`` at pose ``(x, y, θ)``
    towards goal ``(xg, yg, θg)``; backward when the goal is behind and ``reverse``."""
    dx, dy = xg - x, yg - y
    rho = np.hypot(dx, dy) if isinstance(dx, np.ndarray) else math.hypot(dx, dy)
    bearing = _atan2(dy, dx)
    alpha = wrap_angle(bearing - theta)
    if reverse:
        back = np.abs(alpha) > 0.5 * math.pi
        back = bool(back) if isinstance(alpha, float) else back
        alpha = _select(back, wrap_angle(bearing - theta - math.pi), alpha)
        sign = _select(back, -1.0, 1.0)
    else:
        sign = 1.0
    beta = wrap_angle(thetag - theta - alpha)
    return sign * k_rho * rho, k_alpha * alpha + k_beta * beta


def stopped(vr, omegar, v_switch):
    """Whether the reference counts as standing still: ``|vr| ≤ v_switch`` (m/s) and
    ``|ωr| ≤ v_switch / 1 m`` (rad/s)."""
    out = (np.abs(vr) <= v_switch) & (np.abs(omegar) <= v_switch)
    return bool(out) if np.ndim(out) == 0 else out


class _NoIntroducedState:
    def initial_x2d(self, x1e, x2e, x3e) -> float:
        """A baseline has no introduced state: the modes carry a constant 0 (the hook the
        ideal mode calls on every controller)."""
        return 0.0


@dataclass(frozen=True)
class Kanayama(_NoIntroducedState):
    """Kanayama's tracking controller (gains ``kx`` 1/s, ``ky`` 1/m², ``ktheta`` 1/m)."""

    kx: float
    ky: float
    ktheta: float

    kind = "kanayama"

    def command(self, ref: ReferenceSample, x, y, theta):
        """``(v, ω)`` at the pose for the reference sample."""
        return kanayama(
            x, y, theta, ref.x, ref.y, ref.theta, ref.v, ref.omega, self.kx, self.ky, self.ktheta
        )


@dataclass(frozen=True)
class Polar(_NoIntroducedState):
    """The polar point-stabilization controller to the reference's current pose."""

    k_rho: float
    k_alpha: float
    k_beta: float
    reverse: bool = True

    kind = "polar"

    def command(self, ref: ReferenceSample, x, y, theta):
        """``(v, ω)`` at the pose for the reference sample."""
        return polar(
            x,
            y,
            theta,
            ref.x,
            ref.y,
            ref.theta,
            self.k_rho,
            self.k_alpha,
            self.k_beta,
            self.reverse,
        )


@dataclass(frozen=True)
class Switching(_NoIntroducedState):
    """`Kanayama` while the reference moves, `Polar` while it stands still (`stopped`)."""

    v_switch: float
    tracking: Kanayama
    stabilization: Polar

    kind = "switching"

    def command(self, ref: ReferenceSample, x, y, theta):
        """``(v, ω)`` at the pose for the reference sample."""
        return switching(ref, x, y, theta, self)


def switching(ref: ReferenceSample, x, y, theta, c: Switching):
    """The switching law: `kanayama` unless the reference is `stopped`, then `polar`."""
    still = stopped(ref.v, ref.omega, c.v_switch)
    if isinstance(still, bool):
        return (c.stabilization if still else c.tracking).command(ref, x, y, theta)
    vt, wt = c.tracking.command(ref, x, y, theta)
    vp, wp = c.stabilization.command(ref, x, y, theta)
    return np.where(still, vp, vt), np.where(still, wp, wt)


Baseline = Kanayama | Polar | Switching


def evaluate(controller, ref: ReferenceSample, x, y, theta, x2d) -> TrackingEval:
    """`mjchain.tracking.evaluate` for any controller: the universal law, or a baseline's.

    For a baseline the chained state and errors are those of the pose (the same transform), the
    law's universal-only outputs are NaN, ``ẋ2d = 0``, and ``(u1, u2)`` are the command's
    chained inputs.
    """
    if isinstance(controller, UniversalController):
        from .tracking import evaluate as universal

        return universal(controller, ref, x, y, theta, x2d)
    x1, x2, x3 = to_chained(x, y, theta)
    v, omega = controller.command(ref, x, y, theta)
    u1, u2 = chained_inputs(v, omega, x3)
    law = ControlOutput(u1, u2, 0.0, NAN, NAN, NAN, NAN, NAN)
    return TrackingEval(x1, x2, x3, x1 - ref.x1, x2 - ref.x2, x3 - ref.x3, law, v, omega)


class BaselineDigitalController(ContinuousHeading):
    """The zero-order-hold digital controller of a baseline: the interface of
    `mjchain.digital.DigitalController` the sampled and mujoco modes use (``tick`` with the
    same arguments, ``reference``, ``x2d``, and ``initial_heading`` from the shared
    `mjchain.digital.ContinuousHeading`).

    Args:
        controller: a `Kanayama`, `Polar` or `Switching`.
        reference: the closed-form reference.
        dt: control period (s).
    """

    __slots__ = ("controller", "dt", "reference", "x2d")

    def __init__(self, controller: Baseline, reference, dt: float):
        self.controller = controller
        self.reference = reference
        self.dt = dt
        self.x2d = 0.0  # no introduced state (finite, for the modes' divergence checks)

    def tick(self, k: int, x: float, y: float, theta: float, pose: tuple | None = None) -> tuple:
        """Control tick ``k`` (``t = k dt``) with pose ``(x m, y m, theta rad, continuous)``.

        Returns the row of `mjchain.result.CHANNELS`; its last two values are the held command
        ``(v m/s, ω rad/s)``. ``pose``, if given, is the ``(x, y, theta)`` the row records
        instead (the mujoco mode records the true pose, the law sees the measured one).
        """
        t = k * self.dt
        ref = self.reference.at(t)
        ev = evaluate(self.controller, ref, x, y, theta, 0.0)
        if pose is not None:
            x, y, theta = pose
        return row(t, x, y, theta, NAN, ref, ev)


def digital_controller(scenario: Scenario):
    """The digital controller of ``scenario``: `mjchain.digital.DigitalController` for a
    universal controller, `BaselineDigitalController` for a baseline."""
    c = scenario.controller
    if isinstance(c, UniversalController):
        return DigitalController(c, scenario.reference, scenario.dt)
    return BaselineDigitalController(c, scenario.reference, scenario.dt)


def switch_events(controller, series) -> list[dict[str, Any]]:
    """The switches of a `Switching` controller in a run's series: one per tick at which the law
    in use changes (decided by the recorded ``vr``, ``omegar``).

    Each: ``t`` (s), ``to`` (the law switched to), ``jump`` — the jump the switch itself causes,
    ``(v, ω)`` of the new law minus that of the old one at that tick's pose and reference
    (m/s, rad/s) — and ``command_jump``, the recorded command's change from the previous tick
    (which also holds the reference's own jump at a join). Empty for other controllers. The pose
    is the one the controller saw (the measured pose in the mujoco mode).
    """
    if not isinstance(controller, Switching) or series.n == 0:
        return []
    still = np.asarray(stopped(series["vr"], series["omegar"], controller.v_switch))
    idx = np.flatnonzero(still[1:] != still[:-1]) + 1
    out = []
    for i in idx.tolist():
        ref = ReferenceSample(
            *(float(series[c][i]) for c in ("xr", "yr", "thetar", "vr", "omegar")),
            *(float(series[c][i]) for c in ("x1r", "x2r", "x3r", "u1r", "u2r")),
        )
        seen = ("x_meas", "y_meas", "theta_meas") if "x_meas" in series else ("x", "y", "theta")
        pose = tuple(float(series[c][i]) for c in seen)  # the pose the controller saw
        new, old = (
            (controller.stabilization, controller.tracking)
            if still[i]
            else (controller.tracking, controller.stabilization)
        )
        vn, wn = new.command(ref, *pose)
        vo, wo = old.command(ref, *pose)
        out.append(
            {
                "t": float(series["t"][i]),
                "to": new.kind,
                "jump": {"v": _finite(vn - vo), "omega": _finite(wn - wo)},
                "command_jump": {
                    "v": _finite(series["v"][i] - series["v"][i - 1]),
                    "omega": _finite(series["omega"][i] - series["omega"][i - 1]),
                },
            }
        )
    return out


def _finite(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None
