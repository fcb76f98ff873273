"""`DigitalController.tick` equals the tests' plain controller (`conftest.PlainController`,
through `mjchain.tracking`), bit for bit."""

from __future__ import annotations

import math

import pytest
from conftest import PAPER, PlainController, law, variant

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
    ref = PlainController(law(s), s.reference, s.dt)
    fast = DigitalController(s.make_controller(), s.reference, s.dt)
    start = s.spec.robot.start
    x, y, theta = start.x, start.y, fast.initial_heading(start.theta)
    for k in range(s.n_ticks + 1):
        t = k * s.dt
        ev, expected = ref.tick(t, x, y, theta)
        got = fast.tick(k, x, y, theta)
        assert len(got) == len(expected) == len(CHANNELS)
        for c, a, b in zip(CHANNELS, expected, got, strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b)), (k, c, a, b)
        assert fast.controller.instance.x2d == ref.x2d
        assert (got[-2], got[-1]) == (ev.v, ev.omega)
        x, y, theta = arc_step(x, y, theta, ev.v, ev.omega, s.dt)


def test_tick_initialises_x2d_by_the_rule():
    """The first tick sets ``x2d(0)`` by the controller's rule in both paths (K-exp, practical)."""
    for name in ("fig2-circle-kexp", "fig4-circle-practical", "point-exp"):
        s = variant(name)
        a = PlainController(law(s), s.reference, s.dt)
        b = DigitalController(s.make_controller(), s.reference, s.dt)
        _, row = a.tick(0.0, 0.3, -0.2, 0.1)
        assert b.tick(0, 0.3, -0.2, 0.1) == row and a.x2d == b.controller.instance.x2d


def test_tick_reads_its_reference_table_at_any_tick():
    """`tick` at ticks out of order (across and back over `TABLE_TICKS` blocks) gives the rows
    of the plain controller at ``k * dt``: its reference table is refilled for the tick asked
    for."""
    s = variant("fig2-circle-kexp")
    for k in (0, 1, TABLE_TICKS - 1, TABLE_TICKS, 3 * TABLE_TICKS + 7, 5, 2999):
        a = PlainController(law(s), s.reference, s.dt)
        b = DigitalController(s.make_controller(), s.reference, s.dt)
        a.x2d = b.controller.instance.x2d = 0.25
        _, row = a.tick(k * s.dt, 0.3, -0.2, 0.1)
        got = b.tick(k, 0.3, -0.2, 0.1)
        assert got == row and a.x2d == b.controller.instance.x2d, k
    # one controller stepped back and forth
    c = DigitalController(s.make_controller(), s.reference, s.dt)
    c.controller.instance.x2d = 0.25
    for k in (700, 3, 300, 299, 256, 255):
        x2d = c.controller.instance.x2d
        ref = PlainController(law(s), s.reference, s.dt)
        ref.x2d = x2d
        assert c.tick(k, 0.3, -0.2, 0.1) == ref.tick(k * s.dt, 0.3, -0.2, 0.1)[1], k


def test_tick_records_the_pose_it_is_given():
    """With ``pose`` the row records that pose (the mujoco mode's true pose) in x, y, theta;
    every other value, and ``x2d`` after the tick, is what the law computed from the pose it
    saw."""
    s = variant("fig3-line-practical")
    a = DigitalController(s.make_controller(), s.reference, s.dt)
    b = DigitalController(s.make_controller(), s.reference, s.dt)
    for k in range(3):
        plain = a.tick(k, 0.3, -0.2, 0.1)
        seen = b.tick(k, 0.3, -0.2, 0.1, (1.5, 2.5, 3.5))
        assert seen[:4] == (k * s.dt, 1.5, 2.5, 3.5)
        assert seen[4:] == plain[4:] and seen[9] == 0.1  # x1 = theta seen
        assert a.controller.instance.x2d == b.controller.instance.x2d


def test_tick_on_a_segments_reference_equals_the_plain_controller():
    """the stop-and-go reference read a block at a time (`Segments.at` on an array of
    tick times, across its joins) gives the plain controller's rows (the scalar `at`) bit for
    bit over a 40 s sampled closed loop."""
    from conftest import leaderboard_scenario

    s = leaderboard_scenario("stop-and-go", "k_exponential")
    ref = PlainController(law(s), s.reference, s.dt)
    fast = DigitalController(s.make_controller(), s.reference, s.dt)
    start = s.spec.robot.start
    x, y, theta = start.x, start.y, fast.initial_heading(start.theta)
    for k in range(s.n_ticks + 1):
        ev, expected = ref.tick(k * s.dt, x, y, theta)
        got = fast.tick(k, x, y, theta)
        for c, a, b in zip(CHANNELS, expected, got, strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b)), (k, c, a, b)
        x, y, theta = arc_step(x, y, theta, ev.v, ev.omega, s.dt)


def test_every_controller_is_driven_through_the_one_digital_controller():
    """The built-in laws are plugins: each registered by an entry point of mjchain's own
    pyproject, each driven by the one `DigitalController` (one method, ``tick``), the baseline's
    row holding NaN for the universal law's internals and the command's chained inputs."""
    from mjchain import registry
    from mjchain.plugin import INTERNALS

    names = registry.registered()
    for kind in ("exponential", "k_exponential", "practical", "kanayama", "polar", "switching"):
        (ep,) = names[kind]
        assert ep.value.startswith("mjchain.") and registry.resolve(kind).origin.startswith(
            "mjchain "
        )
    assert not hasattr(DigitalController, "step")
    from mjchain.scenario import Scenario

    s = Scenario.from_text(
        "name: k\nduration: 1.0\ncontrol_rate: 100.0\n"
        "robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}\n"
        "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"
        "controller: {kind: kanayama}\n"
    )
    row = DigitalController(s.make_controller(), s.reference, s.dt).tick(0, 0.3, -0.2, 0.1)
    values = dict(zip(CHANNELS, row, strict=True))
    assert all(math.isnan(values[c]) for c in INTERNALS[:6])
    assert values["u1"] == values["omega"]
    assert values["u2"] == values["v"] - values["omega"] * values["x3"]
