"""Every leaderboard cell batched is its single run, bit for bit (issue 28, "Everything batches").

Over the whole leaderboard (`mjchain.studies.tasks`: every task × every roster controller ×
every bundled robot) in the ``sampled`` and ``mujoco`` modes: one batch per task, robot and
mode holds the roster's controllers, and each of its rows (status, end time, message, every
flat figure, the disturbances' figures, the controller's own figures) equals the mode's entry
of that cell's single run's summary exactly (``==`` on floats: no tolerance). The tasks cover
every reference kind (``segments`` included) and every disturbance (kidnap, push, slip).
"""

from __future__ import annotations

import pytest

from mjchain.assets import DEFAULT_ROBOT, bundled_robots
from mjchain.batch import not_batched, run_batch
from mjchain.runner import run_scenario
from mjchain.studies.tasks import leaderboard_scenario, load_leaderboard
from mjchain.summary import FLAT_FIGURES, run_row

BOARD = load_leaderboard()
ROBOTS = [None, *sorted(n for n in bundled_robots() if n != DEFAULT_ROBOT)]  # None: the default
CELLS = [(t, r, m) for r in ROBOTS for t in BOARD.tasks for m in ("sampled", "mujoco")]


@pytest.mark.slow
@pytest.mark.parametrize(("task", "robot", "mode"), CELLS)
def test_leaderboard_cell_batched_is_its_single_run(task, robot, mode):
    scenarios = [leaderboard_scenario(task, c, robot=robot) for c in BOARD.controllers]
    assert all(not_batched(s, mode) is None for s in scenarios)
    outcomes, _ = run_batch(mode, [(s, s.spec.seed) for s in scenarios])
    kinds = set()
    for s, o in zip(scenarios, outcomes, strict=True):
        want = run_row(run_scenario(s, (mode,)).summary["modes"][mode])
        assert set(o) == set(want), (s.name, set(o) ^ set(want))
        for key in want:
            assert o[key] == want[key], (s.name, key, o[key], want[key])
        kinds.update(k for k in ("disturbances",) if k in o)
        kinds.update(k for k in ("switches",) if k in o.get("controller_figures", {}))
        assert len(FLAT_FIGURES) <= len(o)
    if s.spec.disturbances:  # (the disturbances' figures are compared, not absent)
        assert "disturbances" in kinds
    assert "switches" in kinds  # (the switching controller's own figures)
