"""The leaderboard over task families: every instance a seed draws of every task, run with
every controller in every mode, scored, and written as ``instances.csv``, ``scores.csv``,
``leaderboard.md`` and ``submission.json`` (docs/leaderboard.md).

`board_runs` draws the instances (`Leaderboard.instance_data`: the task's family under the
seed, then scaled to the robot) and makes each an ordinary `mjchain.scenario.Scenario`;
`run_board` runs them through the one orchestration of many runs (`mjchain.jobs.plan_chunks`,
`mjchain.jobs.run_chunks`: batched where `mjchain.batch` takes them, else one process per run)
and `write_board` writes the files; `write_instances` writes each instance as a scenario file
(``mjchain run`` of it gives its row's figures); `check_board` checks a board folder apart
from scoring it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..assets import DEFAULT_ROBOT
from ..limits import DEFAULT_RUN_TIMEOUT
from ..score import SCORE_VERSION, run_score, run_success
from ..stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED
from ..summary import FLAT_FIGURES
from .families import get_key
from .rankings import SCORE_COLUMNS, csv_text, score_rows, scores_markdown
from .tasks import Leaderboard, RobotScale

__all__ = [
    "FILES",
    "HOLDOUT",
    "BoardRun",
    "board_runs",
    "check_board",
    "instance_columns",
    "run_board",
    "write_board",
    "write_instances",
]

MODE_ORDER = ("ideal", "sampled", "mujoco")
HOLDOUT = "holdout"  # submission.json's instance seed of a board drawn with --holdout
FILES = ("instances.csv", "scores.csv", "leaderboard.md", "submission.json")
HEAD = ("task", "controller", "mode", "robot", "instance", "seed")
TAIL = (
    "status",
    "success",
    "score",
    "position_tolerance",
    "heading_tolerance",
    "ticks",
    "end_time",
    *FLAT_FIGURES,
    "message",
)


@dataclass(frozen=True)
class BoardRun:
    """One instance of a task with one controller on one robot, as a scenario, and the modes
    it runs in."""

    robot: RobotScale
    task: str
    controller: str
    instance: int
    scenario: Any
    data: dict[str, Any]
    modes: tuple[str, ...]


def _tasks(board: Leaderboard, tasks: list[str] | None) -> list[str]:
    from .tasks import LeaderboardError

    for t in tasks or []:
        if t not in board.tasks:
            raise LeaderboardError(
                f"--task {t}: expected a task of {board.path} ({', '.join(board.tasks)}), got {t!r}"
            )
    return [t for t in board.tasks if not tasks or t in tasks]


def board_runs(
    board: Leaderboard,
    robots: list[RobotScale],
    seed: int,
    instances: int,
    tasks: list[str] | None = None,
    modes: tuple[str, ...] | None = None,
    allow_import: tuple[str, ...] = (),
) -> list[BoardRun]:
    """Every robot × task × instance × controller of the board under ``seed`` (the first
    ``instances`` instances), each with the modes it runs in: ``modes`` (default all three)
    within the task's own ``modes``. ``allow_import``: the modules the controllers may come
    from beyond the rule of docs/controllers.md (nothing is imported here: `run_board`
    loads them)."""
    from ..scenario import Scenario

    out = []
    for robot in robots:
        for task in _tasks(board, tasks):
            for i in range(instances):
                for c in board.controllers:
                    data, _ = board.instance_data(task, c, seed, i, robot)
                    label = f"{board.path}#{task}/{c}/{i}"
                    s = Scenario.from_data(data, board.path, label, allow_import)
                    own = s.spec.modes or MODE_ORDER
                    ms = tuple(m for m in MODE_ORDER if m in own and (not modes or m in modes))
                    if ms:  # (a mujoco-only task under --mode sampled: nothing to run)
                        out.append(BoardRun(robot, task, c, i, s, data, ms))
    return out


def instance_columns(board: Leaderboard, tasks: list[str]) -> list[str]:
    """``instances.csv``'s columns: `HEAD`, every drawn key of ``tasks`` (but ``seed``, its own
    column) in order, `TAIL`."""
    keys = [k for t in tasks for k in board.families.get(t, {}) if k != "seed"]
    return [*HEAD, *dict.fromkeys(keys), *TAIL]


def _row(board: Leaderboard, run: BoardRun, mode: str, outcome: dict[str, Any]) -> dict:
    spec = run.scenario.spec
    pos, head = board.tolerances(run.task, run.robot)
    row: dict[str, Any] = {
        "task": run.task,
        "controller": run.controller,
        "mode": mode,
        "robot": run.robot.name,
        "instance": run.instance,
        "seed": spec.seed,
    }
    for key in board.families.get(run.task, {}):
        if key != "seed":
            row[key] = get_key(run.data, key.split("."))
    row.update(
        {
            "position_tolerance": pos,
            "heading_tolerance": head,
            "ticks": round(spec.duration * spec.control_rate),
            **outcome,
        }
    )
    row["success"] = run_success(row)
    row["score"] = run_score(row)
    return row


@dataclass
class BoardResult:
    rows: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False
    wall_time: float = 0.0
    runs: int = 0


def run_board(
    board: Leaderboard,
    runs: list[BoardRun],
    *,
    jobs: int,
    progress: bool = True,
    run_timeout: float | None = DEFAULT_RUN_TIMEOUT,
) -> BoardResult:
    """Run ``runs`` in their modes (`mjchain.jobs.run_chunks`, each run within ``run_timeout``
    s); a signal stops it (the runs not done are ``interrupted`` rows). Returns the rows, in
    the board's order."""
    from ..jobs import Progress, not_run, plan_chunks, run_chunks, stopping

    bound = [run.scenario.bind() for run in runs]  # the controllers loaded, before any run
    entries = [
        ((n, mode), mode, bound[n], run.scenario.spec.seed)
        for mode in MODE_ORDER
        for n, run in enumerate(runs)
        if mode in run.modes
    ]
    # (every instance of a task × mode, all controllers, is one batch key: `batch_key`)
    chunks = plan_chunks(entries)
    bar = Progress(len(entries), "runs") if progress else None
    if bar:
        batched = sum(len(c.items) for c in chunks if not c.single)
        bar.note(
            f"leaderboard: {len(entries)} run(s) in {len(chunks)} chunk(s) ({batched} batched)"
        )
    done: dict[tuple[int, str], dict[str, Any]] = {}
    finished = [0]

    def record(chunk, outcomes, wall: float) -> None:
        for (n, mode), o in zip(chunk.items, outcomes, strict=True):
            done[n, mode] = _row(board, runs[n], mode, o)
        finished[0] += len(chunk.items)
        if bar:
            bar.show(finished[0], force=True)

    t0 = time.perf_counter()
    with stopping() as stop:
        try:
            run_chunks(
                chunks,
                record,
                jobs=jobs,
                stop=stop,
                bar=bar,
                finished=finished,
                run_timeout=run_timeout,
            )
        except KeyboardInterrupt:
            pass
        finally:
            if bar:
                bar.close()
    result = BoardResult(wall_time=time.perf_counter() - t0, runs=len(entries))
    for n, run in enumerate(runs):
        for mode in run.modes:
            row = done.get((n, mode)) or _row(board, run, mode, not_run())
            result.rows.append(row)
    result.interrupted = stop.received is not None or any(
        r["status"] == "interrupted" for r in result.rows
    )
    order = {m: i for i, m in enumerate(MODE_ORDER)}
    result.rows.sort(key=lambda r: order[r["mode"]])  # stable: the board's order within a mode
    return result


def _legend(sub: dict[str, Any]) -> str:
    b = sub["benchmark"]
    seed = b["instance_seed"]
    seed_text = "a hold-out seed (not recorded)" if seed == HOLDOUT else f"seed {seed}"
    return (
        f"Benchmark `{b['id']}`: made by `mjchain leaderboard` from `{b['file']}` (tasks "
        f"version {b['tasks_version']}), {b['instances']} instances per task drawn from "
        f"{seed_text}, every controller on the same instances. Score version "
        f'{b["score_version"]} (docs/leaderboard.md, "The score"): a run scores 0 unless it '
        "succeeds (status ok, final position error below the task's tolerance in tracks, final "
        "|heading error| below its tolerance), else tol / clip(RMS error, tol, 8 tol) × "
        "(1 − over-limit fraction / 2). Per cell: the mean score with its 95 % bootstrap "
        f"interval over the instances ({b['bootstrap']['resamples']} resamples, seed "
        f"{b['bootstrap']['seed']}), the success rate with its Wilson 95 % interval, and the "
        "median (5–95 %) of each figure over the instances; the overall score is the mean of "
        "a controller's task scores (stratified bootstrap). Ranks: two controllers share a "
        "rank unless a Wilcoxon signed-rank test over the same instances separates them at 5 "
        "%; a rank is 1 + the number of controllers that beat it so. Every number recomputes "
        "from `instances.csv` (`scores.csv` has them at full precision)."
    )


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def submission(
    board: Leaderboard,
    runs: list[BoardRun],
    robots: list[RobotScale],
    seed: int | str,
    instances: int,
    modes: list[str],
    tasks: list[str],
    wall_time: float | None,
    jobs: int,
) -> dict[str, Any]:
    """``submission.json``: the benchmark ID and what defines it, the versions, the machine,
    the wall time and the controllers with their parameters."""
    from ..runner import versions
    from ..summary import controller_summary

    names = [r.name for r in robots]
    seed_id = HOLDOUT if seed == HOLDOUT else f"seed-{seed}"
    controllers: dict[str, Any] = {}
    for run in runs:
        controllers.setdefault(run.controller, controller_summary(run.scenario))
    return {
        "benchmark": {
            "id": f"mjchain-leaderboard:tasks-v{board.version}:score-v{SCORE_VERSION}:"
            f"{'+'.join(names)}:{'+'.join(modes)}:{seed_id}",
            "tasks_version": board.version,
            "score_version": SCORE_VERSION,
            "robots": names,
            "modes": modes,
            "tasks": tasks,
            "instances": instances,
            "instance_seed": seed,
            "bootstrap": {"seed": BOOTSTRAP_SEED, "resamples": BOOTSTRAP_RESAMPLES},
            "file": board.path.name,
            "file_sha256": hashlib.sha256(board.path.read_bytes()).hexdigest(),
        },
        "versions": versions(),
        "cpu": _cpu(),
        "cores": os.cpu_count(),
        "jobs": jobs,
        "wall_time": wall_time,
        "controllers": controllers,
    }


def write_board(
    out: Path, board: Leaderboard, rows: list[dict[str, Any]], sub: dict[str, Any]
) -> dict[str, Path]:
    """The board's files in ``out`` (`FILES`): ``instances.csv`` from ``rows``, then
    ``scores.csv`` and ``leaderboard.md`` from ``instances.csv`` as read back, and
    ``submission.json``."""
    from ..outputs import write_atomic, write_json

    out.mkdir(parents=True, exist_ok=True)
    columns = instance_columns(board, sub["benchmark"]["tasks"])
    files = {name: out / name for name in FILES}
    write_atomic(files["instances.csv"], csv_text(columns, rows))
    read = read_instances(files["instances.csv"])
    scores = score_rows(read)
    write_atomic(files["scores.csv"], csv_text(SCORE_COLUMNS, scores))
    descriptions = {t: board.tasks[t].get("description", t) for t in board.tasks}
    text = scores_markdown(scores, _legend(sub), descriptions)
    write_atomic(files["leaderboard.md"], text + "\n")
    write_json(files["submission.json"], sub)
    return files


def read_instances(path: Path) -> list[dict[str, str]]:
    """The rows of ``instances.csv`` as strings."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def write_instances(runs: list[BoardRun], folder: Path) -> list[Path]:
    """Each run as a scenario file (floats as their repr): ``folder/<task>/<controller>/
    <instance>.yaml`` (another robot's under ``folder/<robot>/``). Returns the files."""
    import yaml

    files = []
    for run in runs:
        base = folder if run.robot.name == DEFAULT_ROBOT else folder / run.robot.name
        f = base / run.task / run.controller / f"{run.instance}.yaml"
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(yaml.safe_dump(run.data, sort_keys=False, allow_unicode=True), "utf-8")
        files.append(f)
    return files


# --------------------------------------------------------------------------- the check


def check_board(folder: Path, board: Leaderboard, holdout: int | None = None) -> str | None:
    """Whether the board in ``folder`` is valid, apart from how it scores: None, or one line
    saying why not. Checked: the score and tasks versions; the instance seed (the public one,
    or ``holdout``); that every row's drawn values are those its seed draws and that the rows
    are every instance of every cell; that every row's tolerances, ``success`` and ``score``
    recompute from it; that ``scores.csv`` recomputes from ``instances.csv``."""
    from ..outputs import csv_cell
    from .tasks import robot_scale

    try:
        sub = json.loads((folder / "submission.json").read_text())
        b = sub["benchmark"]
        rows = read_instances(folder / "instances.csv")
        scores_text = (folder / "scores.csv").read_text()
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return f"{folder}: not a leaderboard board: {exc}"
    if b.get("score_version") != SCORE_VERSION:
        return (
            f"{folder}: score version {b.get('score_version')}, this mjchain scores version "
            f"{SCORE_VERSION}"
        )
    if b.get("tasks_version") != board.version:
        return f"{folder}: tasks version {b.get('tasks_version')}, {board.path} is {board.version}"
    seed = b.get("instance_seed")
    if holdout is not None:
        seed = holdout
    elif seed == HOLDOUT:
        return f"{folder}: a hold-out board: its instances check only with --holdout SEED"
    elif seed != board.seed:
        return (
            f"{folder}: instance seed {seed!r} is not the public seed {board.seed} of {board.path}"
        )
    n = b.get("instances")
    tasks = b.get("tasks") or []
    if not isinstance(n, int) or any(t not in board.tasks for t in tasks):
        return f"{folder}: submission.json: instances {n!r} or tasks {tasks!r} not of {board.path}"
    scales = {name: robot_scale(name) for name in b.get("robots", [])}
    roster = board.controllers
    cells: dict[tuple, set[int]] = {}
    for k, r in enumerate(rows, start=2):
        where = f"{folder}/instances.csv line {k}"
        try:
            robot, task, c, i = scales[r["robot"]], r["task"], r["controller"], int(r["instance"])
        except (KeyError, ValueError):
            return f"{where}: robot, task or instance not of this board"
        if task not in tasks or not 0 <= i < n:
            return f"{where}: task {task!r} instance {i} is not one the board draws"
        cells.setdefault((r["robot"], task, c, r["mode"]), set()).add(i)
        name = c if c in roster else next(iter(roster))  # the draw does not depend on it
        data, _ = board.instance_data(task, name, seed, i, robot)
        expected = {"seed": data.get("seed", 0)}
        for key in board.families.get(task, {}):
            if key != "seed":
                expected[key] = get_key(data, key.split("."))
        pos, head = board.tolerances(task, robot)
        ticks = round(data["duration"] * data["control_rate"])
        expected.update(position_tolerance=pos, heading_tolerance=head, ticks=ticks)
        for key, value in expected.items():
            if r.get(key) != str(csv_cell(value)):
                return f"{where}: {key} is {r.get(key)!r}, the seed draws {value!r}"
        if r["success"] != str(run_success(r)).lower():
            return f"{where}: success {r['success']!r} does not recompute from the row"
        if r["score"] != repr(run_score(r)):
            return (
                f"{where}: score {r['score']} does not recompute (the row gives {run_score(r)!r})"
            )
    for cell, got in cells.items():
        if got != set(range(n)):
            return f"{folder}: {'/'.join(cell)}: {len(got)} of the {n} instances"
    if csv_text(SCORE_COLUMNS, score_rows(rows)) != scores_text:
        return f"{folder}/scores.csv: does not recompute from instances.csv"
    return None
