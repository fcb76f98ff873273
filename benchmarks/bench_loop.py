"""The mujoco closed loop against the physics limit: simulated seconds per wall second.

    python benchmarks/bench_loop.py [--reps 9] [SCENARIO]

*Physics limit*: the scenario's robot (`mjchain.modes.mujoco_mode.load_robot`), at the start pose,
stepped with constant wheel commands (the reference's ``(vr, ωr)`` mapped to wheel speeds) for
the run's number of physics steps by one ``mujoco.mj_step(m, d, nstep=N)`` and nothing else.
*Mode*: `mjchain.modes.mujoco_mode.run` (robot loading, controller, wheel mapping, recording);
*mode + log*: `mjchain.runner.execute` with the MCAP log (what ``mjchain run --mode mujoco``
does). The three are timed in turn, ``--reps`` times, and the medians are printed with each one's
simulated seconds per wall second, its ratio to the physics limit, and the Python time per
control tick beyond the physics. Wall-clock timings: run it on a quiet
machine.

    python benchmarks/bench_loop.py --against CHECKOUT [--reps 15] [--runs 20] [--mujoco-runs 7]
                                    [SCENARIO]

*Against another checkout* (e.g. ``git worktree add ../base <commit>``): the single runs of the
``sampled`` mode (`mjchain.modes.get_mode`, no log) and of the ``mujoco`` mode, each checkout's
own code imported by a subprocess of its own (``--worker``), the two checkouts in turn
(alternating which goes first), ``--reps`` times. Each subprocess loads the scenario (SCENARIO
relative to each checkout; default its ``scenarios/paper/fig2-circle-kexp.yaml``), makes one
warm-up run of each mode, then times ``--runs`` sampled and ``--mujoco-runs`` mujoco runs in
CPU time (`time.process_time`, which other jobs on the machine inflate less than wall time) and
reports the best of them per control tick (other jobs only ever add time): the sampled mode's
whole loop, and the mujoco mode's whole loop and its cost beyond its physics (the run's CPU time
less that of the same number of ``mj_step`` calls at constant wheel commands, the *physics
limit* above: a difference of two noisy figures, for information). Prints
each repetition, the medians over repetitions and the ratio this checkout / the other (the
median of the repetitions' ratios, with their range), and the ratio of the best repetitions:
above 1 this checkout is slower. On a shared machine a whole subprocess can run 30–60 % slow
(another job on its core): the median of 15 or more repetitions and the best ratio hold.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = Path("scenarios") / "paper" / "fig2-circle-kexp.yaml"
DEFAULT = ROOT / SCENARIO


def physics_only(scenario, clock=time.perf_counter) -> tuple[float, int, float]:
    """Time (s, by ``clock``) of the run's physics steps alone, the step count and the
    timestep (s)."""
    import mujoco

    from mjchain.modes import mujoco_mode
    from mjchain.scenario import steps_per_tick
    from mjchain.wheels import wheel_speeds

    robot = mujoco_mode.load_robot(scenario)
    nstep = steps_per_tick(scenario.dt, robot.timestep)
    steps = scenario.n_ticks * nstep
    start, ref = scenario.spec.robot.start, scenario.reference.at(0.0)
    geo = robot.geometry
    wl, wr = wheel_speeds(ref.v, ref.omega, geo.wheel_radius, geo.track_width)
    robot.reset(start.x, start.y, start.theta)
    robot.set_wheel_speeds(wl, wr)
    m, d = robot.model, robot.data
    t0 = clock()
    mujoco.mj_step(m, d, nstep=steps)
    return clock() - t0, steps, robot.timestep


def worker(checkout: Path, scenario_path: Path, runs: int, mujoco_runs: int) -> int:
    """One checkout's figures (``--worker``): its own code imported, one warm-up run of each
    mode, then ``runs`` sampled and ``mujoco_runs`` mujoco runs in CPU time; prints one JSON
    line of the best per tick."""
    sys.path.insert(0, str(checkout))
    import mjchain

    where = Path(mjchain.__file__).resolve().parent.parent
    if where != checkout.resolve():
        raise SystemExit(f"imported mjchain from {where}, not {checkout}")
    from mjchain.modes import get_mode
    from mjchain.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    sampled, mujoco_run = get_mode("sampled"), get_mode("mujoco")
    ticks = scenario.n_ticks + 1
    for mode in (sampled, mujoco_run):  # warm-up: imports, caches
        assert mode(scenario).status == "ok"
    clock = time.process_time
    samp, muj, phys = [], [], []
    for i in range(max(runs, mujoco_runs)):
        if i < runs:
            t0 = clock()
            sampled(scenario)
            samp.append(clock() - t0)
        if i < mujoco_runs:
            t0 = clock()
            mujoco_run(scenario)
            muj.append(clock() - t0)
            phys.append(physics_only(scenario, clock)[0])
    sampled_tick = min(samp) / ticks * 1e6
    mujoco_tick = min(muj) / ticks * 1e6
    physics_tick = min(phys) / ticks * 1e6
    print(json.dumps({"sampled": sampled_tick, "mujoco_mode": mujoco_tick,
                      "mujoco": mujoco_tick - physics_tick, "physics": physics_tick}))  # fmt: skip
    return 0


def against(other: Path, scenario: Path, reps: int, runs: int, mujoco_runs: int) -> int:
    """This checkout against ``other``, alternately in subprocesses (see the module's doc)."""
    checkouts = {"this": ROOT, "other": other.resolve()}
    env = dict(os.environ, PYTHONHASHSEED="0")
    env.pop("PYTHONPATH", None)
    figures: dict[str, list[dict]] = {"this": [], "other": []}
    print(f"this  = {ROOT} ({_commit(ROOT)})\nother = {checkouts['other']} "
          f"({_commit(checkouts['other'])})\nscenario {scenario}, {reps} repetitions of "
          f"{runs} sampled and {mujoco_runs} mujoco runs each (CPU time, the best per control "
          "tick)")  # fmt: skip
    for rep in range(reps):
        order = ("other", "this") if rep % 2 == 0 else ("this", "other")
        for name in order:
            root = checkouts[name]
            cmd = [sys.executable, __file__, "--worker", str(root), "--runs", str(runs),
                   "--mujoco-runs", str(mujoco_runs),
                   str(scenario if scenario.is_absolute() else root / scenario)]  # fmt: skip
            p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
            if p.returncode != 0:
                raise SystemExit(f"{name} ({root}): exit {p.returncode}\n{p.stderr}")
            figures[name].append(json.loads(p.stdout.splitlines()[-1]))
        a, b = figures["this"][-1], figures["other"][-1]
        print(f"  rep {rep + 1}: sampled {a['sampled']:6.2f} / {b['sampled']:6.2f} µs per tick "
              f"= {a['sampled'] / b['sampled']:.3f}; mujoco beyond physics {a['mujoco']:6.2f} "
              f"/ {b['mujoco']:6.2f} µs = {a['mujoco'] / b['mujoco']:.3f}")  # fmt: skip
    for key, label in (("sampled", "sampled mode, whole loop"),
                       ("mujoco_mode", "mujoco mode, whole loop"),
                       ("mujoco", "mujoco mode, beyond the physics"),
                       ("physics", "mujoco physics (5 mj_step)")):  # fmt: skip
        this = [f[key] for f in figures["this"]]
        other_ = [f[key] for f in figures["other"]]
        ratios = [a / b for a, b in zip(this, other_, strict=True)]
        best, best_other = min(this), min(other_)
        print(f"{label:32s} this {statistics.median(this):6.2f}  other "
              f"{statistics.median(other_):6.2f} µs per tick  ratio this/other "
              f"{statistics.median(ratios):.3f} ({min(ratios):.3f}–{max(ratios):.3f}); "
              f"best {best:.2f} / {best_other:.2f} = {best / best_other:.3f}")  # fmt: skip
    return 0


def _commit(root: Path) -> str:
    p = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty"],
                       capture_output=True, text=True)  # fmt: skip
    return p.stdout.strip() or "not a git checkout"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scenario", nargs="?", type=Path, default=None)
    p.add_argument("--reps", type=int, default=None, help="repetitions (≥ 5), medians reported")
    p.add_argument("--against", type=Path, help="another checkout to compare single runs with")
    p.add_argument("--runs", type=int, default=20, help="sampled runs per subprocess (--against)")
    p.add_argument("--mujoco-runs", type=int, default=7, help="mujoco runs per subprocess")
    p.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker is not None:
        return worker(args.worker, args.scenario, args.runs, args.mujoco_runs)
    if args.against is not None:
        return against(args.against, args.scenario or SCENARIO, args.reps or 15, args.runs,
                       args.mujoco_runs)  # fmt: skip
    args.reps = args.reps or 9
    if args.reps < 5:
        p.error("--reps must be at least 5")
    sys.path.insert(0, str(ROOT))
    from mjchain.modes import mujoco_mode
    from mjchain.runner import execute
    from mjchain.scenario import load_scenario

    args.scenario = args.scenario or DEFAULT
    scenario = load_scenario(args.scenario)
    ticks = scenario.n_ticks + 1
    phys, mode, logged = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        mujoco_mode.run(scenario)  # warm-up: imports, caches
        for _ in range(args.reps):  # in turn, so that drifts in machine load hit all three
            wall, steps, h = physics_only(scenario)
            phys.append(wall)
            t0 = time.perf_counter()
            mujoco_mode.run(scenario)
            mode.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            execute(scenario, ("mujoco",), out, force=True, log=True)
            logged.append(time.perf_counter() - t0)
    sim = steps * h
    limit = statistics.median(phys)
    print(
        f"{args.scenario.name}: {sim:g} simulated s, {steps} physics steps of {h:g} s, "
        f"{ticks} control ticks; medians of {args.reps}"
    )
    print(
        f"physics limit  {limit:.3f} s  {sim / limit:7.1f} sim-s/s  "
        f"({limit / steps * 1e6:.2f} µs per mj_step)"
    )
    for name, times in (("mode", mode), ("mode + log", logged)):
        wall = statistics.median(times)
        print(
            f"{name:14s} {wall:.3f} s  {sim / wall:7.1f} sim-s/s  ratio {limit / wall:.3f}  "
            f"(+{(wall - limit) / ticks * 1e6:.1f} µs per tick beyond the physics)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
