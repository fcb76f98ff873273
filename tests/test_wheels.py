"""Tests for the pure wheel-speed mapping in mjchain.wheels."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjchain.wheels import body_speeds, saturate, wheel_speeds

speed = st.floats(-5.0, 5.0, allow_subnormal=False)  # m/s
yaw_rate = st.floats(-10.0, 10.0, allow_subnormal=False)  # rad/s
radius = st.floats(0.01, 0.5)  # m
track = st.floats(0.05, 1.0)  # m
wheel = st.floats(-100.0, 100.0, allow_subnormal=False)  # rad/s
TINY = 1e-300  # absolute floor: products of tiny inputs underflow (irrelevant physically)
limit = st.floats(0.1, 100.0)  # rad/s


def test_wheel_speeds_formula():
    wl, wr = wheel_speeds(1.0, 2.0, 0.1, 0.3)
    assert wl == pytest.approx((1.0 - 2.0 * 0.15) / 0.1, rel=1e-15)
    assert wr == pytest.approx((1.0 + 2.0 * 0.15) / 0.1, rel=1e-15)


def test_body_speeds_formula():
    v, w = body_speeds(7.0, 13.0, 0.1, 0.3)
    assert v == pytest.approx(0.1 * 20.0 / 2.0, rel=1e-15)
    assert w == pytest.approx(0.1 * 6.0 / 0.3, rel=1e-15)


def test_pure_rotation_and_translation():
    assert wheel_speeds(0.5, 0.0, 0.1, 0.3) == (5.0, 5.0)
    wl, wr = wheel_speeds(0.0, 1.0, 0.1, 0.3)
    assert wl == -wr
    assert wr == pytest.approx(1.5)


def test_returns_python_floats_for_float_input():
    wl, wr = wheel_speeds(0.3, 0.2, 0.1, 0.3)
    assert type(wl) is float and type(wr) is float
    v, w = body_speeds(1.0, 2.0, 0.1, 0.3)
    assert type(v) is float and type(w) is float


def test_vectorised_on_arrays():
    v = np.linspace(-1.0, 1.0, 7)
    w = np.linspace(2.0, -2.0, 7)
    wl, wr = wheel_speeds(v, w, 0.1, 0.3)
    v2, w2 = body_speeds(wl, wr, 0.1, 0.3)
    np.testing.assert_allclose(v2, v, rtol=0, atol=1e-14)
    np.testing.assert_allclose(w2, w, rtol=0, atol=1e-14)


@given(speed, yaw_rate, radius, track)
def test_round_trip(v, w, r, b):
    """body_speeds(wheel_speeds(v, w)) == (v, w) to 1e-12 relative.

    "Relative" is with respect to the magnitude of the motion: the wheel rim speeds are
    |v| + |w| b / 2, so that is the scale of the rounding error on v (and / (b/2) on w).
    """
    v2, w2 = body_speeds(*wheel_speeds(v, w, r, b), r, b)
    scale_v = abs(v) + abs(w) * b / 2.0
    scale_w = abs(w) + 2.0 * abs(v) / b
    assert abs(v2 - v) <= 1e-12 * scale_v + TINY
    assert abs(w2 - w) <= 1e-12 * scale_w + TINY


@given(wheel, wheel, radius, track)
def test_round_trip_inverse(wl, wr, r, b):
    wl2, wr2 = wheel_speeds(*body_speeds(wl, wr, r, b), r, b)
    scale = abs(wl) + abs(wr)
    assert abs(wl2 - wl) <= 1e-12 * scale + TINY
    assert abs(wr2 - wr) <= 1e-12 * scale + TINY


@given(wheel, wheel, limit)
def test_saturate_caps_and_keeps_ratio(wl, wr, lim):
    sl, sr, sat = saturate(wl, wr, lim)
    peak = max(abs(wl), abs(wr))
    if peak <= lim:
        assert (sl, sr, sat) == (wl, wr, False)
        return
    assert sat is True
    # the larger wheel is capped at the limit EXACTLY, the other one is within it
    assert max(abs(sl), abs(sr)) == lim
    assert abs(sl) <= lim and abs(sr) <= lim
    # signs kept, and the same scale factor on both wheels: the ratio wr/wl (the commanded
    # curvature) is unchanged: sl * wr == sr * wl up to rounding
    assert math.copysign(1.0, sl) == math.copysign(1.0, wl) or sl == 0.0
    assert math.copysign(1.0, sr) == math.copysign(1.0, wr) or sr == 0.0
    assert abs(sl * wr - sr * wl) <= 4e-16 * (abs(sl * wr) + abs(sr * wl)) + TINY
    factor = lim / peak
    assert sl == pytest.approx(wl * factor, rel=1e-15, abs=TINY)
    assert sr == pytest.approx(wr * factor, rel=1e-15, abs=TINY)


@given(speed, yaw_rate, radius, track, limit)
def test_saturate_keeps_curvature(v, w, r, b, lim):
    wl, wr = wheel_speeds(v, w, r, b)
    sl, sr, sat = saturate(wl, wr, lim)
    v2, w2 = body_speeds(sl, sr, r, b)
    # curvature w / v is kept: w2 * v == v2 * w
    scale = (abs(w) + abs(v)) * (abs(w2) + abs(v2))
    assert abs(w2 * v - v2 * w) <= 1e-12 * scale + TINY
    if sat:  # only slowed down (up to the round-trip rounding of test_round_trip)
        rim = abs(v) + abs(w) * b / 2.0
        assert abs(v2) <= abs(v) + 1e-12 * rim
        assert abs(w2) <= abs(w) + 1e-12 * rim / (b / 2.0)


def test_saturate_examples():
    assert saturate(3.0, -4.0, 5.0) == (3.0, -4.0, False)
    assert saturate(5.0, -5.0, 5.0) == (5.0, -5.0, False)  # exactly at the limit: no-op
    assert saturate(6.0, -12.0, 6.0) == (3.0, -6.0, True)
    assert saturate(-20.0, 10.0, 10.0) == (-10.0, 5.0, True)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_saturate_rejects_nonpositive_limit(bad):
    with pytest.raises(ValueError, match="limit"):
        saturate(1.0, 1.0, bad)
