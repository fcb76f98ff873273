"""A batch of drawn family instances is `mjchain run` of the written instances, bit for bit
(issue 28, "Done when"; issue 29, "an instance is an ordinary scenario").

For every task of the leaderboard: 8 instances drawn from the public seed (each its own start,
reference, disturbance times and sizes, latency, friction, mass, pose noise and seed), a
controller of the roster each, are one batch (one `batch_key`) per mode the task runs in; each
batched row equals the summary entry of its written scenario file run as `mjchain run` runs it
(`load_scenario` then `run_scenario`), exactly (``==`` on floats: no tolerance).
"""

from __future__ import annotations

import pytest

from mjchain.batch import batch_key, run_batch
from mjchain.runner import run_scenario
from mjchain.scenario import load_scenario
from mjchain.studies.board import board_runs, write_instances
from mjchain.studies.tasks import load_leaderboard, robot_scales
from mjchain.summary import run_row

BOARD = load_leaderboard()
INSTANCES = 8
CELLS = [
    (t, m)
    for t in ("kidnap", "stop-and-go", "circle", "point", "push", "slip")
    for m in ("sampled", "mujoco")
]


@pytest.mark.slow
@pytest.mark.parametrize(("task", "mode"), CELLS)
def test_family_batch_is_mjchain_run_of_its_instances(task, mode, tmp_path):
    runs = board_runs(BOARD, robot_scales(None), BOARD.seed, INSTANCES, [task], (mode,))
    if not runs:  # (push, slip: the mujoco mode only)
        assert mode == "sampled" and task in ("push", "slip")
        return
    controllers = list(BOARD.controllers)
    runs = [r for r in runs if r.controller == controllers[r.instance % len(controllers)]]
    assert len(runs) == INSTANCES
    scenarios = [r.scenario for r in runs]
    # the instances differ (their drawn parameters), and still make one batch
    assert len({repr(r.data) for r in runs}) == INSTANCES
    assert len({batch_key(s, mode) for s in scenarios}) == 1
    outcomes, _ = run_batch(mode, [(s, s.spec.seed) for s in scenarios])
    files = write_instances(runs, tmp_path)
    for f, o in zip(files, outcomes, strict=True):
        single = load_scenario(f)
        want = run_row(run_scenario(single, (mode,)).summary["modes"][mode])
        assert set(o) == set(want), (f, set(o) ^ set(want))
        for key in want:
            assert o[key] == want[key], (f, key, o[key], want[key])
