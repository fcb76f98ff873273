"""``mujoco`` mode: the digital controller driving the MJCF robot (design §6).

At each control tick (``control_rate``): read the robot's state (`DiffDriveRobot.state`: the
pose, yaw from the quaternion, unwrapped; optional seeded Gaussian noise on what the controller
sees), evaluate the same `mjchain.digital.DigitalController` as the ``sampled`` mode, map
``(v, ω)`` to wheel speeds with curvature-preserving saturation (`mjchain.wheels`), optionally
delay the command by ``latency_ticks``, and hold it over the physics steps of one control period
(`mjchain.scenario.steps_per_tick`, `DiffDriveRobot.step`). The controller is the scenario's
(`mjchain.digital.digital_controller`: any controller of the plugin API, one ``tick`` method);
a tick's disturbances (`mjchain.disturbances.Schedule`: kidnap, push, slip) are applied to the
robot before its state is read.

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

import mujoco
import numpy as np

from ..assets import model_label
from ..digital import digital_controller
from ..disturbances import Schedule
from ..physics import INSTABILITY_WARNINGS, NOISE_STREAM, CommandDelay, collect_warnings
from ..plants import load_robot
from ..plugin import ControllerFailure, Robot
from ..result import CHANNELS, MUJOCO_CHANNELS, ModeResult, Recorder, Sink, empty_series, next_flush
from ..robot import DiffDriveRobot
from ..scenario import Scenario, steps_per_tick
from ..transform import unwrap_step
from ..wheels import saturate, wheel_speeds
from ..yamlsafe import MSG_FIELD, ScenarioError

__all__ = ["NOISE_STREAM", "CommandDelay", "load_robot", "run"]


def _unstable(robot: DiffDriveRobot) -> bool:
    counters = robot.data.warning
    return any(counters[w].number for w in INSTABILITY_WARNINGS)


def run(scenario: Scenario, sink: Sink | None = None) -> ModeResult:
    """Run ``scenario`` in mujoco mode; ``sink`` takes the recorded blocks as they fill
    (`mjchain.result.Recorder`) and may end the run at one of their ticks."""
    wall0 = time.perf_counter()
    cfg = scenario.spec.mujoco
    robot = load_robot(scenario)
    nstep = steps_per_tick(scenario.dt, robot.timestep)
    if nstep is None:
        raise ScenarioError(
            MSG_FIELD.format(
                file=scenario.path or "<scenario>",
                field="mujoco.timestep",
                where="",
                expected=f"a physics timestep dividing the control period {scenario.dt:g} s",
                got=f"{robot.timestep:g} s ({scenario.dt / robot.timestep:.4g} steps per tick)",
            )
        )
    geo = robot.geometry
    r, b, limit = geo.wheel_radius, geo.track_width, geo.wheel_speed_limit
    dt, n = scenario.dt, scenario.n_ticks

    start = scenario.spec.robot.start
    robot.reset(start.x, start.y, start.theta)
    try:  # the scenario's controller, a new instance, driving this robot
        ctrl = digital_controller(scenario, Robot(r, b, limit))
    except ControllerFailure as exc:
        series = empty_series(CHANNELS + MUJOCO_CHANNELS)
        return ModeResult("mujoco", "error", 0.0, series, message=str(exc))
    disturb = Schedule(scenario, "mujoco")
    true_theta = ctrl.initial_heading(start.theta)
    # the measured heading, continued by `unwrap_step` from θr(0) (at the first tick that is
    # `DigitalController.initial_heading` of the measured yaw)
    theta_m = ctrl.reference.at(0.0).theta

    sigma_p, sigma_h = cfg.pose_noise.position, cfg.pose_noise.heading
    rng = np.random.default_rng([scenario.spec.seed, NOISE_STREAM])
    noisy = sigma_p > 0 or sigma_h > 0
    # the noise of a block of ticks drawn at once: the same stream as 3 draws per tick
    flush_at = next_flush(-1, scenario.n_ticks)
    noise = iter(rng.standard_normal((flush_at + 1, 3)).tolist() if noisy else ())
    delay = CommandDelay(cfg.latency_ticks, (0.0, 0.0))

    rec = Recorder(CHANNELS + MUJOCO_CHANNELS, sink)
    status, message, t, saturated_ticks = "ok", "", 0.0, 0
    isfinite = math.isfinite
    append, tick, read = rec.append, ctrl.tick, robot.state
    set_wheel_speeds, step = robot.set_wheel_speeds, robot.step
    with collect_warnings() as warnings:  # MuJoCo's warnings, not its log file
        try:
            for k in range(n + 1):
                t = k * dt
                if k in disturb.events:  # kidnap, push, slip, before the state is read
                    disturb.fire_mujoco(k, robot)
                x, y, yaw, roll, pitch, wl_meas, wr_meas, finite = read()
                true_theta = unwrap_step(true_theta, yaw)
                if noisy:
                    ex, ey, eh = next(noise)
                    xm, ym, yawm = x + sigma_p * ex, y + sigma_p * ey, yaw + sigma_h * eh
                else:
                    xm, ym, yawm = x, y, yaw
                theta_m = unwrap_step(theta_m, yawm)
                row = tick(k, xm, ym, theta_m, (x, y, true_theta))  # recording the true pose
                wl, wr = wheel_speeds(row[-2], row[-1], r, b)
                sat = False
                command = wl + wr + x + y
                if finite and command - command == 0.0:  # every qpos, qvel, the pose and command
                    if not (-limit <= wl <= limit and -limit <= wr <= limit):
                        wl, wr, sat = saturate(wl, wr, limit)
                        saturated_ticks += 1
                    diverged = warnings and _unstable(robot)
                else:
                    finite = isfinite(wl) and isfinite(wr) and isfinite(x) and isfinite(y)
                    if finite:
                        wl, wr, sat = saturate(wl, wr, limit)
                        saturated_ticks += sat
                    diverged = (
                        not finite or (warnings and _unstable(robot)) or not robot.is_finite()
                    )
                # (a tuple concatenation: faster than unpacking into a new display)
                append(row + (wl, wr, wl_meas, wr_meas, sat, roll, pitch, xm, ym, theta_m))  # noqa: RUF005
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
                if delay.queue:  # (latency_ticks > 0)
                    wl, wr = delay((wl, wr))
                set_wheel_speeds(wl, wr)
                step(nstep)
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted at t = {t:.6g} s"
        except ControllerFailure as exc:  # the series ends at the last tick before it
            status, message = "error", str(exc)
            t = max(t - dt, 0.0)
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
            "model": model_label(robot.model_path, scenario.spec.mujoco.model),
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
            **({"disturbances": disturb.info()} if scenario.spec.disturbances else {}),
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )
