"""The conformance check of a controller (``mjchain check-controller KIND``), as Gymnasium's
``check_env`` is for an environment: whether a controller keeps the plugin API
(``docs/controllers.md``) before it spends an hour on a leaderboard.

`check_controller` builds the controller with its default parameters, once per task of the
leaderboard file (`mjchain.studies.leaderboard.load_leaderboard`: each task's reference, robot
and control period), and ticks it over the task's first `TICKS` control ticks of the sampled
closed loop. It checks that:

- ``kind`` resolves and its ``Params`` (if any) builds from defaults, which meet its own
  ``violations``;
- it keeps a plugin API version (``plugin_api``, 1 or 2) and the form of that version it
  uses: ``command`` (API 1: ``(v, omega)``, ``internals()``; API 2: ``(v, omega, internals)``)
  or API 2's ``chained_command`` (``(u1, u2, internals)``);
- ``command`` (or ``chained_command``) returns two finite numbers at every tick, with API 2
  the values of its ``records`` with them;
- what ``records`` names is a number at every tick;
- a second instance given the same inputs returns the same doubles, its internals included
  (determinism);
- the inputs are not mutated (the pose and the reference sample, arrays included);
- for a ``vectorized`` controller, one instance given arrays of `LANES` poses returns arrays of
  that shape equal (to `AGREE_RTOL`) to `LANES` instances given floats;
- a controller with a continuous state (``continuous_state``, ``continuous_command``) gives a
  state and a derivative of one length.

- a new instance, after every other run of the check in the same process, gives the commands
  the first instance of that process gave (state kept outside the instance, e.g. in its
  module, would make a suite's rows depend on ``--jobs``);
- ``command`` returns numbers (a string or a bool is not one, whatever ``float()`` makes of
  it), and a tick takes less than the control period (the median tick; a tick that has not
  returned after `TICK_LIMIT` s fails the check).

Each check is a `Finding`; nothing the controller raises escapes as a traceback. The checks
run in a process of their own (`mjchain.jobs.call_in_worker`): a controller that ends it
(``os._exit``, a segfault) or keeps it past ``run_timeout`` fails the check, it does not
end the command.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["AGREE_RTOL", "LANES", "TICKS", "TICK_LIMIT", "Finding", "check_controller"]

TICKS = 50  # control ticks per task
LANES = 4  # runs of the vectorized check
AGREE_RTOL = 1e-9  # float against array results (numpy's and math's sin may differ in a bit)
TICK_LIMIT = 5.0  # s, a tick that has not returned by then fails the check
MSG_HUNG = "had not returned"


@dataclass(frozen=True)
class Finding:
    """One check: ``name``, whether it ``passed``, and what was found (``detail``)."""

    name: str
    passed: bool
    detail: str = ""


def _tasks(
    leaderboard: Path | str | None, kind: str, allow_import: tuple[str, ...] = ()
) -> list[tuple[str, Any]]:
    from .scenario import Scenario
    from .studies.leaderboard import LEADERBOARD_FILE, load_leaderboard

    board = load_leaderboard(leaderboard if leaderboard is not None else LEADERBOARD_FILE)
    board = board.with_controllers([kind]) if kind not in board.controllers else board
    from .registry import label

    column = kind if kind in board.controllers else label(kind)
    out = []
    for task in board.tasks:
        data = board.scenario_data(task, column)
        data["controller"] = {"kind": kind}  # its defaults
        data["allow_unproven_gains"] = True  # (the defaults' conditions: their own finding)
        s = Scenario.from_data(data, board.path, f"{board.path}#{task}", allow_import)
        out.append((task, s.bind()))
    return out


def check_controller(
    kind: str, leaderboard: Path | str | None = None, run_timeout: float | None = None
) -> list[Finding]:
    """The findings of every check on controller ``kind`` (see the module docstring);
    ``leaderboard``: the leaderboard file whose tasks it is ticked on (default
    `mjchain.studies.leaderboard.LEADERBOARD_FILE`); ``run_timeout``: s the whole check may
    take (default `mjchain.limits.DEFAULT_RUN_TIMEOUT`). Run in a process of its own. ``kind``
    is the user's own choice (a command's argument, not a file's): its module may be imported
    although the rule of `mjchain.registry.check_import` would refuse it in a scenario file."""
    from .jobs import WorkerLost, call_in_worker
    from .limits import DEFAULT_RUN_TIMEOUT, check_run_timeout

    limit = check_run_timeout(DEFAULT_RUN_TIMEOUT if run_timeout is None else run_timeout)
    try:
        return call_in_worker(_findings, (kind, leaderboard), limit=limit)
    except WorkerLost as exc:
        return [Finding("runs in a process of its own", False, f"the check's process {exc}")]


def _findings(kind: str, leaderboard) -> list[Finding]:
    """`check_controller`, in the process it runs in."""
    from .registry import ParamsError, RegistryError, resolve, typed_modules, validate_params

    found: list[Finding] = []
    try:
        allowed = typed_modules([kind])
        entry = resolve(kind, allowed)
    except RegistryError as exc:
        return [Finding("resolves", False, str(exc))]
    found.append(Finding("resolves", True, f"{entry.cls.__module__}:{entry.cls.__qualname__}"))
    try:
        params = validate_params(entry, {})
    except ParamsError as exc:
        return [*found, Finding("builds from defaults", False, str(exc))]
    except Exception as exc:  # a pydantic ValidationError: required fields without defaults
        why = " ".join(str(exc).split())
        return [*found, Finding("builds from defaults", False, f"{type(exc).__name__}: {why}")]
    check = getattr(entry.cls, "violations", None)
    try:
        problems = list(check(params)) if check is not None else []
    except Exception as exc:
        problems = [f"violations raised {type(exc).__name__}: {exc}"]
    found.append(
        Finding("defaults meet its conditions", not problems, "; ".join(map(str, problems)))
    )
    try:
        tasks = _tasks(leaderboard, kind, allowed)
    except Exception as exc:
        return [*found, Finding("builds on the leaderboard's tasks", False, _why(exc))]
    # the first run of this process, before any other instance is made (`_check_again`)
    first = _ticked(tasks[0][1]) if tasks else None
    api = _check_api(tasks[0][1]) if tasks else None
    if api is not None:
        found.append(api)
        if not api.passed:
            return found
    vectorized = bool(getattr(entry.cls, "vectorized", False))
    for i, (task, s) in enumerate(tasks):
        found += _check_task(task, s, vectorized, first if i == 0 else None)
        if MSG_HUNG in found[-1].detail:  # (every task would wait as long)
            skipped = ", ".join(t for t, _ in tasks[i + 1 :])
            if skipped:
                found.append(Finding("not ticked after a tick that hung", False, skipped))
            return found
    if tasks and not isinstance(first, BaseException):
        found.append(_check_again(tasks[0][0], tasks[0][1], first))
    return found


def _check_api(s) -> Finding:
    """The plugin API version the class keeps and its form (the adapter refuses another)."""
    try:
        c = s.make_controller()
    except Exception as exc:
        return Finding("keeps a plugin API version", False, _why(exc))
    if c.chained:
        form = "chained_command -> (u1, u2, internals)"
    elif c.api >= 2:
        form = "command -> (v, omega, internals)"
    else:
        form = "command -> (v, omega)" + (", internals()" if c.records else "")
    records = ", ".join(c.records) if c.records else "nothing beyond the command"
    return Finding(f"plugin API {c.api}: {form}; records {records}", True)


def _why(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _ticked(s):
    """`_closed_loop` of ``s``, or what it raised (a plugin's ``SystemExit`` included)."""
    try:
        return _closed_loop(s)
    except Exception as exc:
        return exc
    except BaseException as exc:  # a plugin's SystemExit, GeneratorExit, …
        return RuntimeError(_why(exc))


def _check_again(task: str, s, first) -> Finding:
    """The first task's closed loop once more, by a new instance after every other run of
    the check in this process: the same commands as the process's first instance gave."""
    what = f"{task}: the same commands after other runs in the process (no state outside it)"
    again = _ticked(s)
    if isinstance(again, BaseException):
        return Finding(what, False, _why(again))
    for (t, _, _, a), (_, _, _, b) in zip(first, again, strict=False):
        if not (_close(a[-2], b[-2]) and _close(a[-1], b[-1])):
            return Finding(
                what,
                False,
                f"the process's first instance gave (v, omega) = ({a[-2]}, {a[-1]}) at t = "
                f"{t:g} s, a new one after other runs ({b[-2]}, {b[-1]}): state kept outside "
                "the instance (in its module?) makes a suite's rows depend on --jobs",
            )
    return Finding(what, True)


def _numeric(value) -> bool:
    """A real number or an array of them (not a bool, not a string)."""
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "fiu"
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _closed_loop(s) -> list[tuple[float, tuple, Any, tuple]]:
    """The first `TICKS` ticks of ``s``'s sampled closed loop under its controller: ``(t,
    pose, ref, row)`` per tick, ``row`` the tick's of `mjchain.result.CHANNELS` (raises
    `mjchain.plugin.ControllerFailure`)."""
    from .digital import digital_controller
    from .kinematics import arc_step
    from .limits import RunTimeout, run_limit

    ctrl = digital_controller(s)
    p = s.spec.robot.start
    x, y, theta = p.x, p.y, ctrl.initial_heading(p.theta)
    out = []
    walls = []
    for k in range(min(TICKS, s.n_ticks + 1)):
        t = k * s.dt
        ref = s.reference.at(t)
        t0 = time.perf_counter()
        try:
            with run_limit(TICK_LIMIT):
                row = ctrl.tick(k, x, y, theta)
        except RunTimeout:
            raise TimeoutError(
                f"the tick at t = {t:g} s {MSG_HUNG} after {TICK_LIMIT:g} s (control period "
                f"{1e3 * s.dt:g} ms)"
            ) from None
        walls.append(time.perf_counter() - t0)
        out.append((t, (x, y, theta), ref, row))
        v, omega = row[-2], row[-1]
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"returned non-finite (v, omega) = ({v}, {omega}) at t = {t:g} s")
        x, y, theta = arc_step(x, y, theta, v, omega, s.dt)
    median = sorted(walls)[len(walls) // 2] if walls else 0.0
    if median > s.dt:
        raise TimeoutError(
            f"slower than its control period: a tick takes {1e3 * median:.3g} ms (median of "
            f"{len(walls)}), the period is {1e3 * s.dt:g} ms ({1 / s.dt:g} Hz)"
        )
    return out


def _check_task(task: str, s, vectorized: bool, ticks=None) -> list[Finding]:
    from .plugin import Pose

    name = f"{task}: "
    ticks = _ticked(s) if ticks is None else ticks
    if isinstance(ticks, BaseException):
        what = "ticks with finite (v, omega) within its control period"
        return [Finding(name + what, False, _why(ticks))]
    what = f"ticks with finite (v, omega) within its control period over {len(ticks)} ticks"
    out = [Finding(name + what, True)]
    out.append(_check_numbers(name, s, ticks[0]))
    records = s.make_controller().records
    if records:
        out.append(_check_records(name, records, ticks))
    # determinism and no mutation: two new instances on the recorded inputs
    try:
        a, b = s.make_controller(), s.make_controller()
        for t, pose, ref, _ in ticks:
            pa, ra = Pose(*pose), ref
            va = a.command(t, pa, ra)
            vb = b.command(t, Pose(*pose), ref)
            if tuple(pa) != pose:
                raise AssertionError(f"the pose changed during command at t = {t:g} s")
            if va != vb:
                raise AssertionError(f"two instances gave {va} and {vb} at t = {t:g} s")
            ia, ib = a.internals(), b.internals()
            if list(map(_same, ia, ib)) != [True] * len(ia):
                raise AssertionError(f"two instances recorded {ia} and {ib} at t = {t:g} s")
        out.append(Finding(name + "deterministic", True))
    except Exception as exc:
        out.append(Finding(name + "deterministic", False, _why(exc)))
    except BaseException as exc:  # a plugin's SystemExit, …
        out.append(Finding(name + "deterministic", False, _why(exc)))
    if s.entry.cls is not None and getattr(s.make_controller(), "continuous", False):
        out.append(_check_continuous(name, s, ticks[0]))
    if vectorized:
        out.append(_check_arrays(name, s, ticks))
    return out


def _check_numbers(name: str, s, tick) -> Finding:
    """What ``command`` (or ``chained_command``) returns at the first tick, as returned: its
    command is two numbers (or arrays of them), not strings or bools ``float()`` would take."""
    from .plugin import Pose
    from .transform import to_chained

    what = name + "returns numbers (not strings, not bools)"
    t, pose, ref, _ = tick
    try:
        c = s.make_controller()
        if c.chained:
            x1, x2, x3 = to_chained(*pose)
            args = (x1 - ref.x1, x2 - ref.x2, x3 - ref.x3, ref.x1, ref.x2, ref.x3, ref.u1, ref.u2)
            raw = tuple(c.method(t, *args))
        else:
            raw = tuple(c.method(t, Pose(*pose), ref))
    except BaseException as exc:  # (it ticked before: anything now is its own finding)
        return Finding(what, False, _why(exc))
    bad = [v for v in raw[:2] if not _numeric(v)]
    if bad:
        got = ", ".join(f"{type(v).__name__} {v!r}" for v in raw[:2])
        return Finding(what, False, f"returned ({got}) at t = {t:g} s")
    return Finding(what, True)


def _same(a, b) -> bool:
    """The same recorded value (NaN as NaN; None as None)."""
    return a == b or (a != a and b != b)


def _check_records(name: str, records: tuple[str, ...], ticks) -> Finding:
    """Every value ``records`` names is a real number in every tick's row (the log's float
    channels take nothing else)."""
    from .result import CHANNELS

    what = name + f"records {', '.join(records)}: numbers at every tick"
    for t, _, _, row in ticks:
        for r in records:
            v = row[CHANNELS.index(r)]
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                return Finding(what, False, f"{r} = {v!r} at t = {t:g} s, not a number")
    return Finding(what, True)


def _check_continuous(name: str, s, tick) -> Finding:
    from .plugin import Pose

    t, pose, ref, _ = tick
    try:
        c = s.make_controller()
        state = c.continuous_state(t, Pose(*pose), ref)
        _, _, dstate = c.continuous_command(t, Pose(*pose), ref, list(state))
        if len(tuple(dstate)) != len(state):
            raise AssertionError(f"{len(state)} states, {len(tuple(dstate))} derivatives")
        return Finding(name + f"continuous state ({len(state)})", True)
    except Exception as exc:
        return Finding(name + "continuous state", False, _why(exc))


def _check_arrays(name: str, s, ticks) -> Finding:
    """One instance on `LANES` poses as arrays against `LANES` instances on floats: the
    recorded poses, shifted by a few cm and degrees per lane."""
    from .plugin import ControllerFailure, Pose

    what = name + f"arrays of {LANES} agree with floats (rtol {AGREE_RTOL:g})"
    try:
        vec = s.make_controller()
        singles = [s.make_controller() for _ in range(LANES)]
        shift = np.linspace(0.0, 0.03, LANES)
        for t, (x, y, theta), ref, _ in ticks:
            xs, ys, ths = x + shift, y - shift, theta + 2 * shift
            keep = (xs.copy(), ys.copy(), ths.copy())
            try:
                v, w = vec.command(t, Pose(xs, ys, ths), ref)
            except ControllerFailure as exc:
                if "read-only" not in str(exc):
                    raise
                raise AssertionError(
                    f"the pose arrays changed during command at t = {t:g} s (a write into "
                    "them, refused: they are read-only)"
                ) from None
            for arr, orig in zip((xs, ys, ths), keep, strict=True):
                if not np.array_equal(arr, orig):
                    raise AssertionError(f"the pose arrays changed during command at t = {t:g} s")
            v, w = np.broadcast_to(v, (LANES,)), np.broadcast_to(w, (LANES,))
            if np.shape(v) != (LANES,) or np.shape(w) != (LANES,):
                raise AssertionError(f"expected arrays of shape ({LANES},), got {np.shape(v)}")
            for i, c in enumerate(singles):
                vi, wi = c.command(t, Pose(float(xs[i]), float(ys[i]), float(ths[i])), ref)
                if not (_close(v[i], vi) and _close(w[i], wi)):
                    raise AssertionError(
                        f"lane {i} at t = {t:g} s: arrays ({v[i]}, {w[i]}), floats ({vi}, {wi})"
                    )
        return Finding(what, True)
    except Exception as exc:
        return Finding(what, False, _why(exc))


def _close(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=AGREE_RTOL, abs_tol=AGREE_RTOL)
