"""Robots of other classes: the bundled robots' figures, the conventions check of
``mjchain check-robot`` (exit 2 with the exact message), the open-loop validation, a robot named
in a scenario, and the validation circle on every robot in all three modes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mjchain.assets import DEFAULT_MODEL, bundled_robots
from mjchain.cli import main
from mjchain.conventions import (
    MSG_COUPLING,
    MSG_MISSING,
    MSG_MOTOR_JOINT,
    MSG_MOTOR_KIND,
    MSG_ROOT,
    extra_wheels,
)
from mjchain.robot import DiffDriveRobot
from mjchain.robots import spin, validate
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario
from mjchain.yamlsafe import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
CIRCLE = ROOT / "scenarios" / "validation" / "circle-gentle.yaml"
ROBOTS = tuple(bundled_robots())


def _cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_robots_json_lists_the_three_classes_with_their_public_figures(capsys):
    code, out, _ = _cli(capsys, "robots", "--json")
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    assert set(rows) >= {"diffdrive", "burger", "husky"}
    b, h, p = rows["burger"], rows["husky"], rows["diffdrive"]
    # TurtleBot3 Burger: 0.033 m wheels, 0.160 m separation, 0.22 m/s, about 1 kg, a caster
    assert (b["wheel_radius"], b["track_width"]) == (0.033, 0.16)
    assert b["top_speed"] == pytest.approx(0.22, rel=1e-6)
    assert b["mass"] == pytest.approx(1.0) and (b["drive"], b["wheels"]) == ("differential", 2)
    # Husky: 4-wheel skid-steer, >= 35 kg, ~0.33 m wheels, ~0.55 m track, 1.0 m/s
    assert (h["drive"], h["wheels"]) == ("skid-steer", 4) and h["mass"] >= 35.0
    assert h["wheel_radius"] * 2 == pytest.approx(0.33, abs=0.005)
    assert h["track_width"] == pytest.approx(0.555) and h["top_speed"] == pytest.approx(1.0, 1e-4)
    # the top turn rate as commanded (kinematic), the spin at half of it as measured
    assert h["top_turn_rate"] == pytest.approx(2 * 1.0 / 0.555, rel=1e-4)
    assert h["spin_rate_commanded"] == pytest.approx(h["top_turn_rate"] / 2)
    assert h["spin_rate_measured"] / h["spin_rate_commanded"] == pytest.approx(0.5234, abs=5e-4)
    assert h["effective_track"] == pytest.approx(1.0603, rel=2e-3)
    # the Pioneer class is the default and unchanged
    assert p["default"] and (p["mass"], p["wheel_radius"], p["track_width"]) == (9.0, 0.0975, 0.33)
    assert all(r["follows"] for r in rows.values())


def test_the_docs_show_what_mjchain_robots_prints(capsys):
    """docs/robots.md quotes the table verbatim: the commanded (kinematic) top turn rate marked
    as such, the measured spin and effective track beside it, the Burger's 0.22 m/s."""
    code, out, _ = _cli(capsys, "robots")
    assert code == 0
    docs = (ROOT / "docs" / "robots.md").read_text()
    assert f"$ mjchain robots\n{out}```" in docs
    husky = next(line for line in out.splitlines() if line.startswith("husky"))
    assert "3.6rad/s" in husky and "1.8 → 0.943rad/s" in husky and "1.06m" in husky
    assert "† commanded (kinematic" in out and "0.22m/s" in out


@pytest.mark.parametrize("name", ROBOTS)
def test_check_robot_passes_every_bundled_robot(capsys, name):
    code, out, err = _cli(capsys, "check-robot", name)
    assert code == 0, err
    assert f"{bundled_robots()[name]}: conforms" in out
    tests = ("straight-line drift", "forward speed", "spin rate", "spin torque")
    for test in (*tests, "spin wheel contact", "effective track"):
        assert test in out


# The open-loop figures of every bundled robot, measured first (mujoco 4.0.1): forward-speed
# error at 0.5 and 0.9 of the top speed, spin-rate error at half the commanded top turn rate,
# effective track over the geometric one. The differential robots' small wheels sink into the
# soft floor (0.1-0.4 %); the Husky's compliant tyres by 2.9 mm (a 0.87 % shorter rolling
# radius), and it reaches 0.52 of the commanded spin rate (turning needs lateral skid).
FIGURES = {
    "diffdrive": (-0.00154, -0.00148, 1.00148),
    "burger": (-0.00421, -0.00418, 1.00420),
    "husky": (-0.00868, -0.47660, 1.91037),
}
SPEED_ABS = 5e-4  # the speed and spin-rate errors: ±0.05 percentage points
TRACK_REL = 2e-3  # the effective-track ratio: ±0.2 %


@pytest.mark.parametrize("name", ROBOTS)
def test_validation_figures_per_robot(name):
    """Each check's measured value against the figures above, with the stated tolerances; no
    drift (< 1 nm over metres), every wheel on the floor throughout the spin, no motor at its
    torque limit."""
    speed, spin_err, ratio = FIGURES[name]
    robot = DiffDriveRobot(bundled_robots()[name])
    g = robot.geometry
    top = g.wheel_speed_limit * g.wheel_radius
    checks = validate(robot)
    assert all(c.ok is not False for c in checks), [c for c in checks if c.ok is False]
    by_test = {}
    for c in checks:
        by_test.setdefault(c.test, []).append(c.value)
    assert by_test["straight-line drift"][0] < 1e-9
    for frac, measured in zip((0.5, 0.9), by_test["forward speed"], strict=True):
        assert measured / (frac * top) - 1.0 == pytest.approx(speed, abs=SPEED_ABS)
    (rate,) = by_test["spin rate"]
    assert rate / (top / g.track_width) - 1.0 == pytest.approx(spin_err, abs=SPEED_ABS)
    (track,) = by_test["effective track"]
    assert track / g.track_width == pytest.approx(ratio, rel=TRACK_REL)
    assert by_test["spin wheel contact"] == [float(len(robot.wheels))]
    assert by_test["spin torque"][0] < g.torque_limit


# The Husky's spin over the friction range of `mujoco.friction` (measured first): effective
# track over the geometric one, against Coulomb friction's b (1 + (L/b)^2) = 1.85 b for four
# point contacts; the torque per side it takes, against Coulomb's 2 mu N r L / sqrt(L^2 + b^2).
HUSKY_SPIN = [(0.5, 1.8968), (0.7, 1.9104), (0.85, 1.9210), (1.0, 1.9317)]


@pytest.mark.parametrize("mu, ratio", HUSKY_SPIN)
def test_the_husky_spins_on_four_wheels_below_its_torque_limit_over_the_friction_range(mu, ratio):
    robot = DiffDriveRobot(bundled_robots()["husky"], friction=mu)
    s = spin(robot)
    g = robot.geometry
    assert s.stable and s.wheels_min == 4 and s.at_limit == 0.0
    assert s.effective_track / g.track_width == pytest.approx(ratio, rel=TRACK_REL)
    L = 2 * float(robot.model.body("left_wheel").pos[0])  # wheelbase, m
    b = g.track_width
    assert 1.0 < s.effective_track / (b * (1 + (L / b) ** 2)) < 1.05  # Coulomb: 1.85 b
    normal = robot.mass * 9.81 / 4  # N per wheel
    coulomb = 2 * mu * normal * g.wheel_radius * L / (L**2 + b**2) ** 0.5
    assert s.peak_torque == pytest.approx(coulomb, rel=0.02)
    assert s.peak_torque < g.torque_limit


# --------------------------------------------------------------------------- broken models


def _broken(tmp_path, old: str, new: str, source: Path = DEFAULT_MODEL) -> Path:
    text = source.read_text()
    assert old in text
    path = tmp_path / "broken.xml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    "old, new, message",
    [
        (  # a missing wheel joint (its motor then drives a joint of another name)
            '<joint name="left_wheel" type="hinge"',
            '<joint name="lw" type="hinge"',
            MSG_MISSING.format(what="joint", name="left_wheel")
            + "; "
            + MSG_MOTOR_JOINT.format(name="left_wheel_motor", joint="left_wheel"),
        ),
        (  # a torque motor instead of a velocity servo
            '<velocity name="right_wheel_motor" joint="right_wheel" kv="20"',
            '<motor name="right_wheel_motor" joint="right_wheel"',
            MSG_MOTOR_KIND.format(name="right_wheel_motor"),
        ),
        (  # no free joint at all
            '<freejoint name="root"/>',
            "",
            MSG_MISSING.format(what="joint", name="root"),
        ),
        (  # a root that is not free
            '<freejoint name="root"/>',
            '<joint name="root" type="slide" axis="1 0 0"/>',
            MSG_ROOT,
        ),
    ],
)
def test_check_robot_refuses_a_broken_model_with_exit_2_and_the_exact_message(
    tmp_path, capsys, old, new, message
):
    path = _broken(tmp_path, old, new)
    if new == '<joint name="lw" type="hinge"':
        path.write_text(path.read_text().replace('joint="left_wheel" kv', 'joint="lw" kv'))
    code, out, err = _cli(capsys, "check-robot", str(path))
    assert code == 2
    assert err == f"mjchain: error: robot model {path}: {message}\n"
    assert "Traceback" not in err and out == ""


def test_check_robot_lists_every_problem_at_once(tmp_path, capsys):
    path = _broken(tmp_path, 'name="caster"', 'name="castor"')
    path.write_text(path.read_text().replace('<site name="base"', '<site name="origin"'))
    code, _, err = _cli(capsys, "check-robot", str(path))
    assert code == 2
    pairs = (("site", "base"), ("geom", "caster"))
    missing = [MSG_MISSING.format(what=w, name=n) for w, n in pairs]
    assert err == f"mjchain: error: robot model {path}: {'; '.join(missing)}\n"


def test_check_robot_refuses_malformed_xml_and_unknown_names(tmp_path, capsys):
    path = tmp_path / "bad.xml"
    path.write_text("<mujoco><worldbody><body>")
    code, _, err = _cli(capsys, "check-robot", str(path))
    assert code == 2 and err.startswith(f"mjchain: error: robot model {path}: XML parse error")
    assert err.count("\n") == 1 and "  " not in err  # MuJoCo's multi-line text, on one line
    text = tmp_path / "passwd"  # a text file that is no XML at all
    text.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/bin/false\n")
    code, _, err = _cli(capsys, "check-robot", str(text))
    assert code == 2 and err.startswith(f"mjchain: error: robot model {text}: XML parse error")
    assert err.count("\n") == 1 and "  " not in err
    code, _, err = _cli(capsys, "check-robot", "nosuchbot")
    names = ", ".join(ROBOTS)
    assert code == 2
    assert err == (
        f"mjchain: error: robot model nosuchbot: expected a bundled robot ({names}) or an MJCF "
        "file, got neither\n"
    )


def test_a_skid_steer_wheel_must_be_coupled_to_its_driven_wheel(tmp_path, capsys):
    husky = bundled_robots()["husky"]
    path = _broken(
        tmp_path,
        '<joint name="left_drive" joint1="left_wheel_rear" joint2="left_wheel"',
        '<joint name="left_drive" joint1="right_wheel_rear" joint2="right_wheel"',
        husky,
    )
    code, _, err = _cli(capsys, "check-robot", str(path))
    assert code == 2
    msg = MSG_COUPLING.format(name="left_wheel_rear", driven="left_wheel")
    assert err == f"mjchain: error: robot model {path}: {msg}\n"


def test_only_hinged_children_of_the_chassis_are_wheels(tmp_path, capsys):
    """A body named like a wheel inside a wheel (a hub) or without a hinge (a fender) is not a
    drive wheel: the Pioneer class with both is still a two-wheel differential robot."""
    path = _broken(
        tmp_path,
        '<geom name="left_wheel_visual"',
        '<body name="left_wheel_hub"><geom class="visual" type="cylinder" size="0.03 0.03" '
        'zaxis="0 1 0"/></body>\n        <geom name="left_wheel_visual"',
    )
    text = path.read_text()
    fender = (
        '<body name="right_wheel_fender" pos="0 -0.165 0.1"><geom class="visual" type="box" '
        'size="0.05 0.03 0.005"/></body>\n      <body name="left_wheel" '
    )
    path.write_text(text.replace('<body name="left_wheel" ', fender, 1))
    robot = DiffDriveRobot(path)
    assert robot.model.body("left_wheel_hub").parentid[0] == robot.model.body("left_wheel").id
    assert robot.wheels == ("left_wheel", "right_wheel") and robot.drive == "differential"
    assert extra_wheels(robot.model) == ()
    code, out, err = _cli(capsys, "check-robot", str(path))
    assert code == 0, err
    assert f"{path}: conforms (differential, 2 wheels" in out


def _mjchain(cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    """``mjchain ARGV`` in a process of its own (MuJoCo's C-level warnings go to its stderr)."""
    return subprocess.run(
        [sys.executable, "-m", "mjchain", *argv], cwd=cwd, capture_output=True, text=True
    )


@pytest.mark.slow
@pytest.mark.parametrize("given", ["folder", ""])
def test_check_robot_refuses_a_folder_and_an_empty_name_in_one_line(tmp_path, given):
    """No MuJoCo warning about a 'file over 2GB', no MUJOCO_LOG.TXT left in the folder."""
    folder = tmp_path / "models"
    folder.mkdir()
    arg = str(folder) if given else ""
    proc = _mjchain(tmp_path, "check-robot", arg)
    names = ", ".join(ROBOTS)
    got = "a folder" if given else "an empty name"
    shown = arg if given else "''"
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (
        f"mjchain: error: robot model {shown}: expected a bundled robot ({names}) or an MJCF "
        f"file, got {got}\n"
    )
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.slow
def test_an_absurd_mass_is_refused_naming_the_field_before_mujoco_sees_it(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(CIRCLE.read_text() + "mujoco:\n  mass: 1.0e308\n")
    proc = _mjchain(tmp_path, "validate", str(path))
    line = len(CIRCLE.read_text().splitlines()) + 2
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (
        f"{path}: mujoco.mass (line {line}, column 9): expected a total above the wheels' 1 kg "
        "and at most 100 times the model's 9 kg, got 1e+308 kg\n"
    )
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("motor_gain", "1.0e308", "in (0, 2000] N m s/rad (at most 100 times the model's)"),
        ("friction", "1.0e308", "a coefficient in [0, 10]"),
        ("mass", "0.5", "a total above the wheels' 1 kg and at most 100 times the model's 9 kg"),
    ],
)
def test_an_override_out_of_its_bounds_names_its_field(tmp_path, field, value, expected):
    path = tmp_path / "s.yaml"
    path.write_text(CIRCLE.read_text() + f"mujoco:\n  {field}: {value}\n")
    with pytest.raises(ScenarioError) as info:
        Scenario.from_text(path.read_text(), path).check_mujoco()
    line = len(CIRCLE.read_text().splitlines()) + 2
    got = f"{float(value)}" + (" kg" if field == "mass" else "")
    assert str(info.value) == (
        f"{path}: mujoco.{field} (line {line}, column {len(field) + 5}): expected {expected}, "
        f"got {got}"
    )


def test_a_robot_that_does_not_settle_under_an_override_blames_the_override(tmp_path):
    """The Burger class comes to rest at its own 2 ms step but not at 50 ms: the error names
    ``mujoco.timestep``, not the model."""
    data = yaml.safe_load(CIRCLE.read_text())
    data["control_rate"] = 20.0  # Hz: a 50 ms step divides the 50 ms tick
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data) + "mujoco:\n  model: burger\n  timestep: 0.05\n")
    with pytest.raises(ScenarioError) as info:
        Scenario.from_text(path.read_text(), path).check_mujoco()
    message = str(info.value)
    assert message.startswith(
        f"{path}: mujoco.timestep (line {len(path.read_text().splitlines())}, column 13): "
        "expected overrides the robot model can take, got timestep = 0.05: robot did not come "
        "to rest within 1.0 s"
    ), message
    assert "\n" not in message


# --------------------------------------------------------------------------- in a scenario


def _circle_on(robot: str, speed: float, radius: float) -> Scenario:
    data = yaml.safe_load(CIRCLE.read_text())
    data["name"] = f"validation-circle-{robot}"
    data["mujoco"] = {"model": robot}
    data["reference"]["speed"], data["reference"]["radius"] = speed, radius
    scenario = Scenario.from_data(data, CIRCLE, f"circle on {robot}")
    scenario.check_mujoco()
    return scenario


# (robot, reference speed m/s, radius m, mujoco-vs-sampled max gap bounds m): the Pioneer's
# circle as committed; the Burger's scaled below its 0.22 m/s; the Husky's the Pioneer's. The
# gap measured: 0.016 m, 0.014 m, 1.09 m (the skid-steer turns at 0.42 of the commanded
# 0.15 rad/s: the mapping's geometric track against an effective one 2.36 times it on this
# slow arc), the final mujoco error 0.027 m, 0.027 m, 1.10 m.
CIRCLES = [("diffdrive", 0.3, 2.0, 0.0, 0.02), ("burger", 0.1, 1.0, 0.0, 0.02)]
CIRCLES += [("husky", 0.3, 2.0, 0.95, 1.25)]


@pytest.mark.slow
@pytest.mark.parametrize("robot, speed, radius, low, high", CIRCLES)
def test_the_validation_circle_ends_ok_on_every_robot_in_all_three_modes(
    robot, speed, radius, low, high
):
    scenario = _circle_on(robot, speed, radius)
    summary = run_scenario(scenario).summary
    assert {m: v["status"] for m, v in summary["modes"].items()} == dict.fromkeys(
        ("ideal", "sampled", "mujoco"), "ok"
    )
    info = summary["modes"]["mujoco"]
    assert info["final_position_error"] < max(0.03, high)
    gap = summary["comparison"]["mujoco_vs_sampled"]["position_max"]
    assert low <= gap <= high, gap


def test_the_geometry_every_mode_uses_is_the_named_robots():
    """One source of truth: the summary's motion figures and the mujoco mode read the wheel
    radius, track and limit of the robot the scenario names."""
    from mjchain.summary import wheel_geometry

    s = _circle_on("burger", 0.1, 1.0)
    assert s.model_path() == bundled_robots()["burger"]
    assert wheel_geometry(s) == (0.033, 0.16, 6.6666667)


def test_an_unknown_robot_name_is_a_scenario_error(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(CIRCLE.read_text() + "mujoco:\n  model: r2d2\n")
    s = Scenario.from_text(path.read_text(), path)
    with pytest.raises(ScenarioError) as info:
        s.check_mujoco()
    names = ", ".join(ROBOTS)
    line = len(CIRCLE.read_text().splitlines()) + 2
    assert str(info.value) == (
        f"{path}: mujoco.model (line {line}, column 10): expected a bundled robot ({names}) "
        "or an MJCF path, got 'r2d2'"
    )


def test_mass_and_motor_gain_overrides():
    r = DiffDriveRobot(mass=12.0, motor_gain=8.0)
    assert r.mass == pytest.approx(12.0) and r.motor_gain == 8.0
    chassis = r.model.body("chassis")
    assert chassis.mass[0] == pytest.approx(11.0)
    assert chassis.inertia == pytest.approx([0.123 * 11 / 8, 0.168 * 11 / 8, 0.237 * 11 / 8])
    with pytest.raises(ValueError, match="mass must be a total above the wheels' 1 kg"):
        DiffDriveRobot(mass=0.5)
