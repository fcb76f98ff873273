"""The peaking study and the claims table: their arithmetic and their figures."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from conftest import variant

from mjchain.metrics import control_spike_onset, decay_rate, fit_start, peaking_onset
from mjchain.plots import MECHANISM_PANELS, plot_mechanism
from mjchain.runner import execute, run_scenario
from mjchain.scenario import load_scenario
from mjchain.studies.claims import claims_markdown, claims_table
from mjchain.studies.peaking import ABLATION, REFERENCES, STUDY_DIR, markdown, onset_rows


def test_decay_rate_recovers_an_exponential():
    t = np.linspace(0, 30, 3001)
    assert decay_rate(t, 3.0 * np.exp(-0.4 * t), 5.0, 30.0) == pytest.approx(0.4, rel=1e-12)
    assert decay_rate(t, np.zeros_like(t), 5.0, 30.0) is None


def test_onsets_on_synthetic_series():
    """Peaking onset: first tick at or after the settle time with |rate| strictly above the
    threshold (negative rates count by their size, NaN never); the control spike likewise on
    max(|u1 − u1r|, |u2 − u2r|)."""
    t = np.arange(0.0, 10.0, 1.0)
    rate = np.array([9.0, 0, 0, 5.0, -5.5, np.nan, 7, 0, 0, 0])
    zeros = np.zeros_like(t)
    s = {"t": t, "rate": rate, "u1": zeros, "u1r": zeros, "u2": -rate, "u2r": zeros}
    assert peaking_onset(s, 1.0, 5.0) == 4.0  # 9 at t = 0 is before the settle time; 5 is not > 5
    assert peaking_onset(s, 4.0, 5.0) == 4.0  # t == settle time counts
    assert peaking_onset(s, 5.0, 5.0) == 6.0  # NaN at t = 5 does not
    assert peaking_onset(s, 7.0, 5.0) is None
    assert control_spike_onset(s, 1.0, 5.0) == 4.0
    assert control_spike_onset(s, 1.0, 10.0) is None


def test_fit_starts_after_the_last_saturated_tick():
    t = np.arange(0, 10, 0.5)
    sat = (t < 3.2).astype(np.int8)
    assert fit_start({"t": t, "saturated": sat}, 1.0) == pytest.approx(4.0)
    assert fit_start({"t": t}, 1.0) == 1.0


def test_every_ablation_file_exists_and_runs_its_mode():
    for s in ABLATION:
        for ref in REFERENCES:
            sc = load_scenario(STUDY_DIR / f"{ref}-{s.key}.yaml")
            assert sc.name == f"peaking-{ref}-{s.key}"
            assert s.mode in sc.modes
            assert sc.spec.controller.kind == "k_exponential"
            assert sc.spec.duration == 90.0


def test_onset_table_reads_the_runs(tmp_path):
    runs = tmp_path / "runs"
    for ref in REFERENCES:
        for i, s in enumerate(ABLATION):
            d = runs / f"peaking-{ref}-{s.key}"
            d.mkdir(parents=True, exist_ok=True)
            path = d / "summary.json"
            summary = json.loads(path.read_text()) if path.exists() else {"modes": {}}
            summary["modes"][s.mode] = {
                "status": "ok",
                "end_time": 90.0,
                "peaking_onset": 20.0 + i,
                "final_position_error": 0.01,
                "max_oscillator_rate": 7.0,
                "max_control_deviation": 0.5,
            }
            path.write_text(json.dumps(summary))
    rows = onset_rows(runs)
    assert [r["circle_onset"] for r in rows] == [20.0 + i for i in range(len(ABLATION))]
    md = markdown(rows, 90.0, 10.0, 5.0)
    assert md.count("\n| ") == len(ABLATION) + 2  # header, rule, one row per setting
    assert "**20.00 s**" in md


def test_mechanism_figure_has_its_panels():
    sc = variant("fig2-circle-kexp", duration=4.0)
    run = run_scenario(sc, ["sampled", "mujoco"])
    fig = plot_mechanism(
        run.modes,
        title="t",
        settle_time=1.0,
        rate_threshold=5.0,
        k3=1.5,
    )
    gids = [a.get_gid() for a in fig.axes]
    assert gids == list(MECHANISM_PANELS)
    for a in fig.axes:
        assert a.get_yscale() == "log"
        assert len(a.get_lines()) >= 2  # one per run (V and |z| on the first)


V_CLAIM = "v does not converge to vr on the circle under the practical controller"


def test_claims_from_real_runs(tmp_path):
    """The practical circle keeps v away from vr, the K-exponential one converges (design §4);
    claims need only the summaries (the logs are not committed)."""
    paper = tmp_path / "paper"
    for stem in ("fig4-circle-practical", "fig2-circle-kexp"):
        sc = variant(stem)  # the paper's 30 s: the K-exponential gap has closed by then
        execute(sc, ("sampled",), paper / "runs" / sc.name, force=False)
        (paper / "runs" / sc.name / "run.mcap").unlink()
    rows = {r["claim"]: r for r in claims_table(paper)}
    text, holds = rows[V_CLAIM]["sampled"]
    assert holds, text
    gaps = [float(g) for g in re.findall(r"\\\|v − vr\\\| ([0-9.e-]+) m/s", text)]
    assert len(gaps) == 2 and gaps[0] > 0.1 > 0.01 > gaps[1]  # practical apart, K-exp converged
    assert rows[V_CLAIM]["ideal"] == ("not run", False)
    peak_text, peaked = rows["Severe peaking at about 27 s on the circle"]["sampled"]
    assert not peaked and "peaking study not found" in peak_text
    assert "❌ not run" in claims_markdown(list(rows.values()))


def test_a_diverged_run_never_makes_a_claim_hold(tmp_path):
    """Null figures of a diverged run (non-finite at the end) give ❌, not a crash."""
    run = tmp_path / "paper" / "runs" / "paper-fig4-circle-practical"
    run.mkdir(parents=True)
    m = {
        "status": "diverged",
        "end_time": 3.2,
        "final_position_error": None,
        "final_chained_error": [None, None, None],
        "final_speed_gap": None,
        "peaking_onset": None,
        "max_oscillator_rate": None,
        "lyapunov": {"decay_rate": None, "fit_from": 5.0},
    }
    run.joinpath("summary.json").write_text(
        json.dumps(
            {
                "modes": {"sampled": m},
                "controller": {"k1": 0.2, "delta": 0.1},
                "analysis": {"settle_time": 5.0},
            }
        )
    )
    rows = {r["claim"]: r for r in claims_table(tmp_path / "paper")}
    assert rows[V_CLAIM]["sampled"][1] is False
    assert "(diverged)" in rows[V_CLAIM]["sampled"][0]
    assert all(not r[mode][1] for r in rows.values() for mode in ("ideal", "sampled", "mujoco"))


@pytest.mark.slow
def test_peaking_command_on_a_short_study(tmp_path, capsys):
    """`mjchain peaking --scenarios DIR` runs the folder and writes its table and figure."""
    from mjchain.cli import main

    study = tmp_path / "study"
    study.mkdir()
    for key in ("full", "dynamics"):
        text = (STUDY_DIR / f"circle-{key}.yaml").read_text()
        (study / f"circle-{key}.yaml").write_text(text.replace("duration: 90.0", "duration: 12.0"))
    out = tmp_path / "out"
    assert main(["peaking", "--scenarios", str(study), "--out", str(out), "--jobs", "1"]) == 0
    md = (out / "onsets.md").read_text()
    assert "horizon 12 s" in md
    assert md.count("not run") >= 2 * len(ABLATION) - 4  # only circle full/dynamics rows ran
    png = out / "mechanism.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out


def test_claims_command_needs_a_paper_suite(tmp_path, capsys):
    from mjchain.cli import main

    assert main(["claims", "--paper", str(tmp_path / "none")]) == 2
    assert "no runs/ folder" in capsys.readouterr().err


def test_mechanism_figure_marks_the_onset_in_every_panel():
    t = np.linspace(0.0, 20.0, 2001)
    rate = np.where(t < 12.0, 0.5, 20.0)  # runs away at 12 s
    zeros = np.zeros_like(t)
    ts = {
        "t": t,
        "V": np.exp(-0.4 * t),
        "z": 1e-3 + zeros,
        "rate": rate,
        "u1": rate * 1e-2,
        "u1r": zeros,
        "u2": zeros,
        "u2r": zeros,
        "x": t,
        "xr": t + 0.01,
        "y": zeros,
        "yr": zeros,
    }
    fig = plot_mechanism({"synthetic": ts}, title="t", settle_time=5.0, rate_threshold=5.0, k3=1.5)
    for ax in fig.axes:
        marks = [
            ln
            for ln in ax.get_lines()
            if len(set(np.atleast_1d(ln.get_xdata()))) == 1
            and np.atleast_1d(ln.get_xdata())[0] == pytest.approx(12.0, abs=0.011)
        ]
        assert marks, f"no onset line on {ax.get_gid()}"
    notes = [tx.get_text() for tx in fig.axes[1].texts]
    assert any("onset 12.00 s" in n for n in notes), notes
