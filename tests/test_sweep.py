"""Sweeps: the file's validation, the batched engines against single runs, resume, Dask."""

from __future__ import annotations

import csv
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjchain.batch import batch_key, run_batch
from mjchain.cli import main
from mjchain.runner import run_scenario
from mjchain.summary import FLAT_FIGURES, flat_figures
from mjchain.sweep import load_sweep, run_chunk, run_sweep, scenario_of
from mjchain.wheels import saturate

ROOT = Path(__file__).resolve().parent.parent
CIRCLE_FULL = ROOT / "scenarios" / "peaking" / "circle-full.yaml"


def write_sweep(tmp_path: Path, body: str, duration: float = 20.0, name="s") -> Path:
    """A sweep file in ``tmp_path`` over a copy of the Fig. 2 full setting cut to ``duration``."""
    base = CIRCLE_FULL.read_text().replace("duration: 90.0", f"duration: {duration}")
    (tmp_path / "base.yaml").write_text(base)
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: base.yaml\n{body}")
    return path


# --------------------------------------------------------------------------- the file


def test_bundled_sweeps_load():
    for path in sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml")):
        sweep = load_sweep(path)
        assert sweep.points and sweep.modes


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ("grid:\n  controller.k9: [1.0]\n", ["grid.controller.k9", "scenario schema"]),
        ("grid:\n  robot.start.z: [1.0]\n", ["grid.robot.start.z"]),
        ("grid:\n  name: [a]\n", ["grid.name", "the sweep's own"]),
        (
            "grid:\n  controller.k1: [0.2, 1.5]\n",
            ["grid.controller.k1 = 1.5", "base.yaml", "controller", "k2 > 2 k1"],
        ),
        (
            "grid:\n  control_rate: [100.0, 300.0]\n",
            ["grid.control_rate = 300.0", "control_rate", "physics timestep"],
        ),
        ("grid:\n  controller.k1: ['a']\n", ["grid.controller.k1 = 'a'", "a number"]),
        ("seeds: 0\n", ["seeds", "greater than or equal to 1"]),
        ("seeds: [1, 1]\n", ["seeds", "distinct seeds"]),
        ("modes: [sampled, x]\n", ["modes"]),
        ("bogus: 1\n", ["bogus", "unknown key"]),
        ("grid:\n  seed: [1, 2]\nseeds: 3\n", ["seeds", "not both"]),
    ],
)
def test_bad_sweep_files_exit_2_naming_file_axis_value_and_error(tmp_path, capsys, body, expected):
    path = write_sweep(tmp_path, body)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mjchain: error: {path}")
    for text in expected:
        assert text in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_bad_base_is_exit_2(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nbase: missing.yaml\n")
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "base" in err and "no such file" in err


def test_expansion_is_the_cartesian_product_in_axis_order(tmp_path):
    path = write_sweep(
        tmp_path, "grid:\n  controller.k1: [0.2, 0.3]\n  control_rate: [50.0, 100.0]\nseeds: 3\n"
    )
    sweep = load_sweep(path)
    assert [p.values for p in sweep.points] == [
        {"controller.k1": 0.2, "control_rate": 50.0},
        {"controller.k1": 0.2, "control_rate": 100.0},
        {"controller.k1": 0.3, "control_rate": 50.0},
        {"controller.k1": 0.3, "control_rate": 100.0},
    ]
    assert [(r, p.index, s) for r, p, s in sweep.runs()][:4] == [
        (0, 0, 0),
        (1, 0, 1),
        (2, 0, 2),
        (3, 1, 0),
    ]
    s = scenario_of(sweep, 4)
    assert (s.spec.controller.k1, s.spec.control_rate, s.spec.seed) == (0.2, 100.0, 1)


# --------------------------------------------------------------------------- array helpers


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_saturate_on_arrays_is_saturate_on_floats(wl, wr):
    sl, sr, sat = saturate(np.array([wl, 0.0]), np.array([wr, 0.0]), 20.0)
    assert (sl[0], sr[0], bool(sat[0])) == saturate(wl, wr, 20.0)
    assert (sl[1], sr[1], bool(sat[1])) == (0.0, 0.0, False)


def test_batched_poses_are_the_robots_state():
    from mjchain.robot import DiffDriveRobot

    robot = DiffDriveRobot()
    qpos = []
    for x, y, th in ((0.3, -1.2, 2.9), (-4.0, 0.5, -3.1), (0.0, 0.0, 0.0)):
        robot.reset(x, y, th)
        robot.set_wheel_speeds(3.0, -2.0)
        robot.step(7)
        qpos.append(robot.data.qpos.copy())
        want = robot.state()[:3]
        got = [float(a[-1]) for a in robot.poses(np.array(qpos))]
        assert got == pytest.approx(want, abs=1e-15)


# --------------------------------------------------------------------------- single runs


def _compare(sweep, outcomes, mode, position_tol, until_onset, horizon, onset_tol):
    for run, o in enumerate(outcomes):
        single = run_scenario(scenario_of(sweep, run), (mode,))
        summary = single.summary["modes"][mode]
        series = single.results[mode].series
        assert o["status"] == summary["status"], run
        assert o["end_time"] == pytest.approx(summary["end_time"]), run
        a, b = summary["peaking_onset"], o["peaking_onset"]
        assert (a is None) == (b is None), (run, a, b)
        if a is not None:
            assert abs(a - b) <= onset_tol, (run, a, b)
        tr = o["trace"]
        n = min(len(tr["t"]), series.n)
        end = horizon if not until_onset or a is None else min(a, horizon)
        sel = np.asarray(series["t"][:n]) <= end + 1e-9
        assert sel.sum() > 100
        for c in ("x", "y"):
            d = np.abs(tr[c][:n][sel] - series[c][:n][sel])
            assert d.max() <= position_tol, (run, c, d.max())
        d = np.abs(tr["theta"][:n][sel] - series["theta"][:n][sel])
        assert d.max() <= position_tol, (run, "theta", d.max())
        if mode == "mujoco":
            assert o["saturated_ticks"] == summary["saturated_ticks"] or a is not None


MOTION = ("rms_position_error", "max_speed", "max_turn_rate", "control_effort")


def _same_row(outcome, mode_summary, rel, keys=FLAT_FIGURES):
    """A batched run's figures are its single run's row (`flat_figures`) to ``rel``."""
    want = flat_figures(mode_summary)
    for key in keys:
        a, b = outcome[key], want[key]
        assert (a is None) == (b is None), (key, a, b)
        if a is not None:
            assert a == pytest.approx(b, rel=rel, abs=1e-300), (key, a, b)


def test_sampled_batch_matches_single_runs(tmp_path):
    """Sampled: series within 1e-9 up to the onset, same status, onsets within 0.01 s; the
    gains differ across the batch (k1 = 0.4 peaks within the 20 s, 0.2 does not). A run that
    does not peak has its single run's row (every `flat_figures` column) to 1e-9 relative
    (measured: equal but for the two sums, rms_position_error and control_effort, 6e-16)."""
    path = write_sweep(tmp_path, "modes: [sampled]\ngrid:\n  controller.k1: [0.2, 0.3, 0.4]\n")
    sweep = load_sweep(path)
    runs = [(p.scenario, p.scenario.spec.seed) for p in sweep.points]
    assert len({batch_key(s, "sampled") for s, _ in runs}) == 1  # one batch
    outcomes, _ = run_batch("sampled", runs, trace=True)
    assert any(o["peaking_onset"] is not None for o in outcomes)
    _compare(sweep, outcomes, "sampled", 1e-9, True, 20.0, 0.01)
    for run, o in enumerate(outcomes):  # every figure of the row, the motion ones included
        single = run_scenario(scenario_of(sweep, run), ("sampled",)).summary["modes"]["sampled"]
        if o["peaking_onset"] is None:
            _same_row(o, single, 1e-9)
        else:  # (after the onset the two paths part: chaotic)
            _same_row(o, single, 1e-9, ["lyapunov_initial", "peaking_onset"])


@pytest.mark.parametrize("nthread", [1, 2])
def test_mujoco_batch_matches_single_runs(tmp_path, nthread):
    """MuJoCo (noise, latency, saturation): each run of the batch is its single run bit for
    bit (poses over the 14 s, status, onsets), on one thread and on two lanes; seeds and gains
    differ across the batch."""
    path = write_sweep(
        tmp_path, "modes: [mujoco]\ngrid:\n  controller.k1: [0.2, 0.4]\nseeds: [1, 2]\n", 14.0
    )
    sweep = load_sweep(path)
    runs = [(p.scenario, seed) for _, p, seed in sweep.runs()]
    outcomes, _ = run_batch("mujoco", runs, nthread=nthread, trace=True)
    _compare(sweep, outcomes, "mujoco", 0.0, False, 14.0, 0.0)


def test_robot_parameter_axes_batch_together_and_match_single_runs(tmp_path):
    """Mass, wheel friction, motor gain and torque limit as sweep axes: the runs of every
    robot variant form one batch (each stepping its own model) and each is its single run bit
    for bit (poses over the 12 s, status, onsets); the variants do move the trajectory."""
    path = write_sweep(
        tmp_path,
        "modes: [mujoco]\ngrid:\n  mujoco.mass: [6.0, 14.0]\n  mujoco.friction: [0.7, 1.0]\n"
        "  mujoco.motor_gain: [5.0, 20.0]\n  mujoco.force_limit: [1.0, 1.5]\nseeds: [1]\n",
        12.0,
    )
    sweep = load_sweep(path)
    runs = [(p.scenario, seed) for _, p, seed in sweep.runs()]
    assert len(runs) == 16 and len({batch_key(s, "mujoco") for s, _ in runs}) == 1
    outcomes, _ = run_batch("mujoco", runs, nthread=2, trace=True)
    _compare(sweep, outcomes, "mujoco", 0.0, False, 12.0, 0.0)
    finals = {round(o["final_position_error"], 9) for o in outcomes}
    assert len(finals) >= 8  # (friction moves nothing while no wheel slides)


def test_batch_physics_reads_instability_per_run_and_keeps_the_rest_exact(tmp_path, monkeypatch):
    """`make_physics` from the runs' whole states: a run whose velocity is absurd is flagged
    unstable (MuJoCo's bad-qvel warning) and only it; the runs kept after it go on exactly as
    one MjData each stepped alone would. MuJoCo's warning goes to `collect_warnings`, not to
    its log file in the working folder."""
    import mujoco

    monkeypatch.chdir(tmp_path)

    from mjchain.physics import collect_warnings, make_physics
    from mjchain.robot import DiffDriveRobot

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    robots = [DiffDriveRobot() for _ in range(3)]
    states = []
    for i, r in enumerate(robots):
        r.reset(0.5 * i, -0.2, 0.3 * i)
        s = np.empty(mujoco.mj_stateSize(r.model, spec))
        mujoco.mj_getState(r.model, r.data, s, spec)
        states.append(s)
    states = np.array(states)
    nv0 = 1 + robots[0].model.nq  # the qvel of a state row after time and qpos
    states[1, nv0] = 1e30
    ctrl = np.array([[3.0, -2.0], [1.0, 1.0], [-4.0, 2.5]])
    with collect_warnings() as messages:  # (around the batch's making: it takes the handler)
        phys = make_physics([r.model for r in robots], states, 5, 1)
        phys.step(ctrl)
    assert phys.unstable.tolist() == [False, True, False]
    assert len(messages) == 1 and "QVEL" in messages[0], messages
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    phys.keep(np.array([0, 2]))
    assert phys.unstable.tolist() == [False, False]
    for _ in range(3):
        phys.step(ctrl[[0, 2]])
    for j, i in enumerate((0, 2)):
        r = robots[i]
        r.data.ctrl[:] = ctrl[i]
        mujoco.mj_step(r.model, r.data, 5 * 4)
        assert phys.qpos[j].tolist() == r.data.qpos.tolist()
        assert phys.qvel[j].tolist() == r.data.qvel.tolist()


def test_mujoco_batch_rows_are_single_rows(tmp_path):
    """Every figure of a mujoco row, the motion figures included, is the single run's bit for
    bit: the physics is (`mujoco.batch.Batch`), and the figures are made by the same
    functions on the same per-tick values (`mjchain.metrics.tracking_figures`,
    `motion_figures`, `final_figures`)."""
    path = write_sweep(
        tmp_path, "modes: [mujoco]\ngrid:\n  controller.k1: [0.2, 0.4]\nseeds: [1, 2]\n", 10.0
    )
    sweep = load_sweep(path)
    runs = [(p.scenario, seed) for _, p, seed in sweep.runs()]
    outcomes, _ = run_batch("mujoco", runs)
    for run, o in enumerate(outcomes):
        single = run_scenario(scenario_of(sweep, run), ("mujoco",)).summary["modes"]["mujoco"]
        want = flat_figures(single)
        assert {k: o[k] for k in FLAT_FIGURES} == want, run
    # (the decay fit starts after the last saturated tick: exercised)
    assert any(o["saturated_ticks"] > 0 for o in outcomes)


@pytest.mark.parametrize("mode", ["sampled", "mujoco"])
def test_runs_that_diverge_stop_as_their_single_runs_do(tmp_path, mode):
    """In one batch: runs that stay and runs that run away (position error bound, or none):
    each stops at its single run's tick, with its status (and, sampled, its message), while
    the others go on."""
    path = write_sweep(
        tmp_path,
        f"modes: [{mode}]\ngrid:\n  allow_unproven_gains: [true]\n"
        "  controller.k1: [0.2, -0.5, -60.0]\n  analysis.diverge_error: [10.0, null]\n",
        12.0,
    )
    sweep = load_sweep(path)
    outcomes, _ = run_batch(mode, [(p.scenario, 1) for p in sweep.points], nthread=2)
    statuses = set()
    for run, o in enumerate(outcomes):
        single = run_scenario(scenario_of(sweep, run), (mode,)).summary["modes"][mode]
        assert (o["status"], o["end_time"]) == (single["status"], single["end_time"]), run
        if mode == "sampled":
            assert o["message"] == single.get("message", ""), run
        statuses.add((o["status"], o["message"].split(":")[0]))
    assert ("ok", "") in statuses and ("diverged", "runaway") in statuses


# --------------------------------------------------------------------------- the command


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_sweep_command_writes_rows_json_figure_and_resumes(tmp_path, capsys):
    path = write_sweep(
        tmp_path, "modes: [sampled, mujoco]\ngrid:\n  controller.k1: [0.2, 0.3]\nseeds: 2\n", 6.0
    )
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--jobs", "2"]) == 0
    rows = _rows(out / "runs.csv")
    assert len(rows) == 8
    assert [(r["run"], r["mode"]) for r in rows[:2]] == [("0", "sampled"), ("0", "mujoco")]
    assert {r["controller.k1"] for r in rows} == {"0.2", "0.3"}
    info = __import__("json").loads((out / "sweep.json").read_text())
    assert info["rows"] == 8 and info["counts"]["mujoco"] == {"ok": 4}
    assert info["batch_wall_time"]["sampled"] > 0 and "mujoco" in info["versions"]
    assert (out / "figure.png").stat().st_size > 10_000
    # an existing folder needs --force or --resume
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    # resume: rows lost or interrupted run again, the others are kept as they were
    lines = (out / "runs.csv").read_text().splitlines()
    cut = [lines[0], *lines[1:4], lines[4].replace(",ok,", ",interrupted,")]
    (out / "runs.csv").write_text("\n".join(cut) + "\n")
    assert main(["sweep", str(path), "--out", str(out), "--resume"]) == 0
    info = __import__("json").loads((out / "sweep.json").read_text())
    assert (info["rows_kept"], info["rows_run"]) == (3, 5)
    again = _rows(out / "runs.csv")
    assert [(r["run"], r["mode"], r["status"]) for r in again] == [
        (r["run"], r["mode"], r["status"]) for r in rows
    ]
    for a, b in zip(again, rows, strict=True):
        assert float(a["final_position_error"]) == pytest.approx(
            float(b["final_position_error"]), rel=1e-12
        )


def test_sigint_stops_a_sweep_and_resume_finishes_it(tmp_path):
    path = write_sweep(tmp_path, "modes: [mujoco]\nseeds: 8\n", 30.0)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mjchain", "sweep", str(path), "--out", str(out), "--jobs", "1"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # the sweep is planned: its batch starts
    assert "row(s) to run" in first, first
    time.sleep(1.0)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    rows = _rows(out / "runs.csv")
    assert len(rows) == 8 and {r["status"] for r in rows} == {"interrupted"}
    assert "--resume" in err
    done = subprocess.run([*cmd, "--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert {r["status"] for r in _rows(out / "runs.csv")} == {"ok"}


# --------------------------------------------------------------------------- Dask


def test_dask_local_cluster_gives_the_rows_of_a_local_run(tmp_path):
    pytest.importorskip("dask.distributed")
    path = write_sweep(
        tmp_path,
        "modes: [sampled, mujoco]\ngrid:\n  controller.k1: [0.2, 0.3]\n"
        "  analysis.settle_time: [1.0]\nseeds: 2\n",
        4.0,
    )
    sweep = load_sweep(path)
    local = run_sweep(sweep, tmp_path / "local", jobs=1, progress=False)
    from dask.distributed import LocalCluster

    # --dask ADDRESS: a scheduler that is already running (here a LocalCluster's), then
    # --dask local: the sweep starts its own cluster of --jobs workers
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        remote = run_sweep(
            sweep, tmp_path / "remote", dask=cluster.scheduler_address, progress=False
        )
    own = run_sweep(sweep, tmp_path / "dask", jobs=2, dask="local", progress=False)
    for dask in (remote, own):
        assert dask.info["dask_workers"] == 2
        assert len(dask.rows) == len(local.rows) == 8
        for a, b in zip(local.rows, dask.rows, strict=True):
            for key in ("run", "mode", "status", "seed", "peaking_onset", "saturated_ticks"):
                assert a[key] == b[key]
            for key in ("final_position_error", "lyapunov_final", "max_oscillator_rate"):
                assert a[key] is not None and math.isclose(a[key], b[key], rel_tol=1e-9), key


def test_ideal_runs_go_one_per_worker_process_with_their_single_runs_figures(tmp_path):
    path = write_sweep(
        tmp_path,
        "modes: [ideal]\ngrid:\n  controller.k1: [0.2, 0.3]\n  analysis.settle_time: [1.0]\n",
        3.0,
    )
    sweep = load_sweep(path)
    res = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False)
    assert [r["status"] for r in res.rows] == ["ok", "ok"]
    for run, row in enumerate(res.rows):
        single = run_scenario(scenario_of(sweep, run), ("ideal",)).summary["modes"]["ideal"]
        assert row["final_position_error"] == single["final_position_error"]
        assert row["max_oscillator_rate"] == single["max_oscillator_rate"]


def test_what_no_batched_engine_implements_is_refused_and_goes_as_single_runs(
    tmp_path, monkeypatch
):
    import types

    import mjchain.batch as batch

    path = write_sweep(tmp_path, "modes: [sampled, mujoco]\nseeds: [0, 1]\n", 3.0)
    sweep = load_sweep(path)
    s = sweep.points[0].scenario
    assert batch.not_batched(s, "sampled") is None
    assert batch.not_batched(s, "ideal") == "mode 'ideal'"

    def fake(controller="practical", reference="circle", **extra):
        spec = types.SimpleNamespace(
            controller=types.SimpleNamespace(kind=controller),
            reference=types.SimpleNamespace(kind=reference),
            **extra,
        )
        return types.SimpleNamespace(spec=spec)

    assert batch.not_batched(fake("kanayama"), "sampled") is None  # any controller batches
    # every reference kind and every disturbance batches (tests/test_batch_leaderboard.py)
    assert batch.not_batched(fake(reference="segments"), "mujoco") is None
    assert batch.not_batched(fake(disturbances=[{"at": 1.0}]), "mujoco") is None
    assert batch.not_batched(fake(reference="spline"), "mujoco") == "reference kind 'spline'"

    batched = run_sweep(sweep, tmp_path / "batched", jobs=1, progress=False).rows
    # as if circles had no batched engine: refused by run_batch, routed to single runs
    monkeypatch.setattr(batch, "BATCH_REFERENCES", ("line", "point"))
    with pytest.raises(ValueError, match="reference kind 'circle'"):
        run_batch("sampled", [(s, 0)])
    single = run_sweep(sweep, tmp_path / "single", jobs=2, progress=False).rows
    assert [(r["run"], r["mode"], r["status"]) for r in single] == [
        (r["run"], r["mode"], r["status"]) for r in batched
    ]
    for a, b in zip(batched, single, strict=True):
        # in this process, the routed chunk is its single run exactly
        s_run = scenario_of(sweep, a["run"])
        m = run_scenario(s_run, (a["mode"],)).summary["modes"][a["mode"]]
        (o,), _ = run_chunk(a["mode"], [(sweep.points[0].scenario, a["seed"])])
        assert o["final_position_error"] == m["final_position_error"]
        assert o["saturated_ticks"] == m.get("saturated_ticks")
        # the sweep's rows came from worker processes (as the Dask test: within 1e-9)
        assert b["saturated_ticks"] == a["saturated_ticks"]
        for key in ("final_position_error", "lyapunov_final", "peaking_onset"):
            if a[key] is None:
                assert b[key] is None
            else:
                assert math.isclose(a[key], b[key], rel_tol=1e-9), key
