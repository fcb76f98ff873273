"""Disturbances (design §8): kidnap in every mode, push and slip in mujoco only."""

from __future__ import annotations

import numpy as np
import pytest

from mjchain.disturbances import (
    NOT_PHYSICS,
    NOT_REACHED,
    disturbance_summary,
    first_tick_at,
    recovery_time,
)
from mjchain.result import ModeResult, TimeSeries
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario
from mjchain.yamlsafe import ScenarioError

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
    s = kidnapped[1].summary["modes"][mode]["disturbances"][0]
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
    summary = run.summary["modes"]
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
    blip[400] = 0.1  # at 4.0 s, after the first entry: recovered only after the last exit
    assert recovery_time(t, blip, 2.0, 0.05) == pytest.approx(2.01, abs=1e-9)
    late = err.copy()
    late[800] = 0.1  # at 8.0 s, long after a first second below: still the last exit counts
    assert recovery_time(t, late, 2.0, 0.05) == pytest.approx(6.01, abs=1e-9)
    assert recovery_time(t, np.full_like(t, 0.2), 2.0, 0.05) is None
    assert recovery_time(t, err, 9.5, 0.05) is None  # no full second left
    assert recovery_time(t, err, 2.0, 0.25) == 0.0  # never left the band
    nan = err.copy()
    nan[700] = np.nan  # a non-finite error is outside the band
    assert recovery_time(t, nan, 2.0, 0.05) == pytest.approx(5.01, abs=1e-9)
    # windowed: the next disturbance at 4.0 s ends the window
    assert recovery_time(t, err, 2.0, 0.05, t1=4.0) is None  # in the band for 0.61 s only
    assert recovery_time(t, err, 2.0, 0.05, t1=4.5) == pytest.approx(1.39, abs=1e-9)


def _series(t: np.ndarray, err: np.ndarray, rate: np.ndarray) -> TimeSeries:
    zero = np.zeros_like(t)
    return TimeSeries(
        {"t": t, "x": err, "y": zero, "xr": zero, "yr": zero, "rate": rate, "v": err, "omega": rate}
    )


def test_disturbance_summary_is_relative_to_the_error_before_and_windowed():
    """A controller 0.3 m off before a disturbance is judged on what the disturbance did: its
    recovery band is error_before + recovered_error. Every figure, the recovery and the
    peaking onset included, stops at the next applied disturbance."""
    kidnaps = "  - {kind: kidnap, at: 2.0, dy: 0.2}\n  - {kind: kidnap, at: 6.0, dy: 0.2}\n"
    text = BASE.replace("duration: 2.0", "duration: 10.0") + "disturbances:\n" + kidnaps
    sc = Scenario.from_text(text, "d.yaml")
    t = np.arange(0, 1001) * 0.01
    err = np.full_like(t, 0.3)  # a steady offset of 0.3 m
    err[(t >= 2.0) & (t < 3.0)] = 0.6  # the first kidnap moves it for 1 s
    err[t >= 6.0] = 0.32  # the second does not leave the band (0.3 + 0.05 m)
    rate = np.zeros_like(t)
    rate[t >= 7.0] = 10.0  # an oscillator-rate burst after the second disturbance only
    info = {
        "disturbances": [
            {"index": 0, "kind": "kidnap", "applied": True, "time": 2.0},
            {"index": 1, "kind": "kidnap", "applied": True, "time": 6.0},
        ]
    }
    res = ModeResult("sampled", "ok", 10.0, _series(t, err, rate), info)
    first, second = disturbance_summary(sc, res)
    assert first["error_before"] == pytest.approx(0.3) and first["settled_before"] is False
    assert first["recovery_band"] == pytest.approx(0.35)
    assert first["peak_position_error"] == pytest.approx(0.6)
    assert first["recovery_time"] == pytest.approx(1.0, abs=1e-9) and first["left_band"]
    assert first["peaking_onset"] is None  # the burst at 7 s belongs to the second window
    assert second["error_before"] == pytest.approx(0.3)
    assert second["recovery_time"] == 0.0 and second["left_band"] is False
    assert second["peak_position_error"] == pytest.approx(0.32)
    assert second["peaking_onset"] == pytest.approx(7.0) and second["peaking_delay"] == 1.0


def test_disturbance_after_the_end_and_at_the_last_tick():
    """A disturbance after the run is reported not reached; one exactly at the last tick is
    applied there, in every mode, with a one-tick window: no recovery to show."""
    kidnaps = "  - {kind: kidnap, at: 2.0, dx: 0.3}\n  - {kind: kidnap, at: 2.5, dy: 0.2}\n"
    text = BASE + "disturbances:\n" + kidnaps
    run = run_scenario(Scenario.from_text(text, "d.yaml"), MODES)
    summary = run.summary["modes"]
    for mode in MODES:
        last, never = summary[mode]["disturbances"]
        assert summary[mode]["status"] == "ok"
        assert last["applied"] and last["time"] == pytest.approx(2.0, abs=1e-12)
        assert last["peak_position_error"] > last["error_before"]
        assert last["recovery_time"] is None and last["left_band"]
        assert never["applied"] is False and never["note"] == NOT_REACHED
        assert never["time"] is None and never["recovery_time"] is None
        x = run.results[mode].series["x"]
        assert x[-1] - x[-2] == pytest.approx(0.3, abs=0.01)  # the last tick is the moved pose


def test_overlapping_slips_restore_the_friction_and_pushes_add_up():
    """Two overlapping slips leave the wheels their own friction after the last one ends (the
    friction is saved once, not overwritten by the first slip's); concurrent pushes add up and
    the force is gone after each one's duration."""
    from mjchain.disturbances import Schedule
    from mjchain.robot import DiffDriveRobot

    text = BASE + (
        "disturbances:\n"
        "  - {kind: slip, start: 0.5, end: 1.0, friction: 0.2}\n"
        "  - {kind: slip, start: 0.7, end: 1.2, friction: 0.1}\n"
        "  - {kind: push, at: 0.3, duration: 0.4, force: {x: 10.0, y: 0.0}}\n"
        "  - {kind: push, at: 0.5, duration: 0.1, force: {x: 1.0, y: 20.0}}\n"
    )
    schedule = Schedule(Scenario.from_text(text, "d.yaml"), "mujoco")
    robot = DiffDriveRobot()
    model, data = robot.model, robot.data
    own = np.array(robot.wheel_friction)
    assert np.all(own > 0.2)
    chassis = int(model.joint("root").bodyid[0])
    friction, force = {}, {}
    for k in range(200):
        schedule.fire_mujoco(k, robot)
        friction[k] = np.array(robot.wheel_friction)
        force[k] = data.xfrc_applied[chassis, 0:3].copy()
    for k, want in ((49, own), (50, 0.2), (69, 0.2), (70, 0.1), (99, 0.1), (100, 0.1)):
        assert np.all(friction[k] == want), k
    for k in (119, 120, 150, 199):  # [0.7, 1.2) is the last to end: then the wheels' own
        assert np.array_equal(friction[k], own if k >= 120 else np.full_like(own, 0.1)), k
    for k, want in (
        (29, (0, 0)),
        (30, (10, 0)),
        (50, (11, 20)),
        (59, (11, 20)),
        (60, (10, 0)),
        (69, (10, 0)),
        (70, (0, 0)),
        (199, (0, 0)),
    ):
        assert np.array_equal(force[k], (*want, 0.0)), k
    assert sorted(schedule.applied) == [0, 1, 2, 3]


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
