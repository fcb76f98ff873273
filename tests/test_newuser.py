"""What a new user meets, tested from the outside: robot models that break the conventions'
physics, the commands a newcomer reaches for (``--version``, ``run --robot/--controller/--set``,
``robots FILE``, ``--quiet``, ``new-controller``, ``layout``), the messages of a controller's
likely mistakes, figures of laws without an oscillator rate, a large sweep's heatmap, and the
names removed in 0.3.0.

Each case is recorded in tests/test_faults.py's record (its families below): ``MJCHAIN_FAULT_TABLE=
FILE pytest tests/test_faults.py tests/test_newuser.py`` writes docs/faults.md's table.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT
from test_faults import RECORD, Case, _write_table, cli  # noqa: F401 (the table's fixture)

import mjchain
from mjchain import conventions as cv
from mjchain.assets import bundled_robots, foxglove_layout
from mjchain.cli import main
from mjchain.errors import MjchainError
from mjchain.robot import DiffDriveRobot, RobotModelError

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


# --------------------------------------------------------------------------- robot models

SRC = (ROOT / "models" / "diffdrive.xml").read_text()


def _sub(old: str, new: str, text: str = SRC) -> str:
    assert old in text, old
    return text.replace(old, new)


HINGE = 'type="hinge" axis="0 1 0"'
LEFT = '<joint name="left_wheel" type="hinge" axis="0 1 0"'
RIGHT = '<joint name="right_wheel" type="hinge" axis="0 1 0"'
GRIP = 'priority="1" condim="3" friction="1 0.005 0.0001"'
# The model variants a newcomer writes by mistake, each with what the static part says. The
# first nine ran with status ok in `run` and `leaderboard --robot` before 0.3.0.
BAD = {
    "wheels along x": (
        _sub(HINGE, 'type="hinge" axis="1 0 0"'),
        cv.MSG_AXIS.format(
            wheels="wheels 'left_wheel', 'right_wheel' have", gear="", got="1, 0, 0"
        ),
    ),
    "wheels reversed": (
        _sub(HINGE, 'type="hinge" axis="0 -1 0"'),
        cv.MSG_AXIS_REVERSED.format(wheels="wheels 'left_wheel', 'right_wheel' are", gear=""),
    ),
    "left wheel reversed": (
        _sub(LEFT, LEFT.replace("0 1 0", "0 -1 0")),
        cv.MSG_AXIS_REVERSED.format(wheels="wheel 'left_wheel' is", gear=""),
    ),
    "right wheel reversed": (
        _sub(RIGHT, RIGHT.replace("0 1 0", "0 -1 0")),
        cv.MSG_AXIS_REVERSED.format(wheels="wheel 'right_wheel' is", gear=""),
    ),
    "a motor's gear reversed": (
        _sub('joint="left_wheel" kv="20"', 'joint="left_wheel" kv="20" gear="-1"'),
        "wheel 'left_wheel' is reversed: a hinge axis (times its motor's negative gear)",
    ),
    "gravity 0": (
        _sub('cone="elliptic"', 'cone="elliptic" gravity="0 0 0"'),
        cv.MSG_GRAVITY.format(got="0 0 0"),
    ),
    "friction 0": (
        _sub(GRIP, GRIP.replace('friction="1 ', 'friction="0 ')),
        cv.MSG_NO_GRIP.format(
            geoms="wheel geoms 'left_wheel_geom', 'right_wheel_geom' have",
            floor="floor",
            why="sliding friction is 0",
        ),
    ),
    "centre of mass 1 m high": (
        _sub('<inertial pos="-0.07 0 0.0125"', '<inertial pos="-0.07 0 0.9025"'),
        "the robot tips over: its centre of mass, 0.9 m above the floor",
    ),
    "no torque": (
        _sub('forcerange="-1.5 1.5"', 'forcerange="-0.001 0.001"'),
        "the motors give 0.001 N·m",
    ),
    "a third actuator": (
        _sub("</actuator>", '  <motor name="extra" joint="left_wheel"/>\n  </actuator>'),
        cv.MSG_ACTUATORS.format(n=3, extra="'extra'"),
    ),
    "no floor": (re.sub(r'<geom name="floor"[^/]*/>', "", SRC), "no floor: no geom"),
    "caster without priority": (
        _sub('condim="1" priority="1" friction="0 0 0"', 'condim="1" friction="0 0 0"'),
        cv.MSG_CASTER_DRAGS.format(geom="caster", floor="floor", mu=1.0),
    ),
}


@pytest.fixture(scope="module")
def bad_robots(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("robots")
    out = {}
    for name, (text, _) in BAD.items():
        out[name] = folder / (re.sub(r"[^a-z0-9]+", "-", name) + ".xml")
        out[name].write_text(text)
    return out


def test_the_bundled_robots_pass_the_static_physics_part():
    for name, path in bundled_robots().items():
        import mujoco

        model = mujoco.MjModel.from_xml_path(str(path))
        assert cv.convention_problems(model) == [], name
        assert cv.physics_problems(model) == [], name


@pytest.mark.parametrize("case", list(BAD))
def test_a_robot_that_breaks_the_physics_part_is_refused_by_every_command(
    case, bad_robots, tmp_path
):
    """check-robot, robots, run (and mjchain.run), leaderboard --robot and sweep refuse it with
    the reason, exit 2, before any run."""
    path, why = bad_robots[case], BAD[case][1]
    with pytest.raises(RobotModelError) as exc:
        DiffDriveRobot(path)
    assert why in str(exc.value)
    for command in (["check-robot", path], ["robots", path]):
        r = cli(ROBOTS, f"{command[0]}: {case}", *command)
        assert why in r.err
    r = cli(ROBOTS, f"run --robot: {case}", "run", CIRCLE, "--robot", path, "--out", tmp_path / "r")
    assert "mujoco.model" in r.err and why in r.err and not (tmp_path / "r").exists()
    raises(
        ROBOTS, f"mjchain.run(robot=): {case}", lambda: mjchain.run(CIRCLE, robot=path), match=why
    )
    out = tmp_path / "lb"
    r = cli(ROBOTS, f"leaderboard --robot: {case}", "leaderboard", "--robot", path, "--out", out)
    assert why in r.err and not out.exists()
    sweep = tmp_path / "s.yaml"
    base = tmp_path / "base.yaml"
    base.write_text(CIRCLE.read_text() + f"mujoco: {{model: '{path}'}}\n")
    sweep.write_text("name: s\nbase: base.yaml\nmodes: [mujoco]\ngrid:\n  seed: [0, 1]\n")
    r = cli(ROBOTS, f"sweep: {case}", "sweep", sweep, "--out", tmp_path / "sw")
    assert why in r.err


def test_check_robot_says_why_an_open_loop_check_failed(tmp_path, capsys):
    """A robot that passes the static part but whose motors saturate in the spin: exit 1, the
    failed checks and one line saying what to change."""
    from mjchain.robots import WHY_TORQUE

    weak = tmp_path / "weak.xml"
    weak.write_text(_sub('forcerange="-1.5 1.5"', 'forcerange="-0.5 0.5"'))
    code = main(["check-robot", str(weak)])
    out = capsys.readouterr().out
    why = WHY_TORQUE.format(motors="left_wheel_motor and right_wheel_motor", limit=0.5)
    record(
        ROBOTS, "check-robot: motors at their limit", code == 1 and f"  why: {why}\n" in out, out
    )
    assert "spin torque" in out and "FAIL" in out


def test_the_robot_docs_name_the_floor_the_caster_priority_and_every_message():
    text = (ROOT / "docs" / "robot.md").read_text()
    assert "| floor | a geom of `<worldbody>`" in text
    assert 'frictionless against the floor: `priority="1"`' in text
    for name in re.findall(r"`(MSG_[A-Z_]+)`", text):
        assert hasattr(cv, name), name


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
    """A package `mjchain new-controller` wrote, pip-installed into this environment (and
    uninstalled after)."""
    folder = tmp_path_factory.mktemp("template")
    assert main(["new-controller", "my_law", str(folder)]) == 0
    root = folder / "mjchain-my-law"
    written = sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())
    p = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", str(root)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    yield root, written
    subprocess.run(
        [sys.executable, "-m", "pip", "uninstall", "-q", "-y", "mjchain-my-law"],
        capture_output=True, timeout=300,
    )  # fmt: skip


def test_new_controller_writes_a_package_that_conforms_and_passes_its_test(package):
    package, written = package
    assert written == [
        "README.md",
        "pyproject.toml",
        "src/mjchain_my_law/__init__.py",
        "tests/test_my_law.py",
    ]
    assert 'my_law = "mjchain_my_law:MyLaw"' in (package / "pyproject.toml").read_text()
    env = {**os.environ, "MPLBACKEND": "Agg"}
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


# --------------------------------------------------------------------------- controller mistakes


class Three:
    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.1, 0.0, ()


class Nothing(Three):
    def command(self, t, pose, ref):
        self.last = 0.1


class Mutate(Three):
    def command(self, t, pose, ref):
        pose.x = 0.0
        return 0.1, 0.0


def _tick(cls) -> None:
    """One control tick of ``cls`` through the adapter and the sampled mode's digital
    controller (the two paths a command takes)."""
    from mjchain.digital import DigitalController
    from mjchain.plugin import Controller, Pose
    from mjchain.references import Line

    ref = Line(0.0, 0.0, 0.0, 0.5)
    instance = cls({}, robot=None, reference=ref, dt=0.01)
    msgs = []
    for call in (
        lambda: Controller(instance).command(0.0, Pose(0.1, 0.2, 0.3), ref.at(0.0)),
        lambda: DigitalController(Controller(instance), ref, 0.01).tick(0, 0.1, 0.2, 0.3),
    ):
        from mjchain.plugin import ControllerFailure

        try:
            call()
        except ControllerFailure as exc:
            msgs.append(str(exc))
    assert len(msgs) == 2 and msgs[0] == msgs[1], msgs
    raise ControllerFailure(msgs[0])


@pytest.mark.parametrize(
    ("cls", "expected"),
    [
        (
            Three,
            "test_newuser:Three.command at t = 0 s: expected (v, omega) (plugin API 1), got 3 "
            "values (0.1, 0.0, ()): a command that returns (v, omega, internals) is written to "
            "plugin API 2; say so in the class: plugin_api = 2",
        ),
        (
            Nothing,
            "test_newuser:Nothing.command at t = 0 s returned None: expected (v, omega) (does "
            "the method end without its return?)",
        ),
        (Mutate, "(the pose and the reference sample are read-only named tuples: make a new "),
    ],
)
def test_a_controllers_likely_mistakes_say_what_to_change(cls, expected):
    from mjchain.plugin import ControllerFailure

    text = raises(MESSAGES, cls.__name__, lambda: _tick(cls), ControllerFailure, match=expected)
    assert text.startswith(f"test_newuser:{cls.__name__}.command")


def test_a_mistyped_kind_names_the_closest_registered_one():
    from mjchain.registry import RegistryError, resolve

    raises(
        MESSAGES,
        "kind k_exponentail",
        lambda: resolve("k_exponentail"),
        RegistryError,
        match="'k_exponentail' is not a registered controller (did you mean 'k_exponential'? ",
    )
    text = raises(MESSAGES, "kind zzz", lambda: resolve("zzz"), RegistryError)
    assert "did you mean" not in text


def test_the_ideal_solver_failure_gives_its_reason(monkeypatch):
    from scipy import integrate

    from mjchain.modes import ideal

    why = "Required step size is less than spacing between numbers."

    class Fails(integrate.DOP853):
        def _step_impl(self):
            return (False, why) if self.t > 0.5 else super()._step_impl()

    monkeypatch.setitem(ideal.SOLVERS, "DOP853", Fails)
    m = mjchain.run(CIRCLE, "ideal", sets={"duration": 2}).summary["modes"]["ideal"]
    t = float(m["message"].split("t = ")[1].split(" s")[0])
    expected = ideal.MSG_SOLVER.format(t=t, method="DOP853", rtol=1e-10, why=why)
    record(MESSAGES, "ideal solver failed", m["status"] == "diverged" and m["message"] == expected)
    assert 0.5 < t < 0.6


def test_the_non_finite_messages_docs_quote_are_the_modes(tmp_path):
    """docs/controllers.md quotes each mode's message of a non-finite command as it runs
    (scenarios/diverging/non-finite.yaml: the law overflows)."""
    docs = " ".join((ROOT / "docs" / "controllers.md").read_text().split())
    run = mjchain.run(ROOT / "scenarios" / "diverging" / "non-finite.yaml", ["sampled", "mujoco"])
    for mode, quoted in (
        ("sampled", "non-finite control at t = "),
        ("mujoco", "non-finite state or command at t = "),
    ):
        m = run.summary["modes"][mode]
        assert m["status"] == "diverged" and m["message"].startswith(quoted), m
        assert f"the {mode} mode `{quoted}… s`" in docs


# --------------------------------------------------------------------------- figures


def test_a_law_without_an_oscillator_rate_draws_no_onset_panel_and_no_footnote():
    from mjchain.plots import plot_run

    without = mjchain.run(CIRCLE, ["sampled"], controller="kanayama", sets={"duration": 3})
    assert np.isnan(without["sampled"].rate).all()
    with_rate = mjchain.run(CIRCLE, ["sampled"], sets={"duration": 3})
    kw = {"title": "t", "settle_time": 1.0, "peak_threshold": 1.0}
    fig = plot_run(without.modes, **kw)
    gids = {a.get_gid() for a in fig.axes}
    notes = [t.get_text() for t in fig.texts if "not drawn" in t.get_text()]  # the footnote
    ok = "d-rate" not in gids and "d-deviation" in gids and not notes
    record(FIGURES, "plot: no rate recorded", ok, f"{gids} {[t.get_text() for t in fig.texts]}")
    assert "no onset" in next(a for a in fig.axes if a.get_gid() == "d-deviation").get_title()
    fig = plot_run(with_rate.modes, **kw)
    assert "d-rate" in {a.get_gid() for a in fig.axes}


def test_the_overlay_reads_n_a_for_a_controller_without_a_rate():
    from mjchain.render import NO_RATE, rate_text

    record(FIGURES, "render overlay: no rate", rate_text(math.nan) == f"rate {NO_RATE}")
    assert NO_RATE == "n/a" and rate_text(0.25) == "rate +0.25 rad/s"


def _grid_sweep(folder: Path, n0: int, n1: int):
    from mjchain.sweepfile import load_sweep

    (folder / "base.yaml").write_text(CIRCLE.read_text())
    k1 = [round(0.1 + 0.01 * i, 3) for i in range(n0)]
    k2 = [round(1.0 + 0.05 * i, 3) for i in range(n1)]
    (folder / "s.yaml").write_text(
        f"name: s\nbase: base.yaml\nmodes: [sampled]\ngrid:\n  controller.k1: {k1}\n"
        f"  controller.k2: {k2}\n"
    )
    sweep = load_sweep(folder / "s.yaml")
    rows = [
        {"run": p.index, "point": p.index, "mode": "sampled", "status": "ok"}
        | {"peaking_onset": 5 + 0.01 * p.index, "final_position_error": 1e-3 * (p.index + 1)}
        for p in sweep.points
    ]
    return sweep, rows


@pytest.mark.parametrize(("n0", "n1"), [(20, 10), (10, 20)])
def test_heatmap_numbers_do_not_overlap_at_20_by_10(tmp_path, n0, n1):
    """Every cell of a 20 × 10 heatmap holds its number, sized to its cell (at least
    `CELL_FONT_MIN` pt) where it fits, and no two numbers overlap; where they would be smaller
    they are dropped."""
    from mjchain.plots_sweep import CELL_FONT_MIN, sweep_figure

    sweep, rows = _grid_sweep(tmp_path, n0, n1)
    fig = sweep_figure(sweep, rows)
    renderer = fig.canvas.get_renderer()
    for gid in ("onset-sampled", "error-sampled"):
        a = next(a for a in fig.axes if a.get_gid() == gid)
        texts = [t for t in a.texts if t.get_gid() == "cell"]
        boxes = [t.get_window_extent(renderer) for t in texts]
        overlaps = sum(
            boxes[i].overlaps(boxes[j]) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
        )
        sizes = {t.get_fontsize() for t in texts}
        ok = overlaps == 0 and (not texts or min(sizes) >= CELL_FONT_MIN)
        record(FIGURES, f"heatmap {n0} × {n1}: {gid}", ok, f"{overlaps} overlaps, {sizes}")
        if gid == "onset-sampled" or n1 == 10:  # the 10 columns hold the errors' numbers too
            assert len(texts) == n0 * n1


def test_cell_font_size_rule():
    from mjchain.plots_sweep import CELL_FILL, CELL_FONT_MAX, CELL_FONT_MIN, cell_font_size

    assert cell_font_size(100.0, 100.0, 2.0) == CELL_FONT_MAX
    assert cell_font_size(20.0, 100.0, 3.0) == pytest.approx(CELL_FILL * 20.0 / 3.0)
    assert cell_font_size(CELL_FONT_MIN * 3.0 / CELL_FILL * 0.99, 100.0, 3.0) is None


# --------------------------------------------------------------------------- removed names


def test_the_removed_names_are_errors(tmp_path):
    for argv in (
        ["compare", "run.mcap"],
        ["leaderboard", "--benchmark", "f.yaml"],
        ["check-controller", "kanayama", "--benchmark", "f.yaml"],
        ["robots-study", "--benchmark", "f.yaml"],
    ):
        cli(REMOVED, " ".join(argv[:2]), *argv)
    old = tmp_path / "old.yaml"
    old.write_text(CIRCLE.read_text() + "benchmark: {task: circle, controller: k_exponential}\n")
    r = cli(REMOVED, "a benchmark: block", "validate", old)
    assert "expected leaderboard: (the block's name since 0.3.0; rename it)" in r.err
    record(REMOVED, "mjchain.RunData", not hasattr(mjchain, "RunData"))


def test_diff_reads_the_committed_older_summaries(tmp_path):
    """A summary made before 0.3.0 (the leaderboard cell under ``benchmark``, as the single-run
    results/leaderboard had them) is read by ``mjchain diff`` as before: a folder agrees with
    itself."""
    import shutil

    from mjchain.diff import diff_folders

    folder = tmp_path / "old"
    run = ROOT / "results" / "paper" / "runs" / "paper-fig2-circle-kexp"
    shutil.copytree(run, folder / "runs" / run.name, ignore=shutil.ignore_patterns("*.mcap"))
    first = folder / "runs" / run.name / "summary.json"
    data = json.loads(first.read_text())
    data["benchmark"] = {"task": "circle", "controller": "k_exponential"}
    first.write_text(json.dumps(data))
    result = diff_folders(folder, folder)
    record(REMOVED, "diff of a 0.2.0 folder", result.agree)
