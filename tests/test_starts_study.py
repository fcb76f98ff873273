"""The random-starts study: the start generator, the sweep files it writes, and the
success / percentile arithmetic on a tiny synthetic runs.csv."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import leaderboard_data

from mjchain.plots_sweep import plot_sweep
from mjchain.studies.leaderboard import load_leaderboard
from mjchain.studies.sweeps import (
    STARTS_SEED,
    read_rows,
    ring_starts,
    start_statistics,
    starts_sweep_text,
    write_starts_study,
)
from mjchain.sweep import load_sweep

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "scenarios" / "sweeps"


def test_ring_starts_are_on_the_ring_with_headings_in_range_and_reproducible():
    center = {"x": 0.3, "y": -2.0, "theta": -0.5}
    starts = ring_starts(center, radius=1.5, n=100, seed=STARTS_SEED)
    assert len(starts) == 100
    for p in starts:
        assert math.hypot(p["x"] - 0.3, p["y"] + 2.0) == pytest.approx(1.5, abs=1e-12)
        assert -math.pi <= p["theta"] < math.pi
    assert ring_starts(center, 1.5, 100, STARTS_SEED) == starts  # the same seed, the same list
    assert ring_starts(center, 1.5, 100, STARTS_SEED + 1) != starts
    # spread round the ring and over the headings (uniform draws, not a degenerate set)
    angles = np.array([math.atan2(p["y"] + 2.0, p["x"] - 0.3) for p in starts])
    assert np.histogram(angles, bins=4, range=(-math.pi, math.pi))[0].min() >= 10
    assert (
        np.histogram([p["theta"] for p in starts], bins=4, range=(-math.pi, math.pi))[0].min() >= 10
    )


@pytest.mark.parametrize("task", ["circle", "point"])
def test_committed_sweep_files_are_the_generators_and_the_leaderboards_controllers(task):
    path = SWEEPS / f"starts-{task}.yaml"
    assert path.read_text() == starts_sweep_text(task, SWEEPS)
    spec = yaml.safe_load(path.read_text())
    assert spec["modes"] == ["sampled", "mujoco"]
    board = load_leaderboard(ROOT / "scenarios" / "leaderboard" / "leaderboard.yaml")
    assert spec["grid"]["controller"] == [c["controller"] for c in board.controllers.values()]
    ref = board.tasks[task]["reference"]["start"]
    assert spec["grid"]["robot.start"] == ring_starts(ref)


def _write_runs(folder: Path, rows: list[dict]) -> None:
    folder.mkdir(parents=True)
    cols = ["run", "point", "controller", "robot.start", "seed", "mode", "status"]
    cols += ["final_position_error", "final_heading_error"]
    with open(folder / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for i, r in enumerate(rows):
            w.writerow(
                {
                    "run": i,
                    "point": i,
                    "controller": json.dumps({"kind": r["kind"], "k1": 0.2}),
                    "robot.start": json.dumps({"x": 1.5, "y": 0.0, "theta": 0.0}),
                    "seed": 0,
                    "mode": r["mode"],
                    "status": r["status"],
                    "final_position_error": "" if r["pos"] is None else repr(r["pos"]),
                    "final_heading_error": "" if r["head"] is None else repr(r["head"]),
                }
            )


SYNTHETIC = [
    # mujoco k_exponential: 2 full successes, one too far, one with a heading too large,
    # one diverged with no error recorded
    {"mode": "mujoco", "kind": "k_exponential", "status": "ok", "pos": 0.01, "head": 0.05},
    {"mode": "mujoco", "kind": "k_exponential", "status": "ok", "pos": 0.02, "head": -0.09},
    {"mode": "mujoco", "kind": "k_exponential", "status": "ok", "pos": 0.1, "head": 0.0},
    {"mode": "mujoco", "kind": "k_exponential", "status": "ok", "pos": 0.04, "head": -0.5},
    {"mode": "mujoco", "kind": "k_exponential", "status": "diverged", "pos": None, "head": None},
    # sampled kanayama: close but stalled, and one at exactly the tolerance
    {"mode": "sampled", "kind": "kanayama", "status": "stalled", "pos": 0.001, "head": 0.0},
    {"mode": "sampled", "kind": "kanayama", "status": "ok", "pos": 0.05, "head": 0.1},
]


@pytest.mark.slow
def test_start_statistics_on_a_synthetic_runs_csv(tmp_path):
    _write_runs(tmp_path / "starts-point", SYNTHETIC)
    rows = read_rows(tmp_path / "starts-point")
    point = {(s["mode"], s["controller"]): s for s in start_statistics(rows, heading_tol=0.1)}
    assert list(point) == [("sampled", "kanayama"), ("mujoco", "k_exponential")]  # mode order
    k = point[("mujoco", "k_exponential")]
    assert k["runs"] == 5
    assert k["success"] == pytest.approx(2 / 5)
    assert k["success_position"] == pytest.approx(3 / 5)
    assert k["diverged"] == pytest.approx(1 / 5) and k["stalled"] == 0
    assert k["no_error"] == 1
    assert k["median"] == pytest.approx(0.03)  # of 0.01, 0.02, 0.04, 0.1
    assert k["p90"] == pytest.approx(0.04 + 0.7 * 0.06)  # linear: rank 0.9 × 3 = 2.7
    assert k["heading_median"] == pytest.approx(0.07)  # of |0.05|, |-0.09|, 0, |-0.5|
    kan = point[("sampled", "kanayama")]
    assert (kan["success"], kan["success_position"], kan["stalled"]) == (0.5, 0.5, 0.5)
    # without a heading criterion (the circle) the heading does not count
    circle = {(s["mode"], s["controller"]): s for s in start_statistics(rows)}
    assert circle[("mujoco", "k_exponential")]["success"] == pytest.approx(3 / 5)

    _write_runs(tmp_path / "starts-circle", SYNTHETIC[:3])
    written = write_starts_study(tmp_path)
    text = written["summary"].read_text()
    assert "success (ok, pos ≤ 0.05 m, \\|heading\\| ≤ 0.1 rad)" in text
    assert "| mujoco | k_exponential | 5 | 40 % | 60 % | 0.03 | 0.082 |" in text
    assert "| mujoco | k_exponential | 3 | 67 % | 67 % |" in text  # the circle
    assert written["figure"].stat().st_size > 10_000


def test_the_sweep_figure_takes_whole_block_axes(tmp_path):
    """A sweep over `controller` × `robot.start` (mappings as values) draws its heatmaps."""
    (tmp_path / "base.yaml").write_text(json.dumps(leaderboard_data("point", "k_exponential")))
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: s\nbase: base.yaml\nmodes: [sampled]\ngrid:\n"
        "  controller:\n    - {kind: polar}\n    - {kind: kanayama}\n"
        "  robot.start:\n    - {x: 1.5, y: 0.0, theta: 0.0}\n    - {x: 0.0, y: 1.5, theta: 1.0}\n"
    )
    sweep = load_sweep(path)
    rows = [
        {"run": p.index, "point": p.index, "mode": "sampled", "status": "ok", **p.values}
        | {"peaking_onset": None, "final_position_error": 0.1 * (p.index + 1)}
        for p in sweep.points
    ]
    out = plot_sweep(sweep, rows, tmp_path / "figure.png")
    assert out.stat().st_size > 10_000


def test_sweep_study_make_starts_writes_into_any_folder(tmp_path, capsys):
    """``mjchain sweep-study make-starts FOLDER``: the committed files' grid, with the base
    named relative to FOLDER (the bundled leaderboard, wherever mjchain is installed)."""
    from mjchain.cli import main
    from mjchain.studies.leaderboard import LEADERBOARD_FILE

    folder = tmp_path / "elsewhere" / "sweeps"
    folder.mkdir(parents=True)
    assert main(["sweep-study", "make-starts", str(folder)]) == 0
    assert "wrote" in capsys.readouterr().out
    for task in ("circle", "point"):
        made = yaml.safe_load((folder / f"starts-{task}.yaml").read_text())
        committed = yaml.safe_load((SWEEPS / f"starts-{task}.yaml").read_text())
        assert made["grid"] == committed["grid"]
        base, cell = made["base"].split("#")
        assert (folder / base).resolve() == LEADERBOARD_FILE.resolve()
        assert cell == f"{task}/k_exponential"
    assert main(["sweep-study", "make-starts"]) == 2  # the folder is required
