"""The universal controllers on the 3-D chained form (design §3).

One control law, parameterised by a constant ``K ≥ 0`` and a rule for the introduced state's
initial value ``x2d(0)``, serves all three controllers:

| kind            | K    | x2d(0)                                                |
| --------------- | ---- | ----------------------------------------------------- |
| exponential     | 0    | a given nonzero constant ``c`` (``x2d0``)             |
| k_exponential   | 0    | ``sqrt(−x1e² + sqrt(x1e⁴ + o^(4ε)))``, ``o = ‖Xe(0)‖`` |
| practical       | k4   | a given nonzero constant (``x2d0``)                   |

With tracking errors ``xie = xi − xir``::

    V  = ½ (x1e² + x2d²)          W = V + K
    e2 = x2e − x2d                z = 2 x3e − x1e x2e − 2 x2r x1e
    ẋ2d = −k1 x2d + k3 x1e z / W
    u1  = u1r − k1 x1e − k3 x2d z / W
    u2  = u2r + ẋ2d − k2 e2

The law is a pure function of floats (the per-tick fast path) or numpy arrays.

The three controllers are registered as plugins (entry points of group ``mjchain.controllers``
in mjchain's pyproject, `mjchain.registry`) by the classes `Exponential`, `KExponential` and
`Practical`: their ``Params`` and the theorems' conditions (`gain_violations`) live here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple

import numpy as np
from pydantic import Field, computed_field, field_validator

from .params import NonNegReal, ParamsModel, PositiveReal, Real
from .plugin import INTERNALS, Pose, ReferenceSample, Robot
from .tracking import evaluate

__all__ = [
    "ControlOutput",
    "ControllerKind",
    "Exponential",
    "ExponentialParams",
    "Gains",
    "KExponential",
    "KExponentialParams",
    "Practical",
    "PracticalParams",
    "UniversalController",
    "control_law",
    "gain_violations",
    "practical_k4_bound",
]

ControllerKind = Literal["exponential", "k_exponential", "practical"]


@dataclass(frozen=True)
class Gains:
    """Gains of the universal law (dimensionless rates, 1/s) and the constant ``K`` (≥ 0)."""

    k1: float
    k2: float
    k3: float
    K: float = 0.0


_new = tuple.__new__  # builds a NamedTuple without its generated ``__new__`` (half the cost)


class ControlOutput(NamedTuple):
    """One evaluation of the law: chained inputs, ``ẋ2d`` and the internals the logs keep."""

    u1: float  # rad/s
    u2: float  # m/s
    x2d_dot: float
    V: float
    W: float
    z: float
    e2: float
    rate: float  # oscillator angular rate k3 z / W (rad/s)


def control_law(x1e, x2e, x3e, x2r, u1r, u2r, x2d, gains: Gains) -> ControlOutput:
    """Evaluate the universal law at chained errors ``(x1e, x2e, x3e)``.

    Args:
        x1e, x2e, x3e: chained tracking errors ``xi − xir`` (rad, m, m).
        x2r: the reference's chained ``x2`` (m).
        u1r, u2r: the reference's chained inputs (rad/s, m/s).
        x2d: the introduced state.
        gains: `Gains` (k1, k2, k3, K).

    Where ``W = 0`` (``K = 0`` and ``x1e = x2d = 0``) the ``z / W`` terms are taken as 0, so that
    ``u = ur``: the oscillator has no radius left to turn.
    """
    k1, k2, k3, K = gains.k1, gains.k2, gains.k3, gains.K
    V = 0.5 * (x1e * x1e + x2d * x2d)
    W = V + K
    e2 = x2e - x2d
    z = 2.0 * x3e - x1e * x2e - 2.0 * x2r * x1e
    if isinstance(W, float):
        rate = k3 * z / W if W != 0.0 else 0.0
    else:  # numpy arrays (a batch's runs): 0 where W = 0
        rate = k3 * z / W
        if not W.all():
            rate = np.where(W != 0, rate, 0.0)
    x2d_dot = -k1 * x2d + rate * x1e
    u1 = u1r - k1 * x1e - rate * x2d
    u2 = u2r + x2d_dot - k2 * e2
    return _new(ControlOutput, (u1, u2, x2d_dot, V, W, z, e2, rate))  # ControlOutput(u1, …)


K4_BOUND_RTOL = 1e-9  # k4 at the bound passes despite rounding (the paper sets k4 = 1.4 = bound)


def practical_k4_bound(k1: float, k3: float, delta: float) -> float:
    """Theorem 2's upper bound on ``k4``: ``(2 k3 − k1) δ / k1``."""
    return (2.0 * k3 - k1) * delta / k1


def gain_violations(
    k1: float, k2: float, k3: float, k4: float | None = None, delta: float | None = None
) -> list[str]:
    """The theorems' gain conditions that do not hold, as human-readable strings (empty = ok).

    Conditions: ``k2 > 2 k1 > 0``, ``k3 > k1``, and, with ``k4`` and ``delta`` given,
    ``0 ≤ k4 ≤ (2 k3 − k1) δ / k1``.
    """
    out = []
    if not k1 > 0:
        out.append(f"k1 > 0 required, got k1 = {k1}")
    if not k2 > 2 * k1:
        out.append(f"k2 > 2 k1 required, got k2 = {k2}, 2 k1 = {2 * k1}")
    if not k3 > k1:
        out.append(f"k3 > k1 required, got k3 = {k3}, k1 = {k1}")
    if k4 is not None and delta is not None and k1 > 0:
        bound = practical_k4_bound(k1, k3, delta)
        if not 0 <= k4 <= bound * (1 + K4_BOUND_RTOL):
            out.append(f"0 ≤ k4 ≤ (2 k3 − k1) δ / k1 = {bound:g} required, got k4 = {k4}")
    return out


@dataclass(frozen=True)
class UniversalController:
    """One of the three universal controllers: the shared law plus its ``x2d(0)`` rule.

    Attributes:
        kind: ``exponential`` | ``k_exponential`` | ``practical``.
        gains: the law's gains; ``gains.K`` is 0 except for ``practical`` (``K = k4``).
        x2d0: the constant ``x2d(0)`` (exponential, practical).
        epsilon: ``ε`` in (0, 1) (k_exponential).
    """

    kind: ControllerKind
    gains: Gains
    x2d0: float = 1.0
    epsilon: float = 0.5

    def initial_x2d(self, x1e: float, x2e: float, x3e: float) -> float:
        """``x2d(0)`` from the initial chained errors (rad, m, m)."""
        if self.kind != "k_exponential":
            return self.x2d0
        o = math.sqrt(x1e * x1e + x2e * x2e + x3e * x3e)
        if o == 0.0:
            return 0.0  # Xe(0) = 0: W = 0 and the law gives u = ur
        return math.sqrt(-x1e * x1e + math.sqrt(x1e**4 + o ** (4.0 * self.epsilon)))

    def __call__(self, x1e, x2e, x3e, x2r, u1r, u2r, x2d) -> ControlOutput:
        """Evaluate the shared law with this controller's gains."""
        return control_law(x1e, x2e, x3e, x2r, u1r, u2r, x2d, self.gains)


# --------------------------------------------------------------------------- the plugins


def _nonzero_x2d0(v: float) -> float:
    if v == 0.0:
        raise ValueError("a nonzero x2d(0)")
    return v


class _GainsParams(ParamsModel):
    """Gains of the universal law; the theorems' conditions are `gain_violations`."""

    k1: Real = Field(0.2, description="1/s; k1 > 0 (V decays at 2 k1); the paper's 0.2")
    k2: Real = Field(2.0, description="1/s; k2 > 2 k1; the paper's 2")
    k3: Real = Field(1.5, description="1/s; k3 > k1 (the oscillator gain); the paper's 1.5")


class ExponentialParams(_GainsParams):
    x2d0: Real = Field(1.0, description="x2d(0), the introduced state's constant start (nonzero)")

    @field_validator("x2d0")
    @classmethod
    def _check_x2d0(cls, v: float) -> float:
        return _nonzero_x2d0(v)

    @computed_field
    @property
    def K(self) -> float:
        """The law's constant K (0: exponential)."""
        return 0.0


class KExponentialParams(_GainsParams):
    epsilon: Annotated[float, Field(strict=True, gt=0, lt=1)] = Field(
        0.5, description="ε in (0, 1): x2d(0) = sqrt(−x1e² + sqrt(x1e⁴ + ‖Xe(0)‖^(4ε)))"
    )

    @computed_field
    @property
    def K(self) -> float:
        """The law's constant K (0: K-exponential)."""
        return 0.0


class PracticalParams(_GainsParams):
    k4: NonNegReal = Field(
        1.4, description="the constant K (≥ 0; ≤ (2 k3 − k1) δ / k1 with delta); the paper's 1.4"
    )
    delta: PositiveReal | None = Field(None, description="the paper's error bound δ (m)")
    x2d0: Real = Field(1.0, description="x2d(0), the introduced state's constant start (nonzero)")

    @field_validator("x2d0")
    @classmethod
    def _check_x2d0(cls, v: float) -> float:
        return _nonzero_x2d0(v)

    @computed_field
    @property
    def K(self) -> float:
        """The law's constant K = k4."""
        return float(self.k4)


class _Universal:
    """A universal controller as a plugin (plugin API 2 on the chained form, the contract of
    ``docs/controllers.md``): the shared law (`control_law`) with its ``x2d(0)`` rule, its
    introduced state ``x2d`` advanced by forward Euler over the control period between ticks
    (``chained_command``) or integrated with the robot by the ideal mode
    (``continuous_state``, ``continuous_command``). Vectorized: gains may be arrays over a
    batch's runs."""

    __slots__ = ("_gains", "dt", "law", "params", "x2d")
    kind: ControllerKind
    plugin_api = 2
    vectorized = True
    records = INTERNALS  # x2d, V, W, z, e2, rate and the law's own chained inputs u1, u2
    conditions = "the theorems' conditions"

    def __init__(self, params, *, robot: Robot, reference, dt: float) -> None:
        self.params, self.dt = params, dt
        k4 = getattr(params, "k4", None)
        self.law = UniversalController(
            kind=self.kind,
            gains=Gains(params.k1, params.k2, params.k3, k4 if k4 is not None else 0.0),
            x2d0=getattr(params, "x2d0", 1.0),
            epsilon=getattr(params, "epsilon", 0.5),
        )
        self._gains = self.law.gains
        self.x2d = None

    @staticmethod
    def violations(params) -> list[str]:
        """The theorems' gain conditions the parameters break (`gain_violations`)."""
        return gain_violations(
            params.k1, params.k2, params.k3, getattr(params, "k4", None),
            getattr(params, "delta", None),
        )  # fmt: skip

    def _initial_x2d(self, x1e, x2e, x3e):
        """``x2d(0)`` by the rule, elementwise (floats each) for arrays."""
        if isinstance(x1e, float):
            return self.law.initial_x2d(x1e, x2e, x3e)
        law, n = self.law, len(x1e)

        def at(v, i):
            return float(v[i]) if isinstance(v, np.ndarray) else v

        return np.array(
            [
                UniversalController(
                    law.kind, law.gains, at(law.x2d0, i), at(law.epsilon, i)
                ).initial_x2d(float(x1e[i]), float(x2e[i]), float(x3e[i]))
                for i in range(n)
            ]
        )

    def chained_command(self, t: float, x1e, x2e, x3e, x1r, x2r, x3r, u1r, u2r):
        """``(u1, u2, internals)`` at tick time ``t``: the law at the chained errors ``xie =
        xi − xir`` of the pose against the reference (its chained state ``xir``, inputs
        ``u1r, u2r``); ``x2d`` is initialised at the first call and advanced by ``ẋ2d dt``
        after every call (the zero-order-hold controller). ``internals``:
        `mjchain.plugin.INTERNALS`, the ``x2d`` the call used, the law's ``V, W, z, e2, rate``
        and chained inputs."""
        x2d = self.x2d
        if x2d is None:
            x2d = self._initial_x2d(x1e, x2e, x3e)
        u1, u2, x2d_dot, V, W, z, e2, rate = control_law(
            x1e, x2e, x3e, x2r, u1r, u2r, x2d, self._gains
        )
        self.x2d = x2d + x2d_dot * self.dt
        return u1, u2, (x2d, V, W, z, e2, rate, u1, u2)

    # the ideal mode: x2d is a state of the continuous closed loop
    def continuous_state(self, t: float, pose: Pose, ref: ReferenceSample) -> tuple:
        """``(x2d(0),)`` by the rule, from the pose and reference at the start."""
        ev = evaluate(self.law, ref, pose.x, pose.y, pose.theta, 0.0)
        return (self.law.initial_x2d(ev.x1e, ev.x2e, ev.x3e),)

    def continuous_command(self, t, pose: Pose, ref: ReferenceSample, state):
        """``(v, ω, (ẋ2d,), internals)`` at ``x2d = state[0]`` (floats, or arrays over the
        ticks)."""
        ev = evaluate(self.law, ref, pose.x, pose.y, pose.theta, state[0])
        law = ev.law
        inner = (state[0], law.V, law.W, law.z, law.e2, law.rate, law.u1, law.u2)
        return ev.v, ev.omega, (law.x2d_dot,), inner


class Exponential(_Universal):
    """The exponential controller: K = 0, ``x2d(0) = x2d0`` (a nonzero constant)."""

    __slots__ = ()
    Params = ExponentialParams
    kind = "exponential"


class KExponential(_Universal):
    """The K-exponential controller (Theorem 1): K = 0, ``x2d(0)`` from ``‖Xe(0)‖^(2ε)``."""

    __slots__ = ()
    Params = KExponentialParams
    kind = "k_exponential"


class Practical(_Universal):
    """The practical controller (Theorem 2): K = k4 > 0 keeps ``W`` away from 0; the error
    stays within δ."""

    __slots__ = ()
    Params = PracticalParams
    kind = "practical"
