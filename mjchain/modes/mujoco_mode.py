"""``mujoco`` mode: the digital controller driving the MJCF robot (SPEC §6).

At each control tick (``control_rate``): read the pose from the simulator (free joint; yaw from
the quaternion, unwrapped; optional seeded Gaussian noise), evaluate the same
`mjchain.digital.DigitalController` as the ``sampled`` mode, map ``(v, ω)`` to wheel speeds with
curvature-preserving saturation (`mjchain.wheels`), optionally delay the command by
``latency_ticks``, and hold it over ``nstep`` physics steps (``mj_step`` with ``nstep``).

Recorded per tick, beyond the common channels: commanded (after saturation) and measured wheel
speeds, the saturation flag, chassis roll and pitch, and the measured pose the controller saw
(``x_meas``, ``y_meas``, ``theta_meas``). The common pose channels ``x, y, theta`` are the TRUE
pose; the chained channels are what the controller computed from the measured pose (identical
when there is no noise).

A non-finite state, or a MuJoCo instability warning (bad qpos/qvel/qacc), ends the run with
status ``diverged`` and its time.
"""

from __future__ import annotations

import math
import time
from collections import deque

import mujoco
import numpy as np

from ..digital import DigitalController
from ..result import BLOCK_TICKS, CHANNELS, MUJOCO_CHANNELS, ModeResult, Recorder, Sink
from ..robot import (
    BASE_SITE,
    DEFAULT_MODEL,
    ROOT_JOINT,
    WHEEL_JOINTS,
    WHEEL_MOTORS,
    DiffDriveRobot,
)
from ..scenario import MSG_FIELD, Scenario, ScenarioError
from ..transform import unwrap_step
from ..wheels import saturate, wheel_speeds

__all__ = ["NOISE_STREAM", "load_robot", "run"]

NOISE_STREAM = 1  # the pose-noise generator is default_rng([seed, NOISE_STREAM])
_UNSTABLE = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


def _unstable(robot: DiffDriveRobot) -> bool:
    counters = robot.data.warning
    return any(counters[w].number for w in _UNSTABLE)


class _StateReader:
    """The per-tick read-out of the robot's state as floats, from one ``tolist`` of ``qpos``
    and of ``qvel``: the same formulas as `DiffDriveRobot.pose`, `~DiffDriveRobot.wheel_speeds`
    and `~DiffDriveRobot.roll_pitch` (so the same numbers), without their numpy indexing.

    ``reader()`` → ``(x, y, yaw, ωL, ωR, roll, pitch, s)``: pose (m, m, rad in (−π, π]),
    measured wheel speeds (rad/s), chassis roll and pitch (rad), and ``s`` the sum of every
    ``qpos`` and ``qvel`` entry (finite only if all of them are).
    """

    def __init__(self, robot: DiffDriveRobot) -> None:
        m = robot.model
        self.robot = robot
        self.qpos, self.qvel = robot.data.qpos, robot.data.qvel
        self.a = int(m.joint(ROOT_JOINT).qposadr[0])
        self.dl, self.dr = (int(m.joint(j).dofadr[0]) for j in WHEEL_JOINTS)
        self.motors = tuple(int(m.actuator(a).id) for a in WHEEL_MOTORS)
        self.site_at_origin = not np.any(m.site(BASE_SITE).pos)

    def __call__(self) -> tuple[float, float, float, float, float, float, float, float]:
        q, qd = self.qpos.tolist(), self.qvel.tolist()
        a = self.a
        if self.site_at_origin:
            x, y, _, w, qx, qy, qz = q[a:a + 7]
            yaw = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        else:  # the axle midpoint is off the body origin: the robot's own read-out
            x, y, yaw = self.robot.pose()
            w, qx, qy, qz = q[a + 3:a + 7]
        roll = math.atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        s = 2.0 * (w * qy - qz * qx)
        pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        return x, y, yaw, qd[self.dl], qd[self.dr], roll, pitch, sum(q) + sum(qd)


def load_robot(scenario: Scenario) -> DiffDriveRobot:
    """The robot the scenario's ``mujoco`` block describes (raises `RobotModelError`)."""
    cfg = scenario.spec.mujoco
    return DiffDriveRobot(
        scenario.model_path() or DEFAULT_MODEL,
        timestep=cfg.timestep,
        friction=cfg.friction,
        force_limit=cfg.force_limit,
        wheel_speed_limit=cfg.wheel_speed_limit,
    )


def steps_per_tick(scenario: Scenario, timestep: float) -> int:
    """Physics steps per control period; the period must be a whole number of steps."""
    ratio = scenario.dt / timestep
    nstep = round(ratio)
    if nstep < 1 or abs(ratio - nstep) > 1e-6 * ratio:
        raise ScenarioError(
            MSG_FIELD.format(
                file=scenario.path or "<scenario>", field="mujoco.timestep", where="",
                expected=f"a physics timestep dividing the control period {scenario.dt:g} s",
                got=f"{timestep:g} s ({ratio:.4g} steps per tick)",
            )
        )
    return nstep


def run(scenario: Scenario, sink: Sink | None = None) -> ModeResult:
    """Run ``scenario`` in mujoco mode; ``sink`` takes the recorded blocks as they fill
    (`mjchain.result.Recorder`) and may end the run at one of their ticks."""
    wall0 = time.perf_counter()
    cfg = scenario.spec.mujoco
    robot = load_robot(scenario)
    nstep = steps_per_tick(scenario, robot.timestep)
    geo = robot.geometry
    r, b, limit = geo.wheel_radius, geo.track_width, geo.wheel_speed_limit
    dt, n = scenario.dt, scenario.n_ticks

    start = scenario.spec.robot.start
    robot.reset(start.x, start.y, start.theta)
    ctrl = DigitalController(scenario.controller, scenario.reference, dt)
    true_theta = ctrl.initial_heading(start.theta)

    sigma_p, sigma_h = cfg.pose_noise.position, cfg.pose_noise.heading
    rng = np.random.default_rng([scenario.spec.seed, NOISE_STREAM])
    noisy = sigma_p > 0 or sigma_h > 0
    pending: deque[tuple[float, float]] = deque([(0.0, 0.0)] * cfg.latency_ticks)

    warnings: list[str] = []
    mujoco.set_mju_user_warning(warnings.append)  # MuJoCo's warnings, not its log file
    rec = Recorder(CHANNELS + MUJOCO_CHANNELS, sink)
    flush_at = BLOCK_TICKS - 1
    status, message, t, saturated_ticks = "ok", "", 0.0, 0
    read = _StateReader(robot)
    # the loop's per-tick names, bound once
    isfinite, append, tick, mj_step = math.isfinite, rec.append, ctrl.step, mujoco.mj_step
    model, data, ctrl_in = robot.model, robot.data, robot.data.ctrl
    cl, cr = read.motors
    try:
        for k in range(n + 1):
            t = k * dt
            x, y, yaw, awl, awr, roll, pitch, state_sum = read()
            true_theta = unwrap_step(true_theta, yaw)
            if noisy:
                ex, ey, eh = rng.standard_normal(3).tolist()
                xm, ym, yawm = x + sigma_p * ex, y + sigma_p * ey, yaw + sigma_h * eh
            else:
                xm, ym, yawm = x, y, yaw
            theta_m = ctrl.unwrap(yawm)
            row = tick(t, xm, ym, theta_m)
            wl, wr = wheel_speeds(row[-2], row[-1], r, b)
            finite = isfinite(wl) and isfinite(wr) and isfinite(x) and isfinite(y)
            if finite:
                wl, wr, sat = saturate(wl, wr, limit)
                saturated_ticks += sat
            else:
                sat = False
            append((t, x, y, true_theta, *row[4:], wl, wr, awl, awr, sat, roll, pitch,
                    xm, ym, theta_m))
            # MuJoCo reports an instability through the warning callback (the first time each
            # counter moves); a finite sum means every qpos and qvel is finite.
            if (not finite or (warnings and _unstable(robot))
                    or not (isfinite(state_sum) or robot.is_finite())):
                status = "diverged"
                why = "; ".join(warnings) if warnings else "non-finite state or command"
                message = f"{why} at t = {t:.6g} s"
                break
            if k == flush_at:
                flush_at += BLOCK_TICKS
                if not rec.flush():
                    break
            if k == n:
                break
            if pending:
                pending.append((wl, wr))
                wl, wr = pending.popleft()
            ctrl_in[cl] = wl  # robot.set_wheel_speeds(wl, wr)
            ctrl_in[cr] = wr
            mj_step(model, data, nstep)  # robot.step(nstep)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {t:.6g} s"
    finally:
        mujoco.set_mju_user_warning(None)
    series = rec.series()
    if rec.stopped:  # the sink ended the run at a tick of its last block
        t = float(series["t"][-1])
        saturated_ticks = int(series["saturated"].sum())
    return ModeResult(
        mode="mujoco",
        status=status,
        end_time=t,
        series=series,
        info={
            "saturated_ticks": saturated_ticks,
            "model": str(robot.model_path),
            "timestep": robot.timestep,
            "nstep": nstep,
            "integrator": "implicitfast"
            if robot.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
            else int(robot.model.opt.integrator),
            "wheel_radius": r,
            "track_width": b,
            "wheel_speed_limit": limit,
            "torque_limit": geo.torque_limit,
            "pose_noise": {"position": sigma_p, "heading": sigma_h},
            "latency_ticks": cfg.latency_ticks,
            "mujoco_warnings": warnings,
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )
