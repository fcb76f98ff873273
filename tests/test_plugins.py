"""Bring your own controller (plugin API 1, docs/controllers.md), tested from the outside: the
example package examples/regulated-pure-pursuit is pip-installed into the test environment
the way a user installs it, and used only through what the docs promise (scenario files, the
``mjchain`` commands, ``mjchain.run``); deliberately broken controllers live in a module of
the test's own folder, named by ``package.module:ClassName``."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import ROOT

EXAMPLE = ROOT / "examples" / "regulated-pure-pursuit"
ENTRY = "regulated_pure_pursuit"
IMPORT = "mjchain_rpp:RegulatedPurePursuit"
MODES = ("ideal", "sampled", "mujoco")

BROKEN = """
import math
import numpy as np


class Good:
    vectorized = True

    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.5 * (ref.x - pose.x) + 0.0 * pose.y, 0.3 + 0.0 * pose.theta


class NotVectorized(Good):
    vectorized = False

    def command(self, t, pose, ref):
        return 0.5 * math.hypot(ref.x - pose.x, ref.y - pose.y), 0.2 * math.sin(t)


class NonFinite(Good):
    def command(self, t, pose, ref):
        return math.nan, 0.0


class Raises(Good):
    def command(self, t, pose, ref):
        if t > 0.255:
            raise RuntimeError("lost the path")
        return 0.2 + 0.0 * pose.x, 0.0 * pose.x


class Mutates(Good):
    def command(self, t, pose, ref):
        x = pose.x
        if isinstance(x, np.ndarray):
            x += 1.0
        return 0.1 + 0.0 * x, 0.0 * x


class Random(Good):
    def command(self, t, pose, ref):
        return float(np.random.default_rng().random()), 0.0


class WrongShape(Good):
    def command(self, t, pose, ref):
        return np.zeros(3), np.zeros(3)
"""


def _run(*args: str, cwd: Path = ROOT, env_path: Path | None = None, check: bool = False):
    env = dict(os.environ, MPLBACKEND="Agg")
    if env_path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(env_path), env.get("PYTHONPATH", "")])
    cmd = [sys.executable, "-m", "mjchain", *args]
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"{args}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


@pytest.fixture(scope="module")
def installed():
    """The example package, installed as a user installs it (``pip install``)."""
    p = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", str(EXAMPLE)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    return True


@pytest.fixture(scope="module")
def broken(tmp_path_factory) -> Path:
    """A folder holding the module ``brokenctl`` (for ``PYTHONPATH``)."""
    folder = tmp_path_factory.mktemp("plugins")
    (folder / "brokenctl.py").write_text(BROKEN)
    return folder


def scenario(folder: Path, kind: str, extra: str = "", name: str = "p", duration=4.0) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(
        f"name: {name}\nduration: {duration}\ncontrol_rate: 100.0\n"
        "robot: {start: {x: -0.5, y: -0.4, theta: 0.3}}\n"
        "reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5, radius: 1.0}\n"
        f"controller: {{kind: '{kind}'{extra}}}\n"
    )
    return path


def test_by_entry_point_and_by_module_class_in_every_mode(installed, tmp_path):
    """The same law by its entry-point name and by ``module:Class``: the same figures, bit for
    bit, in the three modes; it tracks the circle in each (a few cm)."""
    out = {}
    for label, kind in (("entry", ENTRY), ("import", IMPORT)):
        path = scenario(tmp_path, kind, ", lookahead_time: 0.4", name=label, duration=10.0)
        _run("run", str(path), "--out", str(tmp_path / label), check=True)
        out[label] = json.loads((tmp_path / label / "summary.json").read_text())
    a, b = out["entry"], out["import"]
    assert a["controller"] == {**b["controller"], "kind": ENTRY}
    assert a["controller"]["lookahead_time"] == 0.4 and a["controller"]["min_radius"] == 0.9
    for m in MODES:
        ma, mb = a["modes"][m], b["modes"][m]
        assert ma["status"] == "ok", (m, ma.get("message"))
        for key in ("final_position_error", "rms_position_error", "control_effort", "max_speed"):
            assert ma[key] == mb[key], (m, key)
        assert ma["final_position_error"] < 0.25, m  # (pure pursuit's offset on a circle)
        assert ma["peaking_onset"] is None and ma["lyapunov"]["initial"] is None
    # the kinematic modes agree (the same law on the same kinematics) within 1 cm
    assert a["comparison"]["sampled_vs_ideal"]["position_max"] < 0.01
    # the notebook API and the log: the run's arrays come back
    code = (
        "import mjchain, sys; r = mjchain.run(sys.argv[1], modes=['sampled']); "
        "s = r['sampled']; print(s.n, float(s.v[5]), r.summary['controller']['kind'])"
    )
    p = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "entry.yaml")],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    n, v5, kind = p.stdout.split()
    assert int(n) == 1001 and math.isfinite(float(v5)) and kind == ENTRY
    assert _run("verify", str(tmp_path / "entry")).returncode == 0


@pytest.mark.parametrize(
    ("extra", "text"),
    [
        (
            ", lookahead_time: -1.0",
            "controller (line 6, column 13): expected parameters Params accepts, got "
            "lookahead_time > 0 (got -1.0)",
        ),
        (
            ", lookahead_time: fast",
            "controller.lookahead_time (line 6, column 62): expected a number, got 'fast'",
        ),
        (
            ", gain: 2.0",
            "controller.gain (line 6, column 52): expected a parameter of regulated_pure_pursuit "
            "(lookahead_time, min_lookahead, max_lookahead_time, k_along, min_radius, "
            "approach_distance, "
            "min_approach_speed, speed_fraction, allow_reversing), got unknown key 'gain'",
        ),
    ],
)
def test_bad_parameters_exit_2_with_one_line(installed, tmp_path, extra, text):
    path = scenario(tmp_path, ENTRY, extra)
    p = _run("run", str(path), "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr == f"mjchain: error: {path}: {text}\n"
    assert not (tmp_path / "o").exists()


def test_unknown_kind_and_unimportable_class_exit_2(tmp_path):
    p = _run("validate", str(scenario(tmp_path, "no_such_law")))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "controller.kind (line 6, column 20): expected a registered controller" in p.stderr
    assert "'no_such_law' is not a registered controller (registered: " in p.stderr
    # validating imports nothing: a module of no installed distribution breaks the rule; with
    # --allow-import it validates (its parameters wait for a run) and the run cannot import it
    path = scenario(tmp_path, "nowhere.mod:Law")
    p = _run("validate", str(path))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "package 'nowhere' belongs to no installed distribution" in p.stdout + p.stderr
    p = _run("validate", str(path), "--allow-import", "nowhere")
    assert p.returncode == 0 and "imported, and its parameters checked, only when a run" in p.stdout
    p = _run("run", str(path), "--out", str(tmp_path / "o"), "--allow-import", "nowhere")
    assert p.returncode == 2 and "module 'nowhere.mod' cannot be imported" in p.stderr


def test_check_controller_passes_the_example_and_fails_broken_ones(installed, broken):
    p = _run("check-controller", ENTRY, check=True)
    assert "conforms to the controller plugin API" in p.stdout
    assert "FAIL" not in p.stdout and "arrays of 4 agree with floats" in p.stdout
    assert _run("check-controller", "brokenctl:Good", env_path=broken).returncode == 0
    assert _run("check-controller", "brokenctl:NotVectorized", env_path=broken).returncode == 0
    for cls, why in (
        ("NonFinite", "non-finite (v, omega)"),
        ("Raises", "RuntimeError at t = 0.26 s: lost the path"),
        ("Mutates", "the pose arrays changed during command"),
        ("Random", "two instances gave"),
        ("WrongShape", "expected (v, omega) numbers, got (array([0., 0., 0.]),"),
        ("Missing", "module 'brokenctl' has no 'Missing'"),
    ):
        p = _run("check-controller", f"brokenctl:{cls}", env_path=broken)
        assert p.returncode == 1, (cls, p.stdout, p.stderr)
        assert "Traceback" not in p.stderr + p.stdout, cls
        assert "FAIL" in p.stdout and why in p.stdout, (cls, p.stdout)


def test_a_controller_that_raises_or_returns_nan_ends_its_run_not_the_suite(broken, tmp_path):
    (tmp_path / "s").mkdir()
    for name, kind in (("raises", "brokenctl:Raises"), ("nan", "brokenctl:NonFinite")):
        scenario(tmp_path / "s", kind, name=name)
    scenario(tmp_path / "s", "brokenctl:Good", name="good")
    p = _run("suite", str(tmp_path / "s"), "--out", str(tmp_path / "o"), "--jobs", "1",
             "--no-plots", "--allow-import", "brokenctl", env_path=broken)  # fmt: skip
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    raises = json.loads((tmp_path / "o" / "runs" / "raises" / "summary.json").read_text())
    for m in MODES:
        r = raises["modes"][m]
        assert r["status"] == "error", m
        assert r["message"].startswith("brokenctl:Raises.") and "lost the path" in r["message"]
        assert m == "ideal" or r["end_time"] == 0.25  # the ticks before it are kept
    nan = json.loads((tmp_path / "o" / "runs" / "nan" / "summary.json").read_text())
    assert {m["status"] for m in nan["modes"].values()} == {"diverged"}
    good = json.loads((tmp_path / "o" / "runs" / "good" / "summary.json").read_text())
    assert {m["status"] for m in good["modes"].values()} == {"ok"}


def _sweep(folder: Path, kind: str, grid: str) -> Path:
    base = scenario(folder, kind, name="base", duration=6.0)
    path = folder / "sweep.yaml"
    path.write_text(f"name: s\nbase: {base.name}\nmodes: [sampled, mujoco]\ngrid:\n{grid}")
    return path


@pytest.mark.parametrize(
    ("kind", "grid", "values"),
    [
        (ENTRY, "  controller.lookahead_time: [0.3, 0.6]\n", ("lookahead_time", [0.3, 0.6])),
        ("brokenctl:NotVectorized", "  robot.start.x: [-0.5, 0.2]\n", ("x", [-0.5, 0.2])),
    ],
)
def test_a_sweep_equals_its_single_runs(installed, broken, tmp_path, kind, grid, values):
    """A vectorized plugin (one instance over the batch, its parameter an array) and one that
    is not (one instance per run): the sweep's rows equal the single runs' figures."""
    path = _sweep(tmp_path, kind, grid)
    _run("sweep", str(path), "--out", str(tmp_path / "sw"), "--jobs", "1", "--allow-import",
         "brokenctl", env_path=broken, check=True)  # fmt: skip
    with open(tmp_path / "sw" / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    key, vals = values
    for i, value in enumerate(vals):
        field = "controller" if key == "lookahead_time" else "robot"
        extra = f", {key}: {value}" if field == "controller" else ""
        single = scenario(tmp_path, kind, extra, name=f"one{i}", duration=6.0)
        if field == "robot":
            single.write_text(single.read_text().replace("x: -0.5,", f"x: {value},"))
        _run("run", str(single), "--out", str(tmp_path / f"one{i}"), "--allow-import",
             "brokenctl", env_path=broken, check=True)  # fmt: skip
        summary = json.loads((tmp_path / f"one{i}" / "summary.json").read_text())
        for mode in ("sampled", "mujoco"):
            (row,) = [r for r in rows if int(r["point"]) == i and r["mode"] == mode]
            m = summary["modes"][mode]
            assert row["status"] == m["status"] == "ok"
            for fig in ("final_position_error", "rms_position_error", "control_effort"):
                assert math.isclose(float(row[fig]), m[fig], rel_tol=1e-9), (mode, fig)


def test_leaderboard_controller_ranks_it_on_every_task(installed, tmp_path):
    """``--controller`` adds a column to every task of a leaderboard file (two short tasks,
    two roster controllers here; CI ranks it on the real leaderboard)."""
    board = tmp_path / "board.yaml"
    board.write_text(
        textwrap.dedent(
            """\
            tasks:
              line:
                description: a line
                duration: 3.0
                control_rate: 100.0
                robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}
                reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}
              kidnap:
                description: a kidnap on the line
                duration: 3.0
                control_rate: 100.0
                robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}
                reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}
                disturbances: [{kind: kidnap, at: 1.5, dy: 0.2}]
            controllers:
              kanayama: {controller: {kind: kanayama}}
              practical: {controller: {kind: practical}}
            """
        )
    )
    args = ["leaderboard", "--file", str(board), "--out", str(tmp_path / "lb")]
    args += ["--mode", "sampled", "--jobs", "1", "--controller", ENTRY]
    _run(*args, check=True)
    md = (tmp_path / "lb" / "leaderboard.md").read_text()
    for section in ("### overall", "### line: a line", "### kidnap: a kidnap on the line"):
        table = md.split(section)[1].split("###")[0]
        assert f"| {ENTRY} |" in table and "| kanayama |" in table and "| practical |" in table
    with open(tmp_path / "lb" / "instances.csv", newline="") as f:
        rows = {(r["task"], r["controller"]): r for r in csv.DictReader(f)}
    for task in ("line", "kidnap"):
        r = rows[(task, ENTRY)]
        assert r["status"] == "ok" and float(r["final_position_error"]) < 0.2
        assert 0.0 <= float(r["score"]) <= 1.0
        assert r["peaking_onset"] == ""  # no oscillator rate: no onset
    # a kind already in the roster, or one that is not registered: exit 2, nothing run
    for kind in ("kanayama", "no_such_law"):
        p = _run(*args[:-1], kind, "--force")
        assert p.returncode == 2 and "Traceback" not in p.stderr and "--controller" in p.stderr
