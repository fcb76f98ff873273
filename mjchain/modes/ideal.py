"""``ideal`` mode: the continuous-time closed loop (robot, reference and ``x2d``).

State ``s = (x m, y m, θ rad, x2d)``; the reference is closed-form in ``t``. Integrated by one
of scipy's `solve_ivp` methods (default DOP853, rtol 1e-10, atol 1e-12), driven step by step
exactly as `solve_ivp` drives it, so that the work can be bounded: when the right-hand side has
been evaluated ``max_evaluations`` times the run ends ``stalled`` at the time reached (SPEC §4:
the oscillator rate ``k3 z / V`` grows without bound once ``z`` hits its floating-point floor).
Output is the dense solution evaluated at the control ticks.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import integrate

from ..result import CHANNELS, ModeResult, TimeSeries
from ..scenario import Scenario
from ..tracking import evaluate, row
from ..transform import nearest_angle

__all__ = ["closed_loop_rhs", "initial_state", "run"]

SOLVERS = {
    "DOP853": integrate.DOP853,
    "RK45": integrate.RK45,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "LSODA": integrate.LSODA,
}


def initial_state(scenario: Scenario) -> np.ndarray:
    """``(x, y, θ, x2d)`` at t = 0: heading nearest ``θr(0)``, ``x2d(0)`` by the rule."""
    ref0 = scenario.reference.at(0.0)
    s = scenario.spec.robot.start
    theta = nearest_angle(s.theta, ref0.theta)
    ev = evaluate(scenario.controller, ref0, s.x, s.y, theta, 0.0)
    x2d = scenario.controller.initial_x2d(ev.x1e, ev.x2e, ev.x3e)
    return np.array([s.x, s.y, theta, x2d])


def closed_loop_rhs(scenario: Scenario):
    """The closed loop's right-hand side ``f(t, s)`` as a plain function of floats."""
    at, controller = scenario.reference.at, scenario.controller
    cos, sin = math.cos, math.sin

    def rhs(t, s):
        x, y, th, x2d = s.tolist()
        ev = evaluate(controller, at(float(t)), x, y, th, x2d)
        v = ev.v
        return np.array((v * cos(th), v * sin(th), ev.omega, ev.law.x2d_dot))

    return rhs


def run(scenario: Scenario) -> ModeResult:
    """Run ``scenario`` in ideal mode."""
    wall0 = time.perf_counter()
    cfg = scenario.spec.ideal
    n = scenario.n_ticks
    ticks = np.arange(n + 1) / scenario.spec.control_rate
    s0 = initial_state(scenario)
    solver = SOLVERS[cfg.method](
        closed_loop_rhs(scenario),
        0.0,
        s0,
        t_bound=float(ticks[-1]),
        rtol=cfg.rtol,
        atol=cfg.atol,
    )
    states = [s0[None, :]]
    k = 1  # next tick to output
    status, message = "ok", ""
    try:
        while solver.status == "running":
            if solver.nfev >= cfg.max_evaluations:
                status = "stalled"
                message = (
                    f"work bound reached: {solver.nfev} right-hand-side evaluations "
                    f"(max_evaluations = {cfg.max_evaluations}) at t = {solver.t:.6g} s"
                )
                break
            solver.step()
            if solver.status == "failed":
                status, message = "diverged", f"solver failed at t = {solver.t:.6g} s"
                break
            if not np.all(np.isfinite(solver.y)):
                status, message = "diverged", f"non-finite state at t = {solver.t:.6g} s"
                break
            j = int(np.searchsorted(ticks, solver.t, side="right"))
            if j > k:
                states.append(solver.dense_output()(ticks[k:j]).T)
                k = j
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {solver.t:.6g} s"
    table = np.concatenate(states)
    series = _series(scenario, ticks[: len(table)], table)
    return ModeResult(
        mode="ideal",
        status=status,
        end_time=float(solver.t),
        series=series,
        info={
            "solver": f"scipy.integrate.{cfg.method} (a solve_ivp method, stepped)",
            "method": cfg.method,
            "rtol": cfg.rtol,
            "atol": cfg.atol,
            "max_evaluations": cfg.max_evaluations,
            "evaluations": int(solver.nfev),
            "jacobian_evaluations": int(getattr(solver, "njev", 0)),
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )


def _series(scenario: Scenario, t: np.ndarray, table: np.ndarray) -> TimeSeries:
    x, y, th, x2d = table.T
    ref = scenario.reference.at(t)
    ev = evaluate(scenario.controller, ref, x, y, th, x2d)
    values = row(t, x, y, th, x2d, ref, ev)
    return TimeSeries(
        {
            c: np.broadcast_to(np.asarray(v, dtype=float), t.shape).copy()
            for c, v in zip(CHANNELS, values, strict=True)
        }
    )
