"""The batch against its floors (issue 28, item 3): ratios measured in one run, interleaved.

    python benchmarks/bench_floor.py [--reps 3] [--runs 1000] [--instances 64]

- *floor*: the bare numpy loop of the paper's Fig. 2 closed loop (`bare_loop`: the chained
  transform, the K-exponential law with Euler ``x2d``, exact arcs, six per-tick arrays
  recorded) over the same starts as the sweep: its time per run and tick, and the largest
  difference of its final position errors from the batch's (a check that it is the same loop);
- sampled: `mjchain.batch.run_batch` of those ``--runs`` runs (the sweep's batch) and the whole
  `mjchain.sweep.run_sweep` call, each against the floor per run and tick (targets ≤ 1.5× and
  ≤ 2.5×);
- tasks: ``--instances`` family instances (drawn from the board's seed: distinct parameters)
  of the leaderboard's kidnap and stop-and-go tasks (sampled) and push and slip (mujoco),
  K-exponential controller, one batch each,
  batched against their single runs (`mjchain.runner.run_scenario`, summary included): the
  per-run throughput ratio (targets ≥ 10× sampled, ≥ 1.5× mujoco; ``--threads``: the mujoco
  batch's threads, the single runs on one).

Each line prints the 1-minute load average seen while it was measured (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_sweep import FIG2, grid_of_starts, sweep_file  # noqa: E402


def bare_loop(x, y, theta, ref, k1, k2, k3, K, epsilon, dt, n):
    """The Fig. 2 closed loop over runs ``(x, y, theta)`` (arrays, m, m, rad): ``ref`` the
    reference's columns per tick (``x1r, x2r, x3r, u1r, u2r, xr, yr, vr``, arrays of n + 1),
    gains ``k1 … K`` and ``epsilon`` (x2d(0)), ``n`` ticks of ``dt`` s. Records ``V``, the
    oscillator rate, the control deviation, ``v``, ``ω`` and the position error per tick;
    returns the last tick's error."""
    m = len(x)
    rec = np.empty((6, n + 1, m))
    x2d = None
    x1r, x2r, x3r, u1r, u2r, xr, yr, _ = ref
    err = None
    for k in range(n + 1):
        c, s = np.cos(theta), np.sin(theta)
        x1e = theta - x1r[k]
        x2e = x * c + y * s - x2r[k]
        x3 = x * s - y * c
        x3e = x3 - x3r[k]
        if x2d is None:  # the K-exponential rule for x2d(0), ε = epsilon
            o = np.sqrt(x1e * x1e + x2e * x2e + x3e * x3e)
            x2d = np.sqrt(-x1e * x1e + np.sqrt(x1e**4 + o ** (4.0 * epsilon)))
        V = 0.5 * (x1e * x1e + x2d * x2d)
        W = V + K
        e2 = x2e - x2d
        z = 2.0 * x3e - x1e * x2e - 2.0 * x2r[k] * x1e
        rate = k3 * z / W
        x2d_dot = -k1 * x2d + rate * x1e
        u1 = u1r[k] - k1 * x1e - rate * x2d
        u2 = u2r[k] + x2d_dot - k2 * e2
        v, w = u2 + u1 * x3, u1
        err = np.hypot(x - xr[k], y - yr[k])
        rec[0, k], rec[1, k], rec[3, k], rec[4, k], rec[5, k] = V, np.abs(rate), v, w, err
        rec[2, k] = np.maximum(np.abs(u1 - u1r[k]), np.abs(u2 - u2r[k]))
        if k == n:
            break
        x2d = x2d + x2d_dot * dt
        half = 0.5 * w * dt
        chord = dt * np.sin(half) / half
        mid = theta + half
        x, y, theta = x + v * chord * np.cos(mid), y + v * chord * np.sin(mid), theta + w * dt
    return err


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def floor_and_sampled(reps: int, runs: int) -> None:
    from mjchain.batch import run_batch
    from mjchain.registry import dump_params
    from mjchain.sweep import load_sweep, run_sweep

    nx = 40 if runs >= 1000 else max(1, runs // 25)
    ny = runs // nx
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = sweep_file(folder, "floor", FIG2, "modes: [sampled]\n" + grid_of_starts(nx, ny))
        sweep = load_sweep(path)
        batch = [(p.scenario, p.scenario.spec.seed) for p in sweep.points]
        s0 = batch[0][0]
        p = dump_params(s0.params)
        dt, n = s0.dt, s0.n_ticks
        r = s0.reference.at(np.arange(n + 1, dtype=np.int64) * dt)
        ref = [np.broadcast_to(a, (n + 1,)) for a in (r.x1, r.x2, r.x3, r.u1, r.u2, r.x, r.y, r.v)]
        starts = [s.spec.robot.start for s, _ in batch]
        from mjchain.transform import nearest_angle

        x0 = np.array([q.x for q in starts])
        y0 = np.array([q.y for q in starts])
        th0 = np.array([nearest_angle(q.theta, r.theta[0]) for q in starts])
        ticks = len(batch) * (n + 1)
        gains = [p[k] for k in ("k1", "k2", "k3", "K", "epsilon")]
        floor, bat, whole = [], [], []
        for i in range(reps):
            t0 = time.perf_counter()
            e_floor = bare_loop(x0, y0, th0, ref, *gains, dt, n)
            floor.append((time.perf_counter() - t0, load()))
            t0 = time.perf_counter()
            outcomes, _ = run_batch("sampled", batch)
            bat.append((time.perf_counter() - t0, load()))
            t0 = time.perf_counter()
            run_sweep(sweep, folder / f"out{i}", jobs=1, progress=False)
            whole.append((time.perf_counter() - t0, load()))
        e_batch = np.array([o["final_position_error"] for o in outcomes])
        f = statistics.median(t for t, _ in floor)
        b = statistics.median(t for t, _ in bat)
        w = statistics.median(t for t, _ in whole)
        print(
            f"floor (bare numpy loop, {len(batch)} runs × {n + 1} ticks): {f:.3f} s, "
            f"{f / ticks * 1e6:.3f} µs per run and tick; final errors within "
            f"{np.max(np.abs(e_floor - e_batch)):.2g} m of the batch's  [{floor[-1][1]}]"
        )
        print(
            f"sampled run_batch: {b:.3f} s = {b / f:.2f}× the floor (target ≤ 1.5×)  [{bat[-1][1]}]"
        )
        print(
            f"whole run_sweep:   {w:.3f} s = {w / f:.2f}× the floor (target ≤ 2.5×)  "
            f"[{whole[-1][1]}]"
        )


def instances(task: str, count: int, mode: str) -> list:
    """The first ``count`` family instances of a leaderboard task (drawn from the board's
    public seed: each its own start, reference, disturbance, latency, friction, mass, noise and
    seed) with the K-exponential controller."""
    from mjchain.studies.board import board_runs
    from mjchain.studies.tasks import load_leaderboard, robot_scales

    board = load_leaderboard()
    runs = board_runs(board, robot_scales(None), board.seed, count, [task], (mode,))
    return [r.scenario for r in runs if r.controller == "k_exponential"]


def tasks(reps: int, count: int, threads: int = 1) -> None:
    from mjchain.batch import run_batch
    from mjchain.runner import run_scenario

    for task, mode, singles in (
        ("kidnap", "sampled", 8),
        ("stop-and-go", "sampled", 8),
        ("push", "mujoco", 3),
        ("slip", "mujoco", 3),
    ):
        scen = instances(task, count, mode)
        one, many = [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            for s in scen[:singles]:
                run_scenario(s, (mode,))
            one.append(((time.perf_counter() - t0) / singles, load()))
            t0 = time.perf_counter()
            run_batch(mode, [(s, s.spec.seed) for s in scen], nthread=threads)
            many.append(((time.perf_counter() - t0) / count, load()))
        a = statistics.median(t for t, _ in one)
        b = statistics.median(t for t, _ in many)
        target = 10.0 if mode == "sampled" else 1.5
        on = f", batch on {threads} threads" if mode == "mujoco" and threads > 1 else ""
        print(
            f"{task} ({mode}, {count} instances{on}): single {a * 1e3:.1f} ms per run, batched "
            f"{b * 1e3:.2f} ms per run: {a / b:.1f}× (target ≥ {target:g}×)  [{many[-1][1]}]"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--instances", type=int, default=64)
    ap.add_argument("--threads", type=int, default=1, help="the mujoco batches' threads")
    ap.add_argument("--only", choices=("floor", "tasks"))
    args = ap.parse_args(argv)
    if args.only != "tasks":
        floor_and_sampled(args.reps, args.runs)
    if args.only != "floor":
        tasks(args.reps, args.instances, args.threads)
    return 0


if __name__ == "__main__":
    sys.exit(main())
