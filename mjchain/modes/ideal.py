"""``ideal`` mode: the continuous-time closed loop (robot, reference and ``x2d``).

State ``s = (x m, y m, θ rad, x2d)``; the reference is closed-form in ``t``. Integrated by one
of scipy's `solve_ivp` methods (default DOP853, rtol 1e-10, atol 1e-12), driven step by step
exactly as `solve_ivp` drives it, so that the work can be bounded: when the right-hand side has
been evaluated ``max_evaluations`` times the run ends ``stalled`` at the time reached (design §4:
the oscillator rate ``k3 z / V`` grows without bound once ``z`` hits its floating-point floor).
Output is the dense solution evaluated at the control ticks.

The controller is any of the plugin API (`mjchain.plugin`): a controller with a continuous
state (``continuous_state``, ``continuous_command``: the universal law's ``x2d``) has it
integrated with the robot; any other is evaluated as a feedback of ``(t, pose, ref)`` at the
solver's points, and the state carries one constant 0 in its place (the layout ``(x, y, θ,
x2d)`` the solver's error norm and the ``x2d`` channel have always had). A controller that
raises ends the mode ``error``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import integrate

from ..disturbances import Schedule
from ..plugin import Controller, ControllerFailure, Pose
from ..references import Segments
from ..result import CHANNELS, ModeResult, TimeSeries, empty_series
from ..scenario import Scenario
from ..transform import chained_inputs, nearest_angle, to_chained

__all__ = ["MSG_SOLVER", "closed_loop_rhs", "initial_state", "run"]

# the message of a failed solver step, with scipy's reason (e.g. "Required step size is less
# than spacing between numbers.": near a finite-time blow-up, or a loop too stiff for it)
MSG_SOLVER = "solver failed at t = {t:.6g} s ({method}, rtol {rtol:g}): {why}"

SOLVERS = {
    "DOP853": integrate.DOP853,
    "RK45": integrate.RK45,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "LSODA": integrate.LSODA,
}


def initial_state(scenario: Scenario, controller: Controller | None = None) -> np.ndarray:
    """``(x, y, θ, *c)`` at t = 0: heading nearest ``θr(0)``, ``c`` the continuous state of
    ``controller`` (default: a new instance of the scenario's; ``x2d(0)`` by the rule for the
    universal law), ``(0.0,)`` for a controller without one."""
    controller = controller or scenario.make_controller()
    ref0 = scenario.reference.at(0.0)
    s = scenario.spec.robot.start
    theta = nearest_angle(s.theta, ref0.theta)
    c = controller.continuous_state(0.0, Pose(s.x, s.y, theta), ref0) or (0.0,)
    return np.array([s.x, s.y, theta, *c])


def closed_loop_rhs(scenario: Scenario, controller: Controller | None = None, reference=None):
    """The closed loop's right-hand side ``f(t, s)`` as a plain function of floats, with
    ``controller`` (default: a new instance of the scenario's; ``reference``: instead of the
    scenario's, e.g. one piece of a `Segments` reference)."""
    controller = controller or scenario.make_controller()
    at, command = (reference or scenario.reference).at, controller.continuous_command
    cos, sin = math.cos, math.sin
    still = (0.0,)  # the constant state of a controller without one

    def rhs(t, s):
        x, y, th, *c = s.tolist()
        t = float(t)
        v, omega, dc = command(t, Pose(x, y, th), at(t), c)
        return np.array((v * cos(th), v * sin(th), omega, *(dc or still)))

    return rhs


def run(scenario: Scenario) -> ModeResult:
    """Run ``scenario`` in ideal mode."""
    wall0 = time.perf_counter()
    cfg = scenario.spec.ideal
    n = scenario.n_ticks
    ticks = np.arange(n + 1) / scenario.spec.control_rate
    try:
        controller = scenario.make_controller()
        s0 = initial_state(scenario, controller)
    except ControllerFailure as exc:
        return ModeResult("ideal", "error", 0.0, empty_series(), message=str(exc))
    plan = _Plan(scenario, controller, ticks)  # one solver per piece
    try:
        solver = plan.solver(0.0, s0)
    except (ControllerFailure, NonFiniteStart) as exc:
        status = "error" if isinstance(exc, ControllerFailure) else "diverged"
        series = _series(scenario, controller, ticks[:0], s0[None, :0].reshape(0, len(s0)))
        return ModeResult("ideal", status, 0.0, series, message=str(exc))
    states = [s0[None, :]]
    k = 1  # next tick to output
    status, message = "ok", ""
    try:
        while solver.status == "running":
            if plan.used + solver.nfev >= cfg.max_evaluations:
                status = "stalled"
                message = (
                    f"work bound reached: {plan.used + solver.nfev} right-hand-side evaluations "
                    f"(max_evaluations = {cfg.max_evaluations}) at t = {solver.t:.6g} s"
                )
                break
            why = solver.step()  # scipy's reason when the step fails, else None
            if solver.status == "failed":
                why = MSG_SOLVER.format(
                    t=solver.t, method=cfg.method, rtol=cfg.rtol, why=why or "no reason given"
                )
                status, message = "diverged", why
                break
            if not np.all(np.isfinite(solver.y)):
                status, message = "diverged", f"non-finite state at t = {solver.t:.6g} s"
                break
            j = plan.cap(int(np.searchsorted(ticks, solver.t, side="right")))
            if j > k:
                states.append(solver.dense_output()(ticks[k:j]).T)
                k = j
            if solver.status == "finished":  # the kidnap at its end, the next piece
                solver, k = plan.advance(solver, states, k)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {solver.t:.6g} s"
    except ControllerFailure as exc:  # the ticks before it are output
        status, message = "error", str(exc)
    except NonFiniteStart as exc:  # (at a piece's start)
        status, message = "diverged", str(exc)
    table = np.concatenate(states)
    try:
        series = _series(scenario, controller, ticks[: len(table)], table)
    except ControllerFailure as exc:
        if status != "error":
            status, message = "error", str(exc)
        series = empty_series()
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
            "evaluations": int(plan.used + solver.nfev),
            "jacobian_evaluations": int(getattr(solver, "njev", 0)),
            **({"disturbances": plan.schedule.info()} if scenario.spec.disturbances else {}),
            **({"pieces": plan.count} if plan.count > 1 else {}),
        },
        message=message,
        wall_time=time.perf_counter() - wall0,
    )


def _series(scenario: Scenario, controller: Controller, t: np.ndarray, table) -> TimeSeries:
    """The channels at the output ticks ``t`` from the states ``table`` (ticks × state): a
    vectorized controller evaluated once on arrays over the ticks (``t`` included), any other
    tick by tick."""
    failure = None
    if controller.vectorized or len(t) == 0:
        try:
            x, y, th, c = table[:, 0], table[:, 1], table[:, 2], table[:, 3:]
            ref = scenario.reference.at(t)
            v, omega, _ = controller.continuous_command(t, Pose(x, y, th), ref, c.T)
            inner = controller.internals()
        except ControllerFailure as exc:  # tick by tick: the ticks before the failure
            failure = exc
    if failure is not None or not (controller.vectorized or len(t) == 0):
        at = scenario.reference.at
        out, rows = [], []
        for i, ti in enumerate(t.tolist()):
            pose = Pose(*table[i, :3].tolist())
            try:
                out.append(controller.continuous_command(ti, pose, at(ti), table[i, 3:].tolist()))
                rows.append(controller.internals())
            except ControllerFailure:
                if i == 0:
                    raise
                break
        if not rows:  # (no tick to evaluate, and the controller fails even on no poses)
            return empty_series()
        t, table = t[: len(rows)], table[: len(rows)]
        x, y, th, c = table[:, 0], table[:, 1], table[:, 2], table[:, 3:]
        ref = scenario.reference.at(t)
        v, omega = (np.array(a, dtype=float) for a in list(zip(*out, strict=True))[:2])
        inner = tuple(
            None if col[0] is None else np.array(col, dtype=float)
            for col in zip(*rows, strict=True)
        )
    _, V, W, z, e2, rate, u1, u2 = inner
    x1, x2, x3 = to_chained(x, y, th)
    if u1 is None:
        u1, u2 = chained_inputs(v, omega, x3)
    values = (
        t, x, y, th, ref.x, ref.y, ref.theta, ref.v, ref.omega, x1, x2, x3, ref.x1, ref.x2,
        ref.x3, x1 - ref.x1, x2 - ref.x2, x3 - ref.x3, c[:, 0], V, W, z, e2, rate, u1, u2,
        ref.u1, ref.u2, v, omega,
    )  # fmt: skip
    return TimeSeries(
        {
            c: np.broadcast_to(np.asarray(v, dtype=float), t.shape).copy()
            for c, v in zip(CHANNELS, values, strict=True)
        }
    )


class NonFiniteStart(Exception):
    """The closed loop's derivative is not finite where a solver starts: the mode diverged."""


class _Plan:
    """The horizon cut into pieces integrated one after another, each by its own solver:
    at a join of a `Segments` reference the right-hand side jumps (each piece's rhs
    uses that piece's closed form up to its end, so the identities hold piecewise), and at a
    kidnap's tick (`mjchain.disturbances.Schedule`) the state jumps. The tick at a kidnap records
    the jumped state (the pose the controller reads there). One piece without either."""

    def __init__(self, scenario: Scenario, controller: Controller, ticks: np.ndarray) -> None:
        self.scenario, self.controller, self.ticks = scenario, controller, ticks
        self.schedule = Schedule(scenario, "ideal")
        end, n = float(ticks[-1]), len(ticks) - 1
        cuts: dict[float, int | None] = {}
        ref = scenario.reference
        for t in ref.joins if isinstance(ref, Segments) else ():
            if 0.0 < t < end:
                cuts[t] = None
        for kk in self.schedule.kidnap_ticks:
            if 0 < kk <= n:
                cuts[float(ticks[kk])] = kk
        edges = [0.0, *sorted(t for t in cuts if t < end), end]
        self.pieces = [(b, cuts.get(b)) for b in edges[1:]]  # (end, kidnap tick or None)
        self.count = len(self.pieces)
        self.used = 0  # evaluations of the finished pieces
        self.jump: int | None = None  # the kidnap tick at the end of the current piece

    def solver(self, t0: float, s0: np.ndarray):
        """The solver of the next piece, from ``(t0, s0)``."""
        t1, self.jump = self.pieces.pop(0)
        ref = self.scenario.reference
        if isinstance(ref, Segments):
            ref = ref.pieces[ref.piece_index(t0)]
        cfg = self.scenario.spec.ideal
        rhs = closed_loop_rhs(self.scenario, self.controller, ref)
        if not np.all(np.isfinite(rhs(t0, s0))):  # (the solver's first step would never end)
            raise NonFiniteStart(f"non-finite control at t = {t0:.6g} s")
        return SOLVERS[cfg.method](
            rhs,
            t0,
            s0,
            t_bound=t1,
            rtol=cfg.rtol,
            atol=cfg.atol,
        )

    def cap(self, j: int) -> int:
        """Output ticks below ``j``, but not the kidnap's tick (it gets the jumped state)."""
        return j if self.jump is None else min(j, self.jump)

    def advance(self, solver, states: list, k: int):
        """At the end of a piece: apply its kidnap (recording that tick), start the next piece.
        Returns the solver to go on with and the next tick to output."""
        s = solver.y.copy()
        if self.jump is not None:
            s[:3] = self.schedule.kidnap(self.jump, *s[:3].tolist())
            states.append(s[None, :])
            k = self.jump + 1
        if not self.pieces:
            return solver, k
        self.used += solver.nfev
        return self.solver(float(solver.t), s), k
