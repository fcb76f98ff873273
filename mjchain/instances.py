"""The controller instances of a batch (`mjchain.batch`): which runs share one (`groups`) and
the call of them all at a tick (`BatchControl`).

The runs of one controller class (and one value of each parameter that is not a float) share
one instance of a vectorized controller, which gets arrays over them for the pose (m, m, rad)
and for every float parameter that differs (floats where they agree: `_merge`); a controller
that is not vectorized gets one instance per run, called with floats. The reference sample is
each run's own (arrays over the runs where they differ, sliced to each instance's runs); a
vectorized plugin from outside mjchain (which may read the ``reference`` it was made with)
shares an instance only with runs of the same reference. Each is called through
the plugin adapter, `mjchain.plugin.Controller` (its ``command`` and ``internals``), as a
single run's is.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .plugin import Controller, ControllerFailure, Pose, Robot
from .references import ReferenceSample
from .registry import dump_params
from .summary import wheel_geometry
from .transform import chained_inputs, to_chained

__all__ = ["BatchControl", "groups"]

_new = tuple.__new__


def _float_leaves(dump: Any, path: tuple = ()) -> Any:
    """``dump`` (validated parameters as JSON) with every float replaced by a marker: what
    the runs of one vectorized instance must share (ints, booleans, strings, nulls)."""
    if isinstance(dump, dict):
        return {k: _float_leaves(v, (*path, k)) for k, v in dump.items()}
    if isinstance(dump, list):
        return [_float_leaves(v, (*path, i)) for i, v in enumerate(dump)]
    return "<float>" if isinstance(dump, float) else dump


def _merge(values: list) -> Any:
    """One parameters object for the runs of a group: a float field that differs between them
    becomes an array over the runs (the others keep their value), recursively."""
    first = values[0]
    if all(v == first for v in values[1:]):
        return first
    if isinstance(first, float):
        return np.array(values, dtype=float)
    from pydantic import BaseModel

    if isinstance(first, BaseModel):
        fields = type(first).model_fields
        return first.model_copy(update={f: _merge([getattr(v, f) for v in values]) for f in fields})
    if isinstance(first, dict):
        return {k: _merge([v[k] for v in values]) for k in first}
    import copy
    import dataclasses

    if dataclasses.is_dataclass(first):
        out = copy.copy(first)
        for f in dataclasses.fields(first):
            object.__setattr__(out, f.name, _merge([getattr(v, f.name) for v in values]))
        return out
    raise ValueError(f"parameters {values!r} cannot share one instance")  # (grouped apart)


def groups(runs, geometry: Robot | None) -> list[tuple[np.ndarray, Controller]]:
    """The controller instances of a batch: ``(rows, instance)`` per group of runs, one
    instance per run for a controller that is not vectorized, one per class (robot geometry,
    and value of every non-float parameter) for a vectorized one (`_merge`)."""
    keyed: dict[str, list[int]] = {}
    for i, (s, _) in enumerate(runs):
        robot = geometry or Robot(*wheel_geometry(s))
        if getattr(s.entry.cls, "vectorized", False):
            shape = _float_leaves(dump_params(s.params))
            key = [s.spec.controller.kind, str(robot), shape]
            if not s.entry.cls.__module__.startswith("mjchain."):  # (it may read its reference)
                key.append(repr(s.reference))
            key = json.dumps(key, sort_keys=True)
        else:
            key = f"run {i}"
        keyed.setdefault(key, []).append(i)
    out = []
    for rows in keyed.values():
        s = runs[rows[0]][0]
        params = _merge([runs[i][0].params for i in rows]) if len(rows) > 1 else s.params
        robot = geometry or Robot(*wheel_geometry(s))
        try:
            ctrl = s.make_controller(params, robot)
        except ControllerFailure as exc:
            ctrl = exc
        out.append((np.array(rows), ctrl))
    return out


class BatchControl:
    """Every controller of a batch asked for its command at a tick: the runs' ``(v, ω)``, the
    introduced state ``x2d`` (0 without one), ``V``, the oscillator rate, the chained inputs
    (None where no controller records them) and which runs' controller raised (None: none),
    over the runs still going (``cols``). A stopped run's instance keeps getting its last
    pose (0 where not finite): its rows of a vectorized instance stay in place."""

    def __init__(self, groups: list[tuple[np.ndarray, Any]], n: int) -> None:
        self.groups, self.n = groups, n
        self.errors = [""] * n
        self.one = len(groups) == 1 and isinstance(groups[0][1], Controller)
        self.one = self.one and groups[0][1].vectorized
        self.pose = np.zeros((3, n))
        self.has_u = np.zeros(n, bool)

    def __call__(self, t, x, y, theta, ref, cols):
        if not self.one:
            return self._grouped(t, x, y, theta, ref, cols)
        # one vectorized instance: every run going as is; once some stopped, all its rows,
        # the stopped runs' at their last pose (0 where not finite), as `_grouped` gives them
        ctrl = self.groups[0][1]
        every = isinstance(cols, slice)
        if not every:
            pose = self.pose
            pose[0, cols], pose[1, cols], pose[2, cols] = x, y, theta
            x, y, theta = np.where(np.isfinite(pose), pose, 0.0)
        try:
            v, w = ctrl.command(t, _new(Pose, (x, y, theta)), ref)
            x2d, V, _W, _z, _e2, rate, u1, u2 = ctrl.internals()
        except ControllerFailure as exc:
            return self._fail_all(str(exc), len(x) if every else len(cols))
        v, w, V, rate = _full(v, w, V, rate, n=len(x))
        if every:
            if type(x2d) is float and x2d != x2d:  # (none recorded)
                x2d = 0.0
            return v, w, x2d, V, rate, u1, u2, None
        x2d = _zero_nan(x2d, len(x))[cols]
        if u1 is not None:
            u1, u2 = _runs(u1, len(x))[cols], _runs(u2, len(x))[cols]
        return v[cols], w[cols], x2d, V[cols], rate[cols], u1, u2, None

    def _fail_all(self, why: str, m: int):
        nan = np.full(m, np.nan)
        for i in range(self.n):
            self.errors[i] = self.errors[i] or why
        return nan, nan.copy(), np.zeros(m), nan.copy(), nan.copy(), None, None, np.ones(m, bool)

    def _grouped(self, t, x, y, theta, ref, cols):
        shared = type(ref.x) is float  # (one reference: floats; else arrays over the runs)
        pose = self.pose
        pose[0, cols], pose[1, cols], pose[2, cols] = x, y, theta
        n = self.n
        v, w, V, rate = (np.full(n, np.nan) for _ in range(4))
        x2d = np.zeros(n)
        u1, u2 = np.full(n, np.nan), np.full(n, np.nan)
        failed = np.zeros(n, bool)
        live = np.zeros(n, bool)
        live[cols] = True
        for rows, ctrl in self.groups:
            if not live[rows].any():
                continue
            try:
                if isinstance(ctrl, ControllerFailure):
                    raise ctrl
                p = np.where(np.isfinite(pose[:, rows]), pose[:, rows], 0.0)
                if ctrl.vectorized:
                    gref = ref if shared else _new(ReferenceSample, [a[rows] for a in ref])
                    gv, gw = ctrl.command(t, _new(Pose, (p[0], p[1], p[2])), gref)
                    inner = ctrl.internals()
                    v[rows], w[rows] = gv, gw
                    x2d[rows] = _zero_nan(inner[0], len(rows))
                    V[rows], rate[rows] = inner[1], inner[5]
                    if inner[6] is not None:
                        u1[rows], u2[rows], self.has_u[rows] = inner[6], inner[7], True
                    continue
                i = int(rows[0])
                if not live[i]:
                    continue
                fref = _new(ReferenceSample, [float(a if shared else a[i]) for a in ref])
                gv, gw = ctrl.command(t, _new(Pose, tuple(p[:, 0].tolist())), fref)
                inner = ctrl.internals()
                v[i], w[i] = gv, gw
                x2d[i] = inner[0] if inner[0] == inner[0] else 0.0
                V[i], rate[i] = inner[1], inner[5]
                if inner[6] is not None:
                    u1[i], u2[i], self.has_u[i] = inner[6], inner[7], True
            except ControllerFailure as exc:
                failed[rows] = True
                for i in rows.tolist():
                    self.errors[i] = self.errors[i] or str(exc)
        v, w, has = v[cols], w[cols], self.has_u[cols]
        if not has.any():
            u1 = u2 = None
        else:  # the controllers' own chained inputs, the command's for the others
            u1, u2 = u1[cols], u2[cols]
            if not has.all():
                c1, c2 = chained_inputs(v, w, to_chained(x, y, theta)[2])
                u1, u2 = np.where(has, u1, c1), np.where(has, u2, c2)
        return (
            v, w, x2d[cols], V[cols], rate[cols], u1, u2, failed[cols] if failed.any() else None
        )  # fmt: skip


def _zero_nan(a, m: int):
    """``a`` (the recorded ``x2d``) with NaN as 0, over ``m`` runs."""
    if isinstance(a, np.ndarray):
        return np.where(a == a, a, 0.0)
    return np.zeros(m) if a != a else np.full(m, float(a))


def _full(v, w, V, rate, n: int):
    """The command and ``V``, rate as arrays of ``n`` runs (as they are when they already are)."""
    return tuple(_runs(a, n) for a in (v, w, V, rate))


def _runs(a, n: int) -> np.ndarray:
    if type(a) is np.ndarray and a.shape == (n,) and a.dtype == np.float64:
        return a
    return np.broadcast_to(np.asarray(a, dtype=float), (n,))
