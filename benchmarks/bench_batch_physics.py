"""The mujoco batch's physics step against the other ways MuJoCo offers to step many robots.

    python benchmarks/bench_batch_physics.py [--reps 3] [--runs-per-axis 4] [--duration 10]
        [--robot diffdrive|husky]

The robots: the Fig. 2 full setting on the bundled robot ``--robot`` (default the Pioneer
class, ``diffdrive``), over the robot parameters mass × wheel friction × motor gain × torque
limit (``--runs-per-axis`` values of mass around the model's, two of each other: 4 × 2 × 2 × 2 =
32 robots by default), each on its own model, from its start pose. Each control tick (100 Hz,
``--duration`` s) every robot gets wheel commands (its reference's, ± a per-robot offset) held
over the tick's physics steps, stepped by:

- ``batch``: `mjchain.physics.make_physics`, the engine of the mujoco batch (MuJoCo 4.0's
  `mujoco.batch.Batch`, each run's whole integration state);
- ``rollout``: one `mujoco.rollout.Rollout` call per tick over every robot, persistent pool,
  ``mjSTATE_FULLPHYSICS`` states carried from call to call (what mjchain used before);
- ``mj_step``: one ``MjData`` per robot, ``mj_step`` on ``nthread`` threads (which releases
  the GIL), the reference a single run is.

On 1 and on 2 threads, interleaved over ``--reps``: the best wall time and the best CPU time of
this process (all threads, ``time.process_time``: what other jobs on a shared machine inflate
less than wall time), each engine's ratio to ``batch`` (> 1: ``batch`` is faster), and whether
its final states equal ``mj_step``'s bit for bit.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
FULL = ROOT / "scenarios" / "peaking" / "circle-full.yaml"
ENGINES = ("batch", "rollout", "mj_step")
# per robot: the mass range (kg), motor gains (N·m·s/rad) and torque limits (N·m) swept, around
# the model's own (Pioneer class 9 kg, kv 20, 1.5 N·m; Husky class 50 kg, kv 250, 40 N·m)
AXES = {
    "diffdrive": ((6.0, 14.0), "[10.0, 20.0]", "[1.2, 1.5]"),
    "husky": ((35.0, 65.0), "[150.0, 250.0]", "[30.0, 40.0]"),
}


def sweep_runs(folder: Path, per_axis: int, duration: float, robot: str = "diffdrive"):
    """The sweep's ``(scenario, seed)`` runs (written into ``folder``)."""
    from mjchain.sweep import load_sweep

    base = FULL.read_text().replace("duration: 90.0", f"duration: {duration}")
    (folder / "base.yaml").write_text(base + f"  model: {robot}\n")
    (lo, hi), gains, limits = AXES[robot]
    masses = ", ".join(f"{m:.3g}" for m in np.linspace(lo, hi, per_axis))
    path = folder / "robots.yaml"
    path.write_text(
        "name: robot-parameters\nbase: base.yaml\nmodes: [mujoco]\ngrid:\n"
        f"  mujoco.mass: [{masses}]\n  mujoco.friction: [0.7, 1.0]\n"
        f"  mujoco.motor_gain: {gains}\n  mujoco.force_limit: {limits}\nseeds: [1]\n"
    )
    sweep = load_sweep(path)
    return [(p.scenario, seed) for _, p, seed in sweep.runs()]


def robots_of(runs):
    """Models, start datas, the physics steps per tick and the wheel commands (ticks × runs × 2,
    rad/s) of ``runs``."""
    import mujoco

    from mjchain.modes.mujoco_mode import load_robot
    from mjchain.scenario import steps_per_tick
    from mjchain.wheels import wheel_speeds

    s0 = runs[0][0]
    models, datas = [], []
    for s, _ in runs:
        r = load_robot(s)
        p = s.spec.robot.start
        r.reset(p.x, p.y, p.theta)
        models.append(r.model)
        datas.append(r.data)
    nstep = steps_per_tick(s0.dt, r.timestep)
    geo = r.geometry
    ref = s0.reference.at(np.arange(s0.n_ticks + 1) * s0.dt)  # (constant fields: floats)
    n = s0.n_ticks + 1
    v, omega = np.broadcast_to(ref.v, (n,)), np.broadcast_to(ref.omega, (n,))
    wl, wr = wheel_speeds(v, omega, geo.wheel_radius, geo.track_width)
    offset = np.linspace(-0.5, 0.5, len(runs))  # rad/s, so that the robots differ
    ctrl = np.stack([wl[:, None] + offset, wr[:, None] - offset], axis=2)
    lim = geo.wheel_speed_limit
    return models, datas, nstep, np.clip(ctrl, -lim, lim), mujoco


def run_batch_engine(models, datas, nstep, ctrl, nthread, mujoco):
    from mjchain.physics import make_physics

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    states = np.array([_state(m, d, spec, mujoco) for m, d in zip(models, datas, strict=True)])
    t0 = time.perf_counter()
    phys = make_physics(models, states, nstep, nthread)
    for c in ctrl:
        phys.step(c)
    wall = time.perf_counter() - t0
    return wall, np.hstack([phys.qpos, phys.qvel])


def run_rollout(models, datas, nstep, ctrl, nthread, mujoco):
    from mujoco import rollout

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.array([_state(m, d, spec, mujoco) for m, d in zip(models, datas, strict=True)])
    t0 = time.perf_counter()
    pool = rollout.Rollout(nthread=nthread)
    scratch = [mujoco.MjData(models[0]) for _ in range(max(1, nthread))]
    held = np.empty((len(models), nstep, 2))
    out = np.empty((len(models), nstep, state.shape[1]))
    for c in ctrl:
        held[:] = c[:, None, :]
        pool.rollout(
            models, scratch, state, held, control_spec=int(mujoco.mjtState.mjSTATE_CTRL),
            nstep=nstep, skip_checks=True, state=out,
        )  # fmt: skip
        state[:] = out[:, -1, :]
    wall = time.perf_counter() - t0
    pool.close()
    nq, nv = models[0].nq, models[0].nv
    return wall, state[:, 1 : 1 + nq + nv]


def run_mj_step(models, datas, nstep, ctrl, nthread, mujoco):
    own = [mujoco.MjData(m) for m in models]
    for m, d, o in zip(models, datas, own, strict=True):
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_setState(m, o, _state(m, d, spec, mujoco), spec)
        mujoco.mj_forward(m, o)
    k = max(1, nthread)

    def share(i: int) -> None:
        for m, d in zip(models[i::k], own[i::k], strict=True):
            mujoco.mj_step(m, d, nstep)

    t0 = time.perf_counter()
    with ThreadPoolExecutor(k) as pool:
        for c in ctrl:
            for d, row in zip(own, c.tolist(), strict=True):
                d.ctrl[:] = row
            list(pool.map(share, range(k)))
    wall = time.perf_counter() - t0
    return wall, np.array([np.concatenate([d.qpos, d.qvel]) for d in own])


def _state(model, data, spec, mujoco) -> np.ndarray:
    s = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, s, spec)
    return s


RUN = {"batch": run_batch_engine, "rollout": run_rollout, "mj_step": run_mj_step}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--runs-per-axis", type=int, default=4)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--robot", choices=sorted(AXES), default="diffdrive")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = sweep_runs(Path(tmp), args.runs_per_axis, args.duration, args.robot)
    models, datas, nstep, ctrl, mujoco = robots_of(runs)
    steps = len(models) * len(ctrl) * nstep
    print(
        f"{args.robot}: {len(models)} robots × {len(ctrl)} ticks × {nstep} physics steps "
        f"({steps} steps)"
    )
    print(
        f"{'threads':>7} {'engine':<8} {'best s':>8} {'µs/step':>8} {'batch ×':>8} "
        f"{'CPU s':>8} {'batch ×':>8}  final state"
    )
    for nthread in (1, 2):
        wall, cpu, final = {}, {}, {}
        for _rep in range(args.reps):
            for name in ENGINES:  # interleaved: the machine's load hits each alike
                c0 = time.process_time()
                w, final[name] = RUN[name](models, datas, nstep, ctrl, nthread, mujoco)
                cpu[name] = min(cpu.get(name, np.inf), time.process_time() - c0)
                wall[name] = min(wall.get(name, np.inf), w)
        for name in ENGINES:
            same = np.array_equal(final[name], final["mj_step"])
            print(
                f"{nthread:>7} {name:<8} {wall[name]:>8.3f} {wall[name] / steps * 1e6:>8.2f} "
                f"{wall[name] / wall['batch']:>7.2f}× {cpu[name]:>8.3f} "
                f"{cpu[name] / cpu['batch']:>7.2f}×  "
                f"{'= mj_step' if same else 'differs from mj_step'}"
            )


if __name__ == "__main__":
    main()
