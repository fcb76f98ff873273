"""The leaderboard over task families: the score, the statistics, the draws, the files and
the check (docs/leaderboard.md)."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

# mjchain.suite imported under the session's capture: its progress stream, bound at import,
# must outlive each test's capsys
import mjchain.suite  # noqa: F401
from mjchain.cli import main
from mjchain.score import SCORE_VERSION, run_score, run_success
from mjchain.stats import bootstrap_mean, bootstrap_mean_of_means, paired_p, ranks, spread, wilson
from mjchain.studies.board import board_runs, check_board
from mjchain.studies.tasks import LeaderboardError, load_leaderboard, robot_scales

# --------------------------------------------------------------------------- the score


def _row(**kw):
    row = {
        "status": "ok",
        "final_position_error": 0.01,
        "final_heading_error": -0.02,
        "rms_position_error": 0.165,
        "over_limit_ticks": 300,
        "position_tolerance": 0.0825,
        "heading_tolerance": 0.1,
        "ticks": 3000,
    }
    row.update(kw)
    return row


def test_score_by_hand():
    assert SCORE_VERSION == 1
    # RMS 2 tolerances: 1/2; 10 % of the ticks over the limit: × (1 − 0.05)
    assert run_score(_row()) == pytest.approx(0.5 * 0.95, abs=1e-15)
    # RMS within the tolerance: accuracy 1; no saturation: 1
    assert run_score(_row(rms_position_error=0.01, over_limit_ticks=0)) == 1.0
    # RMS beyond 8 tolerances is clipped there: 1/8, and every tick over the limit: × 1/2
    assert run_score(_row(rms_position_error=5.0, over_limit_ticks=3000)) == 1 / 16
    # a failure scores 0: status, position, heading (its absolute value)
    for bad in (
        {"status": "diverged"},
        {"final_position_error": 0.0825},
        {"final_heading_error": -0.1},
        {"final_position_error": None},
        {"final_heading_error": ""},
    ):
        assert not run_success(_row(**bad)) and run_score(_row(**bad)) == 0.0
    # a row read back from the CSV (strings) scores the same
    text = {k: str(v) for k, v in _row().items()}
    assert run_score(text) == run_score(_row())


# --------------------------------------------------------------------------- statistics


def test_wilson_interval_of_7_in_10():
    # by hand: (k + z²/2) / (n + z²) ± z √n / (n + z²) · √(p̂ q̂ + z² / 4n), z = 1.95996
    lo, hi = wilson(7, 10)
    assert lo == pytest.approx(0.396778, abs=1e-6) and hi == pytest.approx(0.892209, abs=1e-6)
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == pytest.approx(1.0, abs=1e-15)
    assert wilson(0, 10)[1] == pytest.approx(0.277533, abs=1e-6)  # 3.84 / 13.84
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_bootstrap_with_a_fixed_seed():
    x = [0.0, 1.0, 0.5, 0.25, 0.75]
    rng = np.random.default_rng(3)
    means = np.asarray(x)[rng.integers(0, 5, (2000, 5))].mean(axis=1)
    assert bootstrap_mean(x, seed=3, resamples=2000) == tuple(np.quantile(means, [0.025, 0.975]))
    lo, hi = bootstrap_mean(x)
    assert lo < 0.5 < hi and bootstrap_mean(x) == (lo, hi)  # the fixed seed: the same
    assert bootstrap_mean([0.3] * 7) == (0.3, 0.3)
    # the mean of group means: each group resampled alone, one generator, in order
    g = [[0.0, 1.0], [0.5, 0.5, 0.5]]
    rng = np.random.default_rng(0)
    a = np.asarray(g[0])[rng.integers(0, 2, (100, 2))].mean(axis=1)
    b = np.asarray(g[1])[rng.integers(0, 3, (100, 3))].mean(axis=1)
    expected = tuple(np.quantile((a + b) / 2, [0.025, 0.975]))
    assert bootstrap_mean_of_means(g, seed=0, resamples=100) == expected


def test_spread_and_paired_ranks():
    assert spread([None, 1.0, 2.0, 3.0, math.inf]) == (2.0, 1.1, 2.9)
    # one controller better on every one of 10 instances: separated; identical: tied
    a, b = [1.0 - 0.01 * i for i in range(10)], [0.5] * 10
    p = paired_p(a, b)
    assert p < 0.01 and paired_p(a, a) == 1.0
    scores = {"a": a, "b": b, "c": list(a)}
    means = {k: sum(v) / 10 for k, v in scores.items()}
    r = ranks(means, lambda x, y: paired_p(scores[x], scores[y]))
    assert r == {"a": 1, "c": 1, "b": 3}
    # a difference the test cannot see on 3 instances is a tie, whatever the means
    few = {"a": [1.0, 1.0, 1.0], "b": [0.0, 0.0, 0.0]}
    assert ranks({"a": 1.0, "b": 0.0}, lambda x, y: paired_p(few[x], few[y])) == {"a": 1, "b": 1}


# --------------------------------------------------------------------------- families

BOARD = """version: 3
seed: 11
instances: 4
tasks:
  line:
    description: a short line
    duration: 3.0
    control_rate: 100.0
    seed: 0
    robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}
    reference: {kind: line, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5}
    mujoco: {friction: 1.0, pose_noise: {position: 0.0}}
    family:
      robot.start.x: {uniform: [-0.4, -0.2]}
      reference.speed: {uniform: [0.3, 0.6], either_sign: true}
      mujoco.friction: {uniform: [0.8, 1.2]}
      mujoco.pose_noise.position: {uniform: [0.0, 0.002]}
      seed: {integers: [0, 1000]}
    success: {position: 1.0, heading: 0.5}
  point:
    duration: 3.0
    control_rate: 100.0
    robot: {start: {x: -0.3, y: -0.3, theta: 0.3}}
    reference: {kind: point, start: {x: 0.0, y: 0.0, theta: 0.0}}
    family:
      robot.start.theta: {choice: [0.0, 0.3, 0.6]}
controllers:
  kanayama: {controller: {kind: kanayama}}
  polar: {controller: {kind: polar}}
"""


@pytest.fixture
def board_file(tmp_path) -> Path:
    f = tmp_path / "board.yaml"
    f.write_text(BOARD)
    return f


def test_instances_are_drawn_from_the_seed(board_file):
    board = load_leaderboard(board_file)
    assert (board.version, board.seed, board.instances) == (3, 11, 4)
    robots = robot_scales(None)
    runs = board_runs(board, robots, 11, 4)
    assert len(runs) == 2 * 4 * 2
    line = [r for r in runs if r.task == "line"]
    # every controller meets the same instances; instances differ
    for i in range(4):
        k, p = [r.data for r in line if r.instance == i]
        assert k["robot"] == p["robot"] and k["reference"] == p["reference"]
        assert k["seed"] == p["seed"] and k["mujoco"] == p["mujoco"]
    xs = {r.data["robot"]["start"]["x"] for r in line}
    assert len(xs) == 4 and all(-0.4 <= x < -0.2 for x in xs)
    speeds = [abs(r.data["reference"]["speed"]) for r in line]
    assert all(0.3 <= s < 0.6 for s in speeds)
    # instance i is the same whatever the number of instances; another seed draws others
    first = board_runs(board, robots, 11, 2)
    assert [r.data for r in first] == [r.data for r in runs if r.instance < 2]
    other = board_runs(board, robots, 12, 4)
    assert {r.data["robot"]["start"]["x"] for r in other if r.task == "line"}.isdisjoint(xs)
    thetas = {r.data["robot"]["start"]["theta"] for r in runs if r.task == "point"}
    assert thetas <= {0.0, 0.3, 0.6}
    assert runs[0].scenario.name == "bench-line-kanayama-0"


@pytest.mark.parametrize(
    "family, message",
    [
        ("{robot.start.z: {uniform: [0, 1]}}", "tasks.line.family.robot.start.z: expected a key"),
        ("{robot.start.x: {uniform: [1, 0]}}", "two numbers with lo <= hi"),
        ("{robot.start.x: {normal: [0, 1]}}", "exactly one of uniform, integers, choice"),
        ("{seed: {integers: [0.5, 2]}}", "two integers with lo <= hi"),
        ("{robot.start: {uniform: [0, 1]}}", "a key of a single value"),
        ("{seed: {choice: []}}", "a non-empty list of values"),
    ],
)
def test_a_bad_family_is_refused_naming_its_field(board_file, family, message):
    import re

    board_file.write_text(
        re.sub(r"    family:\n(?:      .*\n)+", f"    family: {family}\n", BOARD, count=1)
    )
    with pytest.raises(LeaderboardError) as err:
        load_leaderboard(board_file)
    assert str(board_file) in str(err.value) and message in str(err.value)


def test_the_bundled_board_draws_every_task():
    board = load_leaderboard()
    assert board.version == 2 and board.seed == 2026 and board.instances == 50
    runs = board_runs(board, robot_scales(None), board.seed, 2)
    assert {r.task for r in runs} == set(board.tasks)
    assert {r.modes for r in runs if r.task in ("push", "slip")} == {("mujoco",)}
    # a track-scaled tolerance: 0.25 tracks of the Pioneer-class robot (0.33 m)
    assert board.tolerances("circle", robot_scales(None)[0]) == pytest.approx((0.0825, 0.1))


# --------------------------------------------------------------------------- the board


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def made(tmp_path, board_file, capsys):
    out = tmp_path / "lb"
    args = ["leaderboard", "--file", str(board_file), "--out", str(out), "--jobs", "1"]
    assert main([*args, "--mode", "sampled", "--mode", "mujoco"]) == 0
    capsys.readouterr()
    return board_file, out, args


def test_board_files_recompute_and_check(made, tmp_path, capsys):
    board_file, out, _ = made
    rows = _rows(out / "instances.csv")
    assert list(rows[0])[:6] == ["task", "controller", "mode", "robot", "instance", "seed"]
    assert {"robot.start.x", "reference.speed", "status", "success", "score"} <= set(rows[0])
    assert len(rows) == 2 * 2 * 4 * 2  # tasks × controllers × instances × modes
    scores = _rows(out / "scores.csv")
    cell = next(
        s
        for s in scores
        if (s["task"], s["controller"], s["mode"]) == ("line", "kanayama", "sampled")
    )
    mine = [
        r
        for r in rows
        if (r["task"], r["controller"], r["mode"]) == ("line", "kanayama", "sampled")
    ]
    # every mean and interval recomputes from instances.csv with the documented formula
    x = np.array([float(r["score"]) for r in mine])
    rng = np.random.default_rng(0)
    means = x[rng.integers(0, x.size, (10_000, x.size))].mean(axis=1)
    assert float(cell["score_mean"]) == x.mean()
    assert (float(cell["score_lo"]), float(cell["score_hi"])) == tuple(
        np.quantile(means, [0.025, 0.975])
    )
    k = sum(r["success"] == "true" for r in mine)
    assert (float(cell["success_lo"]), float(cell["success_hi"])) == wilson(k, 4)
    overall = [s for s in scores if s["task"] == "all"]
    assert len(overall) == 2 * 2  # controllers × modes
    sub = json.loads((out / "submission.json").read_text())
    assert (
        sub["benchmark"]["id"] == "mjchain-leaderboard:tasks-v3:score-v1:diffdrive:"
        "sampled+mujoco:seed-11"
    )
    assert sub["controllers"]["kanayama"]["kind"] == "kanayama"
    assert "| kanayama |" in (out / "leaderboard.md").read_text()
    # --check: accepted; refused with an edited score, a foreign seed, another score version
    assert check_board(out, load_leaderboard(board_file)) is None
    assert main(["leaderboard", "--file", str(board_file), "--check", str(out)]) == 0
    edited = tmp_path / "edited"
    shutil.copytree(out, edited)
    text = (edited / "instances.csv").read_text().splitlines()
    cells = text[1].split(",")
    i = text[0].split(",").index("score")
    cells[i] = "0.999"
    (edited / "instances.csv").write_text("\n".join([text[0], ",".join(cells), *text[2:]]) + "\n")
    why = check_board(edited, load_leaderboard(board_file))
    assert why is not None and "score 0.999 does not recompute" in why
    capsys.readouterr()
    assert main(["leaderboard", "--file", str(board_file), "--check", str(edited)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "check failed" in err


def test_two_runs_identical_and_a_holdout_draws_others(made, tmp_path, capsys):
    board_file, out, args = made
    again = tmp_path / "again"
    args2 = [a if a != str(out) else str(again) for a in args]
    assert main([*args2, "--mode", "sampled", "--mode", "mujoco"]) == 0
    for name in ("instances.csv", "scores.csv", "leaderboard.md"):
        assert (again / name).read_text() == (out / name).read_text(), name
    hold = tmp_path / "hold"
    args3 = [a if a != str(out) else str(hold) for a in args]
    assert main([*args3, "--mode", "sampled", "--holdout", "99"]) == 0
    capsys.readouterr()
    sub = json.loads((hold / "submission.json").read_text())
    assert sub["benchmark"]["instance_seed"] == "holdout"
    held = {r["robot.start.x"] for r in _rows(hold / "instances.csv") if r["task"] == "line"}
    public = {r["robot.start.x"] for r in _rows(out / "instances.csv") if r["task"] == "line"}
    assert len(held) == 4 and held.isdisjoint(public)
    board = load_leaderboard(board_file)
    assert "only with --holdout SEED" in check_board(hold, board)
    assert check_board(hold, board, holdout=99) is None
    assert "the seed draws" in check_board(hold, board, holdout=98)
    # a board drawn from another public seed is refused
    foreign = tmp_path / "foreign"
    args4 = [a if a != str(out) else str(foreign) for a in args]
    assert main([*args4, "--mode", "sampled", "--seed", "12"]) == 0
    capsys.readouterr()
    assert "is not the public seed 11" in check_board(foreign, board)
    # mjchain diff: two boards of one score version compare; of two versions, refused
    assert main(["diff", str(out), str(again)]) == 0
    v2 = tmp_path / "v2"
    shutil.copytree(again, v2)
    sub = json.loads((v2 / "submission.json").read_text())
    sub["benchmark"]["score_version"] = SCORE_VERSION + 1
    (v2 / "submission.json").write_text(json.dumps(sub))
    capsys.readouterr()
    assert main(["diff", str(out), str(v2)]) == 2
    assert "scores of different versions are not compared" in capsys.readouterr().err


def test_written_instances_run_to_their_rows_bit_for_bit(tmp_path, capsys):
    """``--write-instances``: ordinary scenario files; ``mjchain run`` of one gives its row's
    figures exactly, for the bundled board's circle (sampled, mujoco) and push (mujoco)."""
    out, inst = tmp_path / "lb", tmp_path / "inst"
    args = ["leaderboard", "--instances", "1", "--task", "circle", "--task", "push"]
    args += ["--mode", "sampled", "--mode", "mujoco", "--jobs", "2"]
    assert main([*args, "--out", str(out)]) == 0
    assert main([*args, "--write-instances", str(inst)]) == 0
    capsys.readouterr()
    rows = _rows(out / "instances.csv")
    assert len(rows) == 5 * 2 + 5
    for task, controller in (("circle", "k_exponential"), ("push", "kanayama")):
        f = inst / task / controller / "0.yaml"
        assert main(["run", str(f), "--out", str(tmp_path / f"run-{task}")]) == 0
        capsys.readouterr()
        summary = json.loads((tmp_path / f"run-{task}" / "summary.json").read_text())
        from mjchain.summary import FLAT_FIGURES, flat_figures

        mine = [r for r in rows if (r["task"], r["controller"]) == (task, controller)]
        assert {r["mode"] for r in mine} == (
            {"sampled", "mujoco"} if task == "circle" else {"mujoco"}
        )
        for row in mine:
            m = summary["modes"][row["mode"]]
            figures = flat_figures(m)
            for k in FLAT_FIGURES:
                assert row[k] == ("" if figures[k] is None else str(figures[k])), (row["mode"], k)
            assert row["status"] == m["status"]


def test_a_plugin_is_ranked_on_the_same_instances(tmp_path, capsys):
    pytest.importorskip("mjchain_rpp")  # examples/regulated-pure-pursuit, installed with pip
    out = tmp_path / "lb"
    args = ["leaderboard", "--controller", "regulated_pure_pursuit", "--mode", "sampled"]
    args += ["--instances", "2", "--task", "circle", "--task", "point", "--out", str(out)]
    assert main([*args, "--jobs", "1"]) == 0
    capsys.readouterr()
    rows = _rows(out / "instances.csv")
    mine = [r for r in rows if r["controller"] == "regulated_pure_pursuit"]
    other = [r for r in rows if r["controller"] == "kanayama"]
    assert len(mine) == len(other) == 4
    assert [r["robot.start.x"] for r in mine] == [r["robot.start.x"] for r in other]
    assert "| regulated_pure_pursuit |" in (out / "leaderboard.md").read_text()
    assert check_board(out, load_leaderboard()) is None
