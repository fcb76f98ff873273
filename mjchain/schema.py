"""The scenario format: the typed models of a scenario file and how their errors read.

The models (pydantic, frozen, unknown keys rejected, angles in rad, lengths in m, times in s)
are what a scenario file must be: `ScenarioFile` and its blocks. `scenario_json_schema` is
their JSON Schema (``mjchain schema``), with one alternative per registered controller.
`format_validation` turns pydantic's errors into the file's messages (`MSG_FIELD`: the field
path with its line and column, what was expected, what came), one line per mistake.
"""

from __future__ import annotations

import math
import re
import typing
from collections.abc import Iterator
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from . import registry
from .params import NonNegReal, PositiveReal, Real
from .yamlsafe import MSG_FIELD, where

__all__ = [
    "REMOVED_KEYS",
    "ScenarioFile",
    "StrictModel",
    "distinct_modes",
    "format_validation",
    "scenario_json_schema",
]

# the blocks of a scenario file renamed, no longer read under their old names: old name → (its
# name, the version that stopped reading the old one); an old name is refused saying so
# (docs/scenarios.md, "Removed names")
REMOVED_KEYS = {"benchmark": ("leaderboard", "0.3.0")}


class StrictModel(BaseModel):
    """A document's mapping: unknown keys are errors, values frozen and finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Pose(StrictModel):
    """A planar pose: x, y in m, theta in rad."""

    x: Real
    y: Real
    theta: Real


class RobotSpec(StrictModel):
    start: Pose


def _nonzero_radius(r: float) -> float:
    """A circle's or an arc's radius (m): signed, never 0."""
    if r == 0.0:
        raise ValueError("a nonzero radius (m)")
    return r


class LineSpec(StrictModel):
    kind: Literal["line"]
    start: Pose
    speed: Real = Field(description="m/s")


class CircleSpec(StrictModel):
    kind: Literal["circle"]
    start: Pose
    speed: Real = Field(description="m/s")
    radius: Real = Field(description="m, positive = counter-clockwise, nonzero")

    @field_validator("radius")
    @classmethod
    def _check_radius(cls, r: float) -> float:
        return _nonzero_radius(r)


class PointSpec(StrictModel):
    kind: Literal["point"]
    start: Pose


# the stop-and-go reference (design §8)
class LineSegment(StrictModel):
    kind: Literal["line"]
    speed: Real = Field(description="m/s (negative: backward)")
    duration: PositiveReal = Field(description="s")


class StopSegment(StrictModel):
    kind: Literal["stop"]
    duration: PositiveReal = Field(description="s")


class ArcSegment(StrictModel):
    kind: Literal["arc"]
    speed: Real = Field(description="m/s")
    radius: Real = Field(description="m, positive = counter-clockwise, nonzero")
    duration: PositiveReal = Field(description="s")

    @field_validator("radius")
    @classmethod
    def _check_radius(cls, r: float) -> float:
        return _nonzero_radius(r)


class TurnSegment(StrictModel):
    kind: Literal["turn"]
    rate: Real = Field(description="rad/s, in place")
    duration: PositiveReal = Field(description="s")


SegmentSpec = Annotated[
    LineSegment | StopSegment | ArcSegment | TurnSegment, Field(discriminator="kind")
]


class SegmentsSpec(StrictModel):
    kind: Literal["segments"]
    start: Pose
    segments: tuple[SegmentSpec, ...]

    @field_validator("segments")
    @classmethod
    def _some(cls, pieces):
        if not pieces:
            raise ValueError("at least one segment")
        return pieces


class ControllerBlock(BaseModel):
    """A scenario's ``controller:`` block: ``kind`` names the controller (`mjchain.registry`:
    a registered name or ``package.module:ClassName``), the other keys are its parameters,
    validated into the controller's ``Params`` when the scenario is built."""

    model_config = ConfigDict(extra="allow", frozen=True)

    kind: Annotated[str, Field(strict=True, min_length=1, max_length=200)]

    @property
    def block(self) -> dict[str, Any]:
        """The parameters as written (without ``kind``)."""
        return dict(self.model_extra or {})


# disturbances (design §8)
class KidnapSpec(StrictModel):
    kind: Literal["kidnap"]
    at: PositiveReal = Field(
        description="s; applied before the controller reads the pose at the "
        "first tick at or after it"
    )
    dx: Real = Field(0.0, description="m, world frame")
    dy: Real = Field(0.0, description="m, world frame")
    dtheta: Real = Field(0.0, description="rad, in (−π, π)")

    @field_validator("dtheta")
    @classmethod
    def _half_turn(cls, v: float) -> float:
        if not -math.pi < v < math.pi:
            raise ValueError("a heading jump in (−π, π) rad")
        return v


class Force2(StrictModel):
    x: Real = Field(description="N, world frame")
    y: Real = Field(description="N, world frame")


class PushSpec(StrictModel):
    kind: Literal["push"]
    at: NonNegReal = Field(description="s")
    duration: PositiveReal = Field(description="s (at least one control period is applied)")
    force: Force2


class SlipSpec(StrictModel):
    kind: Literal["slip"]
    start: NonNegReal = Field(description="s")
    end: PositiveReal = Field(description="s, after start")
    friction: NonNegReal = Field(description="the wheels' sliding friction over [start, end)")

    @field_validator("end")
    @classmethod
    def _after_start(cls, end: float, info: ValidationInfo) -> float:
        start = info.data.get("start")
        if start is not None and not end > start:
            raise ValueError(f"end > start = {start} s")
        return end


DisturbanceSpec = Annotated[KidnapSpec | PushSpec | SlipSpec, Field(discriminator="kind")]


class LeaderboardSpec(StrictModel):
    """Where a scenario sits in a leaderboard (``mjchain leaderboard``): its task and its
    controller's column."""

    task: Annotated[str, Field(strict=True, pattern=r"^[a-z0-9_-]+$", max_length=60)]
    controller: Annotated[str, Field(strict=True, pattern=r"^[a-z0-9_-]+$", max_length=60)]


class AnalysisSpec(StrictModel):
    settle_time: NonNegReal = Field(5.0, description="s; peaking is looked for after it")
    rate_threshold: PositiveReal = Field(
        5.0, description="rad/s; peaking onset: the oscillator rate |k3 z / W| exceeds it"
    )
    peak_threshold: PositiveReal = Field(
        1.0, description="control spike onset: max(|u1 − u1r|, |u2 − u2r|) exceeds it"
    )
    diverge_error: PositiveReal | None = Field(
        10.0,
        description="m; a position error above max(10 × the initial error, this) is a runaway: "
        "the mode ends 'diverged' at that tick (null: no such check)",
    )
    recovered_error: PositiveReal = Field(
        0.05,
        description="m; a disturbance is recovered from once the position error is back within "
        "this of its value just before the disturbance, for the rest of its window and ≥ 1 s",
    )


class IdealSpec(StrictModel):
    """The continuous-time mode's solver and its work bound."""

    method: Literal["DOP853", "RK45", "Radau", "BDF", "LSODA"] = "DOP853"
    rtol: PositiveReal = 1e-10
    atol: PositiveReal = 1e-12
    max_evaluations: Annotated[int, Field(strict=True, gt=0)] = Field(
        500_000, description="right-hand-side evaluations before the run is 'stalled'"
    )


class PoseNoiseSpec(StrictModel):
    position: NonNegReal = Field(0.0, description="m, std of Gaussian noise on x and y")
    heading: NonNegReal = Field(0.0, description="rad, std of Gaussian noise on theta")


class MujocoSpec(StrictModel):
    """The MuJoCo mode's physics settings (every field optional)."""

    model: str | None = Field(
        None,
        description="a bundled robot's name (`mjchain robots`) or an MJCF path, relative to "
        "the scenario file; default the Pioneer 3-DX class robot",
    )
    timestep: PositiveReal | None = Field(None, description="s; default the model's")
    friction: PositiveReal | None = Field(None, description="wheel-floor sliding friction")
    force_limit: PositiveReal | None = Field(None, description="N·m, wheel torque limit")
    wheel_speed_limit: PositiveReal | None = Field(
        None, description="rad/s, wheel-speed limit (actuator ctrlrange); default the model's"
    )
    # robot parameters a sweep can vary (the batch shares nothing else of them)
    mass: PositiveReal | None = Field(
        None, description="kg, the robot's total mass (the chassis' mass and inertia scaled)"
    )
    motor_gain: PositiveReal | None = Field(
        None, description="N·m·s/rad, kv of the wheels' velocity servos; default the model's"
    )
    pose_noise: PoseNoiseSpec = PoseNoiseSpec()
    latency_ticks: Annotated[int, Field(strict=True, ge=0)] = 0


ReferenceSpec = Annotated[
    LineSpec | CircleSpec | PointSpec | SegmentsSpec, Field(discriminator="kind")
]


def distinct_modes(modes):
    """A ``modes`` list validated: each mode at most once (raises ValueError)."""
    if modes is not None and len(set(modes)) != len(modes):
        raise ValueError(f"each mode at most once, got {list(modes)}")
    return modes


class ScenarioFile(StrictModel):
    """The YAML document of a scenario (angles in rad, lengths in m, times in s)."""

    @field_validator("modes")
    @classmethod
    def _distinct_modes(cls, modes):
        return distinct_modes(modes)

    name: Annotated[str, Field(strict=True, pattern=r"^[a-z0-9_-]+$", max_length=100)]
    description: Annotated[str, Field(strict=True)] = ""
    duration: PositiveReal = Field(description="s")
    control_rate: PositiveReal = Field(description="Hz, the digital controller's rate")
    modes: (
        Annotated[tuple[Literal["ideal", "sampled", "mujoco"], ...], Field(min_length=1)] | None
    ) = None
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    allow_unproven_gains: Annotated[bool, Field(strict=True)] = False
    robot: RobotSpec
    reference: ReferenceSpec
    controller: ControllerBlock
    analysis: AnalysisSpec = AnalysisSpec()
    ideal: IdealSpec = IdealSpec()
    mujoco: MujocoSpec = MujocoSpec()
    disturbances: tuple[DisturbanceSpec, ...] = ()
    leaderboard: LeaderboardSpec | None = Field(
        None,
        description="the scenario's cell in a leaderboard (`mjchain leaderboard --scenarios`)",
    )


def scenario_json_schema() -> dict[str, Any]:
    """JSON Schema of the scenario format (for editors' autocompletion)."""
    schema = ScenarioFile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "mjchain scenario"
    # the controller block: one alternative per registered controller, with its parameters
    # for mjchain's own; another's (and any 'package.module:ClassName') only by its kind: its
    # parameters are its own Params', checked when a run loads it (the schema imports nothing)
    defs = schema.setdefault("$defs", {})
    options = []
    for name in registry.registered():
        try:
            ref = registry.parse(name)
            entry = registry.resolve(name) if registry.builtin(ref) else None
        except registry.RegistryError:
            continue
        if entry is None:
            options.append(
                {
                    "type": "object",
                    "title": name,
                    "description": "parameters checked when a run loads the controller",
                    "properties": {"kind": {"const": name, "type": "string"}},
                    "required": ["kind"],
                    "additionalProperties": True,
                }
            )
            continue
        block = registry.params_schema(entry)
        defs.update(block.pop("$defs", {}))
        options.append(block)
    options.append(
        {
            "type": "object",
            "title": "package.module:ClassName",
            "properties": {"kind": {"type": "string", "pattern": registry.IMPORT_KIND.pattern}},
            "required": ["kind"],
            "additionalProperties": True,
        }
    )
    defs.pop("ControllerBlock", None)
    schema["properties"]["controller"] = {"oneOf": options}
    return schema


# --------------------------------------------------------------------------- validation errors


def _iter_errors(exc: ValidationError, prefix: tuple[str, ...] = ()) -> Iterator[tuple]:
    for err in exc.errors(include_url=False):
        loc = [*prefix, *(str(p) for p in err["loc"])]
        # drop the discriminator tags pydantic puts in the path: after "reference" or a list
        # index ("reference.circle.radius", "reference.segments.0.arc.radius",
        # "disturbances.1.push.at"), those of the unions of this module
        loc = [
            p
            for i, p in enumerate(loc)
            if not (i > 0 and p in _TAGS and (loc[i - 1] == "reference" or loc[i - 1].isdigit()))
        ]
        yield ".".join(loc), err, err.get("input")


def _union_tags(*unions) -> frozenset[str]:
    """The ``kind`` tags of discriminated unions of models (read from the models)."""
    out: set[str] = set()
    for u in unions:
        for model in typing.get_args(typing.get_args(u)[0]):
            out |= set(typing.get_args(model.model_fields["kind"].annotation))
    return frozenset(out)


_TAGS = _union_tags(ReferenceSpec, SegmentSpec, DisturbanceSpec)


_EXPECTED = {
    "missing": "a value (this field is required)",
    "extra_forbidden": "only the format's keys (see `mjchain schema`)",
    "float_type": "a number",
    "int_type": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "finite_number": "a finite number",
    "model_type": "a mapping",
    "dict_type": "a mapping",
    "tuple_type": "a list",
    "list_type": "a list",
    "none_required": "null",
}
# the expected value of a length error, from pydantic's context (its own text names types)
_BOUNDS = {
    "too_short": "at least {min_length} item(s)",
    "too_long": "at most {max_length} item(s)",
    "string_too_short": "a string of at least {min_length} character(s)",
    "string_too_long": "a string of at most {max_length} character(s)",
}
# pydantic's labels of a union's members in an error's path ("seeds.constrained-int"): internal
_MEMBER = re.compile(r"^(?:constrained-\w+|[a-z-]+\[.*\]|int|float|str|bool|none)$")


def _is_mismatch(kind: str) -> bool:
    """An error saying the input is not of a union member's type (another member may fit)."""
    return kind.endswith("_type") or kind in ("int_from_float", "none_required")


def _user_errors(exc: ValidationError, prefix: tuple[str, ...] = ()) -> list[tuple[str, dict, Any]]:
    """pydantic's errors as a user reads them: one per mistake, paths without internal labels.

    Of a union's members, only the errors of the members the input's type fits are kept (all
    members' type errors become one: "an integer or a list"); a list's length error is left
    out when one of its items has an error of its own (the bad item is the mistake).
    """
    raw = []
    for field, err, got in _iter_errors(exc, prefix):
        parts = field.split(".") if field else []
        cut = next((i for i, p in enumerate(parts) if _MEMBER.match(p)), None)
        group = ".".join(parts[:cut]) if cut is not None else None
        clean = ".".join(p for p in parts if not _MEMBER.match(p))
        raw.append((clean, err, got, group))
    out: list[tuple[str, dict, Any]] = []
    done: set[str] = set()
    for clean, err, got, group in raw:
        if group is None:
            out.append((clean, err, got))
            continue
        if group in done:
            continue
        members = [r for r in raw if r[3] == group]
        fitting = [r for r in members if not _is_mismatch(r[1]["type"])]
        if fitting:
            out += [(c, e, g) for c, e, g, _ in fitting]
        else:
            kinds = dict.fromkeys(_EXPECTED.get(r[1]["type"], r[1]["type"]) for r in members)
            merged = {"type": "union_mismatch", "msg": " or ".join(kinds)}
            out.append((group, merged, members[0][2]))
        done.add(group)
    fields = [c for c, _, _ in out]
    return [
        (c, e, g)
        for c, e, g in out
        if not (
            e["type"] in ("too_short", "too_long")
            and any(f.startswith(c + ".") for f in fields if f != c)
        )
    ]


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def format_validation(
    exc: ValidationError, label: str, root: yaml.Node | None, prefix: tuple[str, ...] = ()
) -> str:
    """pydantic's errors of a document as one `MSG_FIELD` line per mistake, naming ``label``;
    ``root`` (its `mjchain.yamlsafe.compose` tree, or None) gives each field's line and column,
    ``prefix`` the path of the validated part (e.g. ``("controller",)``)."""
    lines = []
    top = not prefix  # the document itself, where a removed block name can be
    for field, err, got in _user_errors(exc, prefix):
        kind = err["type"]
        if kind == "missing":
            got_text = "nothing"
        elif kind == "union_tag_invalid" or kind == "union_tag_not_found":
            ctx = err.get("ctx", {})
            got_text = _describe(ctx.get("tag", got))
            kind_expected = f"kind one of {ctx.get('expected_tags', '')}"
            lines.append(
                MSG_FIELD.format(
                    file=label,
                    field=f"{field}.kind",
                    where=where(root, [*field.split("."), "kind"]),
                    expected=kind_expected,
                    got=got_text,
                )
            )
            continue
        elif kind == "extra_forbidden" and top and field in REMOVED_KEYS:
            new, version = REMOVED_KEYS[field]
            lines.append(
                MSG_FIELD.format(
                    file=label,
                    field=field,
                    where=where(root, [field]),
                    expected=f"{new}: (the block's name since {version}; rename it)",
                    got=f"{field}:, its old name",
                )
            )
            continue
        elif kind == "extra_forbidden":
            got_text = f"unknown key '{field.rsplit('.', 1)[-1]}'"
        else:
            got_text = _describe(got)
        expected = _EXPECTED.get(kind)
        if expected is None and kind in _BOUNDS:
            try:
                expected = _BOUNDS[kind].format(**err.get("ctx", {}))
            except (KeyError, IndexError):
                expected = None
        if expected is None:
            msg = err["msg"]
            for prefix in ("Value error, ", "Input should be ", "String should "):
                if msg.startswith(prefix):
                    msg = msg[len(prefix) :]
            expected = msg
        lines.append(
            MSG_FIELD.format(
                file=label,
                field=field or "(top level)",
                where=where(root, field.split(".")),
                expected=expected,
                got=got_text,
            )
        )
    return "\n".join(lines)
