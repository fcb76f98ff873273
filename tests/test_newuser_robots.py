"""What a new user meets: robot models that break the conventions' physics, refused by every
command with the reason (the families and helpers: tests/test_newuser.py)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import ROOT
from test_faults import _write_table, cli  # noqa: F401 (the table's fixture)
from test_newuser import CIRCLE, ROBOTS, raises, record

import mjchain
from mjchain import conventions as cv
from mjchain.assets import bundled_robots
from mjchain.cli import main
from mjchain.robot import DiffDriveRobot, RobotModelError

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


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [
        ("force_limit", "0.001", BAD["no torque"][1]),
        ("mass", "500", "the top speed 1.76 m/s takes 0.878 m/s² to reach"),
    ],
)
def test_the_physics_part_is_checked_after_the_scenarios_overrides(field, value, why, tmp_path):
    """A scenario's mujoco overrides (here from --set) make the model that runs: one the static
    part refuses as a file is refused as an override, naming the field, before any run."""
    out = tmp_path / "r"
    args = ["run", CIRCLE, "--mode", "mujoco", "--set", f"mujoco.{field}={value}"]
    r = cli(ROBOTS, f"run --set mujoco.{field}={value}", *args, "--out", out)
    assert f"mujoco.{field}" in r.err and why in r.err, r.err
    assert "expected overrides the robot model can take" in r.err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    raises(
        ROBOTS,
        f"mjchain.run(sets=mujoco.{field})",
        lambda: mjchain.run(CIRCLE, "mujoco", sets={f"mujoco.{field}": float(value)}),
        match=why,
    )
