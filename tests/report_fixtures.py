"""Results folders for the report's tests: a small task-families leaderboard in the public
format (`instances.csv`, `scores.csv`, `submission.json`: docs/leaderboard.md) with known
numbers, and a logged run."""

from __future__ import annotations

import csv
import json
from pathlib import Path

TASKS = ("circle", "point")
CONTROLLERS = ("k_exponential", "kanayama", "polar")
MODES = ("sampled", "mujoco")
INSTANCES = 6
# score of instance i of (task, controller, mode): base + 0.01 i; kanayama and polar tie on
# the point (the same base, in both modes): their rank is shared; overall, k_exponential and
# kanayama tie (0.625 each)
BASE = {
    ("circle", "k_exponential"): 0.40,
    ("circle", "kanayama"): 0.90,
    ("circle", "polar"): 0.10,
    ("point", "k_exponential"): 0.80,
    ("point", "kanayama"): 0.30,
    ("point", "polar"): 0.30,
}
SCORE_COLUMNS = (
    "task",
    "controller",
    "mode",
    "robot",
    "n",
    "success_rate",
    "success_lo",
    "success_hi",
    "score_mean",
    "score_lo",
    "score_hi",
    "rank",
)


def _write(path: Path, columns, rows) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, columns)
        w.writeheader()
        w.writerows(rows)


def families_board(folder: Path) -> Path:
    """A task-families leaderboard folder with known scores and one tie."""
    folder.mkdir(parents=True)
    instances, scores = [], []
    for task in TASKS:
        for mode in MODES:
            means = {}
            for c in CONTROLLERS:
                vals = [BASE[task, c] + 0.01 * i for i in range(INSTANCES)]
                for i, v in enumerate(vals):
                    instances.append(
                        {
                            "task": task,
                            "controller": c,
                            "mode": mode,
                            "robot": "diffdrive",
                            "instance": i,
                            "seed": 1000 + i,
                            "robot.start.x": -1.0 + 0.1 * i,
                            "robot.start.theta": 0.05 * i,
                            "status": "ok",
                            "success": v > 0.35,
                            "score": v,
                            "final_position_error": 0.001 * (1 + i) / v,
                            "final_heading_error": 0.002 * i,
                        }
                    )
                means[c] = sum(vals) / len(vals)
            for c in CONTROLLERS:
                m = means[c]
                rank = 1 + sum(1 for x in means.values() if x > m + 1e-12)
                scores.append(
                    {
                        "task": task,
                        "controller": c,
                        "mode": mode,
                        "robot": "diffdrive",
                        "n": INSTANCES,
                        "success_rate": 1.0 if m > 0.35 else 0.0,
                        "success_lo": 0.61 if m > 0.35 else 0.0,
                        "success_hi": 1.0 if m > 0.35 else 0.39,
                        "score_mean": m,
                        "score_lo": m - 0.02,
                        "score_hi": m + 0.02,
                        "rank": rank,
                    }
                )
    overall = {c: sum(BASE[t, c] + 0.025 for t in TASKS) / len(TASKS) for c in CONTROLLERS}
    for mode in MODES:
        for c in CONTROLLERS:
            m = overall[c]
            scores.append(
                {
                    "task": "all",
                    "controller": c,
                    "mode": mode,
                    "robot": "diffdrive",
                    "n": INSTANCES * len(TASKS),
                    "success_rate": 0.5,
                    "success_lo": 0.25,
                    "success_hi": 0.75,
                    "score_mean": m,
                    "score_lo": m - 0.03,
                    "score_hi": m + 0.03,
                    "rank": 1 + sum(1 for x in overall.values() if x > m + 1e-12),
                }
            )
    columns = list(instances[0])
    _write(folder / "instances.csv", columns, instances)
    _write(folder / "scores.csv", SCORE_COLUMNS, scores)
    (folder / "submission.json").write_text(
        json.dumps(
            {
                "benchmark_id": "diffdrive:score-1:tasks-1:seed-0",
                "seed": 0,
                "versions": {"mjchain": "0.3.0", "mujoco": "4.0.1"},
                "cpu": "Test CPU 9000",
                "wall_time": 123.4,
            }
        )
    )
    (folder / "leaderboard.md").write_text("# Leaderboard\n\n| a | b |\n| --- | --- |\n| 1 | 2 |\n")
    return folder


def logged_run(folder: Path) -> Path:
    """A 5 s run of the paper's Fig. 2 circle (K-exponential) in the sampled mode, with its
    log: a folder as ``mjchain run --out`` writes it."""
    from conftest import variant

    import mjchain

    mjchain.run(variant("fig2-circle-kexp", duration=5.0), modes=["sampled"], log_dir=folder)
    return folder
