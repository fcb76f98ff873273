"""`DigitalController.tick` equals the tests' plain controller (`conftest.PlainController`,
through `mjchain.tracking`), bit for bit."""

from __future__ import annotations

import math

import pytest
from conftest import PAPER, PlainController, variant

from mjchain.digital import TABLE_TICKS, DigitalController
from mjchain.kinematics import arc_step
from mjchain.result import CHANNELS


@pytest.mark.parametrize("name", sorted(PAPER))
def test_tick_equals_the_plain_controller_over_a_closed_loop_run(name):
    """`DigitalController.tick` (fused, floats) against the plain controller (through
    `tracking.evaluate` and `tracking.row`) over a 30 s sampled closed loop of every paper
    scenario: every channel of every row and ``x2d`` after every tick are the same doubles (a
    tolerance of 0)."""
    s = variant(name)
    ref = PlainController(s.controller, s.reference, s.dt)
    fast = DigitalController(s.controller, s.reference, s.dt)
    start = s.spec.robot.start
    x, y, theta = start.x, start.y, fast.initial_heading(start.theta)
    for k in range(s.n_ticks + 1):
        t = k * s.dt
        ev, expected = ref.tick(t, x, y, theta)
        got = fast.tick(k, x, y, theta)
        assert len(got) == len(expected) == len(CHANNELS)
        for c, a, b in zip(CHANNELS, expected, got, strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b)), (k, c, a, b)
        assert fast.x2d == ref.x2d
        assert (got[-2], got[-1]) == (ev.v, ev.omega)
        x, y, theta = arc_step(x, y, theta, ev.v, ev.omega, s.dt)


def test_tick_initialises_x2d_by_the_rule():
    """The first tick sets ``x2d(0)`` by the controller's rule in both paths (K-exp, practical)."""
    for name in ("fig2-circle-kexp", "fig4-circle-practical", "point-exp"):
        s = variant(name)
        a = PlainController(s.controller, s.reference, s.dt)
        b = DigitalController(s.controller, s.reference, s.dt)
        _, row = a.tick(0.0, 0.3, -0.2, 0.1)
        assert b.tick(0, 0.3, -0.2, 0.1) == row and a.x2d == b.x2d


def test_tick_reads_its_reference_table_at_any_tick():
    """`tick` at ticks out of order (across and back over `TABLE_TICKS` blocks) gives the rows
    of the plain controller at ``k * dt``: its reference table is refilled for the tick asked
    for."""
    s = variant("fig2-circle-kexp")
    for k in (0, 1, TABLE_TICKS - 1, TABLE_TICKS, 3 * TABLE_TICKS + 7, 5, 2999):
        a = PlainController(s.controller, s.reference, s.dt)
        b = DigitalController(s.controller, s.reference, s.dt)
        a.x2d = b.x2d = 0.25
        _, row = a.tick(k * s.dt, 0.3, -0.2, 0.1)
        got = b.tick(k, 0.3, -0.2, 0.1)
        assert got == row and a.x2d == b.x2d, k
    # one controller stepped back and forth
    c = DigitalController(s.controller, s.reference, s.dt)
    c.x2d = 0.25
    for k in (700, 3, 300, 299, 256, 255):
        x2d = c.x2d
        ref = PlainController(s.controller, s.reference, s.dt)
        ref.x2d = x2d
        assert c.tick(k, 0.3, -0.2, 0.1) == ref.tick(k * s.dt, 0.3, -0.2, 0.1)[1], k


def test_tick_records_the_pose_it_is_given():
    """With ``pose`` the row records that pose (the mujoco mode's true pose) in x, y, theta;
    every other value, and ``x2d`` after the tick, is what the law computed from the pose it
    saw."""
    s = variant("fig3-line-practical")
    a = DigitalController(s.controller, s.reference, s.dt)
    b = DigitalController(s.controller, s.reference, s.dt)
    for k in range(3):
        plain = a.tick(k, 0.3, -0.2, 0.1)
        seen = b.tick(k, 0.3, -0.2, 0.1, (1.5, 2.5, 3.5))
        assert seen[:4] == (k * s.dt, 1.5, 2.5, 3.5)
        assert seen[4:] == plain[4:] and seen[9] == 0.1 and a.x2d == b.x2d  # x1 = theta seen


def test_tick_on_a_segments_reference_equals_the_plain_controller():
    """Issue 14's stop-and-go reference read a block at a time (`Segments.at` on an array of
    tick times, across its joins) gives the plain controller's rows (the scalar `at`) bit for
    bit over a 40 s sampled closed loop."""
    from conftest import ROOT

    from mjchain.scenario import load_scenario

    s = load_scenario(ROOT / "scenarios" / "benchmark" / "stop-and-go" / "k_exponential.yaml")
    ref = PlainController(s.controller, s.reference, s.dt)
    fast = DigitalController(s.controller, s.reference, s.dt)
    start = s.spec.robot.start
    x, y, theta = start.x, start.y, fast.initial_heading(start.theta)
    for k in range(s.n_ticks + 1):
        ev, expected = ref.tick(k * s.dt, x, y, theta)
        got = fast.tick(k, x, y, theta)
        for c, a, b in zip(CHANNELS, expected, got, strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b)), (k, c, a, b)
        x, y, theta = arc_step(x, y, theta, ev.v, ev.omega, s.dt)


def test_a_baseline_has_the_same_one_controller_method():
    """`BaselineDigitalController` is driven exactly like `DigitalController`: one method,
    ``tick``, with the same signature (no ``step``)."""
    import inspect

    from mjchain.baselines import BaselineDigitalController

    assert inspect.signature(BaselineDigitalController.tick) == inspect.signature(
        DigitalController.tick
    )
    assert not hasattr(BaselineDigitalController, "step")
    assert not hasattr(DigitalController, "step")
