"""The notebook API: `mjchain.run` and `mjchain.load_run`, and the quickstart example."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, variant

import mjchain
from mjchain.runner import OutputError
from mjchain.yamlsafe import ScenarioError


def _same_arrays(a, b) -> None:
    assert list(a) == list(b)
    for c in a:
        np.testing.assert_array_equal(a[c], b[c], err_msg=c)
        assert a[c].dtype == b[c].dtype, c


def test_run_writes_nothing_without_log_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = mjchain.run(variant("fig2-circle-kexp", duration=2.0), modes=["sampled", "mujoco"])
    assert not list(tmp_path.iterdir())
    assert run.path is None and list(run.modes) == ["sampled", "mujoco"]
    s = run["mujoco"]
    assert s is run.modes["mujoco"]
    assert isinstance(s.x, np.ndarray) and s.n == 201 and s.t[-1] == pytest.approx(2.0)
    assert {"wheel_l", "roll", "rate"} <= set(s) and "wheel_l" not in run["sampled"]
    assert run.summary["scenario"]["name"] == "paper-fig2-circle-kexp"
    assert run.summary["modes"]["mujoco"]["status"] == "ok"
    assert run.summary["modes"]["sampled"]["end_time"] == pytest.approx(2.0)
    assert "mujoco_vs_sampled" in run.summary["comparison"]
    # one type for a run's result: the runner's per-mode results are there too
    assert type(run) is mjchain.RunResult and not hasattr(mjchain, "RunData")  # gone in 0.3.0
    r = run.results["mujoco"]
    assert isinstance(r, mjchain.ModeResult) and r.series is s
    assert (r.status, r.message, r.end_time) == (
        "ok",
        "",
        run.summary["modes"]["mujoco"]["end_time"],
    )
    assert r.info["saturated_ticks"] == run.summary["modes"]["mujoco"]["saturated_ticks"]
    assert not run.interrupted


def test_run_with_log_dir_writes_the_run_folder_and_load_run_reads_it(tmp_path):
    out = tmp_path / "fig2"
    run = mjchain.run(variant("fig2-circle-kexp", duration=2.0), ["mujoco"], log_dir=out)
    assert run.path == out
    assert sorted(p.name for p in out.iterdir()) == ["run.mcap", "summary.json"]
    assert json.loads((out / "summary.json").read_text()) == run.summary
    assert "versions" in run.summary
    for where in (out, out / "run.mcap", str(out)):
        logged = mjchain.load_run(where)
        assert type(logged) is mjchain.RunResult
        assert logged.path == out / "run.mcap"
        assert logged.summary == run.summary
        assert logged.scenario.sha256 == run.scenario.sha256
        _same_arrays(logged["mujoco"], run["mujoco"])  # the log holds the live arrays exactly
        live, back = run.results["mujoco"], logged.results["mujoco"]
        assert (back.status, back.end_time, back.message) == (
            live.status,
            live.end_time,
            live.message,
        )
        assert back.info == json.loads(json.dumps(live.info))
        assert back.wall_time == live.wall_time
    # the log's arrays are those of the same run in memory (deterministic)
    again = mjchain.run(variant("fig2-circle-kexp", duration=2.0), "mujoco")
    _same_arrays(again["mujoco"], run["mujoco"])


def test_run_from_a_scenario_file_in_its_own_modes(tmp_path):
    text = (ROOT / "scenarios/paper/fig2-circle-kexp.yaml").read_text()
    path = tmp_path / "short.yaml"
    path.write_text(text.replace("duration: 30.0", "duration: 1.0"))
    run = mjchain.run(path)
    assert tuple(run.modes) == run.scenario.modes == ("ideal", "sampled", "mujoco")
    assert all(run[m].t[-1] == pytest.approx(1.0) for m in run.modes)
    assert not (tmp_path / "results").exists()


def test_an_existing_log_dir_is_replaced_only_with_force(tmp_path):
    s = variant("fig2-circle-kexp", duration=0.5)
    mjchain.run(s, ["sampled"], log_dir=tmp_path / "r")
    with pytest.raises(OutputError, match="output folder exists"):
        mjchain.run(s, ["ideal"], log_dir=tmp_path / "r")
    mjchain.run(s, ["ideal"], log_dir=tmp_path / "r", force=True)
    assert list(mjchain.load_run(tmp_path / "r").modes) == ["ideal"]


def test_bad_input(tmp_path):
    s = variant("fig2-circle-kexp", duration=0.5)
    with pytest.raises(ValueError) as e:
        mjchain.run(s, modes=["sampled", "physics"])
    assert str(e.value) == (
        "modes: expected one or more of ideal, sampled, mujoco, got ['sampled', 'physics']"
    )
    with pytest.raises(ValueError, match=r"got \[\]"):
        mjchain.run(s, modes=[])
    with pytest.raises(TypeError) as e:
        mjchain.run(3)
    assert str(e.value) == "scenario_or_path: expected a Scenario or a scenario file path, got int"
    with pytest.raises(ScenarioError):
        mjchain.run(tmp_path / "missing.yaml")
    with pytest.raises(Exception, match="no such file") as e:
        mjchain.load_run(tmp_path)  # a folder without run.mcap
    assert e.value.exit_code == 2


def test_import_mjchain_stays_light():
    code = (
        "import sys, mjchain; mjchain.run, mjchain.load_run; "
        "print(sorted(m for m in ('mujoco', 'mcap', 'imageio', 'PIL') if m in sys.modules))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.strip() == "[]"


def test_quickstart_example_runs(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "quickstart.py")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert [line.split()[:2] for line in lines] == [["sampled", "ok"], ["mujoco", "ok"]]
    assert all("3001 ticks to t = 30 s" in line for line in lines)
    assert not list(tmp_path.iterdir())  # it writes nothing
