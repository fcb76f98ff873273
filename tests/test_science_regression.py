"""The science of the committed results, rechecked on whatever versions are installed.

The exact numbers of ``results/`` hold only with the locked versions (constraints.txt,
``tests/test_reference_results.py``). What must hold on any supported version of MuJoCo, numpy
and scipy is what the results say:

- which runs of the peaking study peak and which do not, and their onsets within
  `ONSET_TOL` of the committed ones (every sampled and mujoco run of ``scenarios/peaking``; the
  ideal runs, 15 s of solver and independent of MuJoCo, are left out);
- the status up to the onset: a run that peaks is still running at its onset and ends, if
  before its horizon, only by the runaway bound after it (what follows a peak is chaotic: with
  MuJoCo 4.1.0 several line runs end ``diverged`` at other times, and some that diverged run
  to the end); a run that never peaks keeps its status and end time;
- the claims table's verdicts, from a rerun of the paper suite;
- the closed-loop identities (``tests/test_modes.py``, which always runs).

Two figures are not robust to the MuJoCo version and are checked through the claim they
support instead (measured with ``mjchain diff results/peaking <a 4.1.0 rerun>``): the line
without latency peaks at 43.90 s under 4.1.0 against 45.63 s under 4.0.1, and the circle
without the wheel-speed limit peaks at 66.35 s under 4.1.0 (and diverges at 77.5 s) against no
onset under 4.0.1.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import ROOT

from mjchain.runner import run_scenario
from mjchain.scenario import load_scenario
from mjchain.studies.claims import MODES, PAPER_HORIZON, claims_table
from mjchain.suite import run_suite

pytestmark = pytest.mark.slow  # the exact tier reruns committed scenarios

ONSET_TOL = 0.5  # s
TIME_TOL = 0.5  # s, end times of runs that never peak
STUDY = sorted((ROOT / "scenarios" / "peaking").glob("*.yaml"))
COMMITTED = ROOT / "results" / "peaking" / "runs"
# version-sensitive (see the module docstring): checked by the claims they support
SENSITIVE = {("line-no-latency", "mujoco"), ("circle-no-saturation", "mujoco")}


@pytest.fixture(scope="module")
def study():
    """Every sampled and mujoco run of the peaking study, rerun: (summary, results) by name."""
    out = {}
    for path in STUDY:
        s = load_scenario(path)
        run = run_scenario(s, [m for m in s.modes if m != "ideal"])
        out[path.stem] = (run.summary, run.results)
    return out


def _committed(stem: str) -> dict:
    return json.loads((COMMITTED / f"peaking-{stem}" / "summary.json").read_text())


CASES = [
    (p.stem, m)
    for p in STUDY
    for m in load_scenario(p).modes
    if m != "ideal" and (p.stem, m) not in SENSITIVE
]


@pytest.mark.parametrize("stem, mode", CASES)
def test_peaking_onsets_hold(study, stem, mode):
    got = study[stem][0]["modes"][mode]
    ref = _committed(stem)["modes"][mode]
    assert (got["peaking_onset"] is None) == (ref["peaking_onset"] is None), (
        f"{stem} {mode}: onset {got['peaking_onset']} against committed {ref['peaking_onset']}"
    )
    if ref["peaking_onset"] is None:
        assert got["status"] == ref["status"], (stem, mode, got["status"], ref["status"])
        assert got["end_time"] == pytest.approx(ref["end_time"], abs=TIME_TOL)
    else:
        assert got["peaking_onset"] == pytest.approx(ref["peaking_onset"], abs=ONSET_TOL)
        # its status up to the onset: running, ended (if at all) only by the runaway bound
        # after the onset, never by a non-finite state or an instability before or at it
        assert got["status"] in ("ok", "diverged"), (stem, mode, got["status"])
        if got["status"] == "diverged":
            assert "runaway" in got["message"], (stem, mode, got["message"])
            assert got["end_time"] > got["peaking_onset"]


def _onset(study, stem: str) -> float:
    onset = study[stem][0]["modes"]["mujoco"]["peaking_onset"]
    assert onset is not None, stem
    return onset


def test_latency_brings_the_line_onset_forward(study):
    """README: latency matters on the line (about 20 s later without it: 45.6 s against
    23.9 s with MuJoCo 4.0.1, 43.9 s against 23.9 s with 4.1.0), little on the circle."""
    line = _onset(study, "line-no-latency") - _onset(study, "line-full")
    circle = _onset(study, "circle-no-latency") - _onset(study, "circle-full")
    assert line > 15.0 and abs(circle) < 5.0, (line, circle)


def test_without_wheel_limits_the_circle_never_converges(study):
    """README: removing the wheel-speed limit does not help; no onset within the paper's 30 s,
    because the loop never converges: over 30–60 s the position error averages 2.34 m (4.0.1)
    and 2.45 m (4.1.0) and never falls below 0.44 m and 0.24 m. (Later the run is chaotic: no
    onset up to 90 s with 4.0.1, one at 66.35 s with 4.1.0.)"""
    summary, results = study["circle-no-saturation"]
    onset = summary["modes"]["mujoco"]["peaking_onset"]
    assert onset is None or onset > PAPER_HORIZON
    ts = results["mujoco"].series
    window = (ts["t"] >= 30.0) & (ts["t"] <= 60.0)
    error = np.hypot(ts["x"] - ts["xr"], ts["y"] - ts["yr"])[window]
    assert error.mean() > 1.0 and error.min() > 0.1, (error.mean(), error.min())


@pytest.fixture(scope="module")
def rerun_claims(tmp_path_factory, study):
    """The claims table from a rerun of the paper suite and of the peaking study."""
    tmp = tmp_path_factory.mktemp("claims")
    scenarios = [ROOT / "scenarios" / "paper", ROOT / "scenarios" / "validation"]
    result = run_suite(scenarios, tmp / "paper", jobs=2, plot=False, progress=False)
    assert not result.failed
    for stem, (summary, _) in study.items():
        run_dir = tmp / "peaking" / "runs" / f"peaking-{stem}"
        run_dir.mkdir(parents=True)
        (run_dir / "summary.json").write_text(json.dumps(summary))
    return claims_table(tmp / "paper", tmp / "peaking")


def test_the_claims_verdicts_hold(rerun_claims):
    committed = claims_table(ROOT / "results" / "paper", ROOT / "results" / "peaking")
    assert len(rerun_claims) == len(committed)
    for got, ref in zip(rerun_claims, committed, strict=True):
        assert got["claim"] == ref["claim"]
        for mode in MODES:
            assert got[mode][1] == ref[mode][1], (ref["claim"], mode, got[mode][0], ref[mode][0])
