"""Disturbances (design §8): when each applies in a mode, how it is applied, and what it did.

- ``kidnap``: the robot's pose jumps by ``(dx m, dy m, dθ rad)`` in the world frame, in every
  mode, before the controller reads the pose at the first control tick at or after ``at``; the
  controller's own state (``x2d``, the unwrapped heading) is untouched.
- ``push``: a world-frame force ``(x, y)`` N on the chassis (MuJoCo's ``xfrc_applied``, at its
  centre of mass) from the first tick at or after ``at`` to the first tick at or after
  ``at + duration`` (at least one control period); concurrent pushes add up; mujoco only.
- ``slip``: the wheels' sliding friction is ``friction`` from the first tick at or after
  ``start`` to the first at or after ``end``; where slips overlap the one started last holds
  while it lasts, and the wheels' own friction (saved once) is restored when the last ends;
  mujoco only.

A physics-only disturbance is not applied in a kinematic mode, and its summary says so.
`Schedule` is what a mode runs (events by tick, and the record of what it applied, which the
mode puts in its ``info["disturbances"]``, so it is logged); `disturbance_summary` turns that
and the mode's series into the per-disturbance figures of ``summary.json``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .metrics import first_exceedance, position_error

if TYPE_CHECKING:
    from .result import ModeResult
    from .scenario import Scenario

__all__ = [
    "DISTURBANCE_FIGURES",
    "NOT_PHYSICS",
    "NOT_REACHED",
    "PHYSICS_ONLY",
    "RECOVERY_HOLD",
    "Schedule",
    "disturbance_figures",
    "disturbance_summary",
    "first_tick_at",
    "recovery_time",
]

PHYSICS_ONLY = frozenset({"push", "slip"})  # applied by the mujoco mode only
RECOVERY_HOLD = 1.0  # s: recovered once the error stays inside its recovery band this long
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
        self.ticks: dict[int, int] = {}  # index → the tick it was applied at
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
        self._pushes: dict[int, tuple[float, float]] = {}  # active pushes: index → force (N)
        self._slips: dict[int, float] = {}  # active slips, in start order: index → friction
        self._friction: tuple[float, float] | None = None  # the wheels' before any slip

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
                self.applied[i], self.ticks[i] = k * self.dt, k
        return x, y, theta

    def fire_mujoco(self, k: int, robot) -> None:
        """Apply the events of tick ``k`` to a plant, before its state is read: a
        `mjchain.robot.DiffDriveRobot`, or one run of a batch (`mjchain.physics.Physics.run`).
        Kidnap: ``displace``; push: ``push``, the sum of the active pushes; slip:
        ``set_wheel_friction``."""
        for i, action in self.events.get(k, ()):
            d = self.specs[i]
            if action == "kidnap":
                robot.displace(d.dx, d.dy, d.dtheta)
            elif action in ("push_on", "push_off"):
                if action == "push_on":
                    self._pushes[i] = (d.force.x, d.force.y)
                else:
                    self._pushes.pop(i, None)
                # concurrent pushes add up; the last one off leaves no force
                fx = sum(f[0] for f in self._pushes.values())
                fy = sum(f[1] for f in self._pushes.values())
                robot.push(fx, fy)
                if action == "push_off":
                    continue
            elif action in ("slip_on", "slip_off"):
                if self._friction is None:  # the wheels' own friction, saved once
                    self._friction = robot.wheel_friction
                if action == "slip_on":
                    self._slips[i] = d.friction
                else:
                    self._slips.pop(i, None)
                # overlapping slips: the latest started still active one holds; after the
                # last one the wheels get their own friction back
                latest = next(reversed(self._slips.values()), None)
                robot.set_wheel_friction(*(self._friction if latest is None else (latest, latest)))
                if action == "slip_off":
                    continue
            self.applied[i], self.ticks[i] = k * self.dt, k

    def info(self, last_tick: int | None = None) -> list[dict[str, Any]]:
        """What was applied: one record per disturbance (``index``, ``kind``, ``applied``,
        ``time`` s or None, ``note`` when not applied): the mode's ``info["disturbances"]``.
        ``last_tick``: what was applied up to that tick (a run of a batch that ended there)."""
        out = []
        for i, d in enumerate(self.specs):
            done = i in self.applied and (last_tick is None or self.ticks[i] <= last_tick)
            rec: dict[str, Any] = {"index": i, "kind": d.kind, "applied": done}
            rec["time"] = self.applied[i] if done else None
            if not done:
                physics_only = d.kind in PHYSICS_ONLY and self.mode != "mujoco"
                rec["note"] = NOT_PHYSICS if physics_only else NOT_REACHED
            out.append(rec)
        return out


def recovery_time(
    t: np.ndarray,
    error: np.ndarray,
    t0: float,
    band: float,
    hold: float = RECOVERY_HOLD,
    t1: float = math.inf,
) -> float | None:
    """The settling time (s) of ``error`` after a disturbance at ``t0``, within its window
    ``[t0, t1)``: from ``t0`` to the first sample after the last one at or above ``band`` (a
    non-finite error counts as above), provided the error then stays below ``band`` for at
    least ``hold`` s inside the window. ``0.0`` if no sample of the window reaches the band
    (the error never left it); None if it is still outside at the window's end, or back inside
    for less than ``hold`` s, or the window is shorter than ``hold`` (not shown to recover
    before the next disturbance or the end of the run)."""
    win = (t >= t0 - 1e-12) & (t < t1)
    tw, ew = t[win], error[win]
    if tw.size == 0 or tw[-1] - tw[0] < hold - 1e-9:
        return None
    outside = np.flatnonzero(~(np.isfinite(ew) & (ew < band)))
    if outside.size == 0:
        return 0.0
    j = int(outside[-1]) + 1  # the first sample of the final stretch below the band
    if j >= tw.size or tw[-1] - tw[j] < hold - 1e-9:
        return None
    return float(tw[j] - t0)


def _max(values: np.ndarray) -> float | None:
    v = values[np.isfinite(values)]
    return float(np.max(v)) if v.size else None


def disturbance_summary(scenario: Scenario, result: ModeResult) -> list[dict[str, Any]]:
    """Per disturbance, in a mode's result: ``applied``, its ``time``, and, over its window
    (from that time to the next applied disturbance, or to the end of the run):

    - ``error_before`` (m): the position error at the last tick before it (null at t = 0);
      ``settled_before``: whether that was within ``analysis.recovered_error`` (the run had
      converged). If not, the band below is relative to an unconverged error: a displacement
      across a large error can leave its size nearly unchanged, so ``recovery_time`` then
      says how the error's size came back, not that the trajectory did;
    - ``peak_position_error`` (m): the largest error in the window;
    - ``recovery_band`` (m): ``error_before + analysis.recovered_error``: back within
      ``recovered_error`` (default 0.05 m) of where the error was before the disturbance, so a
      controller that had not converged yet, or holds a steady offset (``practical``), is judged
      on what the disturbance did, not on its error before it;
    - ``recovery_time`` (s): the settling time into that band (`recovery_time`): from the
      disturbance until the error is below the band for the rest of the window, and for at
      least `RECOVERY_HOLD` = 1 s. ``0.0`` means the error never left the band (``left_band``
      false: the disturbance did not move it by ``recovered_error``); null means not
      recovered within the window (still outside the band at its end, or back for under 1 s);
    - ``left_band``: whether the error reached the band in the window;
    - ``peaking_onset`` (s): the first tick in the window with the oscillator rate above
      ``analysis.rate_threshold`` (null if none, and for a baseline), ``peaking_delay`` that
      minus its time;
    - ``max_speed`` |v| (m/s) and ``max_turn_rate`` |ω| (rad/s) of the command in the window.
    """
    if not scenario.spec.disturbances:
        return []
    records = result.info.get("disturbances") or Schedule(scenario, result.mode).info()
    s = result.series
    if not s.n:
        return disturbance_figures(scenario, records, *([np.empty(0)] * 5))
    return disturbance_figures(
        scenario, records, s["t"], position_error(s), np.abs(s["rate"]), s["v"], s["omega"]
    )


DISTURBANCE_FIGURES = (
    "error_before",
    "settled_before",
    "peak_position_error",
    "recovery_band",
    "recovery_time",
    "left_band",
    "peaking_onset",
    "peaking_delay",
    "max_speed",
    "max_turn_rate",
)


def disturbance_figures(
    scenario: Scenario,
    records: list[dict[str, Any]],
    t: np.ndarray,
    err: np.ndarray,
    rate: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
) -> list[dict[str, Any]]:
    """`disturbance_summary` of a run's ticks: ``records`` (`Schedule.info`) and per tick
    ``t`` (s), the position error ``err`` (m), the oscillator rate ``|k3 z / W|`` (rad/s), the
    command ``v`` (m/s), ``omega`` (rad/s): a single run's series and a batched run's rows."""
    a = scenario.spec.analysis
    out = []
    times = sorted(r["time"] for r in records if r["applied"])
    for rec in records:
        entry = dict(rec)
        entry.update(dict.fromkeys(DISTURBANCE_FIGURES))
        if rec["applied"] and len(t):
            t0 = rec["time"]
            t1 = next((u for u in times if u > t0), math.inf)
            win = (t >= t0 - 1e-12) & (t < t1)
            before = np.flatnonzero(t < t0 - 1e-12)
            e0 = float(err[before[-1]]) if before.size else None
            if e0 is not None and not math.isfinite(e0):
                e0 = None
            band = (e0 or 0.0) + a.recovered_error
            entry["error_before"] = e0
            entry["settled_before"] = e0 is not None and e0 <= a.recovered_error
            entry["peak_position_error"] = _max(err[win])
            entry["recovery_band"] = band
            rt = recovery_time(t, err, t0, band, t1=t1)
            entry["recovery_time"] = rt
            inside = np.isfinite(err[win]) & (err[win] < band)
            entry["left_band"] = bool(not np.all(inside))
            onset = first_exceedance(t[win], rate[win], a.rate_threshold)
            entry["peaking_onset"] = onset
            entry["peaking_delay"] = onset - t0 if onset is not None else None
            entry["max_speed"] = _max(np.abs(v[win]))
            entry["max_turn_rate"] = _max(np.abs(omega[win]))
        out.append(entry)
    return out
