"""The baseline controllers (design §7): their science and their scenario format."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjchain.baselines import Kanayama, Polar, PolarParams, kanayama, polar, stopped
from mjchain.plugin import Pose
from mjchain.references import ReferenceSample
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario
from mjchain.yamlsafe import ScenarioError

SEGMENTS = """reference:
  kind: segments
  start: {x: 0.0, y: 0.0, theta: 0.0}
  segments:
    - {kind: line, speed: 0.5, duration: 8.0}
    - {kind: stop, duration: 6.0}
    - {kind: arc, speed: 0.5, radius: 1.0, duration: 6.0}
    - {kind: turn, rate: 0.5, duration: 3.0}
    - {kind: line, speed: -0.3, duration: 5.0}
"""
SWITCHING = """controller:
  kind: switching
  v_switch: 0.01
  tracking: {kx: 1.0, ky: 4.0, ktheta: 4.0}
  stabilization: {k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}
"""


def scenario(body: str, *, duration: float = 10.0, modes=("sampled",), start=(0, 0, 0), **kw):
    x, y, th = start
    text = (
        f"name: t\nduration: {duration}\ncontrol_rate: 100.0\nmodes: [{', '.join(modes)}]\n"
        f"robot:\n  start: {{x: {x!r}, y: {y!r}, theta: {th!r}}}\n" + body
    )
    return Scenario.from_text(text, "t.yaml")


# --------------------------------------------------------------------------- the laws


def test_laws_take_floats_and_arrays_alike():
    rng = np.random.default_rng(3)
    x, y, th, xr, yr, thr = rng.uniform(-2, 2, (6, 50))
    vk, wk = kanayama(x, y, th, xr, yr, thr, 0.7, 0.2, 1.0, 4.0, 4.0)
    vp, wp = polar(x, y, th, xr, yr, thr, 0.5, 1.5, -0.3, True)
    for i in range(50):
        args = (float(x[i]), float(y[i]), float(th[i]), float(xr[i]), float(yr[i]), float(thr[i]))
        assert kanayama(*args, 0.7, 0.2, 1.0, 4.0, 4.0) == pytest.approx((vk[i], wk[i]), abs=1e-12)
        assert polar(*args, 0.5, 1.5, -0.3, True) == pytest.approx((vp[i], wp[i]), abs=1e-12)


def test_polar_drives_backward_to_a_goal_behind():
    # the goal 1 m straight behind: α = π → reversed, α' = 0, β' = 0: straight back at kρ ρ
    v, w = polar(0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.5, 1.5, -0.3, True)
    assert (v, w) == pytest.approx((-0.5, 0.0), abs=1e-15)
    v, w = polar(0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.5, 1.5, -0.3, False)
    assert v == 0.5 and abs(w) > 1.0  # forward only: it must turn around


def test_stopped_uses_v_switch_for_both_inputs():
    assert stopped(0.005, 0.0, 0.01) and stopped(0.0, 0.009, 0.01)
    assert not stopped(0.02, 0.0, 0.01) and not stopped(0.0, 0.5, 0.01)


# --------------------------------------------------------------------------- science


def test_kanayama_small_error_response_on_a_line():
    """ye is second order: natural frequency vr √ky and damping kθ / (2 √ky), within 5 %,
    measured from the zero crossings and the peaks of a 1 mm lateral response (ideal mode)."""
    vr, ky, ktheta = 0.5, 4.0, 1.2  # ωn = 1 rad/s, ζ = 0.3
    s = scenario(
        f"reference: {{kind: line, start: {{x: 0.0, y: 0.0, theta: 0.0}}, speed: {vr}}}\n"
        f"controller: {{kind: kanayama, kx: 1.0, ky: {ky}, ktheta: {ktheta}}}\n",
        duration=20.0,
        modes=("ideal",),
        start=(0.0, -0.001, 0.0),
    )
    ts = run_scenario(s).results["ideal"].series
    t, ye = ts["t"], ts["yr"] - ts["y"]  # the robot frame's lateral error (θ ≈ θr = 0)
    cross = np.flatnonzero(np.sign(ye[1:]) != np.sign(ye[:-1]))
    tc = t[cross] - ye[cross] * (t[cross + 1] - t[cross]) / (ye[cross + 1] - ye[cross])
    wd = math.pi / np.mean(np.diff(tc[:4]))  # damped frequency from the half periods
    peaks = [
        cross[i] + int(np.argmax(np.abs(ye[cross[i] : cross[i + 1]]))) for i in range(3)
    ]  # one extremum between consecutive crossings
    amp = np.abs(ye[peaks])
    sigma = np.mean(np.log(amp[:-1] / amp[1:])) / (math.pi / wd)  # ζ ωn from the decrement
    wn = math.hypot(wd, sigma)
    assert wn == pytest.approx(vr * math.sqrt(ky), rel=0.05)
    assert sigma / wn == pytest.approx(ktheta / (2 * math.sqrt(ky)), rel=0.05)


@pytest.mark.parametrize("k", range(8))
def test_polar_reaches_a_point_from_eight_headings(k):
    """From (−1, −0.5) with heading kπ/4 (k = 3 … 6: the goal behind, driven backward)."""
    theta = k * math.pi / 4
    s = scenario(
        "reference: {kind: point, start: {x: 0.0, y: 0.0, theta: 0.0}}\n"
        "controller: {kind: polar, k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}\n",
        duration=40.0,
        start=(-1.0, -0.5, theta),
    )
    ts = run_scenario(s).results["sampled"].series
    bearing = math.atan2(0.5, 1.0) - theta
    behind = abs(math.remainder(bearing, 2 * math.pi)) > math.pi / 2
    assert behind == (k in (3, 4, 5, 6))
    assert (ts["v"][0] < 0) == behind  # backward exactly when the goal is behind
    err = math.hypot(ts["x"][-1], ts["y"][-1])
    assert err < 1e-3
    assert abs(math.remainder(ts["theta"][-1], 2 * math.pi)) < 1e-2


@pytest.mark.parametrize("mode", ["ideal", "sampled"])
def test_kanayama_cannot_stabilize_a_point(mode):
    """With vr = 0 the lateral terms vanish: v = kx xe, ω = 0. From 0.5 m beside the goal's
    heading line the robot only slides along its own heading: the error stays 0.5 m."""
    s = scenario(
        "reference: {kind: point, start: {x: 0.0, y: 0.0, theta: 0.0}}\n"
        "controller: {kind: kanayama, kx: 1.0, ky: 4.0, ktheta: 4.0}\n",
        duration=20.0,
        modes=(mode,),
        start=(-1.0, -0.5, 0.0),
    )
    m = run_scenario(s).summary["modes"][mode]
    assert m["status"] == "ok"
    assert m["final_position_error"] == pytest.approx(0.5, abs=1e-6)  # it does not converge
    assert m["final_pose"]["x"] == pytest.approx(0.0, abs=1e-6)  # xe → 0 along its heading


@pytest.mark.parametrize("mode", ["ideal", "sampled", "mujoco"])
def test_switching_switches_at_each_stop_and_start(mode):
    """Stop at 8 s (→ polar), go at 14 s (→ kanayama; the turn in place counts as moving),
    hold from 28 s (→ polar): exactly these three switches, each with its jump in (v, ω)."""
    s = scenario(SEGMENTS + SWITCHING, duration=32.0, modes=(mode,), start=(-0.3, -0.2, 0.3))
    m = run_scenario(s).summary["modes"][mode]
    sw = m["controller_figures"]["switches"]
    assert [e["t"] for e in sw] == pytest.approx([8.0, 14.0, 28.0], abs=1e-9)
    assert [e["to"] for e in sw] == ["polar", "kanayama", "polar"]
    for e in sw:
        assert all(math.isfinite(e[j][c]) for j in ("jump", "command_jump") for c in ("v", "omega"))
    # the jump at the start (14 s) is the reference's speed the new law feeds forward, about
    assert abs(sw[1]["jump"]["v"]) > 0.05


def test_baselines_report_null_universal_figures():
    s = scenario(
        "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"
        "controller: {kind: kanayama}\n",
        duration=6.0,
        modes=("ideal", "sampled"),
        start=(-0.5, -0.5, 0.5),
    )
    summary = run_scenario(s).summary
    assert "K" not in summary["controller"]
    assert summary["controller"] == {"kind": "kanayama", "kx": 1.0, "ky": 4.0, "ktheta": 4.0}
    for m in summary["modes"].values():
        assert m["peaking_onset"] is None and m["max_oscillator_rate"] is None
        assert m["lyapunov"]["initial"] is None and m["lyapunov"]["decay_rate"] is None
        assert "control_spike_onset" in m
        assert m["final_position_error"] < 0.01
        assert m["max_speed"] > 0.5 and m["control_effort"] > 0
        assert m["control_effort_units"] == "m²/s"


def test_one_law_in_every_mode():
    """The digital controller's command is the law's (the same function the ideal mode uses)."""
    s = scenario(
        "reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5, radius: 1.0}\n"
        "controller: {kind: polar}\n",
        duration=1.0,
    )
    ts = run_scenario(s).results["sampled"].series
    c = Polar(PolarParams(k_rho=0.5, k_alpha=1.5, k_beta=-0.3, reverse=True))
    for i in (0, 37, 100):
        ref = ReferenceSample(
            *(float(ts[k][i]) for k in ("xr", "yr", "thetar", "vr", "omegar")), *(0.0,) * 5
        )
        pose = Pose(float(ts["x"][i]), float(ts["y"][i]), float(ts["theta"][i]))
        v, w = c.command(float(ts["t"][i]), pose, ref)
        assert (ts["v"][i], ts["omega"][i]) == (v, w)
        assert ts["u1"][i] == w and ts["u2"][i] == v - w * ts["x3"][i]
    assert s.entry.cls is Polar and s.params == PolarParams()
    assert not hasattr(Kanayama, "continuous_state")  # no introduced state


# --------------------------------------------------------------------------- scenario format

LINE = "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"


@pytest.mark.parametrize(
    ("controller", "problem"),
    [
        ("{kind: kanayama, ky: 0.0}", "ky > 0 required, got ky = 0.0"),
        ("{kind: kanayama, kx: -1.0}", "kx > 0 required, got kx = -1.0"),
        ("{kind: polar, k_beta: 0.3}", "k_beta < 0 required, got k_beta = 0.3"),
        (
            "{kind: polar, k_rho: 2.0, k_alpha: 1.5}",
            "k_alpha − k_rho > 0 required, got k_alpha = 1.5, k_rho = 2.0",
        ),
        (
            "{kind: switching, stabilization: {k_rho: -1.0}}",
            "stabilization: k_rho > 0 required, got k_rho = -1.0",
        ),
    ],
)
def test_baseline_conditions_are_checked(controller, problem):
    with pytest.raises(ScenarioError) as err:
        scenario(LINE + f"controller: {controller}\n")
    kind = controller.split("kind: ")[1].split(",")[0]
    assert str(err.value) == (
        f"t.yaml: controller (line 8, column 13): expected gains meeting the {kind} law's "
        f"conditions (design §7) (or allow_unproven_gains: true), got {problem}"
    )
    s = scenario(LINE + f"controller: {controller}\nallow_unproven_gains: true\n")
    assert s.warnings == (f"unproven gains allowed: {problem}",)


def test_baseline_fields_are_validated():
    with pytest.raises(ScenarioError, match=r"controller.v_switch .*expected greater than 0"):
        scenario(LINE + "controller: {kind: switching, v_switch: 0.0}\n")
    with pytest.raises(ScenarioError, match=r"controller.tracking.k_rho .*unknown key 'k_rho'"):
        scenario(LINE + "controller: {kind: switching, tracking: {k_rho: 1.0}}\n")
    with pytest.raises(ScenarioError, match=r"controller.reverse .*expected true or false"):
        scenario(LINE + "controller: {kind: polar, reverse: 1}\n")
