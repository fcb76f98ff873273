"""Batched engines: many runs of the ``sampled`` or ``mujoco`` mode advanced together (design §9).

The batch's one loop (`_loop`), over a plant (`mjchain.plants`: exact arcs, or MuJoCo through
`mjchain.physics.Physics`), how its runs share controller instances (`mjchain.instances`)
and how its outcomes are made; every figure is `mjchain.metrics`'.

A batch is a list of runs ``(scenario, seed)`` that share the control period, the horizon, the
analysis settings and (``mujoco``) the model file (`batch_key`); they may differ in the
controller (kind and gains), the start pose, the reference (each distinct one tabulated by its
own `Reference.at`, `_ReferenceTable`: floats when all runs share one, else arrays over the
runs), the disturbances (each run its own `mjchain.disturbances.Schedule`), the latency
(a `mjchain.physics.CommandDelay` of per-run depth), the robot's parameters, the pose noise and the
seed. Each tick the state of every live run is a numpy array over the runs, and
the one `mjchain.controllers.control_law` is evaluated on those arrays: the same law, the same
reference (`Reference.at` on a block of tick times, as `DigitalController.tick` reads it), the
same wheel mapping and curvature-preserving saturation (`mjchain.wheels.wheel_speeds`,
`mjchain.wheels.saturate` on arrays), the robot read by `DiffDriveRobot.poses` (the pose of
`DiffDriveRobot.state` for a batch), the same noise stream per run
(``default_rng([seed, NOISE_STREAM])``, three draws per tick) as the single modes.

The engines implement the ``sampled`` and ``mujoco`` modes of any controller of the plugin API
(`mjchain.plugin`) on every reference kind (``segments`` included), with the scenario's
disturbances: kidnap, push and slip are events on the runs whose own schedule has one at that
tick (`mjchain.disturbances.Schedule.kidnap`, or `Schedule.fire_mujoco` on that run of the
batch's `mjchain.physics.Physics`, `Physics.run`). The runs of one controller class (and one
value of each parameter that is not a float) share one instance of a vectorized controller,
which gets arrays over
them for the pose and for every float parameter that differs (floats where they agree); a
controller that is not vectorized gets one instance per run, called with floats. `not_batched`
says why any other run (the ``ideal`` mode) cannot go through them (`run_batch` refuses it; a
sweep runs it as a single run in a worker process).

A batched run's row holds what its single run's summary entry holds (bit for bit over the
whole leaderboard: ``tests/test_batch_leaderboard.py``): the flat figures, the last tick's
chained error, the disturbances' figures (`mjchain.disturbances.disturbance_figures` on its
rows) and its controller's own (`mjchain.summary.controller_figures`, on the series of the
channels `_series` keeps). No full series is kept: six per-tick quantities are (those of
`mjchain.metrics.Ticks`: ``V``, the oscillator rate, the control deviation, the command
``(v, ω)`` and the position error), so memory is ``6 × 8 bytes × ticks × runs``, with each
run's final pose (and its poses per tick when a controller has its own figures). At the end
the figures are made by the functions that make a single run's
(`mjchain.metrics.tracking_figures`, `motion_figures`, `final_figures`), on the rows of the
runs that ended on one tick at a time: a run's figures are its single run's wherever its
per-tick values are.

The loop is written once for both modes: what differs (reading the pose and its noise, the
disturbances' events, the command's checks, saturation and delay, the step) is the plant's
(`mjchain.plants.ArcPlant`, `mjchain.plants.MujocoPlant`). The ``mujoco`` plant steps MuJoCo's
own `mujoco.batch.Batch`, each run on its own model, from its whole integration state (bit for
bit the single run's physics); a GPU backend (MuJoCo Warp) would be another
`mjchain.physics.Physics`; nothing else changes.
"""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from typing import Any

import numpy as np

from .disturbances import Schedule, disturbance_figures
from .instances import BatchControl, groups
from .metrics import (
    Ticks,
    control_deviation,
    divergence_bound,
    final_figures,
    fit_after,
    motion_figures,
    runaway_message,
    tracking_figures,
)
from .physics import collect_warnings
from .plants import ROBOT_PARAMETERS, make_plant
from .references import ReferenceSample
from .result import BLOCK_TICKS, TimeSeries
from .scenario import Scenario
from .summary import CONTROLLER_FIGURES, FLAT_FIGURES, controller_figures, wheel_geometry
from .transform import chained_inputs, nearest_angle, to_chained

__all__ = [
    "BATCH_MODES",
    "BATCH_REFERENCES",
    "FIGURES",
    "batch_key",
    "not_batched",
    "run_batch",
]

# what the batched engines implement; a run of anything else goes as a single run
BATCH_MODES = ("sampled", "mujoco")
BATCH_REFERENCES = ("line", "circle", "point", "segments")
BLOCK = BLOCK_TICKS  # ticks of reference table and noise prepared at a time (the modes')


# The figures a batch reports per run, those of a single run's row (`flat_figures`; None
# where the single run's summary has null), beside status, end_time and message.
FIGURES = FLAT_FIGURES

Progress = Callable[[int, int], None]  # (ticks done, ticks in total) of the batch


def not_batched(scenario: Scenario, mode: str) -> str | None:
    """Why a run of ``scenario`` in ``mode`` cannot go through a batched engine (it then runs
    as a single run, `mjchain.runner.run_scenario`, in a worker process), or None if it can.

    The engines implement the ``sampled`` and ``mujoco`` modes of any controller (one instance
    per batch for a vectorized one, one per run otherwise: `mjchain.instances.groups`) on
    every reference kind, with the scenario's disturbances (the runs of a batch share them,
    `batch_key`); the ``ideal`` mode (an ODE solver per run) is refused here.
    """
    if mode not in BATCH_MODES:
        return f"mode {mode!r}"
    if scenario.spec.reference.kind not in BATCH_REFERENCES:  # (a kind added without it)
        return f"reference kind {scenario.spec.reference.kind!r}"
    return None


def batch_key(scenario: Scenario, mode: str) -> str:
    """What runs of one batch share: the scenario without its controller, start pose,
    reference, disturbances, noise, latency, robot parameters, seed, runaway bound, name and
    description (JSON text; equal keys batch together): the control period, the duration, the
    analysis settings, the mode and (mujoco) the model file."""
    d = scenario.spec.model_dump(mode="json")
    for k in ("name", "description", "seed", "controller", "robot", "modes", "ideal"):
        d.pop(k, None)
    d.pop("leaderboard", None)  # (a leaderboard cell's name: its task and controller)
    d.pop("reference")  # each run its own (`_ReferenceTable`)
    d.pop("disturbances")  # each run its own schedule
    d["mujoco"].pop("pose_noise")
    d["mujoco"].pop("latency_ticks")  # each run its own delay (`mjchain.physics.CommandDelay`)
    for k in ROBOT_PARAMETERS:  # each run steps its own model
        d["mujoco"].pop(k)
    d["analysis"].pop("diverge_error")  # a per-run bound
    d.pop("allow_unproven_gains")
    if mode != "mujoco":
        d.pop("mujoco")
    d["_mode"] = mode
    d["_model"] = str(scenario.model_path()) if mode == "mujoco" else None
    d["_path"] = str(scenario.path.parent) if scenario.path is not None else None
    return json.dumps(d, sort_keys=True)


# --------------------------------------------------------------------------- the batch loop


class _Figures:
    """What a batch keeps of ``n`` runs (original indices) to make their figures at the end."""

    def __init__(self, n: int, ticks: int, shared: bool) -> None:
        # per tick, up to each run's last: the quantities of `mjchain.metrics.Ticks` (V, the
        # oscillator rate |k3 z / W|, the control deviation, the command, the position error)
        self.V = np.empty((ticks, n))
        self.rate = np.empty((ticks, n))
        self.dev = np.empty((ticks, n))
        self.v = np.empty((ticks, n))
        self.omega = np.empty((ticks, n))
        self.err = np.empty((ticks, n))
        # the reference speed: the batch's one, or each run's (ticks × runs)
        self.vr = np.empty(ticks) if shared else np.empty((ticks, n))
        self.sat = np.zeros(n, np.int64)
        self.last_sat = np.full(n, -1, np.int64)
        self.end = np.full(n, -1, np.int64)  # the last recorded tick
        self.status = ["ok"] * n
        self.message = [""] * n
        self.final = np.full((n, 6), np.nan)  # x, y, theta, xr, yr, thetar at the last tick
        self.chained: list[list] = [[None] * 3 for _ in range(n)]  # the last tick's x1e … x3e
        self.trace: np.ndarray | None = None  # the true pose per tick (3, ticks, n)
        self.traced = False  # the outcomes hold it (``run_batch(trace=True)``)
        self.seen: np.ndarray | None = None  # the pose the controllers saw (mujoco: measured)
        self.schedules: list[Schedule | None] = []  # each run's disturbances (what it applied)

    def saturated(self, rows: np.ndarray, k: int) -> None:
        """Runs ``rows`` (original indices) had their wheel commands saturated at tick ``k``."""
        self.sat[rows] += 1
        self.last_sat[rows] = k


def run_batch(
    mode: str,
    runs: Sequence[tuple[Scenario, int]],
    *,
    nthread: int = 1,
    progress: Progress | None = None,
    trace: bool = False,
) -> tuple[list[dict[str, Any]], float]:
    """Run ``runs`` (``(scenario, seed)`` pairs of one `batch_key`) in ``mode`` together.

    Returns one outcome per run (``status``, ``end_time`` s, ``message`` and the `FIGURES`)
    and the batch's wall time (s). A KeyboardInterrupt ends the runs still going
    ``interrupted`` at their last tick. ``nthread``: the mujoco physics' threads.
    ``trace``: each outcome also holds ``trace``, its true pose per tick (``t``, ``x``, ``y``,
    ``theta``: s, m, m, rad, up to its last tick), to compare with a single run.

    A mujoco batch on ``nthread > 1`` threads runs as ``nthread`` lanes: each lane a share of
    the runs in its own thread, stepping its physics on that thread (``mujoco.batch`` releases
    the GIL), so one lane's control law (numpy, holding the GIL) runs while
    the others' physics does: no core waits for the Python part of a tick.
    """
    for s, _ in runs:
        why = not_batched(s, mode)
        if why is not None:
            raise ValueError(f"{s.name}: no batched engine for its {why} (run it as single runs)")
    keys = {batch_key(s, mode) for s, _ in runs}
    if len(keys) != 1:
        raise ValueError(f"runs of {len(keys)} different batch keys cannot run as one batch")
    wall0 = time.perf_counter()
    lanes = nthread if mode == "mujoco" and nthread > 1 and len(runs) >= 2 * nthread else 1
    # (instabilities are read per run from the warning counters; the messages are not kept)
    with collect_warnings() if mode == "mujoco" else nullcontext():
        if lanes == 1:
            with np.errstate(all="ignore"):
                fig = _loop(mode, runs, nthread, progress, trace)
            outcomes = _outcomes(runs, fig, mode)
        else:
            outcomes = _lanes(mode, runs, lanes, progress, trace)
    return outcomes, time.perf_counter() - wall0


def _lanes(mode, runs, lanes, progress, trace) -> list[dict[str, Any]]:
    """`run_batch` over ``lanes`` threads, each with a contiguous share of ``runs``."""
    bounds = np.linspace(0, len(runs), lanes + 1).round().astype(int).tolist()
    parts = [list(runs[a:b]) for a, b in itertools.pairwise(bounds)]
    halt = threading.Event()

    def lane(i: int) -> list[dict[str, Any]]:
        with np.errstate(all="ignore"):  # numpy's error state is per thread
            fig = _loop(mode, parts[i], 1, progress if i == 0 else None, trace, halt)
        return _outcomes(parts[i], fig, mode)

    with ThreadPoolExecutor(lanes, thread_name_prefix="mjchain-lane") as pool:
        futures = [pool.submit(lane, i) for i in range(lanes)]
        try:
            done = [f.result() for f in futures]
        except KeyboardInterrupt:  # (the main thread's): every lane ends its runs interrupted
            halt.set()
            done = [f.result() for f in futures]
    return [o for part in done for o in part]


def _loop(mode, runs, nthread, progress, trace=False, halt=None) -> _Figures:
    s0 = runs[0][0]
    dt, n = s0.dt, s0.n_ticks
    a = s0.spec.analysis
    settle, rate_thr, peak_thr = a.settle_time, a.rate_threshold, a.peak_threshold
    N = len(runs)
    fig = _Figures(N, n + 1, len({s.reference for s, _ in runs}) == 1)
    # the poses kept: to compare with a single run (``trace``), for a controller's own figures
    # (`mjchain.summary.controller_figures`: the series it reads holds them)
    hooks = any(getattr(s.entry.cls, "figures", None) is not None for s, _ in runs)
    fig.traced = trace
    trace = trace or hooks
    fig.trace = np.full((3, n + 1, N), np.nan) if trace else None
    if hooks:  # (sampled: the true pose)
        fig.seen = np.full((3, n + 1, N), np.nan) if mode == "mujoco" else fig.trace
    # each run's own disturbances (`mjchain.disturbances.Schedule`), fired on the runs whose
    # event is due at a tick: tick → the runs (original indices)
    schedules = [Schedule(s, mode) if s.spec.disturbances else None for s, _ in runs]
    fig.schedules = schedules
    events: dict[int, list[int]] = {}
    for i, schedule in enumerate(schedules):
        for tick in schedule.events if schedule is not None else ():
            events.setdefault(tick, []).append(i)
    table = _ReferenceTable([s.reference for s, _ in runs])
    r0 = table.first()
    theta0 = np.array(
        [nearest_angle(s.spec.robot.start.theta, r0[i]) for i, (s, _) in enumerate(runs)]
    )
    plant = make_plant(mode, runs, theta0, np.array(r0), nthread)
    control = BatchControl(groups(runs, plant.geometry), N)
    live = np.arange(N)  # original indices of the runs still going
    cols: slice | np.ndarray = slice(None)  # the same, as a slice while no run has stopped
    bound = None
    k0 = k1 = 0
    refs: list = []
    k = 0
    try:
        for k in range(n + 1):
            if halt is not None and halt.is_set():
                raise KeyboardInterrupt("stop requested")
            t = k * dt
            if k >= k1:
                k0, k1 = k, k + BLOCK
                refs = table.block(k0, BLOCK, dt)
                plant.block(live, BLOCK)
            sample = refs[k - k0]  # (floats, or arrays over the runs as made)
            if k in events:  # kidnap, push, slip on the runs due, before the pose is read
                due = [(j, schedules[i]) for i in events[k] for j in _position(live, i)]
                plant.fire(due, k)
            x, y, th, xm, ym, theta_m = plant.read(k - k0)
            # every controller's command at the pose it sees (`mjchain.instances.BatchControl`)
            v, omega, x2d, V, rate, u1, u2, failed = control(t, xm, ym, theta_m, sample, cols)
            if u1 is None:  # the chained inputs of the command (no controller records them)
                u1, u2 = chained_inputs(v, omega, to_chained(xm, ym, theta_m)[2])
            going = sample  # (floats, or arrays over the runs going)
            if not (table.shared or isinstance(cols, slice)):
                going = _new(ReferenceSample, [a[cols] for a in sample])
            xr, yr, _thetar, vr, _omegar, _x1r, _x2r, _x3r, u1r, u2r = going
            err = np.hypot(x - xr, y - yr)
            if bound is None:
                e0 = np.where(np.isfinite(err), err, 0.0)
                de = np.array([s.spec.analysis.diverge_error for s, _ in runs], dtype=float)
                bound = np.where(np.isnan(de), np.inf, divergence_bound(e0, de))
            fig.V[k, cols], fig.v[k, cols], fig.omega[k, cols], fig.err[k, cols] = V, v, omega, err
            fig.vr[k] = vr if table.shared else sample.v
            if trace:
                fig.trace[0, k, cols], fig.trace[1, k, cols], fig.trace[2, k, cols] = x, y, th
                if fig.seen is not None and fig.seen is not fig.trace:
                    fig.seen[0, k, cols], fig.seen[1, k, cols] = xm, ym
                    fig.seen[2, k, cols] = theta_m
            bad_control = plant.check(v, omega, x2d, live, k, fig.saturated)
            if failed is not None:  # a controller that raised: its runs end 'error'
                bad_control = bad_control | failed
            fig.rate[k, cols] = np.abs(rate)
            fig.dev[k, cols] = control_deviation({"u1": u1, "u1r": u1r, "u2": u2, "u2r": u2r})
            runaway = err > bound[cols]
            stop = runaway | bad_control
            if k == n or stop.any():
                done = np.flatnonzero(stop) if k < n else np.arange(len(live))
                for j in done.tolist():
                    i = int(live[j])
                    fig.end[i] = k
                    ref_i = sample if table.shared else _new(ReferenceSample, [a[j] for a in going])
                    fig.final[i] = (x[j], y[j], th[j], ref_i.x, ref_i.y, ref_i.theta)
                    fig.chained[i] = _chained_error(xm[j], ym[j], theta_m[j], ref_i)
                    if runaway[j]:
                        fig.status[i] = "diverged"
                        fig.message[i] = runaway_message(
                            err[j], runs[i][0].spec.analysis.diverge_error, bound[i], t
                        )
                    elif failed is not None and failed[j]:
                        fig.status[i] = "error"
                        fig.message[i] = control.errors[i]
                    elif bad_control[j]:
                        fig.status[i] = "diverged"
                        fig.message[i] = f"{plant.why(j)} at t = {t:.6g} s"
                if k == n:
                    break
                keep = np.flatnonzero(~stop)
                if keep.size == 0:
                    break
                live = cols = live[keep]
                v, omega = v[keep], omega[keep]
                plant.keep(keep)
            plant.step(v, omega)
            if progress is not None and k % BLOCK == BLOCK - 1:
                progress(k + 1, n + 1)
    except KeyboardInterrupt:
        for i in live.tolist():
            if fig.end[i] < 0:
                fig.status[i] = "interrupted"
                fig.message[i] = f"interrupted at t = {k * dt:.6g} s"
                fig.end[i] = max(k - 1, 0)
    finally:
        plant.close()
    if progress is not None:
        progress(n + 1, n + 1)
    fig.dt = dt
    fig.analysis = settle, peak_thr, rate_thr
    return fig


_new = tuple.__new__


def _position(live: np.ndarray, i: int) -> list[int]:
    """Run ``i``'s position among the runs going ``live`` (sorted), ``[]`` if it stopped."""
    j = int(np.searchsorted(live, i))
    return [j] if j < len(live) and live[j] == i else []


class _ReferenceTable:
    """The reference samples of a batch's runs by blocks of ticks: each distinct reference
    evaluated by its own `Reference.at` on the block's tick times (the doubles a single run's
    `DigitalController.tick` reads). ``shared`` (one reference for every run): each tick's
    sample holds floats; else arrays over the runs as made (each run's own reference)."""

    def __init__(self, references: list) -> None:
        rows: dict[Any, list[int]] = {}
        for i, r in enumerate(references):
            rows.setdefault(r, []).append(i)
        self.refs = [(r, np.array(idx)) for r, idx in rows.items()]
        self.of = np.empty(len(references), np.int64)  # each run's reference (index)
        for g, (_, idx) in enumerate(self.refs):
            self.of[idx] = g
        self.n = len(references)
        self.shared = len(self.refs) == 1

    def first(self) -> list[float]:
        """Each run's ``θr(0)`` (rad)."""
        out = [0.0] * self.n
        for r, idx in self.refs:
            theta = r.at(0.0).theta
            for i in idx.tolist():
                out[i] = theta
        return out

    def block(self, k0: int, ticks: int, dt: float) -> list[ReferenceSample]:
        """The samples of ticks ``k0 … k0 + ticks − 1`` (``dt`` s apart)."""
        times = np.arange(k0, k0 + ticks, dtype=np.int64) * dt  # = k * dt exactly
        if self.shared:
            columns = (np.broadcast_to(a, (ticks,)).tolist() for a in self.refs[0][0].at(times))
            return [_new(ReferenceSample, row) for row in zip(*columns, strict=True)]
        each = np.empty((len(self.refs), len(ReferenceSample._fields), ticks))
        for g, (r, _) in enumerate(self.refs):
            for f, a in enumerate(r.at(times)):
                each[g, f] = a  # (a float fills the row)
        table = np.ascontiguousarray(each[self.of].transpose(1, 2, 0))  # fields × ticks × runs
        return [_new(ReferenceSample, list(table[:, j])) for j in range(ticks)]


def _chained_error(x, y, theta, ref: ReferenceSample) -> list[float | None]:
    """The chained error ``(x1e, x2e, x3e)`` of the pose a controller saw (m, rad: the
    channels a single run records, `mjchain.digital.DigitalController.tick`), None where not
    finite: a summary's ``final_chained_error``."""
    x1, x2, x3 = to_chained(float(x), float(y), float(theta))
    e = (x1 - ref.x1, x2 - ref.x2, x3 - ref.x3)
    return [v if v - v == 0.0 else None for v in e]


def _run_figures(scenario: Scenario, fig: _Figures, i: int, e: int, mode: str) -> dict[str, Any]:
    """Run ``i``'s figures beyond the flat ones, as its single run's summary has them: the
    controller's own (`mjchain.summary.controller_figures`, on the series of its ticks
    ``0 … e`` that `_series` makes) and ``disturbances``
    (`mjchain.disturbances.disturbance_figures`)."""
    out: dict[str, Any] = {"final_chained_error": fig.chained[i]}
    if fig.seen is not None and getattr(scenario.entry.cls, "figures", None) is not None:
        own = controller_figures(scenario, _series(scenario, fig, i, e, mode))
        if own is not None:  # in their own namespace, as the single run's summary keeps them
            out[CONTROLLER_FIGURES] = own
    schedule = fig.schedules[i]
    if schedule is not None:
        t = np.arange(e + 1, dtype=np.int64) * fig.dt
        rows = (a[: e + 1, i] for a in (fig.err, fig.rate, fig.v, fig.omega))
        out["disturbances"] = disturbance_figures(scenario, schedule.info(e), t, *rows)
    return out


def _series(scenario: Scenario, fig: _Figures, i: int, e: int, mode: str) -> TimeSeries:
    """What a batch keeps of run ``i``'s ticks ``0 … e`` as a series for a controller's own
    figures: ``t``, the reference's channels (``xr`` … ``u2r``), the true pose ``x, y, theta``,
    in the mujoco mode the measured one (``x_meas``, ``y_meas``, ``theta_meas``), the command
    ``v, omega`` and ``V`` (the channels of `mjchain.result.CHANNELS` a hook reads from a
    batched run; the others are not kept)."""
    t = np.arange(e + 1, dtype=np.int64) * fig.dt
    names = ("xr", "yr", "thetar", "vr", "omegar", "x1r", "x2r", "x3r", "u1r", "u2r")
    ref = scenario.reference.at(t)
    data = {"t": t}
    data.update({c: np.broadcast_to(a, t.shape).copy() for c, a in zip(names, ref, strict=True)})
    for c, name in enumerate(("x", "y", "theta")):
        data[name] = fig.trace[c, : e + 1, i].copy()
        if mode == "mujoco":
            data[f"{name}_meas"] = fig.seen[c, : e + 1, i].copy()
    data.update(v=fig.v[: e + 1, i].copy(), omega=fig.omega[: e + 1, i].copy())
    data["V"] = fig.V[: e + 1, i].copy()
    return TimeSeries(data)


def _outcomes(runs, fig: _Figures, mode: str) -> list[dict[str, Any]]:
    """Each run's outcome: status, end time, message and `FIGURES`. The figures are those a
    single run's summary has, made by the same functions: `mjchain.metrics.tracking_figures`
    and `mjchain.metrics.motion_figures` on the runs that ended on one tick at a time (their
    rows), `mjchain.metrics.final_figures` on each run's last tick."""
    t = np.arange(fig.V.shape[0], dtype=np.int64) * fig.dt
    settle = fig.analysis[0]
    geometry = np.array([wheel_geometry(s) for s, _ in runs])  # (m, m, rad/s) per run
    figures: list[dict[str, Any]] = [{} for _ in runs]
    for e in np.unique(fig.end[fig.end >= 0]).tolist():
        idx = np.flatnonzero(fig.end == e)
        cut = (slice(None, e + 1), idx)
        block = Ticks(
            t[: e + 1], *(a[cut].T for a in (fig.V, fig.rate, fig.dev, fig.v, fig.omega)),
            fig.vr[: e + 1] if fig.vr.ndim == 1 else fig.vr[cut].T, fig.err[cut].T,
        )  # fmt: skip
        saturated = [
            float(t[j]) if mode == "mujoco" and j >= 0 else None for j in fig.last_sat[idx]
        ]
        fit_from = np.array([fit_after(settle, s) for s in saturated])
        block_figures = tracking_figures(block, *fig.analysis, fit_from)
        block_figures.update(motion_figures(block, settle, *geometry[idx].T))
        for j, i in enumerate(idx.tolist()):
            figures[i] = {k: v[j] for k, v in block_figures.items()}
            figures[i].update(final_figures(*fig.final[i].tolist()))
            figures[i]["saturated_ticks"] = int(fig.sat[i]) if mode == "mujoco" else None
            figures[i]["_more"] = _run_figures(runs[i][0], fig, i, e, mode)
    out = []
    for i, f in enumerate(figures):
        e = int(fig.end[i])
        row = {"status": fig.status[i], "end_time": float(t[max(e, 0)]), "message": fig.message[i]}
        if e >= 0:
            row.update({k: f[k] for k in FIGURES})
            row.update(f.get("_more", {}))
            if fig.traced:
                row["trace"] = {"t": t[: e + 1]}
                for c, name in enumerate(("x", "y", "theta")):
                    row["trace"][name] = fig.trace[c, : e + 1, i].copy()
        out.append(row)
    return out
