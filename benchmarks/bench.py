"""The timing benchmark: how fast each mode runs on this machine, against its targets.

``python benchmarks/bench.py`` measures, in one run, medians of ``--reps``
(≥ 5) repetitions, and writes ``results/bench.md``:

1. ``physics``: the physics limit, simulated seconds per wall second of the MJCF robot stepped
   with constant wheel commands by one ``mujoco.mj_step(m, d, nstep=N)`` call, ``N`` the
   scenario's number of physics steps. The ceiling of mujoco mode.
2. ``mujoco``: a full mujoco-mode run (`mjchain.runner.execute`, with the MCAP log), target
   ≥ 0.85 × the physics limit.
3. ``sampled``: the same for sampled mode, target ≥ 20 × faster than mujoco mode.
4. ``ideal``: wall time per simulated second of the paper's Figs. 1–4 at 30 s and 120 s, with
   the solver's evaluation count and whether the work bound stalled the run.
5. ``suite``: `mjchain.suite.run_suite` throughput with 2 worker processes against 1, target
   ≥ 1.8×, on 8 scenarios of similar cost, without figures.
6. ``peer``: the ideal closed loop written with python-control (`control.nlsys`,
   `control.input_output_response`, same DOP853 method) against mjchain's ideal mode at equal
   accuracy (final state within 1e-6 of a tightly integrated reference), target mjchain ≥ 2×
   faster.
7. The sweeps: not measured here; ``results/sweeps/bench.md``, the report of
   ``benchmarks/bench_sweep.py``, is copied in as it stands (`sweep_section`).

Parts 1–3 are interleaved repetition by repetition, so that drifts in the machine's load hit
each alike. A part that raises is reported as an error (exit code 1); a missed target is not
an error. ``--quick`` is a smoke test (2 repetitions, horizons of a few seconds): its figures
are not measurements.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # a checkout's mjchain

from mjchain import __version__
from mjchain.scenario import Scenario, steps_per_tick

__all__ = [
    "PARTS",
    "add_arguments",
    "main",
    "peer_closed_loop",
    "peer_final_state",
    "physics_limit",
    "variant",
]

PROJECT_ROOT = Path(__file__).resolve().parent.parent
PAPER_DIR = PROJECT_ROOT / "scenarios" / "paper"
VALIDATION_DIR = PROJECT_ROOT / "scenarios" / "validation"
DEFAULT_SCENARIO = PAPER_DIR / "fig2-circle-kexp.yaml"
DEFAULT_OUT = Path("results") / "bench.md"
# the sweep benchmark's report (`benchmarks/bench_sweep.py`), included as the last section
SWEEP_BENCH = Path("results") / "sweeps" / "bench.md"
FIGURES = ("fig1-line-kexp", "fig2-circle-kexp", "fig3-line-practical", "fig4-circle-practical")
# Eight scenarios of similar cost in all three modes (0.6–0.9 s each on the reference machine;
# paper-circle-exp and paper-fig2-circle-kexp are left out: their ideal runs cost 1.5–1.9 s).
SUITE_SCENARIOS = (
    PAPER_DIR / "fig1-line-kexp.yaml",
    PAPER_DIR / "fig3-line-practical.yaml",
    PAPER_DIR / "fig4-circle-practical.yaml",
    PAPER_DIR / "line-exp.yaml",
    PAPER_DIR / "point-exp.yaml",
    PAPER_DIR / "point-kexp.yaml",
    VALIDATION_DIR / "circle-gentle.yaml",
    VALIDATION_DIR / "line-gentle.yaml",
)
PARTS = ("physics", "mujoco", "sampled", "ideal", "suite", "peer")
MIN_REPS = 5

# Targets (docs/speed.md).
TARGET_MUJOCO = 0.85  # × the physics limit
TARGET_SAMPLED = 20.0  # × faster than mujoco mode
TARGET_SUITE = 1.8  # × the throughput of one worker, with two
TARGET_PEER = 2.0  # × faster than the python-control peer
PEER_ACCURACY = 1e-6  # max abs final-state error (m, rad) against the reference solution
REFERENCE_TOL = (1e-13, 1e-14)  # rtol, atol of the reference solution (DOP853)
TOLERANCE_LADDER = tuple(10.0**-k for k in range(3, 14))  # rtol; atol = rtol × ATOL_RATIO
ATOL_RATIO = 1e-2  # the scenarios' default ratio (rtol 1e-10, atol 1e-12)
WHEEL_COMMAND = (8.0, 10.0)  # rad/s (left, right): a constant arc inside the ±18 rad/s limit


@dataclass(frozen=True)
class Config:
    """What one benchmark run measures (``quick`` shrinks horizons for a smoke test)."""

    reps: int = MIN_REPS
    scenario: Path = DEFAULT_SCENARIO
    duration: float | None = None  # s; None = the scenario's own (physics, mujoco, sampled)
    ideal_horizons: tuple[float, ...] = (30.0, 120.0)
    suite_files: tuple[Path, ...] = SUITE_SCENARIOS
    suite_duration: float | None = None
    peer_duration: float | None = None
    ladder: tuple[float, ...] = TOLERANCE_LADDER
    quick: bool = False

    @classmethod
    def quick_config(cls, reps: int, scenario: Path) -> Config:
        return cls(
            reps=reps,
            scenario=scenario,
            duration=2.0,
            ideal_horizons=(2.0, 4.0),
            suite_files=SUITE_SCENARIOS[:2],
            suite_duration=1.0,
            peer_duration=2.0,
            ladder=(1e-6, 1e-8, 1e-10),
            quick=True,
        )


@dataclass
class Target:
    """A target of the issue: measured ratio against the required one (higher is better)."""

    name: str
    measured: float | None  # the ratio measured (None: not measured in this run)
    required: float
    how: str

    @property
    def verdict(self) -> str:
        if self.measured is None or not math.isfinite(self.measured):
            return "n/a"
        return "PASS" if self.measured >= self.required else "MISS"


@dataclass
class Section:
    """One part's Markdown (title, table, notes) and the figures other parts need."""

    title: str
    lines: list[str] = field(default_factory=list)
    figures: dict[str, float] = field(default_factory=dict)
    targets: list[Target] = field(default_factory=list)


# --------------------------------------------------------------------------- helpers


def variant(
    path: Path | str, *, duration: float | None = None, ideal: dict[str, Any] | None = None
) -> Scenario:
    """Scenario file ``path`` with its ``duration`` (s) and/or its ``ideal`` block replaced.

    Edits the YAML text (as ``tests/conftest.py`` does), so the result is validated like a file.
    """
    path = Path(path)
    text = path.read_text()
    if duration is not None:
        line = f"duration: {_yaml_scalar(float(duration))}"
        text, n = re.subn(r"^duration: .*$", line, text, flags=re.M)
        if n != 1:
            raise ValueError(f"{path}: no top-level 'duration:' line to replace")
    if ideal is not None:
        # drop an existing top-level ideal block (its line and the indented lines after it)
        text = re.sub(r"^ideal:.*\n(?:[ \t]+.*\n?)*", "", text, flags=re.M)
        block = "".join(f"  {k}: {_yaml_scalar(v)}\n" for k, v in ideal.items())
        text = text.rstrip("\n") + "\nideal:\n" + block
    return Scenario.from_text(text, path)


def _yaml_scalar(v: Any) -> str:
    """``v`` as YAML (floats with a mantissa dot and a signed exponent: YAML 1.1 floats)."""
    return f"{v:.16e}" if isinstance(v, float) else str(v)


def _median(xs: list[float]) -> float:
    return statistics.median(xs)


def _spread(xs: list[float]) -> str:
    """``min–max`` of the repetitions, for the noise column."""
    return f"{min(xs):.4g}–{max(xs):.4g}"


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _interleaved(parts: dict[str, Callable[[], float]], reps: int) -> dict[str, list[float]]:
    """One warm-up call of each part, then ``reps`` rounds calling each part once per round."""
    for fn in parts.values():
        fn()
    samples: dict[str, list[float]] = {k: [] for k in parts}
    for _ in range(reps):
        for k, fn in parts.items():
            samples[k].append(fn())
    return samples


def _cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and its waited-for children so far."""
    import resource

    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        total += r.ru_utime + r.ru_stime
    return total


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine() -> dict[str, str]:
    """CPU model, cores, OS, Python and the versions of the stack."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        affinity = os.cpu_count() or 0
    return {
        "CPU": cpu,
        "cores": f"os.cpu_count() = {os.cpu_count()}, usable by this process = {affinity}",
        "OS": platform.platform(),
        "python": platform.python_version(),
        "mjchain": __version__,
        "mujoco": _version("mujoco"),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "mcap": _version("mcap"),
        "control": _version("control"),
        "code": _git_revision(),
        "load average (1, 5, 15 min)": _load(),
    }


def _load() -> str:
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def _git_revision() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(PROJECT_ROOT), "describe", "--always", "--dirty", "--abbrev=10"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        rev = f"git {out.stdout.strip()}"
        status = subprocess.run(
            ["git", "-C", str(PROJECT_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        dirty = [line[3:] for line in status.stdout.splitlines() if line[3:].endswith(".py")]
        return rev + (f" (uncommitted changes measured: {', '.join(dirty)})" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (no git)"


def _table(header: tuple[str, ...], rows: list[tuple]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


# --------------------------------------------------------------------------- 1–3


class PhysicsLimit:
    """Times one ``mj_step(m, d, nstep=N)`` call (wall s) from the scenario's start pose.

    The robot is the one mujoco mode builds for ``scenario`` (`load_robot`); ``nsteps`` is the
    scenario's number of physics steps of ``timestep`` s; the wheels hold `WHEEL_COMMAND`
    (rad/s). Only the ``mj_step`` call is timed (the reset before it is not).
    """

    def __init__(self, scenario: Scenario):
        from mjchain.modes.mujoco_mode import load_robot

        self.robot = load_robot(scenario)
        self.timestep = self.robot.timestep
        self.nsteps = scenario.n_ticks * steps_per_tick(scenario.dt, self.timestep)
        self.start = scenario.spec.robot.start

    def __call__(self) -> float:
        import mujoco

        robot, start = self.robot, self.start
        robot.reset(start.x, start.y, start.theta)
        robot.set_wheel_speeds(*WHEEL_COMMAND)
        m, d = robot.model, robot.data
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=self.nsteps)
        wall = time.perf_counter() - t0
        if not robot.is_finite():
            raise RuntimeError("the physics-limit simulation went non-finite")
        return wall


class ReplayedPhysics(PhysicsLimit):
    """Times the physics of a mujoco-mode run alone: its commanded wheel speeds, replayed.

    Per control tick: set the two wheel commands of ``result`` (``wheel_l_cmd``,
    ``wheel_r_cmd``, rad/s) and ``mj_step(m, d, nstep=steps per tick)``; nothing else. The
    difference to `PhysicsLimit` is what the run's own manoeuvre costs the physics.
    """

    def __init__(self, scenario: Scenario, result):
        super().__init__(scenario)
        self.per_tick = self.nsteps // scenario.n_ticks
        n = scenario.n_ticks
        self.commands = list(
            zip(
                result.series["wheel_l_cmd"][:n].tolist(),
                result.series["wheel_r_cmd"][:n].tolist(),
                strict=True,
            )
        )

    def __call__(self) -> float:
        import mujoco

        robot, start, nstep = self.robot, self.start, self.per_tick
        robot.reset(start.x, start.y, start.theta)
        m, d = robot.model, robot.data
        ctrl, step = d.ctrl, mujoco.mj_step
        t0 = time.perf_counter()
        for wl, wr in self.commands:
            ctrl[0], ctrl[1] = wl, wr
            step(m, d, nstep)
        wall = time.perf_counter() - t0
        if not robot.is_finite():
            raise RuntimeError("the replayed physics went non-finite")
        return wall


def physics_limit(scenario: Scenario, reps: int = MIN_REPS) -> float:
    """The physics limit of ``scenario``'s robot: simulated s per wall s, median of ``reps``."""
    ph = PhysicsLimit(scenario)
    walls = _interleaved({"physics": ph}, reps)["physics"]
    return ph.nsteps * ph.timestep / _median(walls)


def _mode_run(
    scenario: Scenario, mode: str, out: Path, mode_walls: list[float]
) -> Callable[[], float]:
    """A callable timing one `execute` of ``mode`` with the MCAP log (wall s)."""
    from mjchain.runner import execute

    def once() -> float:
        t0 = time.perf_counter()
        run = execute(scenario, (mode,), out, force=True, log=True)
        wall = time.perf_counter() - t0
        r = run.results[mode]
        if r.status != "ok":
            raise RuntimeError(f"{mode} run ended {r.status}: {r.message}")
        mode_walls.append(r.wall_time)
        return wall

    return once


def bench_modes(cfg: Config, parts: set[str], workdir: Path) -> list[Section]:
    """Parts 1–3 (physics limit, mujoco mode, sampled mode), interleaved."""
    if cfg.duration is not None:
        scenario = variant(cfg.scenario, duration=cfg.duration)
    else:
        from mjchain.scenario import load_scenario

        scenario = load_scenario(cfg.scenario)
    sim = scenario.n_ticks * scenario.dt
    fns: dict[str, Callable[[], float]] = {}
    mode_walls: dict[str, list[float]] = {"mujoco": [], "sampled": []}
    if "physics" in parts:
        fns["physics"] = ph = PhysicsLimit(scenario)
        if "mujoco" in parts:
            from mjchain.modes import get_mode

            fns["replay"] = ReplayedPhysics(scenario, get_mode("mujoco")(scenario))
    for mode in ("mujoco", "sampled"):
        if mode in parts:
            fns[mode] = _mode_run(scenario, mode, workdir / mode, mode_walls[mode])
    samples = _interleaved(fns, cfg.reps)
    for walls in mode_walls.values():
        del walls[: len(walls) - cfg.reps]  # drop the warm-up

    sections = []
    what = f"`{scenario.name}`, {sim:g} s simulated"
    if "physics" in samples:
        w = samples["physics"]
        psim = ph.nsteps * ph.timestep
        s = Section("1. Physics limit")
        s.lines.append(
            f"`mujoco.mj_step(m, d, nstep={ph.nsteps})` in one call on `models/diffdrive.xml` "
            f"(timestep {ph.timestep:g} s, the robot mujoco mode builds for {what}), wheels "
            f"held at {WHEEL_COMMAND[0]:g} / {WHEEL_COMMAND[1]:g} rad/s, from the start pose; "
            "only the call is timed."
        )
        s.lines.append("")
        rows = [
            (
                "physics limit",
                ph.nsteps,
                f"{psim:g}",
                f"{_median(w):.4g}",
                _spread(w),
                f"{_median(w) / ph.nsteps * 1e6:.3g}",
                f"{psim / _median(w):.4g}",
            )
        ]
        if "replay" in samples:
            wr = samples["replay"]
            rows.append(
                (
                    "physics, the mujoco run's commands replayed",
                    ph.nsteps,
                    f"{psim:g}",
                    f"{_median(wr):.4g}",
                    _spread(wr),
                    f"{_median(wr) / ph.nsteps * 1e6:.3g}",
                    f"{psim / _median(wr):.4g}",
                )
            )
            s.figures["replay"] = psim / _median(wr)
        s.lines += _table(
            (
                "measure",
                "steps",
                "sim (s)",
                "wall median (s)",
                "wall min–max (s)",
                "µs per step",
                "sim-s per wall-s",
            ),
            rows,
        )
        if "replay" in samples:
            s.lines += [
                "",
                (
                    "The second row steps the same robot through the wheel commands a mujoco-mode "
                    f"run of `{scenario.name}` sent (set `d.ctrl`, `mj_step(m, d, "
                    f"{fns['replay'].per_tick})` per tick, nothing else): the physics cost of the "
                    "run's own manoeuvre, the real ceiling of mujoco mode on this scenario. Its "
                    "ratio to the first row is the most the target ratio can reach here."
                ),
            ]
        s.figures["physics"] = psim / _median(w)
        sections.append(s)
    for mode, title in (("mujoco", "2. mujoco mode"), ("sampled", "3. sampled mode")):
        if mode not in samples:
            continue
        w, mw = samples[mode], mode_walls[mode]
        s = Section(title)
        s.lines.append(
            f"`mjchain.runner.execute(scenario, ({mode!r},), out, force=True, log=True)` on "
            f"{what} at {scenario.spec.control_rate:g} Hz: the whole run (controller, "
            + ("wheel mapping, physics, " if mode == "mujoco" else "exact arcs, ")
            + "summary and MCAP log). `mode loop` is the mode's own `wall_time` (no log)."
        )
        s.lines.append("")
        s.lines += _table(
            (
                "measure",
                "sim (s)",
                "wall median (s)",
                "wall min–max (s)",
                "mode loop (s)",
                "sim-s per wall-s",
            ),
            [
                (
                    f"{mode} mode",
                    f"{sim:g}",
                    f"{_median(w):.4g}",
                    _spread(w),
                    f"{_median(mw):.4g}",
                    f"{sim / _median(w):.4g}",
                )
            ],
        )
        s.figures[mode] = sim / _median(w)
        s.figures[f"{mode}_loop"] = sim / _median(mw)
        sections.append(s)
    return sections


# --------------------------------------------------------------------------- 4


def bench_ideal(cfg: Config, workdir: Path) -> Section:
    """Part 4: ideal mode's cost per simulated second on Figs. 1–4 at each horizon."""
    from mjchain.runner import execute

    s = Section("4. ideal mode")
    rows = []
    for name in FIGURES:
        for horizon in cfg.ideal_horizons:
            scenario = variant(PAPER_DIR / f"{name}.yaml", duration=horizon)
            walls, loops = [], []
            result = None
            for _ in range(cfg.reps):
                wall, run = _timed(
                    lambda sc=scenario: execute(
                        sc, ("ideal",), workdir / "ideal", force=True, log=True
                    )
                )
                result = run.results["ideal"]
                if result.status not in ("ok", "stalled"):
                    raise RuntimeError(f"{name} ideal ended {result.status}: {result.message}")
                walls.append(wall)
                loops.append(result.wall_time)
            assert result is not None
            reached = result.end_time
            stalled = "yes" if result.status == "stalled" else "no"
            rows.append(
                (
                    f"`{scenario.name}`",
                    f"{horizon:g}",
                    f"{reached:.4g}",
                    stalled,
                    result.info["evaluations"],
                    f"{_median(walls):.4g}",
                    _spread(walls),
                    f"{_median(loops):.4g}",
                    f"{_median(walls) / reached * 1e3:.4g}",
                    f"{_median(loops) / reached * 1e3:.4g}",
                )
            )
    cfg_ideal = variant(PAPER_DIR / f"{FIGURES[0]}.yaml").spec.ideal
    s.lines.append(
        f"`execute(scenario, ('ideal',), out, force=True, log=True)`, solver {cfg_ideal.method}, "
        f"rtol {cfg_ideal.rtol:g}, atol {cfg_ideal.atol:g}, work bound `ideal.max_evaluations` "
        f"= {cfg_ideal.max_evaluations}. `reached` is the simulated time at the end (below the "
        "horizon when the work bound stalled the run; per-second costs divide by it). "
        "`solve` is the mode's own `wall_time` (no log). No target: the figures show how the "
        "cost grows as V → 0 (design §4)."
    )
    s.lines.append("")
    s.lines += _table(
        (
            "scenario",
            "horizon (s)",
            "reached (s)",
            "stalled",
            "evaluations",
            "wall median (s)",
            "wall min–max (s)",
            "solve (s)",
            "wall per sim-s (ms)",
            "solve per sim-s (ms)",
        ),
        rows,
    )
    return s


# --------------------------------------------------------------------------- 5


def bench_suite(cfg: Config, workdir: Path) -> Section:
    """Part 5: suite throughput, 2 worker processes against 1 (no figures)."""
    from mjchain.suite import run_suite

    files = list(cfg.suite_files)
    if cfg.suite_duration is not None:
        folder = workdir / "suite-scenarios"
        folder.mkdir(parents=True, exist_ok=True)
        copies = []
        for f in files:
            text = variant(f, duration=cfg.suite_duration).text
            copy = folder / f"{f.parent.name}-{f.name}"
            copy.write_text(text)
            copies.append(copy)
        files = copies

    configs = {"1": 1, "2": 2}  # jobs
    per_scenario: dict[str, list[list[float]]] = {k: [] for k in configs}
    cpu: dict[str, list[float]] = {k: [] for k in configs}

    def once(key: str) -> float:
        out = workdir / f"suite-{key}"
        shutil.rmtree(out, ignore_errors=True)
        c0 = _cpu_seconds()
        t0 = time.perf_counter()
        result = run_suite(files, out, jobs=configs[key], plot=False, progress=False)
        wall = time.perf_counter() - t0
        cpu[key].append(_cpu_seconds() - c0)
        if result.failed:
            raise RuntimeError(
                "suite scenario failed: " + "; ".join(f"{o.name}: {o.error}" for o in result.failed)
            )
        per_scenario[key].append([o.wall_time for o in result.outcomes])
        return wall

    samples = _interleaved({k: (lambda k=k: once(k)) for k in configs}, cfg.reps)
    n = len(files)
    serial = [_median([rep[i] for rep in per_scenario["1"][1:]]) for i in range(n)]
    s = Section("5. Suite scaling")
    names = ", ".join(f"`{Path(f).parent.name}/{Path(f).name}`" for f in cfg.suite_files)
    s.lines.append(
        f"`mjchain.suite.run_suite(files, out, jobs=J, plot=False, progress=False)` on {n} "
        f"scenarios ({names}"
        + (f", shortened to {cfg.suite_duration:g} s" if cfg.suite_duration else "")
        + "), all three modes each, with MCAP logs. `jobs=1` runs in this process; `jobs=2` "
        "starts two worker processes per call (forked from this process on Linux, "
        "`jobs.pool_context`; their start-up is part of the time). Each run's log is "
        "written by the process that runs it. "
        f"Per-scenario serial cost (median over repetitions): "
        f"{min(serial):.3g}–{max(serial):.3g} s (sum {sum(serial):.3g} s). "
        f"`os.cpu_count()` = {os.cpu_count()}."
    )
    s.lines.append("")
    s.lines.append(
        "`CPU` is the CPU time (user + system) of this process and its finished children "
        "(the workers) during the call "
        "(`resource.getrusage`), which machine load does not inflate as it does wall time."
    )
    s.lines.append("")
    med_cpu = {k: _median(v[1:] or v) for k, v in cpu.items()}
    s.lines += _table(
        (
            "measure",
            "scenarios",
            "wall median (s)",
            "wall min–max (s)",
            "scenarios per s",
            "CPU median (s)",
        ),
        [
            (
                f"suite, jobs={k}",
                n,
                f"{_median(w):.4g}",
                _spread(w),
                f"{n / _median(w):.4g}",
                f"{med_cpu[k]:.4g}",
            )
            for k, w in samples.items()
        ],
    )
    w1, w2 = samples["1"], samples["2"]
    ratio = _median(w1) / _median(w2)
    s.figures["suite_ratio"] = ratio
    s.targets.append(
        Target(
            "suite: 2 workers vs 1 (throughput)",
            ratio,
            TARGET_SUITE,
            f"wall(jobs=1) / wall(jobs=2) = {_median(w1):.3f} / {_median(w2):.3f} s",
        )
    )
    return s


# --------------------------------------------------------------------------- 6: the peer


def peer_closed_loop(scenario: Scenario, counter: list[int] | None = None):
    """The ideal closed loop of ``scenario`` as a python-control `control.nlsys`.

    Written independently of mjchain's modules from design §1–3 (only the scenario's numbers are
    read): state ``(x m, y m, θ rad, x2d)``, no inputs, outputs = the state; the reference in
    closed form in ``t``. Returns ``(system, initial_state)``; the initial heading is the
    representative of ``θ(0) mod 2π`` nearest ``θr(0)`` and ``x2d(0)`` follows the controller's
    rule, as in mjchain. With ``counter``, ``counter[0]`` counts right-hand-side evaluations.
    """
    import control

    spec = scenario.spec
    c, ref = spec.controller, spec.reference
    k1, k2, k3 = c.k1, c.k2, c.k3
    K = float(getattr(c, "k4", 0.0) or 0.0) if c.kind == "practical" else 0.0
    x0, y0, th0 = ref.start.x, ref.start.y, ref.start.theta
    cos, sin = math.cos, math.sin
    c0, s0 = cos(th0), sin(th0)
    if ref.kind == "line":
        vr = ref.speed

        def reference(t):
            d = vr * t
            return x0 + d * c0, y0 + d * s0, th0, vr, 0.0
    elif ref.kind == "circle":
        vr, R = ref.speed, ref.radius
        wr = vr / R

        def reference(t):
            thr = th0 + wr * t
            return x0 + R * (sin(thr) - s0), y0 - R * (cos(thr) - c0), thr, vr, wr
    else:

        def reference(t):
            return x0, y0, th0, 0.0, 0.0

    def errors(t, x, y, th):
        xr, yr, thr, vr, wr = reference(t)
        ct, st = cos(th), sin(th)
        cr, sr = cos(thr), sin(thr)
        x2r, x3r = xr * cr + yr * sr, xr * sr - yr * cr
        x2, x3 = x * ct + y * st, x * st - y * ct
        return th - thr, x2 - x2r, x3 - x3r, x2r, x3, ct, st, wr, vr - wr * x3r

    def updfcn(t, s, u, params):
        if counter is not None:
            counter[0] += 1
        x, y, th, x2d = s.tolist()
        x1e, x2e, x3e, x2r, x3, ct, st, u1r, u2r = errors(t, x, y, th)
        W = 0.5 * (x1e * x1e + x2d * x2d) + K
        z = 2.0 * x3e - x1e * x2e - 2.0 * x2r * x1e
        rate = k3 * z / W if W != 0.0 else 0.0
        x2d_dot = -k1 * x2d + rate * x1e
        u1 = u1r - k1 * x1e - rate * x2d
        u2 = u2r + x2d_dot - k2 * (x2e - x2d)
        v = u2 + u1 * x3
        return np.array((v * ct, v * st, u1, x2d_dot))

    start = spec.robot.start
    thr0 = reference(0.0)[2]
    theta0 = thr0 + math.remainder(start.theta - thr0, 2.0 * math.pi)
    if c.kind == "k_exponential":
        x1e, x2e, x3e = errors(0.0, start.x, start.y, theta0)[:3]
        o = math.sqrt(x1e * x1e + x2e * x2e + x3e * x3e)
        x2d0 = (
            0.0 if o == 0.0 else math.sqrt(-x1e * x1e + math.sqrt(x1e**4 + o ** (4.0 * c.epsilon)))
        )
    else:
        x2d0 = c.x2d0
    system = control.nlsys(
        updfcn, None, states=4, inputs=0, outputs=4, name=f"peer-{scenario.name}"
    )
    return system, np.array([start.x, start.y, theta0, x2d0])


def peer_ticks(scenario: Scenario) -> np.ndarray:
    """The output ticks both tools produce: every control tick (s)."""
    return np.arange(scenario.n_ticks + 1) / scenario.spec.control_rate


def peer_response(system, s0: np.ndarray, ticks: np.ndarray, rtol: float, atol: float):
    """`control.input_output_response` with DOP853 at ``rtol``/``atol``, output at ``ticks``."""
    import control

    return control.input_output_response(
        system,
        timepts=ticks,
        initial_state=s0,
        solve_ivp_method="DOP853",
        solve_ivp_kwargs={"rtol": rtol, "atol": atol},
    )


def peer_final_state(scenario: Scenario, rtol: float = 1e-10, atol: float = 1e-12) -> np.ndarray:
    """The peer's state ``(x, y, θ, x2d)`` at the horizon."""
    system, s0 = peer_closed_loop(scenario)
    return np.asarray(peer_response(system, s0, peer_ticks(scenario), rtol, atol).states[:, -1])


def mjchain_final_state(result) -> np.ndarray:
    """mjchain's ideal-mode state ``(x, y, θ, x2d)`` at its last tick."""
    s = result.series
    return np.array([s["x"][-1], s["y"][-1], s["theta"][-1], s["x2d"][-1]])


def reference_solution(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, int]:
    """Final state of a tight DOP853 solve (`REFERENCE_TOL`) of mjchain's and the peer's loop.

    Returns ``(mjchain's, the peer's, mjchain's evaluations)``; the first is the reference.
    """
    from scipy.integrate import solve_ivp

    from mjchain.modes.ideal import closed_loop_rhs, initial_state

    rtol, atol = REFERENCE_TOL
    T = scenario.n_ticks / scenario.spec.control_rate
    sol = solve_ivp(
        closed_loop_rhs(scenario),
        (0.0, T),
        initial_state(scenario),
        method="DOP853",
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"reference solution failed: {sol.message}")
    system, s0 = peer_closed_loop(scenario)
    peer = solve_ivp(
        lambda t, s: system._rhs(t, s, np.zeros(0)),
        (0.0, T),
        s0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
    )
    if not peer.success:
        raise RuntimeError(f"peer reference solution failed: {peer.message}")
    return sol.y[:, -1], peer.y[:, -1], int(sol.nfev)


def _err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def bench_peer(cfg: Config) -> Section:
    """Part 6: mjchain's ideal mode against the python-control peer at equal accuracy."""
    s = Section("6. Peer: python-control")
    try:
        import control
    except ImportError:
        s.lines.append(
            '**Not measured: python-control is not installed** (`pip install -e ".[bench]"` '
            "or `pip install control`)."
        )
        s.targets.append(
            Target(
                "ideal mode vs python-control peer (equal accuracy)",
                None,
                TARGET_PEER,
                "python-control not installed",
            )
        )
        return s
    from mjchain.modes import get_mode

    run_ideal = get_mode("ideal")
    rows, ratios = [], []
    for name in FIGURES:
        base = variant(PAPER_DIR / f"{name}.yaml", duration=cfg.peer_duration)
        ref, peer_ref, ref_evals = reference_solution(base)
        agree = _err(ref, peer_ref)

        # loosest rung of the ladder at which each tool's final state is within PEER_ACCURACY
        mj_choice = peer_choice = None
        for rtol in cfg.ladder:
            atol = rtol * ATOL_RATIO
            if mj_choice is None:
                sc = variant(
                    PAPER_DIR / f"{name}.yaml",
                    duration=cfg.peer_duration,
                    ideal={"method": "DOP853", "rtol": rtol, "atol": atol},
                )
                r = run_ideal(sc)
                e = _err(mjchain_final_state(r), ref)
                if r.status == "ok" and e <= PEER_ACCURACY:
                    mj_choice = (rtol, lambda sc=sc: run_ideal(sc), e, r.info["evaluations"])
            if peer_choice is None:
                counter = [0]
                system, s0 = peer_closed_loop(base, counter)
                ticks = peer_ticks(base)
                e = _err(peer_response(system, s0, ticks, rtol, atol).states[:, -1], ref)
                if e <= PEER_ACCURACY:
                    system, s0 = peer_closed_loop(base)  # without the counter, for timing
                    peer_choice = (
                        rtol,
                        lambda a=(system, s0, ticks, rtol, atol): peer_response(*a),
                        e,
                        counter[0],
                    )
            if mj_choice and peer_choice:
                break
        if mj_choice is None or peer_choice is None:
            raise RuntimeError(f"{name}: no tolerance in {cfg.ladder} reaches {PEER_ACCURACY:g}")
        timings = _interleaved(
            {
                "mjchain": lambda f=mj_choice[1]: _timed(f)[0],
                "peer": lambda f=peer_choice[1]: _timed(f)[0],
            },
            cfg.reps,
        )
        tm, tp = _median(timings["mjchain"]), _median(timings["peer"])
        ratios.append(tp / tm)
        rows.append(
            (
                f"`{base.name}`",
                f"{base.n_ticks / base.spec.control_rate:g}",
                ref_evals,
                f"{agree:.1e}",
                f"{mj_choice[0]:.0e}",
                mj_choice[3],
                f"{mj_choice[2]:.1e}",
                f"{tm:.4g}",
                f"{peer_choice[0]:.0e}",
                peer_choice[3],
                f"{peer_choice[2]:.1e}",
                f"{tp:.4g}",
                f"{tp / tm:.3g}",
            )
        )
    s.lines.append(
        f"The peer (`benchmarks/bench.py: peer_closed_loop`) writes the same closed loop (robot "
        "unicycle, closed-form reference, introduced state `x2d`; state `(x, y, θ, x2d)`) from "
        f"design §1–3 as a `control.nlsys` (python-control {control.__version__}, no inputs, "
        "outputs = state) and runs it with `control.input_output_response(sys, timepts=ticks, "
        "initial_state=s0, solve_ivp_method='DOP853', solve_ivp_kwargs={'rtol': r, 'atol': a})`; "
        "`ticks` are the control ticks, which mjchain's ideal mode also outputs (the system is "
        "built once, outside the timing). mjchain is timed as `get_mode('ideal')(scenario)` "
        "(solver plus all output channels, no log). Both use scipy's DOP853."
    )
    s.lines.append("")
    s.lines.append(
        f"**Equal accuracy**: the reference is DOP853 at rtol {REFERENCE_TOL[0]:g}, atol "
        f"{REFERENCE_TOL[1]:g} on mjchain's right-hand side (`ref evals`; `loops agree` is its "
        "distance to the same tight solve of the peer's right-hand side). Each tool runs at the "
        f"loosest rtol of the ladder {', '.join(f'{r:.0e}' for r in cfg.ladder)} (atol = rtol × "
        f"{ATOL_RATIO:g}) at which its final state is within {PEER_ACCURACY:g} (max abs over "
        "x, y, θ, x2d) of the reference; `error` is that distance, `evals` the right-hand-side "
        "evaluations. `speed-up` = peer time / mjchain time."
    )
    s.lines.append("")
    s.lines += _table(
        (
            "scenario",
            "horizon (s)",
            "ref evals",
            "loops agree",
            "mjchain rtol",
            "mjchain evals",
            "mjchain error",
            "mjchain (s)",
            "peer rtol",
            "peer evals",
            "peer error",
            "peer (s)",
            "speed-up",
        ),
        rows,
    )
    gm = math.exp(statistics.fmean(math.log(r) for r in ratios))
    s.figures["peer_ratio"] = gm
    s.targets.append(
        Target(
            "ideal mode vs python-control peer (equal accuracy)",
            gm,
            TARGET_PEER,
            "geometric mean over Figs. 1–4 of peer time / mjchain time "
            f"(each: {', '.join(f'{r:.2f}' for r in ratios)})",
        )
    )
    return s


# --------------------------------------------------------------------------- report


def run_benchmark(cfg: Config, parts: set[str]) -> tuple[list[Section], list[str]]:
    """Run the selected parts; returns their sections and the errors (one line each)."""
    sections: list[Section] = []
    errors: list[str] = []
    with tempfile.TemporaryDirectory(prefix="mjchain-bench-") as tmp:
        workdir = Path(tmp)
        jobs: list[tuple[str, Callable[[], Any]]] = []
        mode_parts = parts & {"physics", "mujoco", "sampled"}
        if mode_parts:
            jobs.append(
                (
                    "/".join(p for p in PARTS if p in mode_parts),
                    lambda: bench_modes(cfg, mode_parts, workdir),
                )
            )
        if "ideal" in parts:
            jobs.append(("ideal", lambda: [bench_ideal(cfg, workdir)]))
        if "suite" in parts:
            jobs.append(("suite", lambda: [bench_suite(cfg, workdir)]))
        if "peer" in parts:
            jobs.append(("peer", lambda: [bench_peer(cfg)]))
        for name, job in jobs:
            _progress(f"bench: {name} ...")
            t0 = time.perf_counter()
            try:
                sections += job()
            except Exception as exc:
                tb = traceback.format_exc()
                errors.append(f"{name}: {type(exc).__name__}: {exc}")
                print(tb, file=sys.stderr)
            _progress(f"bench: {name} done in {time.perf_counter() - t0:.1f} s")
    return sections, errors


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def mode_targets(sections: list[Section], parts: set[str]) -> list[Target]:
    """Targets 2 and 3 from the figures of parts 1–3."""
    fig: dict[str, float] = {}
    for s in sections:
        fig.update(s.figures)
    out = []
    if "mujoco" in parts:
        ph, mj, rp = fig.get("physics"), fig.get("mujoco"), fig.get("replay")
        how = (
            f"mujoco sim-s per wall-s / physics limit = {mj:.4g} / {ph:.4g}"
            if ph and mj
            else "needs `--only physics` too"
        )
        if ph and mj and rp:
            how += (
                f"; against the replayed commands' physics ({rp:.4g}): {mj / rp:.3g}×, "
                f"and that physics is {rp / ph:.3g}× the limit"
            )
        out.append(
            Target(
                "mujoco mode vs physics limit", mj / ph if ph and mj else None, TARGET_MUJOCO, how
            )
        )
    if "sampled" in parts:
        # the modes alone (each mode's own wall_time: its simulation, streaming its rows), and
        # the whole runs (plus summary and MCAP log, which the sampled run waits for)
        for name, key, what in (
            ("sampled mode vs mujoco mode (per sim-s), the modes", "_loop", "mode `wall_time`s"),
            (
                "sampled mode vs mujoco mode (per sim-s), whole runs with MCAP logs",
                "",
                "whole runs",
            ),
        ):
            sa, mj = fig.get("sampled" + key), fig.get("mujoco" + key)
            out.append(
                Target(
                    name,
                    sa / mj if sa and mj else None,
                    TARGET_SAMPLED,
                    f"sampled / mujoco sim-s per wall-s, {what} = {sa:.4g} / {mj:.4g}"
                    if sa and mj
                    else "needs `--only mujoco` too",
                )
            )
    return out


def render(
    cfg: Config,
    parts: set[str],
    sections: list[Section],
    errors: list[str],
    command: str,
    elapsed: float,
    load_start: str = "unknown",
) -> str:
    """The Markdown report."""
    targets = mode_targets(sections, parts) + [t for s in sections for t in s.targets]
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    lines = ["# mjchain benchmark", ""]
    if cfg.quick:
        lines += [
            "**Quick smoke run (`--quick`): short horizons and few repetitions; these "
            "figures are not measurements.**",
            "",
        ]
    lines += [
        f"Made with `{command}` on {when} in {elapsed:.0f} s. Figures are wall-clock "
        f"**medians of {cfg.reps} repetitions** (min–max beside them), after one warm-up run. "
        "The machine has 2 shared cores and other jobs (other benchmarks, builds) may run "
        "at the same time: expect noise of 10–30 % between runs; the min–max columns show it. "
        "Parts 1–3 are interleaved repetition by repetition, so their ratios are less "
        "affected than their absolute figures.",
        "",
        "## Machine",
        "",
    ]
    info = machine()
    key = "load average (1, 5, 15 min)"
    info[key] = (
        f"{load_start} at the start; {info[key]} at the end ({os.cpu_count()} cores: "
        "a load above that means other jobs competed for them)"
    )
    lines += _table(("", ""), list(info.items()))
    lines += ["", "## Targets", ""]
    lines += _table(
        ("target", "measured", "required", "verdict", "how"),
        [
            (
                t.name,
                f"{t.measured:.3g}×" if t.measured is not None else "n/a",
                f"≥ {t.required:g}×",
                t.verdict,
                t.how,
            )
            for t in targets
        ],
    )
    if errors:
        lines += ["", "## Errors", ""] + [f"- {e}" for e in errors]
    for s in sections:
        lines += ["", f"## {s.title}", "", *s.lines]
    s = sweep_section()
    lines += ["", f"## {s.title}", "", *s.lines]
    return "\n".join(lines) + "\n"


def sweep_section(root: Path = PROJECT_ROOT) -> Section:
    """The sweeps' figures: `SWEEP_BENCH` as `benchmarks/bench_sweep.py` last wrote it (this
    script does not measure sweeps), with where it comes from and where its runs are read."""
    s = Section("7. Sweeps")
    s.lines = [
        "Not measured by this script: `python benchmarks/bench_sweep.py --reps 3 --out "
        f"{SWEEP_BENCH.as_posix()} --json {SWEEP_BENCH.with_suffix('.json').as_posix()}` "
        f"writes [`{SWEEP_BENCH.as_posix()}`](sweeps/bench.md), copied here as it was when this "
        "report was written. Every sweep time is the batch's own wall time from `sweep.json`. "
        "That script's runs of 2026-12-16 side by side, and what they say about this shared "
        "machine: [`docs/sweeps.md`](../docs/sweeps.md).",
        "",
    ]
    path = root / SWEEP_BENCH
    if path.is_file():
        s.lines += path.read_text().rstrip("\n").splitlines()
    else:
        s.lines.append(f"(no `{SWEEP_BENCH.as_posix()}` in this checkout)")
    return s


# --------------------------------------------------------------------------- command line


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``benchmarks/bench.py``."""
    parser.add_argument(
        "--reps",
        type=int,
        default=None,
        help=f"repetitions per figure, medians reported (≥ {MIN_REPS}; "
        f"default {MIN_REPS}, 2 with --quick)",
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"the Markdown report (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--only",
        action="append",
        choices=PARTS,
        default=None,
        help="run only this part (repeatable; default all)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="smoke test: 2 repetitions, horizons of a few seconds"
    )
    parser.add_argument(
        "--scenario",
        type=Path,
        default=DEFAULT_SCENARIO,
        help="scenario of parts 1–3 (default the paper's Fig. 2)",
    )


def main(args: argparse.Namespace) -> int:
    """Run the benchmark, print the targets, write the report. Exit 1 if a part errored."""
    reps = args.reps if args.reps is not None else (2 if args.quick else MIN_REPS)
    if reps < 1 or (reps < MIN_REPS and not args.quick):
        print(
            f"bench: --reps must be at least {MIN_REPS} (got {reps}); --quick allows fewer",
            file=sys.stderr,
        )
        return 2
    cfg = (
        Config.quick_config(reps, args.scenario)
        if args.quick
        else Config(reps=reps, scenario=args.scenario)
    )
    parts = set(args.only or PARTS)
    command = "python benchmarks/bench.py" + "".join(f" {a}" for a in _argv_echo(args))
    t0 = time.perf_counter()
    load_start = _load()
    sections, errors = run_benchmark(cfg, parts)
    text = render(cfg, parts, sections, errors, command, time.perf_counter() - t0, load_start)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(text)
    tmp.replace(out)
    targets = mode_targets(sections, parts) + [t for s in sections for t in s.targets]
    for t in targets:
        measured = f"{t.measured:.3g}x" if t.measured is not None else "n/a"
        print(f"{t.verdict:4s}  {t.name}: {measured} (target >= {t.required:g}x)")
    for e in errors:
        print(f"ERROR {e}", file=sys.stderr)
    print(f"wrote {out}")
    return 1 if errors else 0


def _argv_echo(args: argparse.Namespace) -> list[str]:
    out = []
    if args.reps is not None:
        out.append(f"--reps {args.reps}")
    if args.quick:
        out.append("--quick")
    for p in args.only or ():
        out.append(f"--only {p}")
    if Path(args.out) != DEFAULT_OUT:
        out.append(f"--out {args.out}")
    if Path(args.scenario).resolve() != DEFAULT_SCENARIO:
        out.append(f"--scenario {args.scenario}")
    return out


def cli(argv: list[str] | None = None) -> int:
    """``python benchmarks/bench.py [options]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_arguments(parser)
    return main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
