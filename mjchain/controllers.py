"""The universal controllers on the 3-D chained form (SPEC §3).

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

__all__ = [
    "ControlOutput",
    "ControllerKind",
    "Gains",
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
    else:  # numpy arrays: evaluate where W != 0
        import numpy as np

        rate = np.divide(k3 * z, W, out=np.zeros_like(z * W), where=W != 0)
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
