"""Robots by class: the bundled robots' data sheets and the check of any robot.

A robot is an MJCF file that follows the conventions of docs/robot.md; the bundled ones are
the files of ``models/`` (`mjchain.assets.bundled_robots`), named by their stem, and register
exactly as a user's file does: nothing here lists them by hand.

* `describe` reads a robot's figures from its model (`mjchain.robot.DiffDriveRobot`): mass,
  wheel radius, track, wheel-speed limit, top speed, drive type, wheels, the real robot
  followed (the model's custom text ``mjchain:follows``);
* `validate` drives it open loop (wheel speeds from `mjchain.wheels.wheel_speeds`, commands
  scaled to its top speed) and measures straight-line drift, commanded against measured speed,
  and a spin in place (`spin`): its rate, the motors' torque against their limit, the wheels on
  the floor, the effective track, each against a stated tolerance (or reported).

``mjchain robots`` prints the first for every bundled robot; ``mjchain check-robot`` runs both on
one robot (a conventions problem is a `RobotModelError`: exit 2, no traceback).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .assets import DEFAULT_ROBOT, bundled_robots
from .conventions import WHEEL_MOTORS
from .robot import DiffDriveRobot, RobotModelError
from .wheels import wheel_speeds

__all__ = ["Check", "Spin", "describe", "resolve", "spin", "validate"]

TICK = 0.01  # s, the command period of the open-loop drives (100 Hz, as the leaderboard's tasks')
SPEED_TOL = 0.02  # relative: measured against commanded forward speed
YAW_TOL = 0.05  # relative: measured against commanded spin rate (a differential drive)
DRIFT_TOL = 0.01  # m: lateral drift of a straight drive, per metre driven
VALIDATION_TIME = 20.0  # s simulated by `validate` (its drives, steady runs and spin)


def resolve(robot: str | Path) -> Path:
    """The MJCF file of a bundled robot's name, or ``robot`` itself as a path.

    Raises:
        RobotModelError: an empty name, a folder (or any path that is not a regular file), or
            a name that is neither a bundled robot nor an existing file.
    """
    bundled = bundled_robots()
    expected = f"expected a bundled robot ({', '.join(bundled)}) or an MJCF file"
    if not str(robot).strip():
        raise RobotModelError(repr(str(robot)), f"{expected}, got an empty name")
    if str(robot) in bundled:
        return bundled[str(robot)]
    path = Path(robot)
    if path.is_dir():
        raise RobotModelError(robot, f"{expected}, got a folder")
    if path.exists() and not path.is_file():
        raise RobotModelError(robot, f"{expected}, got a path that is not a regular file")
    if not path.exists() and path.suffix.lower() != ".xml":
        raise RobotModelError(robot, f"{expected}, got neither")
    return path


def describe(robot: str | Path, *, measure: bool = False) -> dict[str, Any]:
    """The figures of one robot, read from its model (units in the keys' docs below).

    Keys: ``name``, ``file``, ``follows`` (the real robot), ``drive`` (``differential`` or
    ``skid-steer``), ``wheels`` (count), ``mass`` kg, ``wheel_radius`` m, ``track_width`` m
    (the geometric track the wheel-speed mapping uses), ``wheel_speed_limit`` rad/s,
    ``top_speed`` m/s (limit × radius), ``top_turn_rate`` rad/s (2 × top speed / track: the
    kinematic figure, as commanded; a skid-steer reaches far less), ``torque_limit`` N·m,
    ``motor_gain`` N·m·s/rad, ``timestep`` s, ``default``.

    With ``measure``, also the spin of `spin` (about a second of simulation):
    ``spin_rate_commanded`` and ``spin_rate_measured`` rad/s, ``effective_track`` m.
    """
    path = resolve(robot)
    r = DiffDriveRobot(path)
    g = r.geometry
    top = g.wheel_speed_limit * g.wheel_radius
    name = path.stem if bundled_robots().get(path.stem) == path else str(robot)
    out = {
        "name": name,
        "file": str(path),
        "follows": r.follows,
        "drive": r.drive,
        "wheels": len(r.wheels),
        "mass": r.mass,
        "wheel_radius": g.wheel_radius,
        "track_width": g.track_width,
        "wheel_speed_limit": g.wheel_speed_limit,
        "top_speed": top,
        "top_turn_rate": 2.0 * top / g.track_width,
        "torque_limit": g.torque_limit,
        "motor_gain": r.motor_gain,
        "timestep": r.timestep,
        "default": name == DEFAULT_ROBOT,
    }
    if measure:
        sp = spin(r)
        out["spin_rate_commanded"] = sp.command
        out["spin_rate_measured"] = sp.rate
        out["effective_track"] = sp.effective_track
    return out


@dataclass(frozen=True)
class Check:
    """One open-loop measurement: what was commanded, what was measured, the bound it is held
    to (``ok`` None: reported, not judged)."""

    test: str
    command: str
    measured: str
    tolerance: str
    ok: bool | None
    value: float  # the measured figure in SI units (m/s, rad/s, m)
    why: str = ""  # a failed check's likely cause and what to change in the model (`WHY_*`)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _drive(robot: DiffDriveRobot, v: float, w: float, duration: float) -> np.ndarray:
    """Hold the wheel speeds of ``(v m/s, w rad/s)`` for ``duration`` s; samples every `TICK`:
    ``(t s, x m, y m, yaw rad unwrapped, wheels on the floor, max |motor torque| N·m)``."""
    g = robot.geometry
    robot.set_wheel_speeds(*wheel_speeds(v, w, g.wheel_radius, g.track_width))
    nsub = max(1, round(TICK / robot.timestep))
    n = round(duration / TICK)
    out = np.empty((n + 1, 6))
    out[0] = (robot.time, *robot.pose(), robot.wheels_on_floor(), 0.0)
    for i in range(1, n + 1):
        robot.step(nsub)
        torque = max(abs(f) for f in robot.motor_torques())
        out[i] = (robot.time, *robot.pose(), robot.wheels_on_floor(), torque)
    out[:, 3] = np.unwrap(out[:, 3])
    return out


def _steady(robot: DiffDriveRobot, v: float, w: float, settle: float = 2.0, window: float = 3.0):
    """Steady (forward speed m/s, yaw rate rad/s) of a held command, from the pose track, and
    the samples of the measured window (`_drive`)."""
    robot.reset(0.0, 0.0, 0.0)
    _drive(robot, v, w, settle)
    s = _drive(robot, v, w, window)
    dt = s[-1, 0] - s[0, 0]
    heading = s[:-1, 3]
    forward = np.sum(np.diff(s[:, 1]) * np.cos(heading) + np.diff(s[:, 2]) * np.sin(heading))
    return float(forward / dt), float((s[-1, 3] - s[0, 3]) / dt), s[1:]


@dataclass(frozen=True)
class Spin:
    """A spin in place at half the commanded top turn rate, measured over its steady 3 s.

    Attributes:
        command: commanded yaw rate, rad/s (``V / b``: half of ``2 V / b``).
        rate: measured yaw rate, rad/s.
        effective_track: ``b × command / rate``, m (the track that explains the rate).
        peak_torque: the largest |motor torque| at a 10 ms tick, N·m.
        at_limit: the share of ticks with a motor at its torque limit (0–1).
        wheels_min: the fewest wheels on the floor at a tick (of ``wheels``).
        wheels: the robot's wheel count.
        stable: the state stayed finite, no MuJoCo instability.
    """

    command: float
    rate: float
    effective_track: float
    peak_torque: float
    at_limit: float
    wheels_min: int
    wheels: int
    stable: bool


def spin(robot: DiffDriveRobot) -> Spin:
    """Spin ``robot`` in place at half its commanded top turn rate and measure it (`Spin`)."""
    g = robot.geometry
    w = g.wheel_speed_limit * g.wheel_radius / g.track_width
    _, rate, s = _steady(robot, 0.0, w)
    limit = g.torque_limit
    at_limit = float(np.mean(s[:, 5] >= limit * (1.0 - 1e-9))) if math.isfinite(limit) else 0.0
    return Spin(
        command=w,
        rate=rate,
        effective_track=g.track_width * w / rate if rate != 0.0 else math.inf,
        peak_torque=float(np.max(s[:, 5])),
        at_limit=at_limit,
        wheels_min=int(np.min(s[:, 4])),
        wheels=len(robot.wheels),
        stable=robot.is_finite() and not _unstable(robot),
    )


def validate(robot: DiffDriveRobot) -> list[Check]:
    """The open-loop validation of a robot, commands scaled to its top speed ``V`` and the
    commanded top turn rate ``W = 2 V / b``.

    * straight line, ``0.5 V`` for 5 s from heading 0.7 rad: lateral drift within
      `DRIFT_TOL` per metre;
    * forward speed at ``0.5 V`` and ``0.9 V``: within `SPEED_TOL`;
    * spin in place at ``0.5 W`` (`spin`): its rate within `YAW_TOL` for a differential drive;
      a skid-steer's is reported, not judged (turning needs lateral skid); the motors below
      their torque limit at every tick of the steady spin (a saturated spin measures the
      motors, not the contacts); every wheel on the floor at every tick;
    * effective track ``b ω_cmd / ω_measured`` of that spin (reported).

    A run whose state turns non-finite or raises a MuJoCo instability fails its check. A
    timestep that would take more than `mjchain.limits.MAX_CHECK_STEPS` steps over the
    `VALIDATION_TIME` s is refused first (`RobotModelError`, with the count).
    """
    from .limits import MAX_CHECK_STEPS

    steps = VALIDATION_TIME / robot.timestep
    if steps > MAX_CHECK_STEPS:
        raise RobotModelError(
            robot.model_path,
            f"timestep: expected at most {MAX_CHECK_STEPS:.0e} physics steps for the "
            f"{VALIDATION_TIME:g} s of the validation (a timestep ≥ "
            f"{VALIDATION_TIME / MAX_CHECK_STEPS:g} s), got {steps:.3g} steps of "
            f"{robot.timestep:g} s",
        )
    g = robot.geometry
    top = g.wheel_speed_limit * g.wheel_radius
    out: list[Check] = []

    x0, y0, th0 = 1.0, -2.0, 0.7
    robot.reset(x0, y0, th0)
    s = _drive(robot, 0.5 * top, 0.0, 5.0)
    dx, dy = s[:, 1] - x0, s[:, 2] - y0
    lateral = float(np.max(np.abs(-dx * math.sin(th0) + dy * math.cos(th0))))
    along = float(dx[-1] * math.cos(th0) + dy[-1] * math.sin(th0))
    stable = robot.is_finite() and not _unstable(robot)
    out.append(
        Check(
            "straight-line drift",
            f"v = {0.5 * top:.4g} m/s, 5 s",
            f"{lateral:.2e} m over {along:.3g} m",
            f"< {DRIFT_TOL:g} m per m",
            stable and lateral < DRIFT_TOL * max(along, 1e-9),
            lateral,
        )
    )
    for frac in (0.5, 0.9):
        v = frac * top
        vm, _, _ = _steady(robot, v, 0.0)
        err = vm / v - 1.0
        out.append(
            Check(
                "forward speed",
                f"v = {v:.4g} m/s",
                f"{vm:.5g} m/s ({100 * err:+.2f} %)",
                f"±{100 * SPEED_TOL:g} %",
                robot.is_finite() and not _unstable(robot) and abs(err) <= SPEED_TOL,
                vm,
            )
        )
    sp = spin(robot)
    w, wm, stable = sp.command, sp.rate, sp.stable
    err = wm / w - 1.0
    skid = robot.drive == "skid-steer"
    command = f"ω = {w:.4g} rad/s"
    out.append(
        Check(
            "spin rate",
            command,
            f"{wm:.5g} rad/s ({100 * err:+.1f} %)",
            "reported (skid-steer)" if skid else f"±{100 * YAW_TOL:g} %",
            (None if stable else False) if skid else stable and abs(err) <= YAW_TOL,
            wm,
        )
    )
    limit = g.torque_limit
    out.append(
        Check(
            "spin torque",
            command,
            f"peak {sp.peak_torque:.3g} N·m, {100 * sp.at_limit:.0f} % at limit",
            f"< {limit:g} N·m (limit)" if math.isfinite(limit) else "reported (no limit)",
            stable and sp.at_limit == 0.0,
            sp.peak_torque,
        )
    )
    out.append(
        Check(
            "spin wheel contact",
            command,
            f"{sp.wheels_min} of {sp.wheels} wheels, fewest",
            f"all {sp.wheels}, every {TICK * 1e3:g} ms",
            stable and sp.wheels_min == sp.wheels,
            float(sp.wheels_min),
        )
    )
    b_eff = sp.effective_track
    out.append(
        Check(
            "effective track",
            f"b = {g.track_width:.4g} m (geometric)",
            f"{b_eff:.4g} m ({b_eff / g.track_width:.3g} × b)",
            "reported",
            None if stable else False,
            b_eff,
        )
    )
    return [replace(c, why=_why(c, robot, sp)) for c in out]


# A failed check's likely cause (`Check.why`), reused by the tests.
WHY_UNSTABLE = (
    "the simulation went unstable (MuJoCo's BADQACC/BADQPOS/BADQVEL warnings): lower the "
    "model's <option timestep>, or check inertias and armature"
)
WHY_BACKWARDS = (
    "the robot moves backwards or sideways when driven forward: a wheel's hinge axis (or its "
    "motor's gear) is reversed or not along +y of the chassis (docs/robot.md)"
)
WHY_SLOW = (
    "the robot is slower than commanded with its motors below their limit: the wheels slip or "
    'something drags (the caster needs priority="1" and condim="1", docs/robot.md; the '
    "wheels need friction with the floor)"
)
WHY_TORQUE = (
    "the motors are at their torque limit: raise the forcerange of {motors} (now ±{limit:g} "
    "N·m), or lower the ctrlrange (the top speed)"
)
WHY_TIPS = (
    "a wheel lost the floor in the spin: the robot tips over, or a slipping wheel chatters "
    "(MuJoCo's sliding contacts push apart); lower the centre of mass, widen the track or give "
    "the wheels more friction"
)


def _why(c: Check, robot: DiffDriveRobot, sp: Spin) -> str:
    """The likely cause of failed check ``c`` (empty if it passed or is reported)."""
    if c.ok is not False:
        return ""
    if not (robot.is_finite() and not _unstable(robot)) or not sp.stable:
        return WHY_UNSTABLE
    limit = robot.geometry.torque_limit
    motors = " and ".join(WHEEL_MOTORS)
    if c.test in ("straight-line drift", "forward speed", "spin rate") and c.value <= 0.0:
        return WHY_BACKWARDS
    if c.test == "spin torque" or (c.test in ("forward speed", "spin rate") and sp.at_limit > 0):
        return WHY_TORQUE.format(motors=motors, limit=limit)
    if c.test == "spin wheel contact":
        return WHY_TIPS
    if c.test == "straight-line drift":
        return WHY_BACKWARDS
    return WHY_SLOW


def _unstable(robot: DiffDriveRobot) -> bool:
    w = robot.warnings()
    return any(w[k] for k in ("BADQACC", "BADQPOS", "BADQVEL"))
