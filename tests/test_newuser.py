"""What a new user meets, tested from the outside: the commands a newcomer reaches for
(``--version``, ``run --robot/--controller/--set``, ``robots FILE``, ``--quiet``,
``new-controller``, ``layout``). The robot models that break the conventions' physics are in
tests/test_newuser_robots.py; a controller's likely mistakes, figures of laws without an
oscillator rate, a large sweep's heatmap and the names removed in 0.3.0 in
tests/test_newuser_messages.py; the helpers below serve all three.

Each case is recorded in tests/test_faults.py's record (its families below): ``MJCHAIN_FAULT_TABLE=
FILE pytest tests/test_faults.py tests/test_newuser*.py`` writes docs/faults.md's table.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from importlib.metadata import entry_points, version
from pathlib import Path

import pytest
from conftest import PAPER, ROOT
from test_faults import RECORD, Case, _write_table, cli  # noqa: F401 (the table's fixture)

import mjchain
from mjchain.assets import foxglove_layout
from mjchain.cli import main
from mjchain.errors import MjchainError

ROBOTS = "robot models"
COMMANDS = "a new user's commands"
MESSAGES = "controller mistakes"
FIGURES = "figures"
REMOVED = "names removed in 0.3.0"
CIRCLE = PAPER["fig2-circle-kexp"]


def record(family: str, name: str, ok: bool, detail: str = "") -> None:
    """Record a case checked in Python (``ok``: what the test asserts held) and assert it."""
    RECORD.append(Case(family, name, ok, "Traceback" in detail, False))
    assert ok, f"{name}: {detail}"


def raises(family: str, name: str, call, error=MjchainError, match: str = "") -> str:
    """Call ``call``; it must raise ``error`` with a one-line message holding ``match``."""
    try:
        call()
    except error as exc:
        text = str(exc)
        record(family, name, "\n" not in text and match in text, text)
        return text
    except Exception as exc:  # a raw error: a defect
        record(family, name, False, f"Traceback: {type(exc).__name__}: {exc}")
    record(family, name, False, "no error")
    return ""


# --------------------------------------------------------------------------- commands


def test_version(capsys):
    code = main(["--version"])
    out = capsys.readouterr().out
    record(COMMANDS, "--version", code == 0 and out == f"mjchain {version('mjchain')}\n", out)
    assert version("mjchain") == mjchain.__version__ == "0.3.0"


def test_run_with_another_robot_controller_and_fields(tmp_path):
    out = tmp_path / "run"
    args = ["run", CIRCLE, "--mode", "sampled", "--controller", "kanayama", "--set"]
    cli(COMMANDS, "run --controller --set", *args, "duration=2", "--out", out, code=0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"]["kind"] == "kanayama"
    assert summary["modes"]["sampled"]["end_time"] == pytest.approx(2.0, abs=1e-12)
    # the log records the changed scenario: a run of it is the same run
    logged = mjchain.load_run(out).scenario
    assert logged.spec.duration == 2.0 and logged.entry.kind == "kanayama"
    assert logged.sha256 == summary["scenario"]["sha256"]
    again = mjchain.run(logged, "sampled")
    ours = summary["modes"]["sampled"]["final_position_error"]
    assert again.summary["modes"]["sampled"]["final_position_error"] == ours
    # the same through the API, on another robot
    run = mjchain.run(CIRCLE, "mujoco", robot="burger", sets={"duration": 0.5})
    assert run.summary["modes"]["mujoco"]["info"]["model"] == "bundled:burger.xml"
    assert run["mujoco"].t[-1] == pytest.approx(0.5)


def test_an_overridden_run_is_named_apart_and_records_the_robot_as_given(tmp_path, monkeypatch):
    """Its default folder is not the unchanged run's (--force would replace it), the same changes
    give the same name, and a robot file is recorded as the user named it (relative to the
    scenario's folder, where the scenario's mujoco.model is read from), not as an absolute path."""
    from mjchain.overrides import with_overrides
    from mjchain.scenario import load_scenario

    base = tmp_path / "scen" / "base.yaml"
    base.parent.mkdir()
    base.write_text(CIRCLE.read_text())
    (tmp_path / "mine.xml").write_text((ROOT / "models" / "diffdrive.xml").read_text())
    monkeypatch.chdir(tmp_path)
    scen = load_scenario(base)
    changed = with_overrides(scen, robot="mine.xml", sets={"duration": 1.0})
    assert re.fullmatch(re.escape(scen.name) + r"-o[0-9a-f]{8}", changed.name), changed.name
    assert with_overrides(scen, robot="mine.xml", sets={"duration": 1.0}).name == changed.name
    assert with_overrides(scen, sets={"duration": 2.0}).name not in (scen.name, changed.name)
    assert with_overrides(scen, sets={"name": "mine"}).name == "mine"  # a name set is kept
    assert changed.spec.mujoco.model == "../mine.xml" and str(tmp_path) not in changed.text
    assert changed.model_path().resolve() == (tmp_path / "mine.xml").resolve()
    cli(COMMANDS, "run --set: its own folder", "run", base, "--mode", "sampled", "--set",
        "duration=0.5", code=0)  # fmt: skip
    cli(COMMANDS, "run: the unchanged run", "run", base, "--mode", "sampled", code=0)
    runs = sorted(p.name for p in (tmp_path / "results" / "runs").iterdir())
    assert len(runs) == 2 and scen.name in runs, runs


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--set", "controller.k1=abc"],
            "fig2-circle-kexp.yaml: controller.k1: expected a number, got 'abc'",
        ),
        (["--set", "dur=3"], "fig2-circle-kexp.yaml: dur: expected only the format's keys"),
        (["--set", "duration"], "--set: expected KEY=VALUE"),
        (["--set", "reference.kind=spiral"], "reference.kind: expected kind one of"),
        (["--controller", "practcal"], "did you mean 'practical'?"),
        (["--robot", "no-such-robot"], "expected a bundled robot (burger, diffdrive, husky)"),
    ],
)
def test_run_overrides_are_validated_as_a_file_is(args, message, tmp_path):
    r = cli(COMMANDS, f"run {' '.join(args)}", "run", CIRCLE, *args, "--out", tmp_path / "r")
    assert message in r.err and not (tmp_path / "r").exists()


def test_the_api_overrides_raise_the_same_errors():
    raises(
        COMMANDS,
        "mjchain.run(sets={controller.k1: 'abc'})",
        lambda: mjchain.run(CIRCLE, sets={"controller.k1": "abc"}),
        match="controller.k1: expected a number, got 'abc'",
    )
    raises(
        COMMANDS,
        "mjchain.run(sets=5)",
        lambda: mjchain.run(CIRCLE, sets=5),
        match="sets: expected a mapping of dotted field paths to values, got 5",
    )


def test_robots_describes_a_file(tmp_path, capsys):
    mine = tmp_path / "mine.xml"
    mine.write_text((ROOT / "models" / "burger.xml").read_text())
    code = main(["robots", "--json", str(mine)])
    rows = json.loads(capsys.readouterr().out)
    record(COMMANDS, "robots FILE.xml", code == 0 and len(rows) == 1)
    assert rows[0]["name"] == str(mine) and rows[0]["top_speed"] == pytest.approx(0.22)
    assert rows[0]["wheels"] == 2 and rows[0]["mass"] == pytest.approx(1.0)


def test_suite_and_leaderboard_quiet_print_only_what_was_written(tmp_path):
    cells = tmp_path / "cells"
    cells.mkdir()
    for c, block in (("kanayama", "{kind: kanayama}"), ("polar", "{kind: polar}")):
        (cells / f"{c}.yaml").write_text(
            f"name: q-{c}\nduration: 1.0\ncontrol_rate: 100.0\nmodes: [sampled]\n"
            f"leaderboard: {{task: line, controller: {c}}}\n"
            "robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}\n"
            "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"
            f"controller: {block}\n"
        )
    lb = tmp_path / "lb"
    r = cli(COMMANDS, "leaderboard --quiet", "leaderboard", "--scenarios", cells, "--out", lb,
            "--quiet", "--jobs", "1", code=0, sub=True)  # fmt: skip
    lines = r.out.splitlines()
    assert len(lines) == 2 and all(line.startswith("wrote ") for line in lines), r.out
    assert r.err == "" and (lb / "leaderboard.md").is_file()
    su = tmp_path / "su"
    r = cli(COMMANDS, "suite --quiet", "suite", cells, "--out", su, "-q", "--jobs", "1", code=0)
    assert r.out == f"wrote {su}/summary.csv, {su}/summary.md and {su}/runs/\n"


def test_layout_prints_the_installed_foxglove_layout(capsys):
    code = main(["layout"])
    path = Path(capsys.readouterr().out.strip())
    record(COMMANDS, "layout", code == 0 and path == foxglove_layout() and path.is_file())
    assert json.loads(path.read_text()) == json.loads(
        (ROOT / "mjchain" / "foxglove" / "mjchain-layout.json").read_text()
    )


def test_the_licence_pyproject_names_is_there():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and 'THE SOFTWARE IS PROVIDED "AS IS"' in text
    assert 'license = "MIT"' in (ROOT / "pyproject.toml").read_text()


def test_render_without_the_extra_is_one_line_before_any_work(tmp_path, monkeypatch):
    """Without imageio (the `render` extra), an MP4 is refused naming the extra, before the log
    is read: a run folder that does not exist is not even looked at."""
    from mjchain import render

    monkeypatch.setitem(sys.modules, "imageio", None)  # as if not installed
    video = tmp_path / "x.mp4"
    r = cli(COMMANDS, "render -o x.mp4 without the extra", "render", tmp_path / "none", "-o", video)
    assert r.err == (
        "mjchain: error: "
        + render.MSG_EXTRA.format(path=video, fmt="MP4", missing="imageio")
        + "\n"
    )
    assert "pip install 'mjchain[render]'" in r.err and not video.exists()


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    """A package `mjchain new-controller` wrote, pip-installed into a folder of its own
    (``pip install --target``): (its source, the files written, the environment whose
    ``PYTHONPATH`` finds it). Nothing is installed into this environment, so a killed run
    leaves no entry point behind."""
    folder = tmp_path_factory.mktemp("template")
    assert main(["new-controller", "my_law", str(folder)]) == 0
    root = folder / "mjchain-my-law"
    written = sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())
    target = tmp_path_factory.mktemp("site")
    p = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
         str(root)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    path = os.pathsep.join(filter(None, [str(target), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path}
    return root, written, env


def test_new_controller_writes_a_package_that_conforms_and_passes_its_test(package):
    package, written, env = package
    assert written == [
        "README.md",
        "pyproject.toml",
        "src/mjchain_my_law/__init__.py",
        "tests/test_my_law.py",
    ]
    assert 'my_law = "mjchain_my_law:MyLaw"' in (package / "pyproject.toml").read_text()
    assert "my_law" not in {e.name for e in entry_points(group="mjchain.controllers")}
    check = subprocess.run(
        [sys.executable, "-m", "mjchain", "check-controller", "my_law"],
        capture_output=True, text=True, timeout=600, env=env, cwd=package.parent,
    )  # fmt: skip
    last = check.stdout.splitlines()[-1] if check.stdout else ""
    ok = check.returncode == 0 and last.startswith("my_law: conforms to the controller plugin API")
    record(COMMANDS, "new-controller: check-controller", ok, check.stdout + check.stderr)
    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
        capture_output=True, text=True, timeout=600, env=env, cwd=package,
    )  # fmt: skip
    record(COMMANDS, "new-controller: its own test", tests.returncode == 0, tests.stdout)
    assert "2 passed" in tests.stdout


def test_new_controller_refuses_a_bad_name_and_an_existing_folder(tmp_path):
    from mjchain.template import MSG_NAME

    r = cli(COMMANDS, "new-controller Bad-Name", "new-controller", "Bad-Name", tmp_path)
    assert r.err == f"mjchain: error: {MSG_NAME.format(got='Bad-Name')}\n"
    (tmp_path / "mjchain-mine").mkdir()
    (tmp_path / "mjchain-mine" / "keep.txt").write_text("mine")
    r = cli(COMMANDS, "new-controller into an existing folder", "new-controller", "mine", tmp_path)
    assert "exists" in r.err and (tmp_path / "mjchain-mine" / "keep.txt").read_text() == "mine"
    assert list((tmp_path / "mjchain-mine").iterdir()) == [tmp_path / "mjchain-mine" / "keep.txt"]
