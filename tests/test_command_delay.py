"""`mjchain.physics.CommandDelay`: one queue for a single run's pair of floats and a batch's
(n, 2) commands, each run of a batch delayed by its own ``latency_ticks``."""

from __future__ import annotations

import numpy as np

from mjchain.physics import CommandDelay


def test_single_run_delay_returns_the_command_sent_ticks_before():
    delay = CommandDelay(2, (0.0, 0.0))
    out = [delay((float(k), -float(k))) for k in range(1, 5)]
    assert out == [(0.0, 0.0), (0.0, 0.0), (1.0, -1.0), (2.0, -2.0)]
    assert CommandDelay(0, (0.0, 0.0))((3.0, 4.0)) == (3.0, 4.0)


def test_each_run_of_a_batch_gets_its_own_depth_and_keep_drops_rows():
    depth = np.array([0, 1, 2, 2])
    delay = CommandDelay(depth, np.zeros((4, 2)))
    sent = [np.arange(8.0).reshape(4, 2) + 10.0 * k for k in range(1, 6)]
    got = [delay(c) for c in sent[:3]]
    for k, g in enumerate(got):  # run i gets the command of tick k − depth[i], 0 before
        for i, d in enumerate(depth.tolist()):
            want = sent[k - d][i] if k >= d else np.zeros(2)
            assert np.array_equal(g[i], want), (k, i)
    delay.keep(np.array([1, 3]))  # runs 1 (depth 1) and 3 (depth 2) go on
    g = delay(sent[3][[1, 3]])
    assert np.array_equal(g, np.stack([sent[2][1], sent[1][3]]))
    # one depth for every run: the plain queue
    same = CommandDelay(np.array([1, 1]), np.zeros((2, 2)))
    assert same.depth is None and np.array_equal(same(np.ones((2, 2))), np.zeros((2, 2)))
