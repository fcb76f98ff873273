"""``sampled`` mode: the digital controller at ``control_rate`` on exact unicycle kinematics.

Zero-order hold: the ``(v, ω)`` computed at tick ``k`` is held over ``[k dt, (k+1) dt)`` and the
unicycle is advanced in closed form over the hold (`mjchain.kinematics.arc_step`). This separates
sampling effects from physics effects.
"""

from __future__ import annotations

import math
import time

from ..digital import digital_controller
from ..disturbances import Schedule
from ..kinematics import arc_step
from ..plugin import ControllerFailure
from ..result import CHANNELS, ModeResult, Recorder, Sink, empty_series, next_flush
from ..scenario import Scenario

__all__ = ["run"]

V_COLUMN, OMEGA_COLUMN = CHANNELS.index("v"), CHANNELS.index("omega")  # the row's command


def run(scenario: Scenario, sink: Sink | None = None) -> ModeResult:
    """Run ``scenario`` in sampled mode; ``sink`` takes the recorded blocks as they fill
    (`mjchain.result.Recorder`) and may end the run at one of their ticks."""
    wall0 = time.perf_counter()
    dt, n = scenario.dt, scenario.n_ticks
    try:
        ctrl = digital_controller(scenario)  # the scenario's controller, a new instance
    except ControllerFailure as exc:
        return ModeResult("sampled", "error", 0.0, empty_series(), message=str(exc))
    kidnaps = Schedule(scenario, "sampled")
    start = scenario.spec.robot.start
    x, y = start.x, start.y
    theta = ctrl.initial_heading(start.theta)
    rec = Recorder(CHANNELS, sink)
    status, message, k, events = "ok", "", 0, kidnaps.events
    isfinite, append, tick, flush_at = math.isfinite, rec.append, ctrl.tick, next_flush(-1, n)
    iv, iw = V_COLUMN, OMEGA_COLUMN
    try:
        for k in range(n + 1):  # (t = k dt, computed where the loop ends)
            if k in events:  # before the controller reads the pose
                x, y, theta = kidnaps.kidnap(k, x, y, theta)
            r = tick(k, x, y, theta)
            append(r)
            v, omega = r[iv], r[iw]
            s = v + omega + ctrl.x2d  # finite only if all three are (s - s is then 0)
            if s - s != 0.0 and not (isfinite(v) and isfinite(omega) and isfinite(ctrl.x2d)):
                status, message = "diverged", f"non-finite control at t = {k * dt:.6g} s"
                break
            if k == flush_at:
                flush_at = next_flush(k, n)
                if not rec.flush():
                    break
            if k == n:
                break
            x, y, theta = arc_step(x, y, theta, v, omega, dt)
        t = k * dt
    except KeyboardInterrupt:
        t = k * dt
        status, message = "interrupted", f"interrupted at t = {t:.6g} s"
    except ControllerFailure as exc:  # the series ends at the last tick before it
        status, message = "error", str(exc)
        t = max(k * dt - dt, 0.0)
    series = rec.series()
    if rec.stopped:  # the sink ended the run at a tick of its last block
        t = float(series["t"][-1])
    return ModeResult(
        mode="sampled",
        status=status,
        end_time=t,
        series=series,
        info={
            "control_rate": scenario.spec.control_rate,
            "hold": "zero-order",
            "integration": "closed-form unicycle arcs",
            **({"disturbances": kidnaps.info()} if scenario.spec.disturbances else {}),
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )
