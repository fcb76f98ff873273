"""Scenarios: a scenario file made into a typed, frozen `Scenario`, ready to run.

`load_scenario` reads a file (`mjchain.yamlsafe`), validates it against the format
(`mjchain.schema`) and builds what a run needs: the closed-form reference, the controller the
``controller`` block names with its validated parameters (`mjchain.registry`) and the checks
the format alone cannot make (the horizon's tick count, the controller's conditions on its
gains). `Scenario.check_mujoco` checks what the ``mujoco`` mode needs once the modes to run are
known (the MJCF model, overrides it can take, a control period the physics timestep divides);
`find_scenarios` expands folders into scenario files.

Every user mistake raises `mjchain.yamlsafe.ScenarioError`, whose message names the file, the
field path (with its line and column where known), what was expected and what came. The CLI
turns it into exit code 2 with no traceback.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from . import registry
from .assets import DEFAULT_MODEL, bundled_robots
from .errors import check_path
from .references import Circle, Line, Point, Reference, Segments
from .schema import (
    CircleSpec,
    LineSpec,
    PointSpec,
    Pose,
    ScenarioFile,
    SegmentsSpec,
    format_validation,
)
from .yamlsafe import MSG_FIELD, MSG_FILE, ScenarioError, compose, construct, read_text, where

__all__ = [
    "MAX_TICKS",
    "MODE_NAMES",
    "MSG_PENDING",
    "Scenario",
    "find_scenarios",
    "load_scenario",
    "steps_per_tick",
]

MODE_NAMES = ("ideal", "sampled", "mujoco")
MAX_TICKS = 10_000_000  # duration × control_rate: bounds memory (one row per control tick)
SWEEPS_FOLDER = "sweeps"  # sweep files live in scenarios/sweeps/, beside the scenarios
# the leaderboard's definition (tasks and roster, `mjchain.studies.leaderboard`) lives in
# scenarios/leaderboard/: not scenarios either
NOT_SCENARIO_FOLDERS = (SWEEPS_FOLDER, "leaderboard")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, ready to run.

    Attributes:
        spec: the validated document.
        path: the file it came from (None if built in memory).
        text: the file's text; ``sha256`` its hash.
        reference: the closed-form reference.
        entry: the controller ``controller.kind`` names (`mjchain.registry.Entry`: its class
            and origin); ``params`` its validated parameters (its ``Params``, or a dict). Both
            None until `bind` for a kind that is not mjchain's own (`pending`): reading a file
            imports no module; its parameters are checked when a run binds it.
        warnings: messages the summary records (e.g. unproven gains allowed).
    """

    spec: ScenarioFile
    path: Path | None
    text: str
    sha256: str
    reference: Reference
    entry: registry.Entry | None
    params: Any
    warnings: tuple[str, ...]
    from_file: bool = True  # ``text`` is the file's (errors give its lines), not a mapping's
    # the modules the rule lets this scenario's controller come from besides its own (None:
    # the rule was not applied: a log's scenario, read only; `bind` applies it)
    allow_import: tuple[str, ...] | None = ()

    @property
    def pending(self) -> bool:
        """Whether the controller is not loaded yet (a kind not of mjchain: `bind` loads it)."""
        return self.entry is None

    def bind(self, allow_import: Iterable[str] | None = None) -> Scenario:
        """This scenario with its controller loaded and its parameters validated (itself if
        they are already): what a run does before it starts. The kind's module is imported
        only under `mjchain.registry.check_import` (``allow_import``: the modules the run
        allows besides, default the scenario's own `allow_import`). Raises `ScenarioError`
        naming ``controller.kind`` (refused, or not found) or the parameter at fault."""
        if self.entry is not None:
            return self
        if allow_import is None:
            allow_import = self.allow_import or ()
        label = str(self.path) if self.path is not None else "<scenario>"
        node = compose(self.text, label) if self.from_file else None
        fail = _failing(label, node)
        folders = (self.path.parent,) if self.path is not None else ()
        allowed = tuple(allow_import)
        entry, params, problems = _controller(self.spec, fail, label, node, allowed, folders, True)
        warnings = _gain_warnings(self.spec, entry, problems, fail)
        return dataclasses.replace(
            self, entry=entry, params=params, warnings=(*self.warnings, *warnings)
        )

    def robot(self):
        """The `mjchain.plugin.Robot` a controller of this scenario drives (the geometry of
        its MJCF robot, `mjchain.summary.wheel_geometry`)."""
        from .plugin import Robot
        from .summary import wheel_geometry

        return Robot(*wheel_geometry(self))

    def make_controller(self, params: Any = None, robot=None):
        """A new instance of the scenario's controller for one run (`mjchain.plugin.Controller`
        around it): ``params`` (default the scenario's) and ``robot`` (default `robot`).
        Raises `mjchain.plugin.ControllerFailure` if the class raises."""
        from .plugin import Controller, ControllerFailure

        cls = self.bind().entry.cls if self.entry is None else self.entry.cls
        try:
            instance = cls(
                self.params if params is None else params,
                robot=self.robot() if robot is None else robot,
                reference=self.reference,
                dt=self.dt,
            )
        except Exception as exc:
            raise ControllerFailure(
                f"{cls.__module__}:{cls.__qualname__}(...) raised {type(exc).__name__}: {exc}"
            ) from exc
        return Controller(instance)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return 1.0 / self.spec.control_rate

    @property
    def n_ticks(self) -> int:
        """Number of control periods in the horizon (ticks are 0 … n_ticks)."""
        return round(self.spec.duration * self.spec.control_rate)

    @property
    def modes(self) -> tuple[str, ...]:
        return self.spec.modes if self.spec.modes is not None else MODE_NAMES

    @classmethod
    def from_text(
        cls,
        text: str,
        path: Path | str | None = None,
        allow_import: Iterable[str] | None = (),
    ) -> Scenario:
        """Parse and validate YAML ``text``; ``path`` names it in errors and resolves models.

        ``controller.kind`` is checked against the rule of `mjchain.registry.check_import`
        (``allow_import``: the modules allowed besides; None: not checked, for a log's scenario
        read only) without importing anything; only mjchain's own controllers are loaded (the
        others' parameters are validated by `bind`, when a run starts)."""
        label = str(path) if path is not None else "<scenario>"
        node = compose(text, label)
        data = construct(node, label)
        try:
            spec = ScenarioFile.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError(format_validation(exc, label, node)) from None
        path = Path(path) if path is not None else None
        allowed = tuple(allow_import) if allow_import is not None else None
        return cls._build(spec, path, text, label, node, allowed)

    @classmethod
    def from_data(
        cls,
        data: dict[str, Any],
        path: Path | str | None,
        label: str,
        allow_import: Iterable[str] | None = (),
    ) -> Scenario:
        """Validate a scenario given as a mapping (e.g. a sweep's base with its overrides).

        ``path`` resolves relative model paths as the file's would; errors name ``label`` and
        the field path (no line: there is no file); ``text`` is the mapping as JSON (which is
        YAML: `from_text` reads it back). ``allow_import`` as `from_text`'s.
        """
        try:
            spec = ScenarioFile.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError(format_validation(exc, label, None)) from None
        text = json.dumps(data, ensure_ascii=False)
        path = Path(path) if path is not None else None
        allowed = tuple(allow_import) if allow_import is not None else None
        s = cls._build(spec, path, text, label, None, allowed)
        return dataclasses.replace(s, from_file=False)

    @classmethod
    def _build(cls, spec: ScenarioFile, path, text, label, node, allowed):
        fail = _failing(label, node)

        ticks = spec.duration * spec.control_rate
        if ticks > MAX_TICKS:
            raise fail(
                "duration",
                f"duration × control_rate ≤ {MAX_TICKS} control ticks",
                f"{spec.duration} s × {spec.control_rate} Hz = {ticks:.0f}",
            )
        if ticks < 1:
            raise fail("duration", "at least one control period", f"{ticks:g} ticks")

        folders = (path.parent,) if path is not None else ()
        entry, params, problems = _controller(spec, fail, label, node, allowed, folders)
        warnings = _gain_warnings(spec, entry, problems, fail)

        s = spec.reference.start
        ref: Reference
        match spec.reference:
            case LineSpec(speed=v):
                ref = Line(s.x, s.y, s.theta, v)
            case CircleSpec(speed=v, radius=r):
                ref = Circle(s.x, s.y, s.theta, v, r)
            case PointSpec():
                ref = Point(s.x, s.y, s.theta)
            case SegmentsSpec(segments=pieces):
                ref = _segments(s, pieces, fail)
        digest = hashlib.sha256(text.encode()).hexdigest()
        return cls(
            spec,
            path,
            text,
            digest,
            ref,
            entry,
            params,
            tuple(warnings),
            allow_import=allowed,
        )

    def check_mujoco(self, modes: tuple[str, ...] | None = None, *, light: bool = False) -> None:
        """Check what the ``mujoco`` mode needs before anything runs (if it is in ``modes``).

        The MJCF model the ``mujoco`` block names is loaded (it must exist and hold the robot's
        named elements, and pass the physics part with the block's overrides applied) and the
        control period must be a whole number of physics timesteps. With ``light``
        (``mjchain validate``) the default robot with only a timestep, a torque or a speed
        limit set is not loaded (mujoco is not imported; the mode checks it when it runs).
        Raises `ScenarioError` naming ``mujoco.model``, the override or ``mujoco.timestep``.
        """
        if "mujoco" not in (modes if modes is not None else self.modes):
            return
        label = str(self.path) if self.path is not None else "<scenario>"
        node = compose(self.text, label)

        def fail(field: str, expected: str, got: Any) -> ScenarioError:
            return ScenarioError(
                MSG_FIELD.format(
                    file=label,
                    field=field,
                    where=where(node, field.split(".")),
                    expected=expected,
                    got=got,
                )
            )

        cfg = self.spec.mujoco
        names = ("timestep", "friction", "force_limit", "wheel_speed_limit", "mass", "motor_gain")
        overrides = {n: getattr(cfg, n) for n in names if getattr(cfg, n) is not None}
        # The default robot is loaded (and MuJoCo imported) only for overrides bounded by it
        # or by its physics (the torque and the speed limit too, unless ``light``); a timestep
        # alone is checked without it.
        unloaded = {"timestep", "force_limit", "wheel_speed_limit"} if light else {"timestep"}
        if cfg.model is None and not set(overrides) - unloaded:
            _check_timestep(self.spec, cfg.timestep, fail)
            return
        path = self.model_path() or DEFAULT_MODEL
        if cfg.model is not None and _robot_name(cfg.model) and not path.exists():
            names = ", ".join(bundled_robots())
            raise fail(
                "mujoco.model",
                f"a bundled robot ({names}) or an MJCF path",
                f"'{cfg.model}'",
            )
        if path.is_dir():  # MuJoCo would only log a warning file about it
            raise fail("mujoco.model", "an MJCF file", f"'{cfg.model}' ({path}: a folder)")
        from .robot import DiffDriveRobot, OverrideError, RobotModelError

        try:
            robot = DiffDriveRobot(path, **overrides)
        except OverrideError as exc:  # out of its bounds: the field that holds it
            raise fail(f"mujoco.{exc.name}", exc.expected, exc.got) from None
        except RobotModelError as exc:
            why = exc.message  # one line
            if overrides and _loads(path):  # the model is fine; what was set on it is not
                field = f"mujoco.{next(iter(overrides))}" if len(overrides) == 1 else "mujoco"
                got = ", ".join(f"{n} = {v:g}" for n, v in overrides.items())
                raise fail(field, "overrides the robot model can take", f"{got}: {why}") from None
            raise fail(
                "mujoco.model", "a valid MJCF model of the robot", f"'{cfg.model or path}': {why}"
            ) from None
        except (OSError, ValueError) as exc:  # the file itself
            raise fail("mujoco.model", "a readable MJCF model", str(exc)) from None
        _check_timestep(self.spec, robot.timestep, fail, model_timestep=cfg.timestep is None)

    def model_path(self) -> Path | None:
        """The MJCF path the ``mujoco`` block names, resolved; None for the default robot.

        A bundled robot's name (no folder, no ``.xml``; `mjchain.assets.bundled_robots`) is its
        packaged file; a relative path is relative to the scenario file's folder (to the working
        folder for a scenario without a file).
        """
        m = self.spec.mujoco.model
        if m is None:
            return None
        if _robot_name(m):
            bundled = bundled_robots()
            return bundled[m] if m in bundled else Path(m)
        p = Path(m)
        if p.is_absolute():
            return p
        return p if self.path is None else self.path.parent / p


def _loads(path: Path) -> bool:
    """Whether the robot model at ``path`` loads and settles without overrides."""
    from .robot import DiffDriveRobot, RobotModelError

    try:
        DiffDriveRobot(path)
    except (RobotModelError, OSError, ValueError):
        return False
    return True


def _robot_name(model: str) -> bool:
    """Whether ``mujoco.model`` names a bundled robot (letters, digits, ``_``, ``-``: no folder,
    no ``.xml``) rather than a file."""
    return re.fullmatch(r"[A-Za-z0-9_-]+", model) is not None


def _segments(start: Pose, pieces, fail) -> Segments:
    """The `Segments` reference of a validated spec; a pose or time that overflows
    is the user's error (`ScenarioError` naming ``reference.segments``)."""
    try:
        return Segments.build(
            start.x,
            start.y,
            start.theta,
            [
                (
                    p.kind,
                    getattr(p, "speed", 0.0),
                    getattr(p, "radius", None),
                    getattr(p, "rate", 0.0),
                    p.duration,
                )
                for p in pieces
            ],
        )
    except (ValueError, OverflowError) as exc:
        raise fail("reference.segments", "finite times and poses", str(exc)) from None


def _failing(label: str, node):
    """The `ScenarioError` maker of a scenario's checks: ``fail(field, expected, got)``."""

    def fail(field: str, expected: str, got: Any) -> ScenarioError:
        return ScenarioError(
            MSG_FIELD.format(
                file=label,
                field=field,
                where=where(node, field.split(".")),
                expected=expected,
                got=got,
            )
        )

    return fail


def _gain_warnings(spec: ScenarioFile, entry, problems: list[str], fail) -> list[str]:
    """The summary's warnings for gains that break the law's conditions, allowed by
    ``allow_unproven_gains`` (else `ScenarioError` naming ``controller``)."""
    if not problems:
        return []
    if not spec.allow_unproven_gains:
        meeting = getattr(entry.cls, "conditions", f"the {entry.kind} law's conditions")
        raise fail(
            "controller",
            f"gains meeting {meeting} (or allow_unproven_gains: true)",
            "; ".join(problems),
        )
    return [f"unproven gains allowed: {p}" for p in problems]


KIND_EXPECTED = "a registered controller (`mjchain controllers`) or 'package.module:ClassName'"
# `mjchain validate`'s note for a kind whose module is imported only by a run
MSG_PENDING = (
    "controller '{kind}' is not mjchain's own: its module is imported, and its parameters "
    "checked, only when a run starts (docs/controllers.md)"
)


def _controller(
    spec: ScenarioFile, fail, label, node, allow_import, folders=(), load: bool = False
) -> tuple[registry.Entry | None, Any, list[str]]:
    """The controller ``spec.controller`` names, its parameters validated into its
    ``Params``, and the conditions they break (its ``violations`` hook).

    The kind is parsed and checked against the rule (`mjchain.registry.check_import`, with
    ``allow_import`` and ``folders``; None: not checked), which imports nothing; then loaded
    if ``load`` (a run) or mjchain's own (`mjchain.registry.builtin`), else ``(None, None,
    [])``: its parameters wait for a run."""
    c = spec.controller
    try:
        ref = registry.parse(c.kind)
        if allow_import is not None:
            registry.check_import(ref, tuple(allow_import), tuple(folders))
        if not (load or registry.builtin(ref)):
            return None, None, []
        entry = registry.resolve(c.kind, allow_import or (), folders)
    except registry.ImportRefused as exc:
        raise fail("controller.kind", registry.EXPECTED_IMPORT, str(exc)) from None
    except registry.RegistryError as exc:
        raise fail("controller.kind", KIND_EXPECTED, str(exc)) from None
    try:
        params = registry.validate_params(entry, c.block)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, label, node, prefix=("controller",))) from None
    except registry.ParamsError as exc:
        field = "controller" + (f".{exc.field}" if exc.field else "")
        raise fail(field, exc.expected, exc.got) from None
    check = getattr(entry.cls, "violations", None)
    try:
        problems = list(check(params)) if check is not None else []
    except Exception as exc:
        raise fail(
            "controller",
            f"parameters {entry.kind}.violations can check",
            f"{type(exc).__name__}: {exc}",
        ) from None
    return entry, params, [str(p) for p in problems]


def steps_per_tick(dt: float, timestep: float) -> int | None:
    """Physics steps per control period ``dt`` (s); None if ``timestep`` does not divide it."""
    ratio = dt / timestep
    nstep = round(ratio)
    if nstep < 1 or abs(ratio - nstep) > 1e-6 * ratio:
        return None
    return nstep


def _model_timestep(path: Path) -> float:
    """The ``<option timestep>`` of an MJCF file (s), MuJoCo's 0.002 s if it sets none."""
    import xml.etree.ElementTree as ET

    option = ET.parse(path).getroot().find("option")
    return float(option.get("timestep", 0.002)) if option is not None else 0.002


_DEFAULT_TIMESTEP: list[float] = []  # cache of the bundled model's timestep


def _check_timestep(
    spec: ScenarioFile, timestep: float | None, fail, model_timestep: bool = False
) -> None:
    """The control period must be a whole number of physics steps (``mujoco.timestep``)."""
    if timestep is None:
        if spec.mujoco.model is not None:
            return  # a model of the user's: checked when it is loaded (`Scenario.check_mujoco`)
        if not _DEFAULT_TIMESTEP:
            _DEFAULT_TIMESTEP.append(_model_timestep(DEFAULT_MODEL))
        timestep, model_timestep = _DEFAULT_TIMESTEP[0], True
    dt = 1.0 / spec.control_rate
    if steps_per_tick(dt, timestep) is None:
        steps = f"{dt / timestep:.4g} steps per tick"
        if model_timestep:
            raise fail(
                "control_rate",
                f"a control period (1 / control_rate) that is a whole number of the model's "
                f"physics timesteps ({timestep:g} s), or a mujoco.timestep dividing it",
                f"{spec.control_rate:g} Hz: {dt:g} s ({steps})",
            )
        raise fail(
            "mujoco.timestep",
            f"a physics timestep dividing the control period {dt:g} s (1 / control_rate)",
            f"{timestep:g} s ({steps})",
        )


def load_scenario(path: Path | str, allow_import: Iterable[str] = ()) -> Scenario:
    """Read and validate one scenario file. Raises `ScenarioError` for any user mistake.

    What running it needs beyond the file (the MJCF model, the physics timestep) is checked by
    `Scenario.check_mujoco` once the modes to run are known (the CLI does, before any run).
    Reading imports no module: ``controller.kind`` is checked against the rule of
    docs/controllers.md (``allow_import``: modules allowed besides), its class loaded by
    `Scenario.bind` when a run starts (mjchain's own controllers at once).
    """
    path = check_path("path", path)
    return Scenario.from_text(read_text(path), path, allow_import)


def find_scenarios(paths: list[Path | str]) -> list[Path]:
    """Expand files and folders (recursively, ``*.yaml``/``*.yml``) into scenario file paths.

    Files under a folder named `SWEEPS_FOLDER` are sweep files (`mjchain.sweep`), those under
    one named ``leaderboard`` the leaderboard's definition (`mjchain.studies.leaderboard`), not
    scenarios: a folder's expansion leaves them out.
    """
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted([*p.rglob("*.yaml"), *p.rglob("*.yml")])
            found = [
                f for f in found if not set(NOT_SCENARIO_FOLDERS) & set(f.relative_to(p).parts[:-1])
            ]
            if not found:
                raise ScenarioError(
                    MSG_FILE.format(file=p, problem="expected scenario files (*.yaml), found none")
                )
            out += found
        else:
            out.append(p)
    return out
