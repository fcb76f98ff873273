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

from ..baselines import digital_controller  # issue 14
from ..disturbances import Schedule  # issue 14
from ..result import CHANNELS, MUJOCO_CHANNELS, ModeResult, Recorder, Sink, next_flush
from ..robot import (
    BASE_SITE,
    DEFAULT_MODEL,
    ROOT_JOINT,
    WHEEL_JOINTS,
    WHEEL_MOTORS,
    DiffDriveRobot,
)
from ..scenario import MSG_FIELD, Scenario, ScenarioError
from ..wheels import saturate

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
                file=scenario.path or "<scenario>",
                field="mujoco.timestep",
                where="",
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
    ctrl = digital_controller(scenario)  # issue 14: the universal or a baseline controller
    disturb = Schedule(scenario, "mujoco")  # issue 14
    true_theta = ctrl.initial_heading(start.theta)
    # the measured heading, continued by `unwrap_step` from θr(0) (at the first tick that is
    # `DigitalController.initial_heading`: the same doubles as `DigitalController.unwrap`)
    theta_m = ctrl.reference.at(0.0).theta

    sigma_p, sigma_h = cfg.pose_noise.position, cfg.pose_noise.heading
    rng = np.random.default_rng([scenario.spec.seed, NOISE_STREAM])
    noisy = sigma_p > 0 or sigma_h > 0
    # the noise of a block of ticks drawn at once: the same stream as 3 draws per tick
    flush_at = next_flush(-1, scenario.n_ticks)
    noise = iter(rng.standard_normal((flush_at + 1, 3)).tolist() if noisy else ())
    pending: deque[tuple[float, float]] = deque([(0.0, 0.0)] * cfg.latency_ticks)

    warnings: list[str] = []
    mujoco.set_mju_user_warning(warnings.append)  # MuJoCo's warnings, not its log file
    rec = Recorder(CHANNELS + MUJOCO_CHANNELS, sink)
    status, message, t, saturated_ticks = "ok", "", 0.0, 0
    # The state read-out: the formulas of `DiffDriveRobot.pose`, `~DiffDriveRobot.wheel_speeds`
    # and `~DiffDriveRobot.roll_pitch` (so the same numbers) on one ``tolist`` of ``qpos`` and
    # of ``qvel``; ``state`` (the sum of all their entries) is finite only if all of them are.
    model, data = robot.model, robot.data
    qpos, qvel, ctrl_in = data.qpos, data.qvel, memoryview(data.ctrl)
    a = int(model.joint(ROOT_JOINT).qposadr[0])
    dl, dr = (int(model.joint(j).dofadr[0]) for j in WHEEL_JOINTS)
    cl, cr = (int(model.actuator(j).id) for j in WHEEL_MOTORS)
    site_at_origin = not np.any(model.site(BASE_SITE).pos)
    # the loop's per-tick names, bound once
    isfinite, atan2, asin, remainder = math.isfinite, math.atan2, math.asin, math.remainder
    pi, two_pi = math.pi, 2.0 * math.pi
    append, step, mj_step, pose = rec.append, ctrl.step, mujoco.mj_step, robot.pose
    try:
        for k in range(n + 1):
            t = k * dt
            if k in disturb.events:  # issue 14: kidnap, push, slip, before the pose is read
                disturb.fire_mujoco(k, robot)
            q, qd = qpos.tolist(), qvel.tolist()
            if site_at_origin:
                x, y, _, w, qx, qy, qz = q[a : a + 7]
                yaw = atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            else:  # the axle midpoint is off the body origin: the robot's own read-out
                x, y, yaw = pose()
                w, qx, qy, qz = q[a + 3 : a + 7]
            roll = atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
            sp = 2.0 * (w * qy - qz * qx)
            pitch = asin(1.0 if sp > 1.0 else -1.0 if sp < -1.0 else sp)
            e = remainder(yaw - true_theta, two_pi)  # true_theta = unwrap_step(true_theta, yaw)
            true_theta += pi if e == -pi else e
            if noisy:
                ex, ey, eh = next(noise)
                xm, ym, yawm = x + sigma_p * ex, y + sigma_p * ey, yaw + sigma_h * eh
            else:
                xm, ym, yawm = x, y, yaw
            e = remainder(yawm - theta_m, two_pi)  # theta_m = unwrap_step(theta_m, yawm)
            theta_m += pi if e == -pi else e
            row = step(k, xm, ym, theta_m, (x, y, true_theta))  # recording the true pose
            v = row[-2]
            half = 0.5 * row[-1] * b  # wl, wr = wheel_speeds(v, ω, r, b)
            wl, wr = (v - half) / r, (v + half) / r
            sat = False
            state = sum(qd, sum(q, wl + wr + x + y))
            if state - state == 0.0:  # all finite: every qpos, qvel, the pose and the command
                if not (-limit <= wl <= limit and -limit <= wr <= limit):
                    wl, wr, sat = saturate(wl, wr, limit)
                    saturated_ticks += 1
                diverged = warnings and _unstable(robot)
            else:
                finite = isfinite(wl) and isfinite(wr) and isfinite(x) and isfinite(y)
                if finite:
                    wl, wr, sat = saturate(wl, wr, limit)
                    saturated_ticks += sat
                diverged = not finite or (warnings and _unstable(robot)) or not robot.is_finite()
            # (a tuple concatenation: faster than unpacking into a new display)
            append(row + (wl, wr, qd[dl], qd[dr], sat, roll, pitch, xm, ym, theta_m))  # noqa: RUF005
            # MuJoCo reports an instability through the warning callback (the first time each
            # counter moves)
            if diverged:
                status = "diverged"
                why = "; ".join(warnings) if warnings else "non-finite state or command"
                message = f"{why} at t = {t:.6g} s"
                break
            if k == flush_at:
                flush_at = next_flush(k, n)
                if not rec.flush():
                    break
                if noisy:  # the ticks up to the next flush
                    noise = iter(rng.standard_normal((flush_at - k, 3)).tolist())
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
            **({"disturbances": disturb.info()} if scenario.spec.disturbances else {}),  # 14
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )
