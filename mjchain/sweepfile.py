"""Sweep files: a base scenario, axes of overrides and seeds (design §9), read and expanded.

A sweep file (YAML, in ``scenarios/sweeps/``)::

    name: peaking-seeds
    description: Peaking onset over noise seeds, paper Fig. 2 circle, full setting
    base: ../peaking/circle-full.yaml       # a scenario file, relative to the sweep file
    modes: [sampled, mujoco]                # optional; default the base's modes
    grid:                                   # optional; the cartesian product of these
      controller.k1: [0.15, 0.2, 0.3]
      control_rate: [50.0, 100.0, 200.0]
    seeds: 200                              # optional: seeds 0..199, or a list

is validated as strictly as a scenario before anything runs (`load_sweep`): every axis must be
a path of the scenario schema, every value must make a valid scenario (the scenario's own
checks: gains, a control period the physics timestep divides, …); any mistake is a
`SweepError` naming the sweep file, the axis, the value and the scenario's error. Running a
`Sweep` is `mjchain.sweep.run_sweep`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator

from .errors import check_path
from .scenario import Scenario, load_scenario
from .schema import StrictModel, distinct_modes, format_validation, scenario_json_schema
from .yamlsafe import MSG_FIELD, MSG_FILE, ScenarioError, compose, construct, load_yaml, read_text

__all__ = ["MAX_RUNS", "Sweep", "SweepError", "SweepFile", "SweepPoint", "load_sweep"]

MAX_RUNS = 1_000_000  # grid points × seeds × modes
NOT_AXES = ("name", "modes", "description")

MSG_AXIS = (
    "{file}: grid.{axis}: expected a path of the scenario schema (see `mjchain schema`), "
    "got '{axis}'{why}"
)
MSG_VALUE = "{file}: grid.{axis} = {value}: makes an invalid scenario: {error}"


class SweepError(ScenarioError):
    """A sweep file is unreadable or invalid (exit code 2, no traceback)."""


# --------------------------------------------------------------------------- the file


class SweepFile(StrictModel):
    """The YAML document of a sweep."""

    name: Annotated[str, Field(strict=True, pattern=r"^[a-z0-9_-]+$", max_length=100)]
    description: Annotated[str, Field(strict=True)] = ""
    base: Annotated[str, Field(strict=True, min_length=1)] = Field(
        description="a scenario file, relative to the sweep file; or a leaderboard file's "
        "task with one of its controllers, FILE#TASK/CONTROLLER (`mjchain.studies.leaderboard`)"
    )
    modes: (
        Annotated[tuple[Literal["ideal", "sampled", "mujoco"], ...], Field(min_length=1)] | None
    ) = None
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] | None = None
    seeds: (
        Annotated[int, Field(strict=True, ge=1, le=MAX_RUNS)]
        | Annotated[list[Annotated[int, Field(strict=True, ge=0)]], Field(min_length=1)]
        | None
    ) = None

    @field_validator("modes")
    @classmethod
    def _distinct_modes(cls, modes):
        return distinct_modes(modes)

    @field_validator("seeds")
    @classmethod
    def _distinct_seeds(cls, seeds):
        if isinstance(seeds, list) and len(set(seeds)) != len(seeds):
            raise ValueError("distinct seeds")
        return seeds


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: its axis values and the scenario they make."""

    index: int
    values: dict[str, Any]
    scenario: Scenario


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its points × seeds, in ``modes``."""

    spec: SweepFile
    path: Path
    text: str
    sha256: str
    base_path: Path
    points: tuple[SweepPoint, ...]
    seeds: tuple[int, ...] | None  # None: each point's own seed
    modes: tuple[str, ...]

    def bind(self, allow_import: tuple[str, ...] | None = None) -> Sweep:
        """The sweep with every point's controller loaded for the run
        (`mjchain.scenario.Scenario.bind`); itself if they are already."""
        if not any(p.scenario.pending for p in self.points):
            return self
        points = tuple(
            dataclasses.replace(p, scenario=p.scenario.bind(allow_import)) for p in self.points
        )
        return dataclasses.replace(self, points=points)

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(self.spec.grid or ())

    def runs(self) -> list[tuple[int, SweepPoint, int]]:
        """``(run index, point, seed)`` in order: points first, then seeds."""
        out = []
        for p in self.points:
            for seed in self.seeds if self.seeds is not None else (p.scenario.spec.seed,):
                out.append((len(out), p, seed))
        return out


def _schema_has(schema: dict, node: dict, path: list[str]) -> bool:
    """Whether ``path`` leads somewhere in JSON-schema ``node`` (through refs and unions)."""
    if "$ref" in node:
        node = schema["$defs"][node["$ref"].rsplit("/", 1)[-1]]
    if not path:
        return True
    for alt in node.get("anyOf", []) + node.get("oneOf", []):
        if _schema_has(schema, alt, path):
            return True
    props = node.get("properties", {})
    return path[0] in props and _schema_has(schema, props[path[0]], path[1:])


def _set_path(data: dict, path: list[str], value: Any) -> None:
    node = data
    for key in path[:-1]:
        nxt = node.get(key)
        if not isinstance(nxt, dict):
            nxt = node[key] = {}
        node = nxt
    node[path[-1]] = copy.deepcopy(value)


def _show(value: Any) -> str:
    text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def load_sweep(path: Path | str, allow_import: tuple[str, ...] = ()) -> Sweep:
    """Read and validate a sweep file and every scenario it makes. Raises `SweepError`.
    ``allow_import``: the modules its controller may come from besides the rule's
    (`mjchain.scenario.load_scenario`)."""
    path = check_path("path", path)
    label = str(path)
    try:  # read with a scenario file's checks (`mjchain.yamlsafe.read_text`)
        text = read_text(path)
        node = compose(text, label)
        data = construct(node, label)
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise SweepError(format_validation(exc, label, node)) from None

    base_file, _, cell = spec.base.partition("#")
    base_path = (path.parent / base_file).resolve()
    try:
        if cell:  # a leaderboard task with one of its controllers
            from .studies.leaderboard import LeaderboardError, leaderboard_scenario

            task, _, controller = cell.partition("/")
            try:
                base = leaderboard_scenario(
                    task, controller, base_path, allow_import=tuple(allow_import)
                )
            except (LeaderboardError, KeyError) as exc:
                raise ScenarioError(f"{spec.base}: {exc}") from None
        else:
            base = load_scenario(base_path, allow_import)
    except ScenarioError as exc:
        raise SweepError(
            MSG_FIELD.format(
                file=label, field="base", where="", expected="a valid scenario file", got=exc
            )
        ) from None
    base_data = load_yaml(base.text, str(base_path))
    modes = spec.modes if spec.modes is not None else base.modes

    grid = spec.grid or {}
    schema = scenario_json_schema()
    for axis in grid:
        keys = axis.split(".")
        why = ""
        if keys[0] in NOT_AXES:
            why = f" ('{keys[0]}' is the sweep's own)"
        # a controller not loaded yet (not mjchain's): its parameters are checked by the run
        theirs = base.pending and keys[0] == "controller" and len(keys) == 2
        if why or not all(keys) or not (theirs or _schema_has(schema, schema, keys)):
            raise SweepError(MSG_AXIS.format(file=label, axis=axis, why=why))
    if "seed" in grid and spec.seeds is not None:
        raise SweepError(
            MSG_FIELD.format(
                file=label,
                field="seeds",
                where="",
                expected="seeds or a grid axis 'seed', not both",
                got="both",
            )
        )
    seeds = (
        tuple(range(spec.seeds))
        if isinstance(spec.seeds, int)
        else tuple(spec.seeds)
        if spec.seeds is not None
        else None
    )
    npoints = math.prod(len(v) for v in grid.values())
    total = npoints * (len(seeds) if seeds else 1) * len(modes)
    if total > MAX_RUNS:
        raise SweepError(
            MSG_FILE.format(file=label, problem=f"expected at most {MAX_RUNS} runs, got {total}")
        )

    def point(values: dict[str, Any]) -> Scenario:
        d = copy.deepcopy(base_data)
        for axis, value in values.items():
            _set_path(d, axis.split("."), value)
        return _check_point(d, base_path, label, values, modes, tuple(allow_import))

    points = []
    for i, combo in enumerate(itertools.product(*grid.values())):
        values = dict(zip(grid, combo, strict=True))
        try:
            points.append(SweepPoint(i, values, point(values)))
        except SweepError:
            for axis, value in values.items():  # name the one value at fault, if it is one
                point({axis: value})
            raise
    digest = hashlib.sha256(text.encode()).hexdigest()
    return Sweep(spec, path, text, digest, base_path, tuple(points), seeds, tuple(modes))


def _check_point(data, base_path: Path, label: str, values: dict, modes, allowed) -> Scenario:
    try:
        s = Scenario.from_data(data, base_path, str(base_path), allowed)
        s.check_mujoco(tuple(modes))
        return s
    except ScenarioError as exc:
        axis = ", ".join(values) if values else "(base)"
        value = ", ".join(_show(v) for v in values.values())
        raise SweepError(MSG_VALUE.format(file=label, axis=axis, value=value, error=exc)) from None
