"""Baseline controllers on the unicycle pose (design §7): what a practitioner would use instead.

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

The laws are pure functions of floats or numpy arrays (m, rad, m/s, rad/s). They are registered
as plugins (`mjchain.registry`; entry points of group ``mjchain.controllers`` in mjchain's
pyproject) by the classes `Kanayama`, `Polar` and `Switching`, whose ``Params`` and conditions
(`baseline_violations`) live here; every mode calls the same ``command`` (`mjchain.digital`,
`mjchain.modes.ideal`). A baseline has no introduced state: the universal-only channels
(``x2d, V, W, z, e2, rate``) are NaN, so their summary figures are null; ``u1, u2`` are the
chained inputs of the command (``u1 = ω``, ``u2 = v − ω x3``), so ``control_spike_onset`` applies.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from .params import ParamsModel, PositiveReal, Real
from .plugin import Pose, ReferenceSample, Robot
from .transform import cos_sin, wrap_angle

__all__ = [
    "Kanayama",
    "KanayamaParams",
    "Polar",
    "PolarParams",
    "Switching",
    "SwitchingParams",
    "baseline_violations",
    "kanayama",
    "polar",
    "stopped",
    "switch_events",
    "switching",
]

NAN = math.nan
_TWO_PI = 2.0 * math.pi


def _select(cond, a, b):
    """``a if cond else b``, elementwise for arrays."""
    if isinstance(cond, bool | np.bool_):
        return a if cond else b
    return np.where(cond, a, b)


def _wrap(a):
    """`mjchain.transform.wrap_angle`, on arrays elementwise its float case's doubles."""
    if isinstance(a, float | int):
        return wrap_angle(a)
    return _wrap_array(np.asarray(a, dtype=float))


def _wrap_array(a: np.ndarray) -> np.ndarray:
    """`wrap_angle` of an array, elementwise the doubles of its float case (numpy's own
    formula differs in the last bit), so that a vectorized baseline in a batch is its single
    run bit for bit: ``math.remainder``
    (the exact IEEE remainder by 2π) is ``a − n 2π`` with ``n`` the nearest integer to
    ``a / 2π`` (ties to even); for ``|n| ≤ 2`` both the product and the difference are exact
    in floating point (Sterbenz), so numpy computes the same value; other angles (beyond
    ±5π) go through ``math.remainder`` one by one."""
    n = np.rint(a / _TWO_PI)  # (a NaN angle wraps to NaN; an infinite one too, with a warning)
    w = a - n * _TWO_PI  # exact for |n| ≤ 2
    over, under = w > math.pi, w < -math.pi  # n one off (a / 2π rounded near a half)
    w = np.where(over, w - _TWO_PI, np.where(under, w + _TWO_PI, w))
    n = n + over - under
    tie = (np.abs(w) == math.pi) & (np.remainder(n, 2.0) != 0.0)  # ±π: n even (IEEE)
    w = np.where(tie, w - np.copysign(_TWO_PI, w), w)
    far = ~(np.abs(n) <= 2.0)  # (NaN, infinities and large angles too)
    if far.any():
        w[far] = [math.remainder(v, _TWO_PI) if math.isfinite(v) else math.nan for v in a[far]]
    return np.where(w == -math.pi, math.pi, w)


def _hypot(x, y):
    """``math.hypot``, elementwise for arrays (numpy's own differs in the last bit)."""
    if not isinstance(x, np.ndarray) and not isinstance(y, np.ndarray):
        return math.hypot(x, y)
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    values = map(math.hypot, x.ravel().tolist(), y.ravel().tolist())
    return np.fromiter(values, float, x.size).reshape(x.shape)


def _atan2(y, x):
    return math.atan2(y, x) if isinstance(y, float) and isinstance(x, float) else np.arctan2(y, x)


def kanayama(x, y, theta, xr, yr, thetar, vr, omegar, kx, ky, ktheta):
    """Kanayama's tracking law: ``(v m/s, ω rad/s)`` at pose ``(x, y, θ)`` for reference pose
    ``(xr, yr, θr)`` moving at ``(vr, ωr)``; gains ``kx`` 1/s, ``ky`` 1/m², ``kθ`` 1/m."""
    c, s = cos_sin(theta)
    dx, dy = xr - x, yr - y
    xe = c * dx + s * dy
    ye = -s * dx + c * dy
    cos_the, sin_the = cos_sin(_wrap(thetar - theta))
    return vr * cos_the + kx * xe, omegar + vr * (ky * ye + ktheta * sin_the)


def polar(x, y, theta, xg, yg, thetag, k_rho, k_alpha, k_beta, reverse=True):
    """The polar-coordinate point-stabilization law: ``(v m/s, ω rad/s)`` at pose ``(x, y, θ)``
    towards goal ``(xg, yg, θg)``; backward when the goal is behind and ``reverse``."""
    dx, dy = xg - x, yg - y
    rho = _hypot(dx, dy)
    bearing = _atan2(dy, dx)
    alpha = _wrap(bearing - theta)
    if reverse:
        back = np.abs(alpha) > 0.5 * math.pi
        back = bool(back) if isinstance(alpha, float) else back
        alpha = _select(back, _wrap(bearing - theta - math.pi), alpha)
        sign = _select(back, -1.0, 1.0)
    else:
        sign = 1.0
    beta = _wrap(thetag - theta - alpha)
    return sign * k_rho * rho, k_alpha * alpha + k_beta * beta


def stopped(vr, omegar, v_switch):
    """Whether the reference counts as standing still: ``|vr| ≤ v_switch`` (m/s) and
    ``|ωr| ≤ v_switch / 1 m`` (rad/s)."""
    out = (np.abs(vr) <= v_switch) & (np.abs(omegar) <= v_switch)
    return bool(out) if np.ndim(out) == 0 else out


# Defaults for this robot (wheel-speed limit 1.755 m/s, the paper's start 1.4 m from the
# reference): Kanayama's ky = 4 1/m², kθ = 4 1/m give a critically damped lateral response
# (kθ / (2 √ky) = 1) at vr √ky = 2 rad/s at 1 m/s, kx = 1 1/s a 1 s along-track time constant;
# polar kρ = 0.5 1/s asks 0.7 m/s at 1.4 m (inside the limit), kα = 1.5, kβ = −0.3 meet the
# strong-stability condition kα + 5/3 kβ − 2/π kρ > 0.
class KanayamaParams(ParamsModel):
    kx: Real = Field(1.0, description="1/s, along-track gain (> 0)")
    ky: Real = Field(4.0, description="1/m², lateral gain (> 0)")
    ktheta: Real = Field(4.0, description="1/m, heading gain (> 0)")


class PolarParams(ParamsModel):
    k_rho: Real = Field(0.5, description="1/s (> 0)")
    k_alpha: Real = Field(1.5, description="1/s (k_alpha − k_rho > 0)")
    k_beta: Real = Field(-0.3, description="1/s (< 0)")
    reverse: Annotated[bool, Field(strict=True)] = Field(
        True, description="drive backward to a goal behind the robot (|α| > π/2)"
    )


class SwitchingParams(ParamsModel):
    v_switch: PositiveReal = Field(
        0.01, description="m/s; below it (and |ωr| below v_switch / 1 m) the reference is stopped"
    )
    tracking: KanayamaParams = KanayamaParams()
    stabilization: PolarParams = PolarParams()


def baseline_violations(c) -> list[str]:
    """The conditions a baseline's gains break (``docs/controllers.md``), as human-readable
    strings (empty: they hold)."""
    out = []
    if isinstance(c, KanayamaParams):
        for name in ("kx", "ky", "ktheta"):
            if not getattr(c, name) > 0:
                out.append(f"{name} > 0 required, got {name} = {getattr(c, name)}")
    if isinstance(c, PolarParams):
        if not c.k_rho > 0:
            out.append(f"k_rho > 0 required, got k_rho = {c.k_rho}")
        if not c.k_beta < 0:
            out.append(f"k_beta < 0 required, got k_beta = {c.k_beta}")
        if not c.k_alpha - c.k_rho > 0:
            out.append(
                f"k_alpha − k_rho > 0 required, got k_alpha = {c.k_alpha}, k_rho = {c.k_rho}"
            )
    if isinstance(c, SwitchingParams):
        out += [f"tracking: {p}" for p in baseline_violations(c.tracking)]
        out += [f"stabilization: {p}" for p in baseline_violations(c.stabilization)]
    return out


class _Baseline:
    """What the three baselines share as plugins: vectorized (every law works on arrays), no
    state, the conditions of `baseline_violations`."""

    kind: str
    vectorized = True

    def __init__(self, params, *, robot: Robot | None = None, reference=None, dt=None) -> None:
        self.params = params

    @staticmethod
    def violations(params) -> list[str]:
        return baseline_violations(params)


class Kanayama(_Baseline):
    """Kanayama's tracking controller (gains ``kx`` 1/s, ``ky`` 1/m², ``ktheta`` 1/m)."""

    Params = KanayamaParams
    kind = "kanayama"
    conditions = "the kanayama law's conditions (design §7)"

    def command(self, t: float, pose: Pose, ref: ReferenceSample):
        """``(v, ω)`` at the pose for the reference sample."""
        p = self.params
        return kanayama(
            pose.x, pose.y, pose.theta, ref.x, ref.y, ref.theta, ref.v, ref.omega,
            p.kx, p.ky, p.ktheta,
        )  # fmt: skip


class Polar(_Baseline):
    """The polar point-stabilization controller to the reference's current pose."""

    Params = PolarParams
    kind = "polar"
    conditions = "the polar law's conditions (design §7)"

    def command(self, t: float, pose: Pose, ref: ReferenceSample):
        """``(v, ω)`` at the pose for the reference sample."""
        p = self.params
        return polar(
            pose.x, pose.y, pose.theta, ref.x, ref.y, ref.theta,
            p.k_rho, p.k_alpha, p.k_beta, p.reverse,
        )  # fmt: skip


class Switching(_Baseline):
    """`Kanayama` while the reference moves, `Polar` while it stands still (`stopped`)."""

    Params = SwitchingParams
    kind = "switching"
    conditions = "the switching law's conditions (design §7)"

    def __init__(self, params, *, robot: Robot | None = None, reference=None, dt=None) -> None:
        super().__init__(params)
        self.tracking = Kanayama(params.tracking)
        self.stabilization = Polar(params.stabilization)

    def command(self, t: float, pose: Pose, ref: ReferenceSample):
        """``(v, ω)`` at the pose for the reference sample."""
        return switching(t, pose, ref, self)

    def figures(self, series) -> dict[str, Any]:
        """The mode summary's ``switches`` (`switch_events`)."""
        return {"switches": switch_events(self, series)}


def switching(t, pose: Pose, ref: ReferenceSample, c: Switching):
    """The switching law: `kanayama` unless the reference is `stopped`, then `polar`."""
    still = stopped(ref.v, ref.omega, c.params.v_switch)
    if isinstance(still, bool):
        return (c.stabilization if still else c.tracking).command(t, pose, ref)
    vt, wt = c.tracking.command(t, pose, ref)
    vp, wp = c.stabilization.command(t, pose, ref)
    return np.where(still, vp, vt), np.where(still, wp, wt)


def switch_events(controller: Switching, series) -> list[dict[str, Any]]:
    """The switches of a `Switching` controller in a run's series: one per tick at which the law
    in use changes (decided by the recorded ``vr``, ``omegar``).

    Each: ``t`` (s), ``to`` (the law switched to), ``jump`` — the jump the switch itself causes,
    ``(v, ω)`` of the new law minus that of the old one at that tick's pose and reference
    (m/s, rad/s) — and ``command_jump``, the recorded command's change from the previous tick
    (which also holds the reference's own jump at a join). The pose is the one the controller
    saw (the measured pose in the mujoco mode).
    """
    if series.n == 0:
        return []
    still = np.asarray(stopped(series["vr"], series["omegar"], controller.params.v_switch))
    idx = np.flatnonzero(still[1:] != still[:-1]) + 1
    out = []
    for i in idx.tolist():
        ref = ReferenceSample(
            *(float(series[c][i]) for c in ("xr", "yr", "thetar", "vr", "omegar")),
            *(float(series[c][i]) for c in ("x1r", "x2r", "x3r", "u1r", "u2r")),
        )
        seen = ("x_meas", "y_meas", "theta_meas") if "x_meas" in series else ("x", "y", "theta")
        pose = Pose(*(float(series[c][i]) for c in seen))  # the pose the controller saw
        new, old = (
            (controller.stabilization, controller.tracking)
            if still[i]
            else (controller.tracking, controller.stabilization)
        )
        t = float(series["t"][i])
        vn, wn = new.command(t, pose, ref)
        vo, wo = old.command(t, pose, ref)
        out.append(
            {
                "t": t,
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
