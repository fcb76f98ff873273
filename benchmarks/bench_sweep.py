"""Sweep throughput against its targets (item 5): medians and ratios in one run.

    python benchmarks/bench_sweep.py [--reps 3] [--out results/sweeps/bench.md]

- sampled: a 1,000-run sweep of Fig. 2 (30 s, 100 Hz; the runs start from a 40 × 25 grid of
  poses) against the single sampled mode (median mode time of 10 singles, measured between
  the sweep's repetitions): per-run throughput ratio, target ≥ 15×; and the same in CPU time
  (the sweep's chunk against whole single runs with their figures), the ratio the shared
  machine's load moves least;
- mujoco: a 256-run sweep of the Fig. 2 full setting (noise seeds 0–255, cut to 10 s) on
  ``--threads`` threads, against the open-loop batch physics limit of the same 256 robots on
  the same threads (one `mujoco.rollout` call, constant controls), target ≥ 0.85×, and
  against the single-thread physics limit of one robot (``mj_step``), target ≥ 1.6×;
- Dask: a `LocalCluster` of 2 single-threaded workers against 1 on 8 chunks (a 128-run
  mujoco sweep), target ≥ 1.6×;
- memory: a 10,000-run sampled sweep of 30 s (`mjchain sweep` in a child process): its peak
  resident memory, target < 2 GB.

Every sweep time is the batch's own wall time from ``sweep.json`` (process start-up, file
checks and the figure excluded); the Dask time is from the first chunk sent to the last result.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "scenarios" / "paper" / "fig2-circle-kexp.yaml"
FULL = ROOT / "scenarios" / "peaking" / "circle-full.yaml"


def sweep_file(folder: Path, name: str, base: Path, body: str, duration: float | None = None):
    text = base.read_text()
    if duration is not None:
        text = text.replace("duration: 90.0", f"duration: {duration}")
    (folder / f"{name}-base.yaml").write_text(text)
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {name}-base.yaml\n{body}")
    return path


def grid_of_starts(nx: int, ny: int) -> str:
    xs = ", ".join(f"{v:.4f}" for v in np.linspace(-1.5, -0.5, nx))
    ys = ", ".join(f"{v:.4f}" for v in np.linspace(-1.5, -0.5, ny))
    return f"grid:\n  robot.start.x: [{xs}]\n  robot.start.y: [{ys}]\n"


def batch_time(path: Path, out: Path, mode: str, **kw) -> tuple[float, dict]:
    from mjchain.sweep import load_sweep, run_sweep

    res = run_sweep(load_sweep(path), out, progress=False, **kw)
    assert not res.interrupted
    return res.info["batch_wall_time"][mode], res.info


def bench_sampled(tmp: Path, reps: int) -> dict:
    """The 1,000-run sweep against single runs, interleaved repetition by repetition: in wall
    time (the sweep's own batch time against the single mode's), and in CPU time of this
    process (the sweep's one chunk, `mjchain.sweep.run_chunk` as a worker runs it, against
    whole single runs with their figures, `run_scenario(...)`), which the other jobs
    on a shared machine move far less than wall time."""
    from mjchain.modes import get_mode
    from mjchain.runner import run_scenario
    from mjchain.scenario import load_scenario
    from mjchain.sweep import load_sweep, plan_chunks, run_chunk

    path = sweep_file(tmp, "sampled1000", FIG2, "modes: [sampled]\n" + grid_of_starts(40, 25))
    scenario = load_scenario(FIG2)
    single = get_mode("sampled")
    sweep = load_sweep(path)
    (chunk,) = plan_chunks(sweep, {(i, "sampled") for i in range(1000)})
    runs = chunk.payload()
    singles, batches, cpu_singles, cpu_batches = [], [], [], []
    for _ in range(reps):
        singles += [single(scenario).wall_time for _ in range(10 // reps + 1)]
        batches.append(batch_time(path, tmp / "o-sampled", "sampled")[0])
        for _ in range(10 // reps + 1):
            c0 = time.process_time()
            run_scenario(scenario, ("sampled",))  # the run and its summary's figures
            cpu_singles.append(time.process_time() - c0)
        c0 = time.process_time()
        run_chunk("sampled", runs)
        cpu_batches.append(time.process_time() - c0)
    s, b = statistics.median(singles), statistics.median(batches)
    cs, cb = statistics.median(cpu_singles), statistics.median(cpu_batches)
    return {
        "single_mode_s": s,
        "batch_s": b,
        "runs": 1000,
        "us_per_run_tick": b / 1000 / (scenario.n_ticks + 1) * 1e6,
        "single_us_per_tick": s / (scenario.n_ticks + 1) * 1e6,
        "ratio": s / (b / 1000),
        "cpu_single_run_s": cs,
        "cpu_batch_s": cb,
        "cpu_ratio": cs / (cb / 1000),
    }


def open_loop(model, states, nsteps: int, nthread: int, calls: int = 10) -> float:
    """Constant controls over ``nsteps`` in ``calls`` rollout calls (one call would have to
    hold every state of every step: 184 MB for 256 robots × 5,000 steps, whose writing costs
    more than the calls), states carried from call to call."""
    per = nsteps // calls
    ctrl = np.full((len(states), per, model.nu), 5.0)
    out = np.empty((len(states), per, states.shape[1]))
    state = states.copy()
    models = [model] * len(states)
    with rollout.Rollout(nthread=nthread) as r:
        datas = [mujoco.MjData(model) for _ in range(nthread)]
        t0 = time.perf_counter()
        for _ in range(calls):
            r.rollout(models, datas, state, ctrl, nstep=per, state=out)
            state[:] = out[:, -1, :]
        return time.perf_counter() - t0


def one_robot(model, state, nsteps: int, robots: int = 64) -> float:
    """One robot's ``nsteps`` on one thread (``mj_step``): ``robots`` of them one after the
    other, per robot, so that it is timed over seconds, as the batches are (on a shared
    machine a 30 ms measurement gets a whole core more often than a 10 s one)."""
    d = mujoco.MjData(model)
    t0 = time.perf_counter()
    for _ in range(robots):
        mujoco.mj_setState(model, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        d.ctrl[:] = 5.0
        mujoco.mj_step(model, d, nsteps)
    return (time.perf_counter() - t0) / robots


def bench_mujoco(tmp: Path, reps: int, threads: int, n: int = 256) -> dict:
    from mjchain.modes.mujoco_mode import load_robot
    from mjchain.scenario import steps_per_tick
    from mjchain.sweep import load_sweep

    path = sweep_file(tmp, "mujoco256", FULL, f"modes: [mujoco]\nseeds: {n}\n", 10.0)
    scenario = load_sweep(path).points[0].scenario
    robot = load_robot(scenario)
    m = robot.model
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    p = scenario.spec.robot.start
    robot.reset(p.x, p.y, p.theta)
    st = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, robot.data, st, spec)
    nsteps = scenario.n_ticks * steps_per_tick(scenario.dt, robot.timestep)
    states = np.tile(st, (n, 1))
    out: dict = {"runs": n, "threads": threads, "physics_steps_per_run": nsteps}
    samples: dict[str, list[float]] = {"batch": [], "limit": [], "one": []}
    for _ in range(reps):
        samples["batch"].append(batch_time(path, tmp / "o-mujoco", "mujoco", jobs=threads)[0])
        samples["limit"].append(open_loop(m, states, nsteps, threads))
        samples["one"].append(one_robot(m, st, nsteps))
    med = {k: statistics.median(v) for k, v in samples.items()}
    out.update({f"{k}_s": v for k, v in med.items()})
    out["batch_vs_open_loop"] = med["limit"] / med["batch"]
    out["batch_vs_one_robot"] = med["one"] * n / med["batch"]
    return out


def bench_dask(tmp: Path, reps: int) -> dict:
    path = sweep_file(tmp, "dask128", FULL, "modes: [mujoco]\nseeds: 128\n", 10.0)
    walls: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(reps):
        for workers in (1, 2):
            out = tmp / f"o-dask{workers}"
            _, info = batch_time(path, out, "mujoco", jobs=workers, dask="local")
            walls[workers].append(info["dask_wall_time"])
    w1, w2 = statistics.median(walls[1]), statistics.median(walls[2])
    return {"chunks": 8, "one_worker_s": w1, "two_workers_s": w2, "ratio": w1 / w2}


def bench_memory(tmp: Path) -> dict:
    path = sweep_file(tmp, "sampled10000", FIG2, "modes: [sampled]\n" + grid_of_starts(100, 100))
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "mjchain", "sweep", str(path), "--out", str(tmp / "o-10k")]
    subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "MPLBACKEND": "Agg"})
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # KiB, the largest child
    info = json.loads((tmp / "o-10k" / "sweep.json").read_text())
    return {
        "runs": 10_000,
        "peak_rss_mb": max(peak, before) / 1024,
        "command_wall_s": wall,
        "batch_s": info["batch_wall_time"]["sampled"],
    }


def markdown(r: dict) -> str:
    s, m, d, mem = r["sampled"], r["mujoco"], r["dask"], r["memory"]
    ok = lambda v, t: "yes" if v >= t else "**no**"  # noqa: E731
    lines = [
        f"Measured {r['date']} on {r['cores']} cores (shared), mujoco {mujoco.__version__}, "
        f"git {r['commit']}; medians of {r['reps']} repetitions, each ratio from one run of "
        "`python benchmarks/bench_sweep.py`. Load average (1 min) "
        f"{r['load'][0]:.2f} at the start, {r['load'][1]:.2f} at the end: above "
        f"{r['cores']}, other jobs competed for the cores, which caps every parallel ratio.",
        "",
        "| target | measured | ratio | target | met |",
        "| --- | --- | --- | --- | --- |",
        f"| sampled: 1,000-run Fig. 2 sweep vs the single sampled mode (per run) | "
        f"batch {s['batch_s']:.2f} s ({s['us_per_run_tick']:.3f} µs per run and tick); single "
        f"{s['single_mode_s'] * 1e3:.1f} ms ({s['single_us_per_tick']:.2f} µs per tick) | "
        f"{s['ratio']:.1f}× | ≥ 15× | {ok(s['ratio'], 15)} |",
        "| sampled, in CPU time: the sweep's chunk (`run_chunk`, 1,000 runs) vs whole single "
        f"runs (`run_scenario(...)`) | batch {s['cpu_batch_s']:.2f} CPU s; one run "
        f"{s['cpu_single_run_s'] * 1e3:.1f} CPU ms (its figures included) | "
        f"{s['cpu_ratio']:.1f}× | ≥ 15× | {ok(s['cpu_ratio'], 15)} |",
    ]
    for b in ("batch",):
        lines += [
            f"| mujoco ({b}): 256 runs vs the open-loop batch limit, {m['threads']} threads | "
            f"batch {m[b + '_s']:.2f} s; limit {m['limit_s']:.2f} s | "
            f"{m[b + '_vs_open_loop']:.2f}× | ≥ 0.85× | {ok(m[b + '_vs_open_loop'], 0.85)} |",
            f"| mujoco ({b}): 256 runs vs 256 × one robot on one thread | "
            f"one robot {m['one_s']:.3f} s | {m[b + '_vs_one_robot']:.2f}× | ≥ 1.6× | "
            f"{ok(m[b + '_vs_one_robot'], 1.6)} |",
        ]
    limit_vs_one = m["one_s"] * m["runs"] / m["limit_s"]
    lines += [
        f"| (the bound on the row above: the open-loop limit on {m['threads']} threads vs 256 × "
        f"one robot on one thread) | | {limit_vs_one:.2f}× | | |",
        f"| Dask LocalCluster, 2 workers vs 1, 8 chunks (128 mujoco runs of 10 s) | "
        f"{d['two_workers_s']:.2f} s vs {d['one_worker_s']:.2f} s | {d['ratio']:.2f}× | ≥ 1.6× "
        f"| {ok(d['ratio'], 1.6)} |",
        f"| memory: 10,000-run sampled sweep of 30 s | peak RSS {mem['peak_rss_mb']:.0f} MB "
        f"(batches {mem['batch_s']:.1f} s, command {mem['command_wall_s']:.1f} s) | | < 2 GB | "
        f"{'yes' if mem['peak_rss_mb'] < 2048 else '**no**'} |",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, help="write the Markdown table here too")
    p.add_argument("--json", type=Path, help="write the figures as JSON here")
    p.add_argument("--only", choices=("sampled", "mujoco", "dask", "memory"), action="append")
    p.add_argument("--render", type=Path, help="only print (and --out) the table of a --json")
    args = p.parse_args(argv)
    if args.render:
        text = markdown(json.loads(args.render.read_text()))
        print(text)
        if args.out:
            args.out.write_text(text)
        return 0
    todo = args.only or ["sampled", "mujoco", "dask", "memory"]
    r: dict = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "cores": os.cpu_count(),
        "reps": args.reps,
        "load": [os.getloadavg()[0]],
        "commit": subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
        ).stdout.strip(),
    }
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if "sampled" in todo:
            r["sampled"] = bench_sampled(tmp, args.reps)
            print("sampled", json.dumps(r["sampled"]), flush=True)
        if "mujoco" in todo:
            r["mujoco"] = bench_mujoco(tmp, args.reps, args.threads)
            print("mujoco", json.dumps(r["mujoco"]), flush=True)
        if "dask" in todo:
            r["dask"] = bench_dask(tmp, args.reps)
            print("dask", json.dumps(r["dask"]), flush=True)
        if "memory" in todo:
            r["memory"] = bench_memory(tmp)
            print("memory", json.dumps(r["memory"]), flush=True)
    r["load"].append(os.getloadavg()[0])
    if args.json:
        args.json.write_text(json.dumps(r, indent=2) + "\n")
    if all(k in r for k in ("sampled", "mujoco", "dask", "memory")):
        text = markdown(r)
        print(text)
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
