"""The digital controller shared by the ``sampled`` and ``mujoco`` modes (design §6).

It runs at ``control_rate``: at each tick it reads a pose, asks the scenario's controller
(any controller of the plugin API, `mjchain.plugin`) for its command at that tick's time and
reference sample, and the mode holds the command until the next tick. A controller with an
introduced state keeps it itself (the universal law advances ``x2d`` by forward Euler,
``x2d ← x2d + ẋ2d / control_rate``, in its ``chained_command``).

`DigitalController.tick` is written on floats for speed: the reference is read from a block
of `TABLE_TICKS` ticks (`Reference.at` on an array of tick times: the same doubles as
``reference.at(k * dt)``), the chained state of the pose is computed once
(`mjchain.transform.to_chained`, written out) for the row and for a controller on the chained
form (API 2's ``chained_command``, whose ``(u1, u2)`` it maps to ``(v, ω)``), and the row of
`mjchain.result.CHANNELS` holds that chained state, the controller's
`mjchain.plugin.INTERNALS` where it records them (NaN otherwise) and the command. The checks
of `mjchain.plugin.Controller` (its ``command`` and ``internals``) are written out here on the
instance's own method. ``tests/test_digital.py`` asserts that it gives, bit for bit, what
`mjchain.tracking.evaluate` and `mjchain.tracking.row` give for the universal law.
"""

from __future__ import annotations

from functools import partial
from math import cos, sin

import numpy as np

from .plugin import Controller, ControllerFailure, Pose
from .references import Reference, ReferenceSample
from .result import BLOCK_TICKS
from .transform import nearest_angle

__all__ = ["TABLE_TICKS", "ContinuousHeading", "DigitalController", "digital_controller"]

TABLE_TICKS = BLOCK_TICKS  # reference samples computed at a time by `DigitalController.tick`
_new = tuple.__new__
_samples = partial(map, partial(_new, ReferenceSample))  # rows → ReferenceSamples, in C


class ContinuousHeading:
    """The initial continuous heading every digital controller starts from (design §1): needs
    ``reference``."""

    __slots__ = ()

    def initial_heading(self, theta0: float) -> float:
        """The representative of ``theta0 mod 2π`` nearest ``θr(0)`` (design §1)."""
        return nearest_angle(theta0, self.reference.at(0.0).theta)


class DigitalController(ContinuousHeading):
    """Stateful zero-order-hold controller around one controller instance.

    Args:
        controller: a `mjchain.plugin.Controller` (the instance the scenario builds for this
            run, `mjchain.scenario.Scenario.make_controller`).
        reference: the closed-form reference.
        dt: control period (s).

    ``x2d`` is the introduced state the last row recorded (0 for a controller without one):
    the modes' finiteness check.
    """

    __slots__ = ("_api", "_call", "_chained", "_internals", "_k0", "_k1", "_refs")
    __slots__ += ("_rows", "_unpack", "controller", "dt", "reference", "x2d")

    def __init__(self, controller: Controller, reference: Reference, dt: float):
        self.controller = controller
        self.reference = reference
        self.dt = dt
        self.x2d = 0.0
        self._api, self._chained = controller.api, controller.chained
        self._call = controller.method  # the instance's command or chained_command
        full = controller.records_all
        # API 1: a controller that records every one of `INTERNALS`: its own internals(), the
        # adapter's otherwise (NaN for what it does not record); API 2: the internals the call
        # returned, as they are when they name every one of `INTERNALS` (expanded otherwise)
        if self._api == 1:
            self._internals = controller.instance.internals if full else controller.internals
        self._unpack = self._api == 1 or full
        self._k0 = self._k1 = 0  # the reference tables hold ticks k0 ≤ k < k1
        self._rows: list[tuple] = []  # the reference's values per tick, plain tuples
        self._refs: list[ReferenceSample] = []  # the same as ReferenceSamples (for command)

    def tick(self, k: int, x: float, y: float, theta: float, pose: tuple | None = None) -> tuple:
        """Control tick ``k`` (``t = k dt``) with pose ``(x m, y m, theta rad, continuous)``.

        Returns the row of `mjchain.result.CHANNELS`; its last two values are the held command
        ``(v m/s, ω rad/s)``. ``pose``, if given, is the ``(x, y, theta)`` the row records
        instead (the mujoco mode records the true pose, the controller sees the measured one).
        Raises `mjchain.plugin.ControllerFailure` if the controller raises or returns something
        else than the plugin API says.
        """
        if not self._k0 <= k < self._k1:
            self._table(k)
        xr, yr, thetar, vr, omegar, x1r, x2r, x3r, u1r, u2r = self._rows[k - self._k0]
        t = k * self.dt
        c, s = cos(theta), sin(theta)  # to_chained(x, y, theta), written out
        x2, x3 = x * c + y * s, x * s - y * c
        x1e, x2e, x3e = theta - x1r, x2 - x2r, x3 - x3r
        if self._chained:  # API 2 on the chained form
            try:
                out = self._call(t, x1e, x2e, x3e, x1r, x2r, x3r, u1r, u2r)
            except Exception as exc:
                raise ControllerFailure(self.controller._why("chained_command", t, exc)) from exc
            try:
                u1, u2, inner = out
            except Exception:  # not three values: as the adapter says
                u1, u2, inner = self.controller.triple(out, "chained_command", t)
            if type(u1) is not float or type(u2) is not float:
                u1, u2 = self.controller._numbers(u1, u2, t, _new(Pose, (x, y, theta)), "u1, u2")
            v, omega = u2 + u1 * x3, u1  # unicycle_inputs(u1, u2, x3), written out
        else:
            try:
                out = self._call(t, _new(Pose, (x, y, theta)), self._refs[k - self._k0])
            except Exception as exc:
                raise ControllerFailure(self.controller._why("command", t, exc)) from exc
            if self._api == 1:
                try:
                    v, omega = out
                except Exception:  # not two values: as the adapter says
                    v, omega = self.controller.pair(out, t)
            else:
                v, omega, inner = self.controller.triple(out, "command", t)
            if type(v) is not float or type(omega) is not float:
                v, omega = self.controller._numbers(v, omega, t, _new(Pose, (x, y, theta)))
            if self._api == 1:
                try:
                    inner = self._internals()
                except Exception:  # it raised: as the adapter says
                    inner = self.controller.internals()
        if self._unpack:
            try:
                x2d, V, W, z, e2, rate, r1, r2 = inner
            except Exception:  # not the 8 values of `INTERNALS`: as the adapter says
                x2d, V, W, z, e2, rate, r1, r2 = self._internals_of(inner)
        else:
            x2d, V, W, z, e2, rate, r1, r2 = self._internals_of(inner)
        if r1 is not None:  # the controller's own chained inputs
            u1, u2 = r1, r2
        elif not self._chained:  # chained_inputs(v, omega, x3), written out
            u1, u2 = omega, v - omega * x3
        self.x2d = x2d if x2d == x2d else 0.0
        x1 = theta
        if pose is not None:
            x, y, theta = pose
        return (
            t, x, y, theta, xr, yr, thetar, vr, omegar, x1, x2, x3, x1r, x2r, x3r,
            x1e, x2e, x3e, x2d, V, W, z, e2, rate, u1, u2, u1r, u2r, v, omega,
        )  # fmt: skip

    def _table(self, k: int) -> None:
        """The reference at ticks ``k … k + TABLE_TICKS − 1``, by one `Reference.at`."""
        self._k0, self._k1 = k, k + TABLE_TICKS
        times = np.arange(k, k + TABLE_TICKS, dtype=np.int64) * self.dt  # = k * dt exactly
        sample = self.reference.at(times)  # constant fields are floats
        n = TABLE_TICKS
        columns = (a.tolist() if isinstance(a, np.ndarray) else [a] * n for a in sample)
        self._rows = list(zip(*columns, strict=False))  # (equal lengths; strict costs 20 %)
        if not self._chained:
            self._refs = list(_samples(self._rows))

    def _internals_of(self, inner) -> tuple:
        """The `INTERNALS` of the last call as the adapter gives them (API 1: its
        ``internals()``; API 2: the values ``inner`` the call returned), or its
        `ControllerFailure`."""
        if self._api == 1:
            return self.controller.internals()
        return self.controller.internals_of(inner)


def digital_controller(scenario, robot=None) -> DigitalController:
    """The digital controller of a new instance of ``scenario``'s controller (driving
    ``robot``, a `mjchain.plugin.Robot`; default the scenario's). Raises
    `mjchain.plugin.ControllerFailure` if the controller's class raises."""
    return DigitalController(scenario.make_controller(robot=robot), scenario.reference, scenario.dt)
