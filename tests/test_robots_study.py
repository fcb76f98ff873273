"""The robots study (mjchain.studies.robots) cut down: the circle (30 s, as the leaderboard's)
and the point (4 s), one controller, two seeds of a 12 s full setting, every bundled robot."""

from __future__ import annotations

import csv
import math

import pytest
import yaml

from mjchain.studies.robots import FULL_SETTING, run_study

pytestmark = pytest.mark.slow  # the robots study on every bundled robot

BOARD = """\
tasks:
  circle:
    duration: 30.0
    control_rate: 100.0
    robot: {start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}}
    reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: -0.5235987755982988},
                speed: 1.0, radius: 1.0}
  point:
    duration: 4.0
    control_rate: 100.0
    robot: {start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}}
    reference: {kind: point, start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}}
controllers:
  kanayama: {controller: {kind: kanayama}}
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robots-study")
    (folder / "board.yaml").write_text(BOARD)
    full = yaml.safe_load(FULL_SETTING.read_text())
    full["duration"] = 12.0
    (folder / "full.yaml").write_text(yaml.safe_dump(full))
    out = folder / "out"
    written = run_study(
        out,
        seeds=2,
        jobs=1,
        leaderboard=folder / "board.yaml",
        full_setting=folder / "full.yaml",
        progress=False,
    )
    with open(written["gap"], newline="") as f:
        gap = {(r["robot"], r["task"]): r for r in csv.DictReader(f)}
    with open(written["peaking"], newline="") as f:
        peaking = {r["robot"]: r for r in csv.DictReader(f)}
    return written, gap, peaking


def test_gap_per_robot(study):
    """Every robot runs the scaled circle and point in both modes; on the circle the Husky's
    skid leaves a steady error in mujoco more than ten times the differential robots' (in
    tracks), while the sampled mode tracks it exactly on every robot."""
    written, gap, _ = study
    robots = ("diffdrive", "burger", "husky")
    assert set(gap) == {(r, t) for r in robots for t in ("circle", "point")}
    for row in gap.values():
        assert row["sampled_status"] == row["mujoco_status"] == "ok"
        assert int(row["ticks"]) == (3001 if row["task"] == "circle" else 401)
        assert 0.0 < float(row["gap_position_rms"]) <= float(row["gap_position_max"])
    track = {"diffdrive": 0.33, "burger": 0.16, "husky": 0.555}
    final = {r: float(gap[r, "circle"]["mujoco_final_error"]) / b for r, b in track.items()}
    # results/robots/README.md: 0.145 m (0.26 tracks) against 0.0060 and 0.0025 m
    assert math.isclose(final["husky"] * 0.555, 0.145, rel_tol=0.01), final
    assert final["husky"] > 10 * max(final["diffdrive"], final["burger"]), final
    for r in robots:  # the sampled mode tracks the circle exactly, the gap is the dynamics'
        assert float(gap[r, "circle"]["sampled_final_error"]) < 0.01 * track[r]
    md = written["table"].read_text()
    assert "| husky | 0.5698 | 1.682 | 0.555 m |" in md
    assert written["figure"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_peaking_rows_and_effective_track(study):
    written, _, peaking = study
    assert set(peaking) == {"diffdrive", "burger", "husky"}
    for row in peaking.values():
        assert row["seeds"] == "2" and row["ticks"] == "1201"
        assert row["statuses"] == "ok 2"
    md = written["table"].read_text()
    line = next(x for x in md.splitlines() if x.startswith("| husky | 0.5698"))
    eff = float(line.split("|")[5].split("m")[0])
    assert math.isclose(eff, 1.060, rel_tol=0.003)  # docs/robots.md: 1.060 m, 1.91 × b
