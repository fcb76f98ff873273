"""Disturbances (SPEC §8, issue 14): kidnap in every mode, push and slip in mujoco only."""

from __future__ import annotations

import numpy as np
import pytest

from mjchain.disturbances import NOT_PHYSICS, first_tick_at, recovery_time
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario, ScenarioError

BASE = """name: d
duration: 2.0
control_rate: 100.0
robot:
  start: {x: -0.3, y: -0.2, theta: 0.2}
reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}
controller: {kind: practical, k1: 0.2, k2: 2.0, k3: 1.5, k4: 1.4, delta: 0.1}
"""
KIDNAP = "disturbances:\n  - {kind: kidnap, at: 1.234, dx: 0.05, dy: -0.2, dtheta: 0.3}\n"
MODES = ("ideal", "sampled", "mujoco")


def test_first_tick_at():
    assert [first_tick_at(t, 0.01) for t in (30.0, 1.234, 0.005, 0.01, 2.0)] == [
        3000,
        124,
        1,
        1,
        200,
    ]


@pytest.fixture(scope="module")
def kidnapped():
    plain = run_scenario(Scenario.from_text(BASE, "d.yaml"), MODES)
    moved = run_scenario(Scenario.from_text(BASE + KIDNAP, "d.yaml"), MODES)
    return plain, moved


@pytest.mark.parametrize(("mode", "tol"), [("ideal", 1e-7), ("sampled", 1e-12), ("mujoco", 1e-9)])
def test_kidnap_same_time_and_offset_in_every_mode(kidnapped, mode, tol):
    """At the first tick at or after 1.234 s (1.24 s) the pose the controller reads is the
    undisturbed run's plus (dx, dy, dθ); the tick before is untouched, and so is the
    controller's own state x2d at the kidnap tick (it was advanced at the tick before)."""
    plain, moved = (r.results[mode] for r in kidnapped)
    assert moved.status == "ok"
    rec = moved.info["disturbances"][0]
    assert rec["applied"] and rec["time"] == pytest.approx(1.24, abs=1e-12)
    k = 124
    assert moved.series["t"][k] == pytest.approx(1.24, abs=1e-12)
    for ch, d in (("x", 0.05), ("y", -0.2), ("theta", 0.3)):
        a, b = plain.series[ch], moved.series[ch]
        assert b[k - 1] == pytest.approx(a[k - 1], abs=tol)
        assert b[k] - a[k] == pytest.approx(d, abs=tol)
    assert moved.series["x2d"][k] == pytest.approx(plain.series["x2d"][k], abs=tol)
    s = kidnapped[1].summary()["modes"][mode]["disturbances"][0]
    assert s["time"] == pytest.approx(1.24, abs=1e-12)
    assert s["peak_position_error"] > 0.2


PHYSICS = """disturbances:
  - {kind: push, at: 0.5, duration: 0.3, force: {x: 0.0, y: 150.0}}
  - {kind: slip, start: 1.0, end: 1.5, friction: 0.0}
"""


def test_physics_disturbances_only_in_mujoco():
    s = Scenario.from_text(BASE + PHYSICS, "d.yaml")
    plain = run_scenario(Scenario.from_text(BASE, "d.yaml"), ["sampled", "mujoco"])
    run = run_scenario(s, ["sampled", "mujoco"])
    summary = run.summary()["modes"]
    for d in summary["sampled"]["disturbances"]:
        assert d["applied"] is False and d["note"] == NOT_PHYSICS
        assert d["peak_position_error"] is None and d["recovery_time"] is None
    # the kinematic run is the undisturbed one, tick for tick
    assert np.array_equal(run.results["sampled"].series["x"], plain.results["sampled"].series["x"])
    push, slip = summary["mujoco"]["disturbances"]
    assert push["applied"] and push["time"] == 0.5 and slip["applied"] and slip["time"] == 1.0
    a, b = plain.results["mujoco"].series, run.results["mujoco"].series
    dev = np.hypot(a["x"] - b["x"], a["y"] - b["y"])
    assert np.all(dev[a["t"] <= 0.5] == 0.0)  # nothing before the push
    assert dev[np.searchsorted(a["t"], 0.8)] > 0.01  # pushed sideways by then


def test_slip_changes_the_motion_only_from_its_start():
    s = Scenario.from_text(
        BASE + "disturbances:\n  - {kind: slip, start: 1.0, end: 1.5, friction: 0.0}\n", "d.yaml"
    )
    plain = run_scenario(Scenario.from_text(BASE, "d.yaml"), ["mujoco"]).results["mujoco"].series
    slip = run_scenario(s, ["mujoco"]).results["mujoco"].series
    dev = np.hypot(plain["x"] - slip["x"], plain["y"] - slip["y"])
    assert np.all(dev[plain["t"] <= 1.0] == 0.0)
    assert dev[-1] > 1e-3  # frictionless wheels for 0.5 s: the commands are not delivered


def test_recovery_time():
    t = np.arange(0, 1001) * 0.01
    err = np.where(t < 2.0, 0.0, 0.2 * np.exp(-(t - 2.0)))
    # below 0.05 m once e^-(t-2) < 1/4, i.e. t − 2 > ln 4 = 1.386: the tick 1.39 s after
    assert recovery_time(t, err, 2.0, 0.05) == pytest.approx(1.39, abs=1e-9)
    blip = err.copy()
    blip[400] = 0.1  # at 4.0 s, inside the first hold: recovered only after it
    assert recovery_time(t, blip, 2.0, 0.05) == pytest.approx(2.01, abs=1e-9)
    assert recovery_time(t, np.full_like(t, 0.2), 2.0, 0.05) is None
    assert recovery_time(t, err, 9.5, 0.05) is None  # no full second left


@pytest.mark.parametrize(
    ("item", "message"),
    [
        (
            "{kind: slip, start: 2.0, end: 1.0, friction: 0.2}",
            "d.yaml: disturbances.0.end (line 9, column 35): expected end > start = 2.0 s, got 1.0",
        ),
        (
            "{kind: kidnap, at: 0.0, dy: 0.2}",
            "d.yaml: disturbances.0.at (line 9, column 24): expected greater than 0, got 0.0",
        ),
        (
            "{kind: kidnap, at: 1.0, dtheta: 3.2}",
            "d.yaml: disturbances.0.dtheta (line 9, column 37): expected a heading jump in (−π, π) "
            "rad, got 3.2",
        ),
        (
            "{kind: push, at: 1.0, duration: 0.1, force: {x: 1.0}}",
            "d.yaml: disturbances.0.force.y (line 9, column 49): expected a value (this field is "
            "required), got nothing",
        ),
        (
            "{kind: shove, at: 1.0}",
            "d.yaml: disturbances.0.kind (line 9, column 12): expected kind one of 'kidnap', "
            "'push', 'slip', got 'shove'",
        ),
    ],
)
def test_disturbances_are_validated(item, message):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_text(BASE + f"disturbances:\n  - {item}\n", "d.yaml")
    assert str(err.value) == message
