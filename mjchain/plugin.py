"""The controller plugin API (version `PLUGIN_API`): what mjchain hands a controller and what it
expects back. The contract is documented in ``docs/controllers.md``; this module holds its
types and the one adapter, `Controller`, through which every mode calls any controller.

A controller is a class with::

    Params = MyParams                    # optional: a dataclass or a pydantic model
    vectorized = True                    # optional: works elementwise on numpy arrays

    def __init__(self, params, *, robot, reference, dt): ...
    def command(self, t, pose, ref):     # -> (v m/s, omega rad/s)

``robot`` is a `Robot`, ``reference`` the run's reference (``reference.at(t)`` is a
`mjchain.references.ReferenceSample` at any ``t``), ``dt`` the control period (s); ``pose`` a
`Pose` (m, m, rad; θ continuous), ``ref`` the reference sample at ``t``. Optional hooks
(``violations``, ``records``/``internals``, ``continuous_state``/``continuous_command``,
``figures``) are described in ``docs/controllers.md``; the built-in laws use them.

API 2 (``plugin_api = 2`` on the class) adds, without changing what an API-1 class gets: every
call that returns a command returns the values its ``records`` name with it (``command`` →
``(v, ω, internals)``, ``continuous_command`` → ``(v, ω, state_dot, internals)``; no
``internals()``), and a controller on the chained form may define ``chained_command(t, x1e,
x2e, x3e, x1r, x2r, x3r, u1r, u2r) -> (u1, u2, internals)`` instead of ``command``: mjchain
hands it the chained errors ``xie = xi − xir`` of the pose (`mjchain.transform.to_chained`)
and the reference's chained state and inputs, and maps its chained inputs back to ``(v, ω)``
(`mjchain.transform.unicycle_inputs`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from .references import ReferenceSample
from .transform import to_chained, unicycle_inputs

__all__ = [
    "APIS",
    "INTERNALS",
    "PLUGIN_API",
    "Controller",
    "ControllerFailure",
    "Pose",
    "ReferenceSample",
    "Robot",
]

PLUGIN_API = 2  # the newest version; a class says which it is written to by ``plugin_api``
APIS = (1, 2)  # the versions the adapter calls (a class without ``plugin_api``: 1)
# the channels a controller may report (naming them in ``records``; API 1 through
# ``internals()``, API 2 with the command):
# the log's ``controller`` group and the chained inputs (without them: NaN, and the chained
# inputs of the command, ``u1 = ω``, ``u2 = v − ω x3``)
INTERNALS = ("x2d", "V", "W", "z", "e2", "rate", "u1", "u2")

_new = tuple.__new__
_ALL = tuple(range(len(INTERNALS)))
_NOTHING = (math.nan,) * 6 + (None, None)


class Pose(NamedTuple):
    """The pose a controller sees: ``x``, ``y`` (m), ``theta`` (rad, continuous: not wrapped).
    Floats, or numpy arrays of shape (n,) for a vectorized controller in a batch."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class Robot:
    """The robot a controller drives: ``wheel_radius`` (m), ``track_width`` (m, between the
    wheels' contact points), ``wheel_speed_limit`` (rad/s, each wheel; the mujoco mode
    saturates beyond it, preserving curvature)."""

    wheel_radius: float
    track_width: float
    wheel_speed_limit: float

    @property
    def max_speed(self) -> float:
        """The largest forward speed the wheels allow (m/s): ``wheel_speed_limit × r``."""
        return self.wheel_speed_limit * self.wheel_radius


class ControllerFailure(Exception):
    """A controller raised, or returned something that is not a pair of finite numbers (with
    its internals, for API 2); the mode ends with status ``error`` and this message
    (``str(err)``)."""


def _name(obj: Any) -> str:
    cls = obj if isinstance(obj, type) else type(obj)
    return f"{cls.__module__}:{cls.__qualname__}"


class Controller:
    """One controller instance as the modes call it: ``command`` returns floats (or arrays for
    a vectorized one), ``internals`` the `INTERNALS` of the last command (NaN where the
    controller does not record one; ``u1``, ``u2`` None: the modes then take the command's
    chained inputs). Anything the controller raises, or a result that is not a pair of numbers
    (with as many internals as its ``records`` name, for API 2), becomes a `ControllerFailure`
    naming the controller, the call and the time.

    ``api`` is the version the class is written to (``plugin_api``, default 1); ``chained``
    whether it is called through ``chained_command`` (API 2), whose ``(u1, u2)`` the adapter
    maps to ``(v, ω)``: ``u1, u2`` are then the internals' chained inputs unless it records
    them itself; ``method`` the instance's ``command`` or ``chained_command`` (what
    `mjchain.digital.DigitalController.tick` calls, with these checks written out)."""

    __slots__ = ("_inner", "_internals", "_slots", "_u", "api", "chained", "continuous")
    __slots__ += ("instance", "method", "name", "records", "vectorized")

    def __init__(self, instance: Any) -> None:
        self.instance = instance
        self.name = _name(instance)
        self.vectorized = bool(getattr(instance, "vectorized", False))
        api = getattr(instance, "plugin_api", 1)
        if type(api) is not int or api not in APIS:
            raise ControllerFailure(
                f"{self.name}: plugin_api: expected one of {', '.join(map(str, APIS))}, got {api!r}"
            )
        self.api = api
        chained = getattr(instance, "chained_command", None) if api >= 2 else None
        command = getattr(instance, "command", None)
        if callable(chained) and callable(command):
            raise ControllerFailure(
                f"{self.name}: expected one of command, chained_command, got both"
            )
        self.chained = callable(chained)
        self.method = chained if self.chained else command  # what a tick calls
        records = tuple(getattr(instance, "records", ()) or ())
        unknown = [r for r in records if r not in INTERNALS]
        if unknown:
            raise ControllerFailure(
                f"{self.name}: records: expected names among {', '.join(INTERNALS)}, got {unknown}"
            )
        self.records = records
        self._internals = getattr(instance, "internals", None) if records and api == 1 else None
        self._slots = tuple(INTERNALS.index(r) for r in records)
        self._inner: tuple = ()  # API 2: the internals of the last command, as returned
        self._u = None  # chained: the last command's (u1, u2)
        self.continuous = callable(getattr(instance, "continuous_command", None)) and callable(
            getattr(instance, "continuous_state", None)
        )

    def command(self, t, pose: Pose, ref: ReferenceSample):
        """``(v, ω)`` of the controller at ``t`` (s): floats (a scalar call) or whatever arrays
        a vectorized controller returns."""
        if self.chained:
            return self._chained(t, pose, ref)
        if self.vectorized and type(pose.x) is not float:
            pose = _readonly(pose)
        try:
            out = self.method(t, pose, ref)
        except Exception as exc:
            raise ControllerFailure(self._why("command", t, exc)) from exc
        if self.api == 1:
            v, omega = out if type(out) is tuple and len(out) == 2 else self.pair(out, t)
        else:
            v, omega, self._inner = self.triple(out, "command", t)
        if type(v) is float and type(omega) is float:
            return v, omega
        return self._numbers(v, omega, t, pose)

    def _chained(self, t, pose: Pose, ref: ReferenceSample):
        """``command`` of a chained controller: its ``(u1, u2)`` at the pose's chained state,
        as ``(v, ω)``."""
        x1, x2, x3 = to_chained(pose.x, pose.y, pose.theta)
        x1r, x2r, x3r = ref.x1, ref.x2, ref.x3
        try:
            out = self.method(t, x1 - x1r, x2 - x2r, x3 - x3r, x1r, x2r, x3r, ref.u1, ref.u2)
        except Exception as exc:
            raise ControllerFailure(self._why("chained_command", t, exc)) from exc
        u1, u2, self._inner = self.triple(out, "chained_command", t)
        if type(u1) is not float or type(u2) is not float:
            u1, u2 = self._numbers(u1, u2, t, pose, "u1, u2")
        self._u = (u1, u2)
        return unicycle_inputs(u1, u2, x3)

    def pair(self, out, t) -> tuple:
        """An API-1 ``command``'s result ``out`` as its two values, or a `ControllerFailure`
        saying what was expected (`MSG_NONE`, `MSG_THREE` for the likely mistakes)."""
        try:
            v, omega = out
            return v, omega
        except Exception:
            pass
        at = f"{self.name}.command at t = {_t(t)} s"
        if out is None:
            raise ControllerFailure(MSG_NONE.format(at=at, what="(v, omega)")) from None
        if isinstance(out, tuple | list) and len(out) == 3:
            raise ControllerFailure(MSG_THREE.format(at=at, got=_short(out))) from None
        raise ControllerFailure(
            f"{at}: expected (v, omega) (plugin API 1), got {_short(out)}"
        ) from None

    def triple(self, out, call: str, t) -> tuple:
        """An API-2 call's result ``out`` as its three values (the command's two and the
        internals), or a `ControllerFailure` saying what was expected."""
        if type(out) is tuple and len(out) == 3:
            return out
        try:
            a, b, inner = out
            return a, b, inner
        except Exception:
            what = "u1, u2" if call == "chained_command" else "v, omega"
            if out is None:
                at = f"{self.name}.{call} at t = {_t(t)} s"
                what = f"({what}, internals)"
                raise ControllerFailure(MSG_NONE.format(at=at, what=what)) from None
            raise ControllerFailure(
                f"{self.name}.{call} at t = {_t(t)} s: expected ({what}, internals) (plugin API "
                f"2; internals: the values of records, () for none), got {_short(out)}"
            ) from None

    def _numbers(self, v, omega, t, pose, what: str = "v, omega"):
        import numpy as np

        shape = np.shape(pose.x)
        if type(v) is np.ndarray and type(omega) is np.ndarray and shape:  # a batch's own case
            if v.shape == omega.shape == shape and v.dtype == omega.dtype == np.float64:
                return v, omega
        try:
            if isinstance(v, np.ndarray) or isinstance(omega, np.ndarray):
                v, omega = np.asarray(v, dtype=float), np.asarray(omega, dtype=float)
                if v.ndim == 0 and omega.ndim == 0:
                    return float(v), float(omega)
                if not shape or not {v.shape, omega.shape} <= {shape, ()}:
                    raise ValueError(f"arrays of shape {v.shape}, {omega.shape} for a pose of "
                                     f"shape {shape or 'float'}")  # fmt: skip
                return np.broadcast_to(v, shape), np.broadcast_to(omega, shape)
            return float(v), float(omega)
        except (TypeError, ValueError) as exc:
            call = "chained_command" if self.chained else "command"
            raise ControllerFailure(
                f"{self.name}.{call} at t = {_t(t)} s: expected ({what}) numbers, got "
                f"({_short(v)}, {_short(omega)}): {exc}"
            ) from None

    @property
    def records_all(self) -> bool:
        """Whether the controller records every one of `INTERNALS` (in their order)."""
        return self._slots == _ALL and (self.api >= 2 or self._internals is not None)

    def internals(self) -> tuple:
        """The `INTERNALS` of the last command, in order (NaN where not recorded; ``u1``,
        ``u2``: None where not recorded, or a chained controller's own command)."""
        if self.api == 1:
            if self._internals is None:
                return _NOTHING
            try:
                return self._expand(self._internals())
            except Exception as exc:
                raise ControllerFailure(self._why("internals", None, exc)) from exc
        out = self.internals_of(self._inner)
        if self.chained and out[6] is None and self._u is not None:
            out = (*out[:6], *self._u)
        return out

    def internals_of(self, values) -> tuple:
        """The internals an API-2 call returned (one value per name of ``records``, in that
        order) as the `INTERNALS` (NaN where not recorded; ``u1``, ``u2`` None); a
        `ControllerFailure` for another count."""
        try:
            return self._expand(values)
        except Exception as exc:
            call = "chained_command" if self.chained else "command"
            raise ControllerFailure(
                f"{self.name}.{call} returned internals that are not the values of records "
                f"({', '.join(self.records) or 'none'}): {exc}"
            ) from None

    def _expand(self, values) -> tuple:
        if self._slots == _ALL:
            if type(values) is tuple and len(values) == 8:
                return values
            values = tuple(values)
            if len(values) == len(_ALL):
                return values
            raise ValueError(f"{len(values)} values for the {len(_ALL)} names of records")
        values = tuple(values)
        if len(values) != len(self._slots):
            raise ValueError(f"{len(values)} values for the {len(self._slots)} names of records")
        out = list(_NOTHING)
        for i, v in zip(self._slots, values, strict=True):
            out[i] = v
        return tuple(out)

    def continuous_state(self, t, pose: Pose, ref: ReferenceSample) -> tuple:
        """The controller's own state at the start of the ideal mode (floats; ``()`` for a
        controller without ``continuous_state``)."""
        if not self.continuous:
            return ()
        try:
            return tuple(float(v) for v in self.instance.continuous_state(t, pose, ref))
        except Exception as exc:
            raise ControllerFailure(self._why("continuous_state", t, exc)) from exc

    def continuous_command(self, t, pose: Pose, ref: ReferenceSample, state):
        """``(v, ω, state_dot)`` in the ideal mode: the controller's ``continuous_command``, or
        its ``command`` (``state_dot = ()``) for one without a continuous state."""
        if not self.continuous:
            v, omega = self.command(t, pose, ref)
            return v, omega, ()
        try:
            if self.api == 1:
                v, omega, dstate = self.instance.continuous_command(t, pose, ref, state)
            else:
                out = self.instance.continuous_command(t, pose, ref, state)
        except Exception as exc:
            raise ControllerFailure(self._why("continuous_command", t, exc)) from exc
        if self.api != 1:
            try:
                v, omega, dstate, self._inner = out
            except Exception:
                raise ControllerFailure(
                    f"{self.name}.continuous_command at t = {_t(t)} s: expected (v, omega, "
                    f"state_dot, internals) (plugin API 2), got {_short(out)}"
                ) from None
            self._u = None
        if type(v) is not float or type(omega) is not float:
            v, omega = self._numbers(v, omega, t, pose)
        return v, omega, dstate

    def _why(self, call: str, t, exc: BaseException) -> str:
        at = f" at t = {_t(t)} s" if t is not None else ""
        text = str(exc)
        hint = ""
        if isinstance(exc, AttributeError) and any(w in text for w in _READ_ONLY_ATTRIBUTE):
            hint = f" ({MSG_READ_ONLY})"
        elif isinstance(exc, ValueError) and "read-only" in text:
            hint = f" ({MSG_READ_ONLY_ARRAY})"
        return f"{self.name}.{call} raised {type(exc).__name__}{at}: {text}{hint}"


# The messages of a command's likely mistakes (`Controller.pair`, `Controller.triple`,
# `Controller._why`), reused by the tests.
MSG_NONE = "{at} returned None: expected {what} (does the method end without its return?)"
MSG_THREE = (
    "{at}: expected (v, omega) (plugin API 1), got 3 values {got}: a command that returns "
    "(v, omega, internals) is written to plugin API 2; say so in the class: plugin_api = 2"
)
MSG_READ_ONLY = (
    "the pose and the reference sample are read-only named tuples: make a new one, e.g. "
    "pose._replace(x=...)"
)
MSG_READ_ONLY_ARRAY = "the arrays a controller is given are read-only: copy one to change it"
# what Python says of an assignment to a named tuple's field (3.11; 3.12 and later)
_READ_ONLY_ATTRIBUTE = ("can't set attribute", "has no setter")


def _t(t) -> str:
    try:
        return f"{float(t):.6g}"
    except (TypeError, ValueError):
        return str(t)


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _readonly(p: Pose) -> Pose:
    """``p`` with read-only views of its arrays: a vectorized controller that writes into them
    raises (it would change the runs' state)."""
    import numpy as np

    out = []
    for a in p:
        if type(a) is np.ndarray and a.flags.writeable:
            a = a.view()
            a.flags.writeable = False
        out.append(a)
    return _new(Pose, tuple(out))


def pose(x, y, theta) -> Pose:
    """A `Pose` without the NamedTuple's generated ``__new__`` (the per-tick path)."""
    return _new(Pose, (x, y, theta))
