"""The leaderboard's definition: its file (tasks × roster), expanded into scenarios, scaled to
a robot.

``scenarios/leaderboard/leaderboard.yaml`` (`LEADERBOARD_FILE`) holds each task once (a scenario
without its controller) and the controllers in one roster with their parameters
(`load_leaderboard`); `write_scenarios` expands it into one scenario file per task ×
controller, `leaderboard_scenario` makes one of them in memory (a sweep's ``FILE#TASK/CONTROLLER``
base), and `robot_scale`/`scale_task` fit the tasks to another robot's top speed and track
(docs/leaderboard.md). The tables and figures made from the runs are
`mjchain.studies.leaderboard`.
"""

from __future__ import annotations

import copy
import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..assets import DEFAULT_ROBOT, bundled_robots, bundled_scenarios
from ..errors import MjchainError
from .families import parse_family

__all__ = [
    "ALL_ROBOTS",
    "LEADERBOARD_FILE",
    "ORDER_FILE",
    "Leaderboard",
    "LeaderboardError",
    "RobotScale",
    "leaderboard_scenario",
    "load_leaderboard",
    "robot_scale",
    "robot_scales",
    "scale_task",
    "write_scenarios",
]

LEADERBOARD_FILE = (
    bundled_scenarios("leaderboard") / "leaderboard.yaml"
)  # wherever mjchain is installed
DEFAULT_SUCCESS = {"position": 0.25, "heading": 0.1}  # tracks, rad: a task without success:
ORDER_FILE = "leaderboard.json"  # the tasks and controllers of an expanded leaderboard, in order


class LeaderboardError(MjchainError):
    """The leaderboard file or a ``--controller`` cannot be used (``str(err)`` says where)."""


@dataclass(frozen=True)
class Leaderboard:
    """The leaderboard file: ``tasks`` (name → a scenario mapping without ``name``,
    ``controller`` and ``leaderboard``; its ``description`` says what the task is) and
    ``controllers`` (column name → ``{description, controller}``), in the file's order."""

    path: Path
    tasks: dict[str, dict[str, Any]]
    controllers: dict[str, dict[str, Any]]
    version: int = 1  # the tasks' version: bumped when a task or its family changes
    seed: int = 0  # the public instance seed
    instances: int = 1  # instances per task of the committed board
    families: dict[str, dict[str, Any]] = field(default_factory=dict)  # task → key → Distribution
    success: dict[str, dict[str, float]] = field(default_factory=dict)  # task → tolerances

    def tolerances(self, task: str, robot: RobotScale) -> tuple[float, float]:
        """``(position m, heading rad)`` tolerances of ``task`` on ``robot``: the position
        tolerance is written in tracks (× the robot's track)."""
        s = {**DEFAULT_SUCCESS, **self.success.get(task, {})}
        return s["position"] * robot.track, s["heading"]

    def instance_data(
        self, task: str, controller: str, seed: int, instance: int, robot: RobotScale
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Instance ``instance`` of ``task`` under ``seed`` with ``controller`` on ``robot``:
        ``(scenario mapping, drawn values by key)``. Drawn on the task as written, then scaled
        to the robot (`scale_task`); named ``bench-<task>-<controller>-<instance>`` (and
        ``-<robot>`` for a robot other than the default)."""
        from .families import draw, set_key

        drawn = draw(self.families.get(task, {}), seed, task, instance)
        t = copy.deepcopy(self.tasks[task])
        for key, value in drawn.items():
            set_key(t, key, value)
        board = Leaderboard(self.path, {**self.tasks, task: t}, self.controllers)
        data = board.scenario_data(task, controller, robot)
        # an ordinary scenario: its cell is instances.csv's row (and runs of one instance
        # with different controllers share a batch key)
        del data["leaderboard"]
        base = f"bench-{task}-{controller.replace('_', '-')}"
        data["name"] = data["name"].replace(base, f"{base}-{instance}", 1)
        data["description"] += f", instance {instance} of seed {seed}"
        return data, drawn

    def with_controllers(self, kinds: list[str]) -> Leaderboard:
        """The leaderboard with a roster column per kind (its default parameters), named by
        `mjchain.registry.label`."""
        from ..registry import RegistryError, label, resolve, typed_modules

        roster = dict(self.controllers)
        for kind in kinds:
            try:  # the user's own choice (a command's argument): its module may be imported
                resolve(kind, typed_modules([kind]))
            except RegistryError as exc:
                raise LeaderboardError(f"--controller {kind}: {exc}") from None
            name = label(kind)
            if name in roster:
                raise LeaderboardError(
                    f"--controller {kind}: expected a controller not in the roster of "
                    f"{self.path}, got '{name}' (already a column)"
                )
            roster[name] = {"description": f"{kind} (its defaults)", "controller": {"kind": kind}}
        return Leaderboard(
            self.path,
            self.tasks,
            roster,
            self.version,
            self.seed,
            self.instances,
            self.families,
            self.success,
        )

    def scenario_data(
        self, task: str, controller: str, robot: RobotScale | None = None
    ) -> dict[str, Any]:
        """The scenario of ``task`` with ``controller`` on ``robot`` (default: the default
        robot, the task as written; another robot's task is scaled by `scale_task`), as a
        mapping. Its name is ``bench-<task>-<controller>``, with ``-<robot>`` appended for a
        robot other than the default."""
        on = robot is not None and robot.model is not None
        t = dict(self.tasks[task])
        if on:
            t = scale_task(t, robot, f"{self.path}#tasks.{task}")
        c = self.controllers[controller]
        what = t.pop("description", task)
        name = f"bench-{task}-{controller.replace('_', '-')}"
        description = f"Leaderboard, {what}, with {c.get('description', controller)}"
        if on:
            name += f"-{robot.name}"
            description += (
                f", on {robot.name} (speeds × {robot.speed:.4g}, lengths × {robot.length:.4g})"
            )
        return {
            "name": name,
            "description": description,
            **t,
            "leaderboard": {"task": task, "controller": controller},
            "controller": c["controller"],
        }


_NAME = re.compile(r"^[a-z0-9_-]{1,60}$")
_OPTIONAL = {"version": 1, "seed": 0, "instances": 1}  # top-level integers and their minimum
_SHARED = "shared"  # a top-level mapping of YAML anchors the tasks merge (not read otherwise)


def load_leaderboard(path: Path | str = LEADERBOARD_FILE) -> Leaderboard:
    """Read a leaderboard file (raises `LeaderboardError` naming the file and the field; each
    scenario it makes is validated when it runs)."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise LeaderboardError(f"{path}: cannot be read: {exc}") from None

    def fail(field: str, expected: str, got: Any) -> LeaderboardError:
        return LeaderboardError(f"{path}: {field}: expected {expected}, got {got!r}")

    top = {"tasks", "controllers"}
    if not isinstance(data, dict) or not top <= set(data) <= top | {*_OPTIONAL, _SHARED}:
        got = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise fail(
            "(top level)",
            "a mapping of 'tasks' and 'controllers' (and 'version', 'seed', 'instances', 'shared')",
            got,
        )
    for key, minimum in _OPTIONAL.items():
        v = data.get(key, minimum)
        if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
            raise fail(key, f"an integer >= {minimum}", v)
    for key in ("tasks", "controllers"):
        if not isinstance(data[key], dict) or not data[key]:
            raise fail(key, "a non-empty mapping of names", data[key])
        for name, value in data[key].items():
            if not isinstance(name, str) or not _NAME.match(name):
                raise fail(key, "names of [a-z0-9_-] (at most 60)", name)
            if not isinstance(value, dict):
                raise fail(f"{key}.{name}", "a mapping", value)
    families, success = {}, {}
    for name, task in data["tasks"].items():
        bad = sorted({"name", "controller", "leaderboard", "benchmark"} & set(task))
        if bad:
            raise fail(f"tasks.{name}", "a scenario without name, controller, leaderboard", bad)
        block = task.pop("success", None)
        if block is not None:
            ok = isinstance(block, dict) and set(block) <= set(DEFAULT_SUCCESS)
            ok = ok and all(
                isinstance(v, int | float) and not isinstance(v, bool) and v > 0
                for v in block.values()
            )
            if not ok:
                raise fail(
                    f"tasks.{name}.success",
                    "{position: tracks, heading: rad}, positive numbers",
                    block,
                )
            success[name] = dict(block)
        families[name] = parse_family(task.pop("family", None), task, f"tasks.{name}.family", fail)
    for name, c in data["controllers"].items():
        if not isinstance(c.get("controller"), dict) or "kind" not in c["controller"]:
            raise fail(f"controllers.{name}.controller", "a controller block with kind", c)
        if set(c) - {"description", "controller"}:
            raise fail(f"controllers.{name}", "description and controller", sorted(c))
    return Leaderboard(
        path,
        data["tasks"],
        data["controllers"],
        version=data.get("version", 1),
        seed=data.get("seed", 0),
        instances=data.get("instances", 1),
        families=families,
        success=success,
    )


def write_scenarios(
    board: Leaderboard, folder: Path, robots: list[RobotScale] | None = None
) -> list[Path]:
    """Write one scenario file per robot × task × controller (floats written exactly, as
    ``repr``): ``folder/<task>/<controller>.yaml`` for the default robot,
    ``folder/<robot>/<task>/<controller>.yaml`` for another; and ``folder/../leaderboard.json``
    (the order of the robots, tasks and controllers, each robot's `RobotScale` and each
    scenario's robot, for `write_leaderboard`). ``robots`` defaults to the default robot.
    Returns the files."""
    import yaml

    folder = Path(folder)
    robots = robots or robot_scales(None)
    files, runs = [], {}
    for robot in robots:
        base = folder if robot.model is None else folder / robot.name
        for task in board.tasks:
            (base / task).mkdir(parents=True, exist_ok=True)
            for c in board.controllers:
                f = base / task / f"{c}.yaml"
                data = board.scenario_data(task, c, robot)
                text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
                if not f.is_file() or f.read_text(encoding="utf-8") != text:
                    f.write_text(text, encoding="utf-8")
                files.append(f)
                runs[data["name"]] = robot.name
    order = {
        "tasks": list(board.tasks),
        "controllers": list(board.controllers),
        "robots": {r.name: asdict(r) for r in robots},
        "runs": runs,
    }
    (folder.parent / ORDER_FILE).write_text(json.dumps(order, indent=2) + "\n")
    return files


def leaderboard_scenario(
    task: str,
    controller: str,
    path: Path | str = LEADERBOARD_FILE,
    robot: str | None = None,
    allow_import: tuple[str, ...] = (),
):
    """The `mjchain.scenario.Scenario` of ``task`` with ``controller`` of the leaderboard file
    ``path`` on ``robot`` (a bundled name or an MJCF file; default the default robot; in
    memory; errors name ``path#task/controller``)."""
    from ..scenario import Scenario

    board = load_leaderboard(path)
    label = f"{board.path}#{task}/{controller}"
    scale = robot_scale(robot) if robot is not None else None
    data = board.scenario_data(task, controller, scale)
    return Scenario.from_data(data, board.path, label, allow_import)


# --------------------------------------------------------------------------- robots

ALL_ROBOTS = "all"  # `--robot all`: every bundled robot


@dataclass(frozen=True)
class RobotScale:
    """How the leaderboard's tasks, written for the default robot, are scaled to one robot
    (docs/leaderboard.md, "Tasks that fit every robot").

    Speeds are multiplied by ``speed`` (the robot's top speed over the default robot's),
    lengths (start positions, radii, a kidnap's displacement, pose noise, the analysis'
    ``recovered_error`` and ``diverge_error``) by ``length`` (track over track), turn rates by
    ``speed / length``, a push's force by ``force`` (the wheels' grip over the default's: wheel
    friction × the weight the wheels carry at rest, N), a slip patch's friction by
    ``friction`` (wheel friction over wheel friction). Times, the control rate and the
    roster's parameters stay as written. Every reference then asks the same fraction of the
    robot's wheel-speed limit as it asks of the default robot's (a wheel's rim speed is
    ``v ± ω b / 2``: both terms scale by ``speed``).

    ``name`` labels the robot in the leaderboard; ``model`` is the scaled tasks'
    ``mujoco.model`` (None for the default robot, whose tasks run exactly as written);
    ``top_speed`` m/s, ``track`` m and ``grip`` N are the robot's own figures.
    """

    name: str
    model: str | None
    speed: float
    length: float
    force: float
    friction: float
    top_speed: float
    track: float
    grip: float
    mass: float = 1.0  # the robot's total mass over the default's (a drawn mujoco.mass's factor)

    @property
    def turn(self) -> float:
        """The factor of a turn rate (rad/s): ``speed / length``."""
        return self.speed / self.length


def _figures(path: Path) -> tuple[float, float, float, float, float]:
    """``(top speed m/s, track m, grip N, wheel friction, total mass kg)`` of the robot model
    ``path``: the grip is the wheel friction times the normal force of the wheels' contacts at
    rest (the weight the wheels carry; a caster carries the rest)."""
    import mujoco

    from ..robot import DiffDriveRobot, extra_wheels, wheel_geom_name

    r = DiffDriveRobot(path)
    m, d = r.model, r.data
    g = r.geometry
    wheels = {
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, wheel_geom_name(w))
        for w in ("left_wheel", "right_wheel", *extra_wheels(m))
    }
    force, load = np.zeros(6), 0.0
    for i in range(d.ncon):
        if d.contact.geom[i][0] in wheels or d.contact.geom[i][1] in wheels:
            mujoco.mj_contactForce(m, d, i, force)
            load += float(force[0])
    mu = float(np.mean(r.wheel_friction))
    top = g.wheel_speed_limit * g.wheel_radius
    return top, g.track_width, mu * load, mu, float(mujoco.mj_getTotalmass(m))


def robot_scale(robot: str) -> RobotScale:
    """The `RobotScale` of a bundled robot's name or an MJCF file (`mjchain.robots.resolve`;
    raises `mjchain.robot.RobotModelError`, exit 2, for anything else)."""
    from ..robots import resolve

    path = resolve(robot)
    bundled = bundled_robots()
    name = (
        path.stem
        if bundled.get(path.stem) == path
        else re.sub(r"[^a-z0-9_-]", "-", path.stem.lower())
    )
    top, track, grip, mu, mass = _figures(path)
    if name == DEFAULT_ROBOT and bundled.get(name) == path:
        return RobotScale(name, None, 1.0, 1.0, 1.0, 1.0, top, track, grip)
    top0, track0, grip0, mu0, mass0 = _figures(bundled[DEFAULT_ROBOT])
    model = name if bundled.get(name) == path else str(path.resolve())
    return RobotScale(
        name,
        model,
        top / top0,
        track / track0,
        grip / grip0,
        mu / mu0,
        top,
        track,
        grip,
        mass / mass0,
    )


def robot_scales(robot: str | None) -> list[RobotScale]:
    """The robots of ``--robot``: the default robot (None), every bundled robot
    (`ALL_ROBOTS`, the default robot first), or one robot (`robot_scale`)."""
    if robot is None:
        return [robot_scale(DEFAULT_ROBOT)]
    if robot == ALL_ROBOTS:
        names = [DEFAULT_ROBOT, *(n for n in bundled_robots() if n != DEFAULT_ROBOT)]
        return [robot_scale(n) for n in names]
    return [robot_scale(robot)]


def _scaled_pose(p: dict[str, Any], k: float) -> dict[str, Any]:
    return {**p, "x": p.get("x", 0.0) * k, "y": p.get("y", 0.0) * k}


def scale_task(task: dict[str, Any], s: RobotScale, where: str) -> dict[str, Any]:
    """Task mapping ``task`` (a scenario mapping of the leaderboard file) scaled to robot ``s``
    (`RobotScale` says how); the default robot's is ``task`` itself. ``where`` names the task
    in errors: a `LeaderboardError` for a task that names its own robot or has a reference or
    disturbance this scaling does not know (it would not fit the robot)."""
    if s.model is None:
        return task
    from ..schema import AnalysisSpec

    t = copy.deepcopy(task)

    def fail(field: str, expected: str, got: Any) -> LeaderboardError:
        return LeaderboardError(
            f"{where}: {field}: expected {expected} (to scale it to robot {s.name}), got {got!r}"
        )

    if "start" in t.get("robot", {}):
        t["robot"]["start"] = _scaled_pose(t["robot"]["start"], s.length)
    ref = t.get("reference", {})
    if "start" in ref:
        ref["start"] = _scaled_pose(ref["start"], s.length)
    kind = ref.get("kind")
    if kind in ("line", "circle"):
        ref["speed"] = ref["speed"] * s.speed
        if kind == "circle":
            ref["radius"] = ref["radius"] * s.length
    elif kind == "segments":
        for i, seg in enumerate(ref.get("segments", [])):
            if seg.get("kind") in ("line", "arc"):
                seg["speed"] = seg["speed"] * s.speed
            if seg.get("kind") == "arc":
                seg["radius"] = seg["radius"] * s.length
            elif seg.get("kind") == "turn":
                seg["rate"] = seg["rate"] * s.turn
            elif seg.get("kind") not in ("line", "stop"):
                raise fail(
                    f"reference.segments[{i}].kind", "line, stop, arc or turn", seg.get("kind")
                )
    elif kind != "point":
        raise fail("reference.kind", "line, circle, point or segments", kind)
    for i, dist in enumerate(t.get("disturbances", [])):
        if dist.get("kind") == "kidnap":
            for k in ("dx", "dy"):
                dist[k] = dist.get(k, 0.0) * s.length
        elif dist.get("kind") == "push":
            dist["force"] = {k: v * s.force for k, v in dist["force"].items()}
        elif dist.get("kind") == "slip":
            dist["friction"] = dist["friction"] * s.friction
        else:
            raise fail(f"disturbances[{i}].kind", "kidnap, push or slip", dist.get("kind"))
    a = t.setdefault("analysis", {})
    for key in ("recovered_error", "diverge_error"):
        value = a.get(key, AnalysisSpec.model_fields[key].default)
        if value is not None:
            a[key] = value * s.length
    mj = t.setdefault("mujoco", {})
    if "model" in mj:
        raise fail("mujoco.model", "a task without a robot of its own", mj["model"])
    if "friction" in mj:  # a task's own wheel friction: the same fraction of the robot's
        mj["friction"] = mj["friction"] * s.friction
    if "mass" in mj:
        mj["mass"] = mj["mass"] * s.mass
    if "pose_noise" in mj and "position" in mj["pose_noise"]:
        mj["pose_noise"]["position"] = mj["pose_noise"]["position"] * s.length
    mj["model"] = s.model
    return t
