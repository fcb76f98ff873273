"""Peaking reproduced in physics (design §4): K-exponential peaks in mujoco mode, practical not.

Onset = the oscillator rate |k3 z / W| exceeding analysis.rate_threshold (5 rad/s) after the
settle time. Measured (mujoco 4.0.1, 60 s, settle time 10 s, no noise or latency): K-exponential
on the paper's line (fig1) has onset 39.44 s with max |k3 z / W| = 27.8 rad/s, and its controls
spike above |u − ur| = 1 at 40.56 s; V has shrunk to ~5e-6 while z sits at its floor, so the
rate k3 z / V explodes. The practical controller (fig3, W ≥ k4) has no onset and max rate
0.009 rad/s. The ideal mode shows no onset on either (on the line its rate passes 5 rad/s only
at 71 s, results/peaking/onsets.md).
"""

import re

import numpy as np
import pytest
from conftest import PAPER

from mjchain.runner import run_scenario
from mjchain.scenario import Scenario


def _long(name: str) -> Scenario:
    text = re.sub(r"^duration: .*$", "duration: 60.0", PAPER[name].read_text(), flags=re.M)
    text = re.sub(r"settle_time: [0-9.]+", "settle_time: 10.0", text)
    return Scenario.from_text(text, PAPER[name])


@pytest.fixture(scope="module")
def runs():
    return {
        n: run_scenario(_long(n), ["ideal", "mujoco"])
        for n in ("fig1-line-kexp", "fig3-line-practical")
    }


@pytest.mark.slow
def test_k_exponential_peaks_in_mujoco(runs):
    m = runs["fig1-line-kexp"].summary["modes"]["mujoco"]
    assert m["status"] == "ok"
    assert m["peaking_onset"] is not None and 35.0 < m["peaking_onset"] < 45.0
    # the controls spike right after the rate runs away
    assert m["control_spike_onset"] is not None
    assert 0.0 < m["control_spike_onset"] - m["peaking_onset"] < 5.0
    assert m["max_oscillator_rate"] > 10.0
    ts = runs["fig1-line-kexp"].results["mujoco"].series
    # the mechanism: just before the onset V is tiny and the rate climbs by orders of magnitude
    before = (ts.t > m["peaking_onset"] - 5) & (ts.t < m["peaking_onset"])
    assert np.min(ts.V[before]) < 1e-4
    late = (ts.t > 20) & (ts.t < 30)
    assert np.max(np.abs(ts.rate[late])) < 1e-3 < m["max_oscillator_rate"]


def test_practical_does_not_peak_in_mujoco(runs):
    m = runs["fig3-line-practical"].summary["modes"]["mujoco"]
    assert m["status"] == "ok"
    assert m["peaking_onset"] is None
    assert m["max_oscillator_rate"] < 0.1


@pytest.mark.parametrize("name", ["fig1-line-kexp", "fig3-line-practical"])
def test_ideal_mode_shows_no_peaking(runs, name):
    m = runs[name].summary["modes"]["ideal"]
    assert m["status"] == "ok"
    assert m["peaking_onset"] is None
