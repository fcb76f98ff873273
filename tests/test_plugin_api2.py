"""Plugin API 2 (docs/controllers.md, "Plugin API 2"), tested from the outside: a small package
written here, pip-installed into a folder of its own the way a user installs a package, its
controllers found by their entry points and used only through what the docs promise
(scenario files, the ``mjchain`` commands, ``mjchain.run``). Its API-1 controller gives the
same doubles as its API-2 twin; deliberately broken API-2 controllers live in a module of the
test's own folder, named by ``package.module:ClassName``."""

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

MODES = ("ideal", "sampled", "mujoco")

PYPROJECT = """\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "chainedlaws"
version = "0.1.0"
requires-python = ">=3.11"
dependencies = ["numpy>=1.26"]

[project.entry-points."mjchain.controllers"]
chained_track = "chainedlaws:ChainedTrack"
seek_api1 = "chainedlaws:Seek"
seek_api2 = "chainedlaws:SeekTriple"

[tool.setuptools.packages.find]
where = ["src"]
"""

PACKAGE = '''\
"""Controllers written to mjchain's plugin API 2 (and one to API 1)."""

import numpy as np


class ChainedTrack:
    """The linear tracking law of the chained form, on API 2's chained_command: stable for
    u1r != 0 (k1, k2, k3 > 0)."""

    plugin_api = 2
    vectorized = True
    records = ("V",)

    def __init__(self, params, *, robot, reference, dt):
        self.k1 = params.get("k1", 1.0)
        self.k2 = params.get("k2", 2.0)
        self.k3 = params.get("k3", 4.0)

    def chained_command(self, t, x1e, x2e, x3e, x1r, x2r, x3r, u1r, u2r):
        u1 = u1r - self.k1 * x1e
        u2 = u2r - self.k2 * x2e - self.k3 * u1r * x3e
        return u1, u2, (0.5 * (x1e * x1e + x2e * x2e + x3e * x3e),)


def _seek(k, pose, ref):
    dx, dy = ref.x - pose.x, ref.y - pose.y
    alpha = np.arctan2(dy, dx) - pose.theta
    alpha = np.arctan2(np.sin(alpha), np.cos(alpha))
    rho = np.hypot(dx, dy)
    return k * rho, 2.0 * alpha, rho


class Seek:
    """Drive at the reference's current point (plugin API 1)."""

    vectorized = True

    def __init__(self, params, *, robot, reference, dt):
        self.k = params.get("k", 0.5)

    def command(self, t, pose, ref):
        v, omega, _ = _seek(self.k, pose, ref)
        return v, omega


class SeekTriple(Seek):
    """The same law on plugin API 2: its command returns what it records."""

    plugin_api = 2
    records = ("V",)

    def command(self, t, pose, ref):
        v, omega, rho = _seek(self.k, pose, ref)
        return v, omega, (0.5 * rho * rho,)
'''

BROKEN = """
import random


class Pair:
    plugin_api = 2

    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.2, 0.1


class Short(Pair):
    records = ("V", "rate")

    def command(self, t, pose, ref):
        return 0.2, 0.1, (1.0,)


class Text(Pair):
    records = ("V",)

    def chained_command(self, t, x1e, x2e, x3e, x1r, x2r, x3r, u1r, u2r):
        return u1r, u2r, ("high",)

    command = None


class Both(Pair):
    def chained_command(self, t, x1e, x2e, x3e, x1r, x2r, x3r, u1r, u2r):
        return u1r, u2r, ()


class Future(Pair):
    plugin_api = 3


class Wandering(Pair):
    records = ("rate",)

    def command(self, t, pose, ref):
        return 0.2, 0.1, (random.random(),)
"""


def _run(*args: str, env_path: list[Path] = (), check: bool = False, code: str | None = None):
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([*map(str, env_path), env.get("PYTHONPATH", "")])
    cmd = [sys.executable, "-c", code, *args] if code else [sys.executable, "-m", "mjchain", *args]
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"{args}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The package ``chainedlaws``, pip-installed into a folder of its own (for
    ``PYTHONPATH``), and the module ``brokenapi2`` beside it."""
    src = tmp_path_factory.mktemp("chainedlaws")
    (src / "pyproject.toml").write_text(PYPROJECT)
    (src / "src" / "chainedlaws").mkdir(parents=True)
    (src / "src" / "chainedlaws" / "__init__.py").write_text(PACKAGE)
    target = tmp_path_factory.mktemp("site")
    p = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
         str(src)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    (target / "brokenapi2.py").write_text(BROKEN)
    return target


def scenario(folder: Path, kind: str, name: str, reference: str = "circle", duration=20.0):
    refs = {
        "circle": "{kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5, radius: 1.0}",
        "point": "{kind: point, start: {x: 1.0, y: 0.5, theta: 0.0}}",
    }
    path = folder / f"{name}.yaml"
    path.write_text(
        f"name: {name}\nduration: {duration}\ncontrol_rate: 100.0\n"
        "robot: {start: {x: -0.5, y: -0.4, theta: 0.3}}\n"
        f"reference: {refs[reference]}\ncontroller: {{kind: '{kind}'}}\n"
    )
    return path


def test_the_package_is_registered_with_its_api(site):
    p = _run("controllers", env_path=[site], check=True)
    for name in ("chained_track", "seek_api1", "seek_api2"):
        assert name in p.stdout and "chainedlaws 0.1.0" in p.stdout, name


def test_a_chained_controller_in_every_mode(site, tmp_path):
    """``chained_command`` gets the chained errors and reference, mjchain maps its ``(u1, u2)``
    to the command: it tracks the circle in every mode, the log's ``u1, u2`` are its own, the
    command their unicycle inputs, and what it records is what it computed from the errors the
    log holds (bit for bit in the sampled mode); what it does not record is NaN."""
    path = scenario(tmp_path, "chained_track", "track")
    _run("run", str(path), "--out", str(tmp_path / "out"), env_path=[site], check=True)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for m in MODES:
        r = summary["modes"][m]
        assert r["status"] == "ok", (m, r.get("message"))
        assert r["final_position_error"] < 0.02, m
    assert summary["comparison"]["sampled_vs_ideal"]["position_max"] < 0.01
    code = textwrap.dedent(
        """\
        import sys, numpy as np, mjchain
        r = mjchain.run(sys.argv[1], modes=["sampled", "ideal"])
        for mode in ("sampled", "ideal"):
            s = r[mode]
            v = 0.5 * (s.x1e * s.x1e + s.x2e * s.x2e + s.x3e * s.x3e)
            exact = mode == "sampled"
            same = np.array_equal if exact else (lambda a, b: np.allclose(a, b, rtol=1e-12))
            assert same(s.V, v), mode
            assert np.array_equal(s.omega, s.u1), mode
            assert np.array_equal(s.v, s.u2 + s.u1 * s.x3), mode
            assert np.isnan(s.rate).all() and np.isnan(s.W).all(), mode
            print(mode, s.n, float(s.V[0]), float(s.V[-1]))
        """
    )
    p = _run(str(path), code=code, env_path=[site], check=True)
    lines = dict((ln.split()[0], ln.split()[1:]) for ln in p.stdout.splitlines())
    assert int(lines["sampled"][0]) == 2001
    assert float(lines["sampled"][1]) > 100 * float(lines["sampled"][2])  # V decays


def test_an_api2_command_gives_its_api1_twins_doubles(site, tmp_path):
    """The same law written to API 1 (``command -> (v, omega)``) and to API 2 (``command ->
    (v, omega, internals)``): the same figures, bit for bit, in the three modes; only the
    API-2 one records V."""
    out = {}
    for kind in ("seek_api1", "seek_api2"):
        path = scenario(tmp_path, kind, kind, reference="point", duration=10.0)
        _run("run", str(path), "--out", str(tmp_path / kind), env_path=[site], check=True)
        out[kind] = json.loads((tmp_path / kind / "summary.json").read_text())
    for m in MODES:
        a, b = out["seek_api1"]["modes"][m], out["seek_api2"]["modes"][m]
        assert a["status"] == b["status"] == "ok", m
        for key in ("final_position_error", "rms_position_error", "control_effort", "max_speed"):
            assert a[key] == b[key], (m, key)
        assert a["final_position_error"] < 0.05, m
        assert a["lyapunov"]["initial"] is None and b["lyapunov"]["initial"] > 0, m


def test_check_controller_checks_the_api2_forms(site):
    for kind, form in (
        ("chained_track", "plugin API 2: chained_command -> (u1, u2, internals); records V"),
        ("seek_api2", "plugin API 2: command -> (v, omega, internals); records V"),
        ("seek_api1", "plugin API 1: command -> (v, omega); records nothing"),
    ):
        p = _run("check-controller", kind, env_path=[site], check=True)
        assert form in p.stdout and "FAIL" not in p.stdout, (kind, p.stdout)
        assert "arrays of 4 agree with floats" in p.stdout, kind
    for cls, why in (
        ("Pair", "Pair.command at t = 0 s: expected (v, omega, internals) (plugin API 2"),
        ("Short", "Short.command returned internals that are not the values of records (V, "
         "rate): 1 values for the 2 names of records"),
        ("Text", "records V: numbers at every tick: V = 'high' at t = 0 s, not a number"),
        ("Both", "expected one of command, chained_command, got both"),
        ("Future", "plugin_api: expected one of 1, 2, got 3"),
        ("Wandering", "deterministic: AssertionError: two instances recorded"),
    ):  # fmt: skip
        p = _run("check-controller", f"brokenapi2:{cls}", env_path=[site])
        assert p.returncode == 1, (cls, p.stdout, p.stderr)
        assert "Traceback" not in p.stderr + p.stdout, cls
        assert "FAIL" in p.stdout and why in p.stdout, (cls, p.stdout)


def test_a_broken_api2_controller_ends_its_runs_with_one_message(site, tmp_path):
    path = scenario(tmp_path, "brokenapi2:Pair", "pair", duration=2.0)
    p = _run("run", str(path), "--out", str(tmp_path / "o"), env_path=[site])
    assert p.returncode == 2 and "'brokenapi2' belongs to no installed distribution" in p.stderr
    assert not (tmp_path / "o").exists()  # refused before anything is written
    p = _run("run", str(path), "--out", str(tmp_path / "o"), "--allow-import", "brokenapi2",
             env_path=[site])  # fmt: skip
    assert "Traceback" not in p.stderr, p.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    for m in MODES:
        r = summary["modes"][m]
        assert r["status"] == "error", m
        assert r["message"] == (
            "brokenapi2:Pair.command at t = 0 s: expected (v, omega, internals) (plugin API 2; "
            "internals: the values of records, () for none), got (0.2, 0.1)"
        ), m


def test_a_sweep_of_a_chained_controller_equals_its_single_runs(site, tmp_path):
    """One vectorized instance over the batch (the errors arrays, the reference floats): the
    sweep's rows equal the single runs' figures."""
    base = scenario(tmp_path, "chained_track", "base", duration=6.0)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("name: s\nbase: base.yaml\nmodes: [sampled, mujoco]\n"
                     "grid:\n  robot.start.x: [-0.5, 0.2]\n")  # fmt: skip
    _run("sweep", str(sweep), "--out", str(tmp_path / "sw"), "--jobs", "1", env_path=[site],
         check=True)  # fmt: skip
    with open(tmp_path / "sw" / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    for i, x in enumerate((-0.5, 0.2)):
        single = tmp_path / f"one{i}.yaml"
        single.write_text(base.read_text().replace("x: -0.5,", f"x: {x},"))
        _run("run", str(single), "--out", str(tmp_path / f"one{i}"), env_path=[site],
             check=True)  # fmt: skip
        summary = json.loads((tmp_path / f"one{i}" / "summary.json").read_text())
        for mode in ("sampled", "mujoco"):
            (row,) = [r for r in rows if int(r["point"]) == i and r["mode"] == mode]
            m = summary["modes"][mode]
            assert row["status"] == m["status"] == "ok"
            for fig in ("final_position_error", "rms_position_error", "control_effort"):
                assert math.isclose(float(row[fig]), m[fig], rel_tol=1e-9), (mode, fig)
