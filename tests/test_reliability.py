"""Reliability: bad setups exit 2, diverging runs end 'diverged' with a finalized log,
suites survive divergence and SIGINT/SIGTERM (then --resume), and runs are deterministic."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT, exact, signal_when, variant
from mcap.reader import make_reader
from test_scenario import BAD

from mjchain.cli import main
from mjchain.log import LOG_NAME, diff_summaries, read_run
from mjchain.metrics import DIVERGE_FACTOR, mode_metrics
from mjchain.runner import bound_runaway, run_scenario
from mjchain.scenario import MODE_NAMES, Scenario, load_scenario
from mjchain.suite import run_suite

DIVERGING = ROOT / "scenarios" / "diverging"
ROOT_USER = os.geteuid() == 0  # chmod does not stop root


def short(name: str, duration: float = 1.0, **changes) -> str:
    """The text of paper scenario ``name`` with ``duration`` (s) and other top-level fields."""
    text = PAPER[name].read_text()
    for key, value in {"duration": duration, **changes}.items():
        text, n = re.subn(rf"^{key}: .*$", f"{key}: {value}", text, flags=re.M)
        if n == 0:
            text += f"{key}: {value}\n"
    return text


def strict_json(path: Path):
    def refuse(token):
        raise ValueError(f"not strict JSON: {token}")

    return json.loads(path.read_text(), parse_constant=refuse)


def finalized_messages(path: Path) -> list[tuple[str, int, bytes]]:
    """Every message of a finalized MCAP file, read with the official reader (CRCs checked)."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary() is not None, f"{path} is not finalized"
        return [
            (c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)
        ]


def rows(out: Path) -> list[dict[str, str]]:
    with open(out / "summary.csv") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------- bad setups


def _good(tmp_path: Path, name: str = "good") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(short("point-exp").replace("name: paper-point-exp", f"name: {name}"))
    return path


def _dir_without_scenarios(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no scenarios here\n")
    return ["suite", str(tmp_path / "empty"), "--out", str(tmp_path / "out")], [
        "empty",
        "found none",
    ]


def _directory_as_file(tmp_path):
    (tmp_path / "dir.yaml").mkdir()
    return ["run", str(tmp_path / "dir.yaml"), "--out", str(tmp_path / "out")], [
        "dir.yaml",
        "is a directory",
    ]


def _not_utf8(tmp_path):
    (tmp_path / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    return ["run", str(tmp_path / "latin1.yaml"), "--out", str(tmp_path / "out")], [
        "latin1.yaml",
        "expected UTF-8 text",
    ]


def _too_large(tmp_path):
    (tmp_path / "big.yaml").write_text("# " + "x" * (1 << 20) + "\n")
    return ["validate", str(tmp_path / "big.yaml")], ["big.yaml", "expected at most"]


def _unreadable(tmp_path):
    path = _good(tmp_path)
    if ROOT_USER:  # root reads anything: a path through a regular file fails for root too
        return ["run", str(path / "x.yaml"), "--out", str(tmp_path / "out")], ["good.yaml/x.yaml"]
    path.chmod(0)
    return ["run", str(path), "--out", str(tmp_path / "out")], ["good.yaml", "cannot be read"]


def _duplicate_names(tmp_path):
    _good(tmp_path / "a" if (tmp_path / "a").mkdir() is None else tmp_path)
    (tmp_path / "b").mkdir()
    _good(tmp_path / "b")
    return ["suite", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "out")], [
        "b/good.yaml",
        "name",
        "unique in the suite",
        "a/good.yaml",
    ]


def _run_output_exists(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "summary.json").write_text("{}")
    return ["run", str(_good(tmp_path)), "--mode", "sampled", "--out", str(tmp_path / "out")], [
        "out",
        "exists",
        "--force",
    ]


def _suite_output_exists(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "summary.csv").write_text("")
    return ["suite", str(_good(tmp_path)), "--out", str(tmp_path / "out")], [
        "exists",
        "--force",
        "--resume",
    ]


def _run_output_under_a_file(tmp_path):
    (tmp_path / "file.txt").write_text("")
    return [
        "run",
        str(_good(tmp_path)),
        "--mode",
        "sampled",
        "--out",
        str(tmp_path / "file.txt" / "out"),
    ], ["file.txt/out", "cannot be written"]


def _suite_output_under_a_file(tmp_path):
    (tmp_path / "file.txt").write_text("")
    return [
        "suite",
        str(_good(tmp_path)),
        "--mode",
        "sampled",
        "--out",
        str(tmp_path / "file.txt" / "out"),
    ], ["file.txt/out", "cannot be written"]


def _output_read_only(tmp_path):
    if ROOT_USER:
        pytest.skip("chmod does not stop root (the 'under a file' cases cover root)")
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o555)
    return [
        "suite",
        str(_good(tmp_path)),
        "--mode",
        "sampled",
        "--out",
        str(tmp_path / "ro" / "out"),
    ], ["ro/out", "cannot be written"]


# (id, setup(tmp_path) -> (argv, fragments the message must contain)); all exit 2
SETUPS = [
    ("dir-without-scenarios", _dir_without_scenarios),
    ("directory-as-file", _directory_as_file),
    ("not-utf8", _not_utf8),
    ("too-large", _too_large),
    ("unreadable", _unreadable),
    ("duplicate-names", _duplicate_names),
    ("run-output-exists", _run_output_exists),
    ("suite-output-exists", _suite_output_exists),
    ("run-output-under-a-file", _run_output_under_a_file),
    ("suite-output-under-a-file", _suite_output_under_a_file),
    ("output-read-only", _output_read_only),
]


@pytest.mark.parametrize("case_id, setup", SETUPS, ids=[s[0] for s in SETUPS])
def test_bad_setups_exit_2_with_one_message(tmp_path, capsys, case_id, setup):
    argv, fragments = setup(tmp_path)
    before = {p for p in tmp_path.rglob("*")}
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("mjchain: error: ") or err.count("\n") == 1, err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in err, err
    new = {p for p in tmp_path.rglob("*")} - before
    assert not [p for p in new if p.name in ("summary.json", "summary.csv", LOG_NAME)], new


@pytest.mark.parametrize("case_id, text, fragments", BAD, ids=[b[0] for b in BAD])
def test_a_bad_file_stops_a_suite_before_anything_runs(tmp_path, capsys, case_id, text, fragments):
    """`mjchain suite` validates every file first: one bad file is exit 2, nothing written."""
    folder = tmp_path / "scen"
    folder.mkdir()
    _good(folder)
    path = folder / f"{case_id}.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    mode = "mujoco" if case_id.startswith("mujoco-") else "sampled"
    assert main(["suite", str(folder), "--mode", mode, "--out", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err
    for frag in fragments:
        assert frag in err, err
    assert not out.exists()


# --------------------------------------------------------------------------- divergence


@pytest.mark.slow
def test_the_diverging_scenario_diverges_in_every_mode(tmp_path, capsys):
    """k1 < 0 (allowed as unproven): each mode ends 'diverged' early; the run folder is complete."""
    out = tmp_path / "run"
    assert main(["run", str(DIVERGING / "unproven-gains.yaml"), "--out", str(out)]) == 0
    summary = strict_json(out / "summary.json")
    assert summary["warnings"] and "k1" in summary["warnings"][0]
    logged = read_run(out / LOG_NAME)
    assert logged.complete and logged.summary == summary
    for mode in MODE_NAMES:
        m = summary["modes"][mode]
        assert m["status"] == "diverged", (mode, m)
        assert 0 < m["end_time"] < 12.0 and m["message"].startswith("runaway")
        assert f"t = {m['end_time']:g} s" in m["message"]
        # the log holds every tick up to the divergence, and no more
        ts = logged.modes[mode]
        assert ts.n == round(m["end_time"] * 100) + 1 and ts.t[-1] == m["end_time"]
        assert logged.mode_info[mode]["status"] == "diverged"
        err = np.hypot(ts.x - ts.xr, ts.y - ts.yr)
        assert err[-1] > DIVERGE_FACTOR * err[0] >= np.max(err[:-1])
    assert finalized_messages(out / LOG_NAME)
    assert main(["verify", str(out)]) == 0
    assert "matches" in capsys.readouterr().out


@pytest.mark.slow
def test_non_finite_controls_give_null_figures_not_a_lost_run(tmp_path):
    """The digital modes stop on a non-finite command, whose row is logged; the summary keeps
    only finite figures (non-finite ones are null) and is strict JSON (the NaN bug)."""
    out = tmp_path / "run"
    assert main(["run", str(DIVERGING / "non-finite.yaml"), "--out", str(out)]) == 0
    summary = strict_json(out / "summary.json")
    logged = read_run(out / LOG_NAME)
    assert logged.complete
    assert summary["modes"]["ideal"]["status"] == "stalled"
    for mode in ("sampled", "mujoco"):
        m = summary["modes"][mode]
        assert m["status"] == "diverged" and "non-finite" in m["message"], m
        ts = logged.modes[mode]
        last = np.array([ts[c][-1] for c in ("u1", "u2", "v", "omega", "rate", "V")])
        assert not np.all(np.isfinite(last))  # the row that diverged is in the log
        assert np.isfinite(m["max_control_deviation"])
        assert m["max_oscillator_rate"] is None or np.isfinite(m["max_oscillator_rate"])
    assert summary["modes"]["sampled"]["lyapunov"]["final"] is None  # V overflowed
    assert diff_summaries(summary, logged.recompute_summary()) == []


def test_metrics_ignore_non_finite_samples():
    s = variant("point-exp", duration=0.05)
    series = run_scenario(s, ["sampled"]).results["sampled"].series
    data = {c: v.copy() for c, v in series.items()}
    data["u1"][-1], data["V"][-1], data["x"][-1] = np.nan, np.inf, np.nan
    m = mode_metrics(type(series)(data), 0.0, 1.0)
    assert m["final_pose"]["x"] is None and m["final_position_error"] is None
    assert m["lyapunov"]["final"] is None and np.isfinite(m["max_control_deviation"])
    json.dumps(m, allow_nan=False)


RUNAWAY = dict(duration=50.0, mujoco="{latency_ticks: 1}")  # Fig. 1, one tick of latency


@pytest.fixture(scope="module")
def runaway_run():
    return run_scenario(variant("fig1-line-kexp", **RUNAWAY), ["mujoco"]).summary["modes"]


@pytest.mark.slow
def test_a_runaway_after_peaking_is_diverged_not_ok(runaway_run):
    """Fig. 1 (K-exponential), mujoco, one tick of latency: the robot peaks and then runs away
    (45 m off the line by 120 s, measured); the bound max(10 × 1.41 m, 10 m) stops it after
    the onset (46.14 s with the locked MuJoCo 4.0.1, 46.01 s with 4.1.0).
    Without latency the same scenario stays 'ok' (and peaks: tests/test_peaking.py)."""
    m = runaway_run["mujoco"]
    assert m["status"] == "diverged" and "runaway" in m["message"] and "14.14 m" in m["message"]
    assert m["peaking_onset"] is not None and m["peaking_onset"] < m["end_time"] < 50.0
    s = variant("fig1-line-kexp", **RUNAWAY)
    off = Scenario.from_text(
        s.text.replace("peak_threshold: 1.0", "peak_threshold: 1.0\n  diverge_error: null"), s.path
    )
    assert run_scenario(off, ["mujoco"]).summary["modes"]["mujoco"]["status"] == "ok"


@exact
def test_the_runaway_ends_at_its_locked_time(runaway_run):
    assert runaway_run["mujoco"]["end_time"] == pytest.approx(46.14)


def test_bound_runaway_keeps_ordinary_runs():
    s = variant("fig2-circle-kexp", duration=3.0)
    r = run_scenario(s, ["sampled"]).results["sampled"]
    assert bound_runaway(s, r) is r and r.status == "ok"


def test_a_suite_carries_on_after_a_diverging_scenario(tmp_path):
    scen = tmp_path / "scen"
    scen.mkdir()
    (scen / "a-diverging.yaml").write_text((DIVERGING / "unproven-gains.yaml").read_text())
    _good(scen, "z-good")
    result = run_suite(
        [scen], tmp_path / "out", jobs=1, plot=False, progress=False, modes=("sampled",)
    )
    assert not result.failed and not result.interrupted
    assert [(r["scenario"], r["status"]) for r in rows(tmp_path / "out")] == [
        ("diverging-unproven-gains", "diverged"),
        ("z-good", "ok"),
    ]


# --------------------------------------------------------------------------- interruption

LONG = "ideal: {max_evaluations: 100000000}\n"  # 300 s of ideal mode: runs until stopped


def _suite_folder(tmp_path: Path, long: bool) -> Path:
    """a-quick (0.5 s, finishes first), then three runs that take long unless ``long`` is off."""
    scen = tmp_path / "scen"
    scen.mkdir(exist_ok=True)
    (scen / "a-quick.yaml").write_text(
        short("point-exp", 0.5).replace("name: paper-point-exp", "name: a-quick")
    )
    for name in ("b-long", "c-long", "d-long"):
        text = short("fig2-circle-kexp", 300.0 if long else 0.5).replace(
            "name: paper-fig2-circle-kexp", f"name: {name}"
        )
        (scen / f"{name}.yaml").write_text(text + (LONG if long else ""))
    return scen


def _suite_cmd(scen: Path, out: Path, *extra: str, jobs: int = 2) -> list[str]:
    return [
        sys.executable,
        "-m",
        "mjchain",
        "suite",
        str(scen),
        "--out",
        str(out),
        "--jobs",
        str(jobs),
        "--mode",
        "ideal",
        "--no-plots",
        *extra,
    ]


def _assert_complete_run_folders(runs: Path) -> dict[str, dict]:
    """Every run folder has a strict-JSON summary and a finalized log agreeing with it."""
    assert not [p.name for p in runs.iterdir() if p.name.startswith(".")], "temporary left"
    out = {}
    for run_dir in sorted(runs.iterdir()):
        summary = strict_json(run_dir / "summary.json")
        assert finalized_messages(run_dir / LOG_NAME)
        logged = read_run(run_dir / LOG_NAME)
        assert logged.complete and logged.summary == summary
        out[run_dir.name] = summary
    return out


@pytest.mark.parametrize(
    "sig, jobs",
    [(signal.SIGINT, 2), (signal.SIGTERM, 2), (signal.SIGTERM, 1)],
    ids=["SIGINT", "SIGTERM", "SIGTERM-jobs1"],
)
@pytest.mark.slow
def test_an_interrupted_suite_finalizes_and_resumes(sig, jobs, tmp_path):
    """Workers (``jobs=2``) or the suite's own process (``jobs=1``) stop at the signal."""
    scen, out = _suite_folder(tmp_path, long=True), tmp_path / "out"
    proc = subprocess.Popen(
        _suite_cmd(scen, out, jobs=jobs),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    stdout, stderr = signal_when(  # once one run finished, and the next has started
        proc, (out / "runs" / "a-quick" / "summary.json").exists, sig, timeout=60, settle=0.5
    )
    assert proc.returncode == 130, (stdout, stderr)
    assert "interrupted: 3 scenario(s) unfinished" in stderr and "Traceback" not in stderr
    status = {r["scenario"]: r["status"] for r in rows(out)}
    assert status == {
        "a-quick": "ok",
        "b-long": "interrupted",
        "c-long": "interrupted",
        "d-long": "interrupted",
    }
    assert "interrupted" in (out / "summary.md").read_text()
    kept = _assert_complete_run_folders(out / "runs")
    assert kept["a-quick"]["modes"]["ideal"]["status"] == "ok"
    for name in set(kept) - {"a-quick"}:  # the runs that were stopped mid-way
        m = kept[name]["modes"]["ideal"]
        assert m["status"] == "interrupted" and m["end_time"] < 300.0
    assert "b-long" in kept  # it was running when the signal came
    quick = out / "runs" / "a-quick" / "summary.json"
    stamp = quick.stat().st_mtime_ns

    # --resume: the finished run is kept as it is, only the rest runs (shortened, to be quick)
    _suite_folder(tmp_path, long=False)
    again = subprocess.run(
        _suite_cmd(scen, out, "--resume"), cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert again.returncode == 0, again.stderr
    assert "1 complete run(s) kept, 3 to run" in again.stderr
    assert quick.stat().st_mtime_ns == stamp
    assert {r["scenario"]: r["status"] for r in rows(out)} == dict.fromkeys(status, "ok")
    assert set(_assert_complete_run_folders(out / "runs")) == set(status)


def test_resume_reruns_changed_and_incomplete_runs(tmp_path):
    scen, out = _suite_folder(tmp_path, long=False), tmp_path / "out"
    run_suite([scen], out, jobs=1, modes=("sampled",), plot=False, progress=False)
    (out / "runs" / "b-long" / "summary.json").unlink()  # incomplete
    text = (scen / "c-long.yaml").read_text()
    (scen / "c-long.yaml").write_text(
        text.replace("seed: 0", "seed: 3") if "seed:" in text else text + "seed: 3\n"
    )  # changed: another hash
    stamps = {
        p.name: (p / "summary.json").stat().st_mtime_ns
        for p in (out / "runs").iterdir()
        if (p / "summary.json").exists()
    }
    result = run_suite(
        [scen], out, jobs=1, modes=("sampled",), plot=False, progress=False, resume=True
    )
    assert [o.name for o in result.outcomes if o.kept] == ["a-quick", "d-long"]
    after = {p.name: (p / "summary.json").stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert after["a-quick"] == stamps["a-quick"] and after["d-long"] == stamps["d-long"]
    assert after["c-long"] != stamps["c-long"] and "b-long" in after
    assert [r["status"] for r in rows(out)] == ["ok"] * 4
    # other modes than the kept run's: run again
    result = run_suite(
        [scen], out, jobs=1, modes=("ideal",), plot=False, progress=False, resume=True
    )
    assert not [o for o in result.outcomes if o.kept]


# --------------------------------------------------------------------------- determinism


def _determinism_folder(tmp_path: Path) -> Path:
    scen = tmp_path / "scen"
    scen.mkdir()
    noisy = short("fig2-circle-kexp", 1.5, seed=7) + (
        "mujoco: {pose_noise: {position: 0.001, heading: 0.001}, latency_ticks: 1}\n"
    )
    (scen / "circle-noisy.yaml").write_text(noisy)
    (scen / "point.yaml").write_text(short("point-practical", 1.5))
    return scen


@pytest.mark.parametrize("mode", MODE_NAMES)
def test_serial_and_parallel_suites_are_identical(mode, tmp_path):
    """Same scenario and seed: the same summary.json (wall times aside) and the same MCAP
    message payloads, whether the suite runs serially or in two worker processes."""
    scen = _determinism_folder(tmp_path)
    for jobs in (1, 2):
        run_suite(
            [scen], tmp_path / f"j{jobs}", jobs=jobs, modes=(mode,), plot=False, progress=False
        )
    names = sorted(p.name for p in (tmp_path / "j1" / "runs").iterdir())
    assert names == ["paper-fig2-circle-kexp", "paper-point-practical"]
    for name in names:
        a, b = (tmp_path / f"j{j}" / "runs" / name for j in (1, 2))
        sa, sb = strict_json(a / "summary.json"), strict_json(b / "summary.json")
        assert sa["modes"][mode]["status"] == "ok"
        assert diff_summaries(sa, sb) == []
        ma, mb = finalized_messages(a / LOG_NAME), finalized_messages(b / LOG_NAME)
        assert len(ma) > 0 and ma == mb
    ra, rb = rows(tmp_path / "j1"), rows(tmp_path / "j2")
    for r in (*ra, *rb):
        r.pop("wall_time")
    assert ra == rb


def test_the_seed_is_what_makes_noise_differ(tmp_path):
    text = short("fig2-circle-kexp", 0.5) + "mujoco: {pose_noise: {position: 0.001}}\n"
    runs = []
    for seed in (1, 1, 2):
        path = tmp_path / f"s{len(runs)}.yaml"
        path.write_text(text + f"seed: {seed}\n")
        runs.append(run_scenario(load_scenario(path), ["mujoco"]).results["mujoco"].series)
    assert np.array_equal(runs[0].x_meas, runs[1].x_meas)
    assert not np.array_equal(runs[0].x_meas, runs[2].x_meas)


def test_an_ideal_solver_failure_ends_diverged_with_a_finalized_log(tmp_path, monkeypatch):
    """A real solver failure (scipy's ``_step_impl`` reporting that the step size underflowed,
    as it does near a finite-time blow-up) ends the ideal mode ``diverged`` at that time; the
    summary is strict JSON and the finalized log holds every tick up to it."""
    from scipy import integrate

    from mjchain.modes import ideal

    class FailingAfterOneSecond(integrate.DOP853):
        def _step_impl(self):
            if self.t > 1.0:
                return False, "Required step size is less than spacing between numbers."
            return super()._step_impl()

    monkeypatch.setitem(ideal.SOLVERS, "DOP853", FailingAfterOneSecond)
    out = tmp_path / "run"
    assert main(["run", str(PAPER["fig1-line-kexp"]), "--mode", "ideal", "--out", str(out)]) == 0
    summary = strict_json(out / "summary.json")
    m = summary["modes"]["ideal"]
    assert m["status"] == "diverged" and m["message"].startswith("solver failed at t = ")
    assert 1.0 < m["end_time"] < 2.0
    logged = read_run(out / LOG_NAME)
    assert logged.complete and logged.summary == summary
    t = logged.modes["ideal"]["t"]
    assert t[0] == 0.0 and t[-1] <= m["end_time"] and len(t) == int(m["end_time"] * 100) + 1
    assert diff_summaries(summary, logged.recompute_summary()) == []


def test_resume_reruns_runs_of_an_older_summary_format(tmp_path):
    """A run folder made by a version whose figures meant something else is not kept."""
    scen, out = _suite_folder(tmp_path, long=False), tmp_path / "out"
    run_suite([scen], out, jobs=1, modes=("sampled",), plot=False, progress=False)
    path = out / "runs" / "a-quick" / "summary.json"
    old = json.loads(path.read_text())
    del old["format"]  # as written before the format was recorded
    path.write_text(json.dumps(old))
    result = run_suite(
        [scen], out, jobs=1, modes=("sampled",), plot=False, progress=False, resume=True
    )
    assert [o.name for o in result.outcomes if o.kept] == ["b-long", "c-long", "d-long"]
    assert "format" in json.loads(path.read_text())
