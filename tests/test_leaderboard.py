"""The leaderboard: tables from scenario files alone, per mode."""

from __future__ import annotations

import csv
import math
from pathlib import Path

# mjchain.suite imported under the session's capture: its progress stream, bound at import,
# must outlive each test's capsys
import pytest

import mjchain.suite  # noqa: F401
from mjchain.cli import main
from mjchain.studies.leaderboard import COLUMNS

CONTROLLERS = {
    "kanayama": "controller: {kind: kanayama}\n",
    "practical": "controller: {kind: practical, k1: 0.2, k2: 2.0, k3: 1.5, k4: 1.4, delta: 0.1}\n",
    "polar": "controller: {kind: polar}\n",
}
TASKS = {
    "line": "",
    "kidnap": "disturbances:\n  - {kind: kidnap, at: 1.5, dx: 0.0, dy: 0.2}\n",
}


def write(folder, task: str, controller: str, block: str = "leaderboard") -> None:
    """A scenario file of ``task`` with ``controller``, its cell in a ``block:`` block."""
    (folder / f"{task}-{controller}.yaml").write_text(
        f"name: b-{task}-{controller}\nduration: 3.0\ncontrol_rate: 100.0\n"
        f"{block}: {{task: {task}, controller: {controller}}}\n"
        "robot:\n  start: {x: -0.3, y: -0.3, theta: 0.3}\n"
        "reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}\n"
        + CONTROLLERS[controller]
        + TASKS[task]
    )


def test_leaderboard_from_scenario_files(tmp_path, capsys):
    scen, out = tmp_path / "cells", tmp_path / "out"
    scen.mkdir()
    for task in TASKS:
        for c in ("kanayama", "practical"):
            write(scen, task, c)
    args = ["leaderboard", "--scenarios", str(scen), "--out", str(out), "--mode", "sampled"]
    capsys.readouterr()
    assert main([*args, "--jobs", "1"]) == 0
    assert "note:" not in capsys.readouterr().err
    md = (out / "leaderboard.md").read_text()
    assert "## sampled" in md and "## mujoco" not in md
    assert "| task | kanayama | practical |" in md  # (a folder of files: names in order)
    with open(out / "leaderboard.csv", newline="") as f:
        rows = {(r["task"], r["controller"]): r for r in csv.DictReader(f)}
    assert set(rows) == {(t, c) for t in TASKS for c in ("kanayama", "practical")}
    # the best final error of each row is marked, and only it
    table = md.split("### final error (m)")[1].split("###")[0]
    for task in TASKS:
        errs = {
            c: float(rows[(task, c)]["final_position_error"]) for c in ("practical", "kanayama")
        }
        best = min(errs, key=errs.get)
        line = next(x for x in table.splitlines() if x.startswith(f"| {task} |"))
        cells = dict(zip(("kanayama", "practical"), line.split("|")[2:4], strict=True))
        assert cells[best].strip().startswith("**")
        assert not cells[next(c for c in errs if c != best)].strip().startswith("**")
    assert rows[("kidnap", "kanayama")]["disturbances"]  # the per-disturbance figures
    assert rows[("line", "kanayama")]["recovery_time"] == ""  # no disturbance: no recovery
    for task in TASKS:
        assert (out / f"task-{task}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a new controller: one new scenario file per task, nothing else
    for task in TASKS:
        write(scen, task, "polar")
    assert main([*args, "--resume"]) == 0
    md = (out / "leaderboard.md").read_text()
    assert "| task | kanayama | polar | practical |" in md
    capsys.readouterr()


def test_verify_recomputes_baseline_and_disturbance_figures(tmp_path, capsys):
    """`mjchain verify` rebuilds the new figures (switches, disturbances, effort) from the
    log alone, equal to the stored summary."""
    f = tmp_path / "s.yaml"
    f.write_text(
        "name: c\nduration: 2.0\ncontrol_rate: 100.0\n"
        "robot:\n  start: {x: -0.3, y: -0.3, theta: 0.3}\n"
        "reference:\n  kind: segments\n  start: {x: 0.0, y: 0.0, theta: 0.0}\n"
        "  segments:\n    - {kind: line, speed: 0.5, duration: 1.0}\n"
        "    - {kind: stop, duration: 0.5}\n"
        "controller: {kind: switching}\n"
        "disturbances:\n  - {kind: kidnap, at: 0.5, dy: 0.1}\n"
        "  - {kind: push, at: 0.7, duration: 0.1, force: {x: 50.0, y: 0.0}}\n"
    )
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["verify", str(out)]) == 0
    text = capsys.readouterr().out
    assert "matches the summary stored in the log" in text


def test_best_ties_nulls_and_inf():
    from mjchain.studies.leaderboard import _best

    inf = math.inf
    assert _best({"a": 0.1, "b": 0.1 * (1 + 1e-12), "c": 0.2}, "final_position_error") == {
        "a",
        "b",
    }  # a tie within 1e-9 relative: both
    assert _best({"a": None, "b": inf, "c": 0.3}, "recovery_time") == {"c"}
    assert _best({"a": None, "b": inf}, "recovery_time") == set()  # nothing to rank
    assert _best({}, "final_position_error") == set()
    assert _best({"a": 0, "b": 0, "c": 3}, "over_limit_ticks") == {"a", "b"}
    # onset: the latest is best, no peaking (None) best of all; nothing if none peaks
    assert _best({"a": 23.1, "b": None, "c": None}, "peaking_onset") == {"b", "c"}
    assert _best({"a": 23.1, "b": 30.0}, "peaking_onset") == {"b"}
    assert _best({"a": None, "b": None}, "peaking_onset") == set()
    assert _best({}, "peaking_onset") == set()


def _row(controller, universal, status="ok", **figures):
    base = {k: None for k in COLUMNS}
    base.update(task="t", controller=controller, mode="sampled", scenario=controller)
    base.update(status=status, end_time=3.0, universal=universal)
    base.update(figures)
    return base


def test_baselines_are_na_for_universal_only_figures_and_only_ok_runs_are_ranked():
    from mjchain.studies.leaderboard import _markdown

    rows = [
        _row("k_exponential", True, peaking_onset=23.1, final_position_error=0.2),
        _row("practical", True, status="diverged", peaking_onset=None, final_position_error=0.01),
        _row("kanayama", False, peaking_onset=None, final_position_error=0.1),
        _row("switching", False, peaking_onset=None, recovery_time=0.0, left_band=False),
    ]
    rows[0].update(recovery_time=5.0, left_band=True, settled_before=True)
    rows[2].update(recovery_time=1.0, left_band=True, settled_before=True)
    rows[3].update(settled_before=False)
    md = _markdown(rows, ["t"], ["k_exponential", "practical", "kanayama", "switching"])

    def cells(heading):
        table = md.split(f"### {heading}")[1].split("###")[0]
        line = next(x for x in table.splitlines() if x.startswith("| t |"))
        return [c.strip() for c in line.split("|")[2:6]]

    # the diverged practical run does not peak, but is not ranked: the only ranked onset
    # (k_exponential's) is best; the baselines say n/a, unmarked
    assert cells("onset") == ["**23.1**", "— (diverged 3 s)", "n/a", "n/a"]
    # the diverged run's smaller final error is not marked
    assert cells("final error") == ["0.2", "0.01 (diverged 3 s)", "**0.1**", "—"]
    # the switching run had not settled before: shown with †, not ranked against the others
    assert cells("recovery") == ["5", "— (diverged 3 s)", "**1**", "0 (stayed) †"]
    assert "'n/a' for a baseline" in md and "among the runs that ended ok" in md


def test_task_figure_styles_tell_identical_curves_apart():
    """Switching's curves equal Kanayama's on three tasks: every controller of the leaderboard
    gets its own line style (and colour), not the colour alone."""
    from mjchain.studies.leaderboard import LEADERBOARD_FILE, _style, load_leaderboard

    roster = load_leaderboard(Path(__file__).resolve().parent.parent / LEADERBOARD_FILE).controllers
    styles = [_style(i) for i in range(len(roster))]
    assert len({str(s["ls"]) for s in styles}) == len(styles)
    assert len({s["color"] for s in styles}) == len(styles)


# --------------------------------------------------------------------------- robots


def _rim_demand(scenario) -> float:
    """The largest wheel rim speed the scenario's reference asks, over the robot's top speed
    (the kinematic demand v ± ω b / 2, every control tick)."""
    import numpy as np

    robot = scenario.robot()
    t = np.arange(0.0, scenario.spec.duration, scenario.dt)
    ref = scenario.reference.at(t)
    rim = np.abs(ref.v) + np.abs(ref.omega) * robot.track_width / 2
    return float(np.max(rim) / robot.max_speed)


def test_tasks_scaled_to_every_robot_ask_the_same_fraction_of_its_limits():
    """Each bundled robot follows every task within its limits: the reference asks the same
    fraction of the wheel-speed limit as of the default robot's (within 1e-12 relative), and
    the default robot's scenarios are the tasks exactly as written."""
    from mjchain.studies.leaderboard import leaderboard_scenario, load_leaderboard, robot_scales

    board = load_leaderboard()
    default, *others = robot_scales("all")
    assert default.model is None and [o.name for o in others] == ["burger", "husky"]
    for task in board.tasks:
        as_written = board.scenario_data(task, "kanayama")
        assert board.scenario_data(task, "kanayama", default) == as_written
        demand = _rim_demand(leaderboard_scenario(task, "kanayama"))
        assert 0.0 <= demand < 1.0
        for o in others:
            scaled = leaderboard_scenario(task, "kanayama", robot=o.name)
            assert scaled.spec.mujoco.model == o.name
            assert scaled.name == f"bench-{task}-kanayama-{o.name}"
            assert math.isclose(_rim_demand(scaled), demand, rel_tol=1e-12, abs_tol=1e-15), task


def test_robot_scale_figures():
    """The scale factors come from the models: top speeds 1.755 / 0.22 / 1.0 m/s, tracks
    0.33 / 0.16 / 0.555 m, wheel grip 70.0 / 6.18 / 343.3 N (friction × the wheels' load at
    rest: the Pioneer and Burger classes rest partly on a caster)."""
    from mjchain.studies.leaderboard import load_leaderboard, robot_scale

    burger, husky = robot_scale("burger"), robot_scale("husky")
    assert math.isclose(burger.speed, 0.22 / 1.755, rel_tol=1e-8)
    assert math.isclose(burger.length, 0.16 / 0.33, rel_tol=1e-12)
    assert math.isclose(husky.speed, 1.0 / 1.755, rel_tol=1e-5)
    assert math.isclose(husky.length, 0.555 / 0.33, rel_tol=1e-12)
    assert math.isclose(husky.friction, 0.7, rel_tol=1e-12)
    assert math.isclose(robot_scale("diffdrive").grip, 69.98, rel_tol=1e-3)
    assert math.isclose(burger.grip, 6.176, rel_tol=1e-3)
    assert math.isclose(husky.grip, 0.7 * 50 * 9.81, rel_tol=1e-6)  # no caster: all its weight
    board = load_leaderboard()
    push = board.scenario_data("push", "kanayama", husky)
    assert math.isclose(push["disturbances"][0]["force"]["y"], 80.0 * husky.force)
    kidnap = board.scenario_data("kidnap", "kanayama", burger)["disturbances"][0]
    assert math.isclose(math.hypot(kidnap["dx"], kidnap["dy"]), 0.2 * burger.length)
    slip = board.scenario_data("slip", "kanayama", husky)["disturbances"][0]
    assert math.isclose(slip["friction"], 0.2 * 0.7)
    assert board.scenario_data("circle", "kanayama", burger)["analysis"]["recovered_error"] == (
        0.05 * burger.length
    )


def test_scaling_refuses_a_task_with_its_own_robot(tmp_path):
    from mjchain.studies.leaderboard import LeaderboardError, load_leaderboard, robot_scale

    f = tmp_path / "b.yaml"
    f.write_text(
        "tasks:\n  t:\n    duration: 1.0\n    robot: {start: {x: 0.0, y: 0.0, theta: 0.0}}\n"
        "    reference: {kind: point, start: {x: 0.0, y: 0.0, theta: 0.0}}\n"
        "    mujoco: {model: husky}\n"
        "controllers:\n  k: {controller: {kind: kanayama}}\n"
    )
    board = load_leaderboard(f)
    try:
        board.scenario_data("t", "k", robot_scale("burger"))
    except LeaderboardError as exc:
        assert str(exc) == (
            f"{f}#tasks.t: mujoco.model: expected a task without a robot of its own (to scale "
            "it to robot burger), got 'husky'"
        )
    else:
        raise AssertionError("no error")


def test_leaderboard_robot_all(tmp_path, capsys):
    """``--robot all``: every bundled robot's rows with the same instances, scaled to each
    robot (its drawn start in units of its track), and the robots' sections in the table."""
    board = tmp_path / "board.yaml"
    board.write_text(
        "instances: 2\n"
        "tasks:\n  circle:\n    duration: 3.0\n    control_rate: 100.0\n"
        "    robot: {start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}}\n"
        "    reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}, "
        "speed: 1.0, radius: 1.0}\n"
        "    family: {robot.start.x: {uniform: [-1.2, -0.8]}}\n"
        "controllers:\n  kanayama: {controller: {kind: kanayama}}\n"
        "  polar: {controller: {kind: polar}}\n"
    )
    out = tmp_path / "lb"
    args = ["leaderboard", "--file", str(board), "--out", str(out), "--robot", "all"]
    assert main([*args, "--mode", "sampled", "--jobs", "1"]) == 0
    capsys.readouterr()
    with open(out / "instances.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["robot"], r["instance"], r["controller"]) for r in rows] == [
        (robot, i, c)
        for robot in ("diffdrive", "burger", "husky")
        for i in ("0", "1")
        for c in ("kanayama", "polar")
    ]
    x = {(r["robot"], r["instance"]): float(r["robot.start.x"]) for r in rows}
    for i in ("0", "1"):
        assert -1.2 <= x["diffdrive", i] < -0.8
        assert x["husky", i] == pytest.approx(x["diffdrive", i] * 0.555 / 0.33, rel=1e-12)
    # the position tolerance in units of each robot's track
    tol = {r["robot"]: float(r["position_tolerance"]) for r in rows}
    assert tol == pytest.approx({"diffdrive": 0.0825, "burger": 0.04, "husky": 0.13875})
    md = (out / "leaderboard.md").read_text()
    assert "## burger: sampled" in md and "## husky: sampled" in md
    # the saturated ticks differ (each robot's own limit), the kinematic tracking is similar
    sat = {
        r["robot"]: int(r["over_limit_ticks"])
        for r in rows
        if r["controller"] == "kanayama" and r["instance"] == "0"
    }
    assert sat["diffdrive"] < sat["burger"] and sat["diffdrive"] < sat["husky"]


# --------------------------------------------------------------------------- removed names

CELL = """name: cell
duration: 1.0
control_rate: 100.0
robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}
reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}
controller: {kind: kanayama}
"""
MSG_OLD_BLOCK = (
    "{file}: benchmark (line 7, column 12): expected leaderboard: (the block's name since "
    "0.3.0; rename it), got benchmark:, its old name"
)


def test_the_benchmark_block_removed_in_0_3_0_is_refused_naming_its_new_name(tmp_path, capsys):
    """A scenario's ``benchmark:`` block (the ``leaderboard:`` block's name until 0.3.0) is a
    one-line error naming the line and the new name, exit 2; the summary's cell keeps its key
    ``benchmark`` (the summary format is unchanged)."""
    import pytest

    from mjchain.scenario import Scenario
    from mjchain.schema import LeaderboardSpec
    from mjchain.summary import scenario_extras
    from mjchain.yamlsafe import ScenarioError

    new = Scenario.from_text(CELL + "leaderboard: {task: line, controller: kanayama}\n", "n.yaml")
    cell = LeaderboardSpec(task="line", controller="kanayama")
    assert new.spec.leaderboard == cell
    assert scenario_extras(new) == {"benchmark": cell.model_dump()}
    with pytest.raises(ScenarioError) as old:
        Scenario.from_text(CELL + "benchmark: {task: line, controller: kanayama}\n", "o.yaml")
    assert str(old.value) == MSG_OLD_BLOCK.format(file="o.yaml")
    f = tmp_path / "old.yaml"
    f.write_text(CELL + "benchmark: {task: line, controller: kanayama}\n")
    capsys.readouterr()
    assert main(["validate", str(f)]) == 2
    assert capsys.readouterr().err == MSG_OLD_BLOCK.format(file=f) + "\n"


def test_the_removed_benchmark_option_and_compare_command_are_usage_errors(capsys):
    """``--benchmark FILE`` (the leaderboard file's option until 0.3.0) and ``mjchain compare``
    (``verify`` until 0.3.0) are argparse usage errors, exit 2, one line; --help lists
    neither."""
    for argv in (
        ["leaderboard", "--benchmark", "f.yaml"],
        ["check-controller", "kanayama", "--benchmark", "f.yaml"],
        ["robots-study", "--benchmark", "f.yaml"],
        ["compare", "run.mcap"],
    ):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ("--benchmark" in err or "'compare'" in err), err
    assert main(["--help"]) == 0
    assert "compare" not in capsys.readouterr().out
