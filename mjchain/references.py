"""Reference trajectories in closed form (SPEC §2).

A reference is a unicycle trajectory with known ``(xr, yr, θr, vr, ωr)(t)``; it maps to chained
form through the same transform as the robot (`mjchain.transform`): ``u1r = ωr``,
``u2r = vr − ωr x3r``. Evaluation works on a float ``t`` (s) and on numpy arrays of times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .transform import chained_inputs, to_chained

__all__ = ["Circle", "Line", "Piece", "Point", "Reference", "ReferenceSample", "Segments"]


class ReferenceSample(NamedTuple):
    """A reference evaluated at time(s) ``t``: pose, inputs, chained state and chained inputs.

    Units: x, y, x2, x3 in m; theta, x1 in rad; v in m/s; omega, u1 in rad/s; u2 in m/s.
    """

    x: float
    y: float
    theta: float
    v: float
    omega: float
    x1: float
    x2: float
    x3: float
    u1: float
    u2: float


def _sample(x, y, theta, v, omega) -> ReferenceSample:
    x1, x2, x3 = to_chained(x, y, theta)
    u1, u2 = chained_inputs(v, omega, x3)
    return ReferenceSample(x, y, theta, v, omega, x1, x2, x3, u1, u2)


def _is_scalar(t) -> bool:
    return isinstance(t, float | int)


def _ticks(k0: int, k1: int, dt: float) -> np.ndarray:
    """``[k * dt for k in range(k0, k1)]`` as an array: the same doubles (an exact int → float
    conversion, then one rounded product)."""
    return np.arange(k0, k1, dtype=np.int64) * dt


def _table(x, y, theta, v, omega, c, s) -> list[tuple]:
    """Rows of `_sample` from arrays (or floats, broadcast) of the pose and inputs, with
    ``c, s = cos θ, sin θ`` already evaluated by `math` (elementwise + − × only below, which
    numpy rounds exactly as Python floats do)."""
    x2, x3 = x * c + y * s, x * s - y * c
    u2 = v - omega * x3
    n = len(x2)
    x, y, theta, v, omega, x2, x3, u2 = (
        a.tolist() if isinstance(a, np.ndarray) else [a] * n
        for a in (x, y, theta, v, omega, x2, x3, u2)
    )
    return list(zip(x, y, theta, v, omega, theta, x2, x3, omega, u2, strict=True))


@dataclass(frozen=True)
class Line:
    """Straight line from pose ``(x0 m, y0 m, theta0 rad)`` at speed ``speed`` (m/s), ``ωr = 0``."""

    x0: float
    y0: float
    theta0: float
    speed: float

    kind = "line"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array)."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        if _is_scalar(t):
            d = self.speed * t
            return _sample(self.x0 + d * c, self.y0 + d * s, self.theta0, self.speed, 0.0)
        t = np.asarray(t, dtype=float)
        d = self.speed * t
        full = np.full_like(t, 1.0)
        return _sample(
            self.x0 + d * c, self.y0 + d * s, self.theta0 * full, self.speed * full, 0.0 * full
        )

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``, bit for bit, vectorised."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        d = self.speed * _ticks(k0, k1, dt)
        return _table(self.x0 + d * c, self.y0 + d * s, self.theta0, self.speed, 0.0, c, s)


@dataclass(frozen=True)
class Circle:
    """Circle from pose ``(x0, y0, theta0)`` at ``speed`` (m/s), signed ``radius`` (m, > 0 = CCW).

    ``ωr = vr / R``, ``θr = θ0 + ωr t``, ``xr = x0 + R (sin θr − sin θ0)``,
    ``yr = y0 − R (cos θr − cos θ0)``.
    """

    x0: float
    y0: float
    theta0: float
    speed: float
    radius: float

    kind = "circle"

    def __post_init__(self) -> None:
        if self.radius == 0.0:
            raise ValueError("circle radius must be nonzero")

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array)."""
        r = self.radius
        w = self.speed / r
        if _is_scalar(t):
            th = self.theta0 + w * t
            sin, cos = math.sin, math.cos
            v, om = self.speed, w
        else:
            t = np.asarray(t, dtype=float)
            th = self.theta0 + w * t
            sin, cos = np.sin, np.cos
            v, om = np.full_like(t, self.speed), np.full_like(t, w)
        x = self.x0 + r * (sin(th) - math.sin(self.theta0))
        y = self.y0 - r * (cos(th) - math.cos(self.theta0))
        return _sample(x, y, th, v, om)

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``, bit for bit, vectorised (the sines
        and cosines by `math`, numpy's may differ in the last bit)."""
        r = self.radius
        w = self.speed / r
        th = self.theta0 + w * _ticks(k0, k1, dt)
        angles, n = th.tolist(), len(th)
        sin = np.fromiter(map(math.sin, angles), float, n)
        cos = np.fromiter(map(math.cos, angles), float, n)
        x = self.x0 + r * (sin - math.sin(self.theta0))
        y = self.y0 - r * (cos - math.cos(self.theta0))
        return _table(x, y, th, self.speed, w, cos, sin)


@dataclass(frozen=True)
class Point:
    """A fixed pose ``(x0, y0, theta0)``: ``vr = ωr = 0`` (point stabilization)."""

    x0: float
    y0: float
    theta0: float

    kind = "point"

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array)."""
        if _is_scalar(t):
            return _sample(self.x0, self.y0, self.theta0, 0.0, 0.0)
        full = np.ones_like(np.asarray(t, dtype=float))
        return _sample(self.x0 * full, self.y0 * full, self.theta0 * full, 0 * full, 0 * full)

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1``: one constant row."""
        return [tuple(self.at(0.0))] * max(0, k1 - k0)


# --------------------------------------------------------------------------- stop-and-go (issue 14)


@dataclass(frozen=True)
class Piece:
    """One piece of a `Segments` reference: constant ``(v m/s, ω rad/s)`` on ``[t0, t1)`` (s)
    from pose ``(x0 m, y0 m, theta0 rad)``; ``radius`` (m) is ``v / ω`` for an arc, 0 for a turn
    in place, unused (``None``) when ``ω = 0``. `at` is the piece's closed form, valid for every
    ``t`` (extrapolated outside the piece: the ideal mode integrates each piece on its own)."""

    kind: str  # line | stop | arc | turn | hold (the final pose, after the last piece)
    t0: float
    t1: float
    x0: float
    y0: float
    theta0: float
    v: float
    omega: float
    radius: float | None = None

    def at(self, t) -> ReferenceSample:
        """Evaluate the piece's closed form at time ``t`` (s, float or array)."""
        scalar = _is_scalar(t)
        tau = t - self.t0 if scalar else np.asarray(t, dtype=float) - self.t0
        sin, cos = (math.sin, math.cos) if scalar else (np.sin, np.cos)
        full = 1.0 if scalar else np.ones_like(tau)
        if self.radius is None:  # ω = 0: a straight piece (or a stop)
            d = self.v * tau
            x = self.x0 + d * math.cos(self.theta0)
            y = self.y0 + d * math.sin(self.theta0)
            th = self.theta0 * full
        else:  # ω ≠ 0: an arc of signed radius R (R = 0: a turn in place)
            r = self.radius
            th = self.theta0 + self.omega * tau
            x = self.x0 + r * (sin(th) - math.sin(self.theta0))
            y = self.y0 - r * (cos(th) - math.cos(self.theta0))
        return _sample(x, y, th, self.v * full, self.omega * full)

    def end_pose(self) -> tuple[float, float, float]:
        """The pose at ``t1`` (m, m, rad): the next piece's start."""
        s = self.at(float(self.t1))
        return s.x, s.y, s.theta


@dataclass(frozen=True)
class Segments:
    """Consecutive pieces of constant ``(vr, ωr)`` (SPEC §8): ``line`` (speed m/s), ``stop``,
    ``arc`` (speed m/s, signed radius m, > 0 counter-clockwise), ``turn`` (in place, rate rad/s).

    Build with `Segments.build`. Pieces are half-open, ``[t0, t1)``: at a join the new piece's
    ``(vr, ωr)`` applies. The pose is continuous (each piece starts at the previous piece's
    closed-form end pose); after the last piece the reference holds its final pose (a ``hold``
    piece to infinity). Before t = 0 the first piece is extrapolated.
    """

    pieces: tuple[Piece, ...]

    kind = "segments"

    @classmethod
    def build(cls, x0: float, y0: float, theta0: float, segments) -> Segments:
        """From a start pose and ``(kind, speed m/s, radius m, rate rad/s, duration s)`` tuples
        (the unused fields of a kind are ignored)."""
        pieces: list[Piece] = []
        t, pose = 0.0, (x0, y0, theta0)
        for kind, speed, radius, rate, duration in segments:
            if not duration > 0.0:
                raise ValueError(f"a segment's duration must be > 0 s, got {duration}")
            t1 = t + duration
            if kind == "line":
                p = Piece("line", t, t1, *pose, v=speed, omega=0.0)
            elif kind == "stop":
                p = Piece("stop", t, t1, *pose, v=0.0, omega=0.0)
            elif kind == "arc":
                if radius == 0.0:
                    raise ValueError("an arc's radius must be nonzero")
                p = Piece("arc", t, t1, *pose, v=speed, omega=speed / radius, radius=radius)
            elif kind == "turn":
                p = Piece("turn", t, t1, *pose, v=0.0, omega=rate, radius=0.0)
                if rate == 0.0:
                    p = Piece("turn", t, t1, *pose, v=0.0, omega=0.0)
            else:
                raise ValueError(f"unknown segment kind {kind!r}")
            if p.omega == 0.0 and p.radius is not None:  # an arc of zero speed: a stop
                p = Piece(p.kind, t, t1, *pose, v=p.v, omega=0.0)
            pieces.append(p)
            t, pose = t1, p.end_pose()
            if not (math.isfinite(t) and all(map(math.isfinite, pose))):
                raise ValueError(f"segment {len(pieces) - 1} ends at t = {t:g} s, pose {pose}")
        if not pieces:
            raise ValueError("at least one segment")
        pieces.append(Piece("hold", t, math.inf, *pose, v=0.0, omega=0.0))
        return cls(tuple(pieces))

    @property
    def joins(self) -> tuple[float, ...]:
        """The times (s) at which ``(vr, ωr)`` may jump: each piece's end but the hold's."""
        return tuple(p.t1 for p in self.pieces[:-1])

    def piece_index(self, t: float) -> int:
        """The piece that holds ``t`` (half-open pieces; before 0: the first)."""
        import bisect

        return max(0, bisect.bisect_right([p.t0 for p in self.pieces], t) - 1)

    def at(self, t) -> ReferenceSample:
        """Evaluate at time ``t`` (s, float or array): each time by its own piece's closed form."""
        if _is_scalar(t):
            return self.pieces[self.piece_index(t)].at(t)
        t = np.asarray(t, dtype=float)
        starts = np.array([p.t0 for p in self.pieces])
        idx = np.maximum(np.searchsorted(starts, t, side="right") - 1, 0)
        out = [np.empty_like(t) for _ in ReferenceSample._fields]
        for i in np.unique(idx):
            sel = idx == i
            for arr, val in zip(out, self.pieces[i].at(t[sel]), strict=True):
                arr[sel] = val
        return ReferenceSample(*out)

    def table(self, k0: int, k1: int, dt: float) -> list[tuple]:
        """``tuple(self.at(k * dt))`` for ``k0 ≤ k < k1`` (the same doubles: scalar path)."""
        return [tuple(self.at(t)) for t in _ticks(k0, k1, dt).tolist()]


Reference = Line | Circle | Point | Segments
