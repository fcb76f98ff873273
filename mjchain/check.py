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

Each check is a `Finding`; nothing the controller raises escapes as a traceback.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["AGREE_RTOL", "LANES", "TICKS", "Finding", "check_controller"]

TICKS = 50  # control ticks per task
LANES = 4  # runs of the vectorized check
AGREE_RTOL = 1e-9  # float against array results (numpy's and math's sin may differ in a bit)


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


def check_controller(kind: str, leaderboard: Path | str | None = None) -> list[Finding]:
    """The findings of every check on controller ``kind`` (see the module docstring);
    ``leaderboard``: the leaderboard file whose tasks it is ticked on (default
    `mjchain.studies.leaderboard.LEADERBOARD_FILE`). ``kind`` is the user's own choice (a
    command's argument, not a file's): its module may be imported although the rule of
    `mjchain.registry.check_import` would refuse it in a scenario file."""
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
    api = _check_api(tasks[0][1]) if tasks else None
    if api is not None:
        found.append(api)
        if not api.passed:
            return found
    vectorized = bool(getattr(entry.cls, "vectorized", False))
    for task, s in tasks:
        found += _check_task(task, s, vectorized)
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


def _closed_loop(s) -> list[tuple[float, tuple, Any, tuple]]:
    """The first `TICKS` ticks of ``s``'s sampled closed loop under its controller: ``(t,
    pose, ref, row)`` per tick, ``row`` the tick's of `mjchain.result.CHANNELS` (raises
    `mjchain.plugin.ControllerFailure`)."""
    from .digital import digital_controller
    from .kinematics import arc_step

    ctrl = digital_controller(s)
    p = s.spec.robot.start
    x, y, theta = p.x, p.y, ctrl.initial_heading(p.theta)
    out = []
    for k in range(min(TICKS, s.n_ticks + 1)):
        t = k * s.dt
        ref = s.reference.at(t)
        row = ctrl.tick(k, x, y, theta)
        out.append((t, (x, y, theta), ref, row))
        v, omega = row[-2], row[-1]
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"returned non-finite (v, omega) = ({v}, {omega}) at t = {t:g} s")
        x, y, theta = arc_step(x, y, theta, v, omega, s.dt)
    return out


def _check_task(task: str, s, vectorized: bool) -> list[Finding]:
    from .plugin import Pose

    name = f"{task}: "
    try:
        ticks = _closed_loop(s)
    except Exception as exc:
        return [Finding(name + "ticks with finite (v, omega)", False, _why(exc))]
    out = [Finding(name + f"ticks with finite (v, omega) over {len(ticks)} ticks", True)]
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
    if s.entry.cls is not None and getattr(s.make_controller(), "continuous", False):
        out.append(_check_continuous(name, s, ticks[0]))
    if vectorized:
        out.append(_check_arrays(name, s, ticks))
    return out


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
    from .plugin import Pose

    what = name + f"arrays of {LANES} agree with floats (rtol {AGREE_RTOL:g})"
    try:
        vec = s.make_controller()
        singles = [s.make_controller() for _ in range(LANES)]
        shift = np.linspace(0.0, 0.03, LANES)
        for t, (x, y, theta), ref, _ in ticks:
            xs, ys, ths = x + shift, y - shift, theta + 2 * shift
            keep = (xs.copy(), ys.copy(), ths.copy())
            v, w = vec.command(t, Pose(xs, ys, ths), ref)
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
