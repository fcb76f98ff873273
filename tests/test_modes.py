"""The ideal and sampled modes: identities along whole runs, convergence, paper results."""

import math

import numpy as np
import pytest
from conftest import PAPER, variant

from mjchain.metrics import compare_series
from mjchain.modes import get_mode
from mjchain.runner import run_scenario

KINEMATIC = ("ideal", "sampled")


@pytest.fixture(scope="module")
def ideal_runs(paper):
    return {k: get_mode("ideal")(s) for k, s in paper.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PAPER))
def test_ideal_identities_along_the_whole_run(name, paper, ideal_runs):
    """Every controller × every reference kind, 30 s, rtol 1e-10 / atol 1e-12:

    - ``V(t) = V(0) e^(−2 k1 t)`` to a relative 1e-6 at every tick;
    - ``e2(t) = e2(0) e^(−k2 t)`` to a relative 1e-6 while ``|e2| ≥ 1e-3 |e2(0)|`` and to an
      absolute 1e-7 |e2(0)| everywhere (below that, e2 is under the solver's atol).
    """
    r, g = ideal_runs[name], paper[name].params
    assert r.status == "ok" and r.end_time == 30.0
    ts = r.series
    assert ts.n == 3001
    v_exact = ts.V[0] * np.exp(-2 * g.k1 * ts.t)
    assert np.max(np.abs(ts.V / v_exact - 1)) < 1e-6
    e2_exact = ts.e2[0] * np.exp(-g.k2 * ts.t)
    big = np.abs(e2_exact) >= 1e-3 * abs(ts.e2[0])
    assert big.sum() > 100
    assert np.max(np.abs(ts.e2[big] / e2_exact[big] - 1)) < 1e-6
    assert np.max(np.abs(ts.e2 - e2_exact)) < 1e-7 * abs(ts.e2[0])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig1-line-kexp", "fig2-circle-kexp"])
def test_sampled_converges_to_ideal_at_least_linearly(name):
    """Max position deviation sampled vs ideal over 10 s, at 100 … 800 Hz, halves per doubling.

    Measured (fig2): 0.155, 0.0767, 0.0382, 0.0190 m: ratio 0.495–0.498; asserted ≤ 0.55.
    """
    errors = []
    for rate in (100, 200, 400, 800):
        s = variant(name, duration=10.0, control_rate=float(rate))
        cmp = compare_series(get_mode("sampled")(s).series, get_mode("ideal")(s).series)
        errors.append(cmp["position_max"])
    ratios = np.array(errors[1:]) / np.array(errors[:-1])
    assert np.all(ratios <= 0.55), (errors, ratios)


def _summary_without_wall(run):
    s = run.summary
    for m in s["modes"].values():
        m.pop("wall_time")
    return s


def test_deterministic():
    s = variant("fig4-circle-practical", duration=5.0)
    a = _summary_without_wall(run_scenario(s, KINEMATIC))
    b = _summary_without_wall(run_scenario(s, KINEMATIC))
    assert a == b


def test_kexp_line_converges_within_5mm(ideal_runs):
    """Paper Fig. 1 setting, ideal: final position error 3.98 mm (asserted < 5 mm)."""
    s = run_scenario(variant("fig1-line-kexp"), ["ideal"]).summary["modes"]["ideal"]
    assert s["final_position_error"] < 5e-3
    assert abs(s["final_heading_error"]) < 1e-6
    assert s["peaking_onset"] is None


def test_practical_circle_has_the_steady_offset(ideal_runs):
    """Practical controller on the circle (Fig. 4), ideal: design §4's frozen z and offset.

    Measured: final position error 0.366 m (> δ = 0.1 m); x3e → z∞ / 2; z nearly frozen in
    the last 5 s (measured 3.8 %, asserted 5 %); no peaking (W ≥ k4 bounds the rate).
    """
    ts = ideal_runs["fig4-circle-practical"].series
    err = math.hypot(ts.x[-1] - ts.xr[-1], ts.y[-1] - ts.yr[-1])
    assert 0.33 < err < 0.40
    assert abs(ts.x3e[-1] - ts.z[-1] / 2) < 0.02 * abs(ts.x3e[-1])  # measured 1.1 %
    late = ts.t >= 25.0
    assert np.ptp(ts.z[late]) < 0.05 * abs(ts.z[-1])  # measured 3.8 %
    assert np.max(np.abs(ts.rate)) <= 1.5 * np.max(np.abs(ts.z)) / 1.4 + 1e-12  # k3 |z| / k4


def test_practical_line_offset_and_v_on_circle():
    """Line practical: offset 0.055 m measured. Circle practical: v does not tend to vr (§4)."""
    run = run_scenario(variant("fig3-line-practical"), ["ideal"])
    assert 0.02 < run.summary["modes"]["ideal"]["final_position_error"] < 0.08
    ts = run_scenario(variant("fig4-circle-practical"), ["ideal"]).results["ideal"].series
    assert abs(ts.v[-1] - ts.vr[-1]) > 0.1


def test_ideal_stalls_within_its_budget():
    """A tiny evaluation budget ends the run 'stalled' with the time reached, quickly."""
    text = PAPER["fig2-circle-kexp"].read_text() + "ideal:\n  max_evaluations: 2000\n"
    from mjchain.scenario import Scenario

    r = get_mode("ideal")(Scenario.from_text(text, "budget.yaml"))
    assert r.status == "stalled"
    assert 0.0 < r.end_time < 30.0
    assert "max_evaluations = 2000" in r.message
    assert r.info["evaluations"] < 2100
    assert r.series.n >= 1 and r.series.t[-1] <= r.end_time


def test_sampled_diverges_cleanly_with_unproven_gains():
    """k1 = −30 (outside the theorems: V̇ = +60 V) overflows: status 'diverged' at 19.19 s."""
    from mjchain.scenario import Scenario

    text = PAPER["fig1-line-kexp"].read_text().replace("k1: 0.2", "k1: -30.0")
    text += "allow_unproven_gains: true\n"
    s = Scenario.from_text(text, "unstable.yaml")
    assert any("k1 > 0" in w for w in s.warnings)
    r = get_mode("sampled")(s)
    assert r.status == "diverged"
    assert 0 < r.end_time < 30.0
    assert "non-finite" in r.message
    assert np.all(np.isfinite(r.series.x[:-1]))
