"""Disturbances (SPEC §8): when each applies in a mode, how it is applied, and what it did.

- ``kidnap``: the robot's pose jumps by ``(dx m, dy m, dθ rad)`` in the world frame, in every
  mode, before the controller reads the pose at the first control tick at or after ``at``; the
  controller's own state (``x2d``, the unwrapped heading) is untouched.
- ``push``: a world-frame force ``(x, y)`` N on the chassis (MuJoCo's ``xfrc_applied``, at its
  centre of mass) from the first tick at or after ``at`` to the first tick at or after
  ``at + duration`` (at least one control period); mujoco only.
- ``slip``: the wheels' sliding friction is ``friction`` from the first tick at or after
  ``start`` to the first at or after ``end``, then restored; mujoco only.

A physics-only disturbance is not applied in a kinematic mode, and its summary says so.
`Schedule` is what a mode runs (events by tick, and the record of what it applied, which the
mode puts in its ``info["disturbances"]``, so it is logged); `disturbance_summary` turns that
and the mode's series into the per-disturbance figures of ``summary.json``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .metrics import position_error

if TYPE_CHECKING:
    from .result import ModeResult
    from .scenario import Scenario

__all__ = [
    "NOT_PHYSICS",
    "NOT_REACHED",
    "PHYSICS_ONLY",
    "RECOVERY_HOLD",
    "Schedule",
    "disturbance_summary",
    "first_tick_at",
    "recovery_time",
]

PHYSICS_ONLY = frozenset({"push", "slip"})  # applied by the mujoco mode only
RECOVERY_HOLD = 1.0  # s: recovered once the error stays below analysis.recovered_error this long
NOT_PHYSICS = "not applied: a physics-only disturbance (mujoco mode only)"
NOT_REACHED = "not applied: the run ended before it"


def first_tick_at(t: float, dt: float) -> int:
    """The first control tick ``k`` with ``k dt ≥ t`` (``t`` s, ``dt`` s), robust to the
    rounding of ``t / dt`` (30 s at 100 Hz is tick 3000)."""
    ratio = t / dt
    if not ratio < 1e15:  # far beyond any run (MAX_TICKS), or not finite: never reached
        return 1 << 62
    k = round(ratio)
    if k * dt < t - 1e-9 * max(1.0, abs(t)):
        k += 1
    return max(k, 0)


class Schedule:
    """The disturbances of ``scenario`` as events at control ticks of ``mode``.

    ``events``: tick → ``[(index, action)]`` with action ``kidnap``, ``push_on``, ``push_off``,
    ``slip_on`` or ``slip_off``; ``applied``: index → time (s) it was applied.
    """

    def __init__(self, scenario: Scenario, mode: str) -> None:
        self.mode = mode
        self.dt = scenario.dt
        self.specs = scenario.spec.disturbances
        self.applied: dict[int, float] = {}
        self.events: dict[int, list[tuple[int, str]]] = {}
        physics = mode == "mujoco"
        for i, d in enumerate(self.specs):
            if d.kind == "kidnap":
                self._add(first_tick_at(d.at, self.dt), i, "kidnap")
            elif physics and d.kind == "push":
                on = first_tick_at(d.at, self.dt)
                self._add(on, i, "push_on")
                self._add(max(on + 1, first_tick_at(d.at + d.duration, self.dt)), i, "push_off")
            elif physics and d.kind == "slip":
                on = first_tick_at(d.start, self.dt)
                self._add(on, i, "slip_on")
                self._add(max(on + 1, first_tick_at(d.end, self.dt)), i, "slip_off")
        self._saved_friction: dict[int, Any] = {}

    def _add(self, k: int, i: int, action: str) -> None:
        self.events.setdefault(k, []).append((i, action))

    @property
    def kidnap_ticks(self) -> list[int]:
        """The ticks at which a kidnap happens, in order."""
        return sorted(k for k, ev in self.events.items() if any(a == "kidnap" for _, a in ev))

    def kidnap(self, k: int, x: float, y: float, theta: float) -> tuple[float, float, float]:
        """The pose after the kidnaps of tick ``k`` (m, m, rad; theta continuous)."""
        for i, action in self.events.get(k, ()):
            if action == "kidnap":
                d = self.specs[i]
                x, y, theta = x + d.dx, y + d.dy, theta + d.dtheta
                self.applied[i] = k * self.dt
        return x, y, theta

    def fire_mujoco(self, k: int, robot) -> None:
        """Apply the events of tick ``k`` to a `mjchain.robot.DiffDriveRobot`, before its pose
        is read (kidnap: ``qpos`` moved, the chassis velocity turned with it, ``mj_forward``)."""
        import mujoco

        from .robot import ROOT_JOINT, WHEEL_JOINTS

        model, data = robot.model, robot.data
        root = model.joint(ROOT_JOINT)
        chassis = int(root.bodyid[0])
        for i, action in self.events.get(k, ()):
            d = self.specs[i]
            if action == "kidnap":
                a, dof = int(root.qposadr[0]), int(root.dofadr[0])
                data.qpos[a] += d.dx
                data.qpos[a + 1] += d.dy
                if d.dtheta:
                    h = 0.5 * d.dtheta  # q ← q_z(dθ) ⊗ q; the world-frame velocity turns too
                    rot = np.array([math.cos(h), 0.0, 0.0, math.sin(h)])
                    q = np.empty(4)
                    mujoco.mju_mulQuat(q, rot, data.qpos[a + 3 : a + 7].copy())
                    data.qpos[a + 3 : a + 7] = q
                    c, s = math.cos(d.dtheta), math.sin(d.dtheta)
                    vx, vy = float(data.qvel[dof]), float(data.qvel[dof + 1])
                    data.qvel[dof], data.qvel[dof + 1] = c * vx - s * vy, s * vx + c * vy
                mujoco.mj_forward(model, data)
            elif action == "push_on":
                data.xfrc_applied[chassis, 0:3] = (d.force.x, d.force.y, 0.0)
            elif action == "push_off":
                data.xfrc_applied[chassis, 0:3] = 0.0
                continue
            elif action == "slip_on":
                bodies = {int(model.joint(j).bodyid[0]) for j in WHEEL_JOINTS}
                for g in range(model.ngeom):
                    if int(model.geom_bodyid[g]) in bodies:
                        self._saved_friction[g] = float(model.geom_friction[g, 0])
                        model.geom_friction[g, 0] = d.friction
            elif action == "slip_off":
                for g, f in self._saved_friction.items():
                    model.geom_friction[g, 0] = f
                self._saved_friction.clear()
                continue
            self.applied[i] = k * self.dt

    def info(self) -> list[dict[str, Any]]:
        """What was applied: one record per disturbance (``index``, ``kind``, ``applied``,
        ``time`` s or None, ``note`` when not applied): the mode's ``info["disturbances"]``."""
        out = []
        for i, d in enumerate(self.specs):
            rec: dict[str, Any] = {"index": i, "kind": d.kind, "applied": i in self.applied}
            rec["time"] = self.applied.get(i)
            if i not in self.applied:
                physics_only = d.kind in PHYSICS_ONLY and self.mode != "mujoco"
                rec["note"] = NOT_PHYSICS if physics_only else NOT_REACHED
            out.append(rec)
        return out


def recovery_time(
    t: np.ndarray, error: np.ndarray, t0: float, threshold: float, hold: float = RECOVERY_HOLD
) -> float | None:
    """Time (s) from ``t0`` until ``error`` is below ``threshold`` and stays so for ``hold`` s
    (the whole hold inside the series); None if never."""
    below = np.isfinite(error) & (error < threshold)
    bad = np.concatenate([[0], np.cumsum(~below)])  # bad[j] = not-below samples before j
    start = np.flatnonzero((t >= t0 - 1e-12) & below)
    if start.size == 0 or t[-1] < t0 + hold - 1e-9:
        return None
    end = np.searchsorted(t, t[start] + hold - 1e-9, side="right")  # window [j, end)
    ok = (t[start] + hold <= t[-1] + 1e-9) & (bad[end] - bad[start] == 0)
    idx = np.flatnonzero(ok)
    return float(t[start[idx[0]]] - t0) if idx.size else None


def _max(values: np.ndarray) -> float | None:
    v = values[np.isfinite(values)]
    return float(np.max(v)) if v.size else None


def disturbance_summary(scenario: Scenario, result: ModeResult) -> list[dict[str, Any]]:
    """Per disturbance, in a mode's result: ``applied``, its ``time``, and, from that time to
    the next applied disturbance (or the end): ``peak_position_error`` (m), ``recovery_time``
    (s, `recovery_time` below ``analysis.recovered_error``; null if never),
    ``peaking_onset`` (s, the first tick from it on with the oscillator rate above
    ``analysis.rate_threshold``; null for a baseline), ``peaking_delay`` (that minus its
    time), ``max_speed`` |v| (m/s) and ``max_turn_rate`` |ω| (rad/s) of the command."""
    specs = scenario.spec.disturbances
    if not specs:
        return []
    records = result.info.get("disturbances") or Schedule(scenario, result.mode).info()
    a = scenario.spec.analysis
    s = result.series
    out = []
    times = sorted(r["time"] for r in records if r["applied"])
    for rec in records:
        entry = dict(rec)
        for key in ("peak_position_error", "recovery_time", "peaking_onset", "peaking_delay"):
            entry[key] = None
        entry["max_speed"] = entry["max_turn_rate"] = None
        if rec["applied"] and s.n:
            t0 = rec["time"]
            t1 = next((u for u in times if u > t0), math.inf)
            t = s["t"]
            win = (t >= t0 - 1e-12) & (t < t1)
            err = position_error(s)
            entry["peak_position_error"] = _max(err[win])
            entry["recovery_time"] = recovery_time(t, err, t0, a.recovered_error)
            after = np.flatnonzero((t >= t0 - 1e-12) & (np.abs(s["rate"]) > a.rate_threshold))
            entry["peaking_onset"] = float(t[after[0]]) if after.size else None
            entry["peaking_delay"] = float(t[after[0]] - t0) if after.size else None
            entry["max_speed"] = _max(np.abs(s["v"][win]))
            entry["max_turn_rate"] = _max(np.abs(s["omega"][win]))
        out.append(entry)
    return out
