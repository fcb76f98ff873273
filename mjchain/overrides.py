"""A scenario changed for one run: another robot, another controller, fields set by name
(``mjchain run SCENARIO --robot NAME|FILE --controller KIND --set key=value``, and the same
arguments of `mjchain.run`).

The changes are made to the scenario's mapping and the result is validated as a file is
(`mjchain.scenario.Scenario.from_data`), so a bad key or value is the usual one-line error
naming the file, the field, what was expected and what came. The run's summary records the
changed scenario (its text is the changed mapping), so ``mjchain reproduce`` reruns what ran;
the changed scenario is named apart (`overridden_name`: ``NAME-o`` and a hash of the changes),
so its default run folder is not the unchanged run's.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from .errors import MSG_ARGUMENT, ArgumentError
from .scenario import Scenario
from .yamlsafe import compose, construct, load_yaml

__all__ = ["MSG_SET", "overridden_name", "parse_sets", "with_overrides"]

MSG_SET = (
    "--set: expected KEY=VALUE (a dotted field path of the scenario, e.g. duration=10), got {got!r}"
)


def parse_sets(items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings (``--set``) as a mapping of dotted field paths to values, each
    value read as YAML (``0.3`` a number, ``true`` a bool, ``[1, 2]`` a list, ``abc`` a string).
    Raises `ArgumentError` for an item without ``=`` or with an empty key, `ScenarioError` for a
    value that is not YAML."""
    out: dict[str, Any] = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key or not all(key.split(".")):
            raise ArgumentError(MSG_SET.format(got=item))
        out[key] = _value(text, f"--set {key}") if text.strip() else text
    return out


def _value(text: str, label: str) -> Any:
    """One YAML value, read as a scenario file's values are (safe, YAML 1.2 numbers)."""
    node = compose(text, label)
    key = yaml.ScalarNode("tag:yaml.org,2002:str", "value")
    return construct(yaml.MappingNode("tag:yaml.org,2002:map", [(key, node)]), label)["value"]


def _set_path(data: dict, keys: list[str], value: Any, label: str) -> None:
    node = data
    for i, key in enumerate(keys[:-1]):
        nxt = node.get(key)
        if nxt is None:
            nxt = node[key] = {}
        elif not isinstance(nxt, dict):
            field = ".".join(keys[: i + 1])
            raise ArgumentError(
                f"{label}: {field}: expected a block to set {'.'.join(keys)} in, got {nxt!r}"
            )
        node = nxt
    node[keys[-1]] = copy.deepcopy(value)


def with_overrides(
    scenario: Scenario,
    *,
    robot: str | Path | None = None,
    controller: str | None = None,
    sets: Mapping[str, Any] | None = None,
) -> Scenario:
    """``scenario`` with its robot, its controller and fields replaced, validated as a file.

    Args:
        robot: a bundled robot's name or an MJCF file (relative to the working folder): the
            scenario's ``mujoco.model``.
        controller: a controller kind: the scenario's ``controller`` block becomes
            ``{kind: controller}`` (its old parameters belong to the old kind; set new ones
            with ``sets``, e.g. ``{"controller.k1": 0.3}``).
        sets: dotted field paths to values (``{"duration": 10, "mujoco.friction": 0.5}``),
            applied after ``robot`` and ``controller``.

    Raises:
        ScenarioError: the changed scenario is not valid (file, field, expected, got).
        RobotModelError: ``robot`` names neither a bundled robot nor an MJCF file.
        ArgumentError: an argument of the wrong type.
    """
    if robot is None and controller is None and not sets:
        return scenario
    label = str(scenario.path) if scenario.path is not None else "<scenario>"
    data = load_yaml(scenario.text, label)
    if robot is not None:
        from .assets import bundled_robots
        from .robots import resolve

        resolve(robot)  # a name or a file, or a RobotModelError
        name = str(robot) if str(robot) in bundled_robots() else _as_given(robot, scenario)
        data.setdefault("mujoco", {})
        if not isinstance(data["mujoco"], dict):
            data["mujoco"] = {}
        data["mujoco"]["model"] = name
    if controller is not None:
        if not isinstance(controller, str) or not controller.strip():
            raise ArgumentError(
                MSG_ARGUMENT.format(
                    name="controller", expected="a controller kind", got=repr(controller)
                )
            )
        data["controller"] = {"kind": controller}
    if sets:
        if not isinstance(sets, Mapping) or not all(isinstance(k, str) and k for k in sets):
            raise ArgumentError(
                MSG_ARGUMENT.format(
                    name="sets",
                    expected="a mapping of dotted field paths to values",
                    got=repr(sets),
                )
            )
        for key, value in sets.items():
            keys = key.split(".")
            if not all(keys):
                raise ArgumentError(MSG_SET.format(got=f"{key}={value}"))
            _set_path(data, keys, value, label)
    if not (sets and "name" in sets):  # its own name: its run folder is not the base run's
        data["name"] = overridden_name(scenario.name, robot, controller, sets)
    allowed = scenario.allow_import
    if controller is not None and allowed is not None:  # the user's own choice: allowed
        from .registry import RegistryError, parse

        try:
            allowed = (*allowed, parse(controller).module)
        except RegistryError:
            pass  # from_data says why, naming controller.kind
    return Scenario.from_data(data, scenario.path, label, allowed)


def overridden_name(name: str, robot, controller, sets) -> str:
    """The name of ``name`` changed by ``robot``, ``controller`` and ``sets``: ``NAME-o`` and 8
    hex digits of the changes' sha256 (the same changes, the same name), so a changed run's
    default folder (``results/runs/NAME-o…/``) never replaces the unchanged run's."""
    changes = json.dumps(
        {"robot": None if robot is None else str(robot), "controller": controller,
         "sets": dict(sets or {})},
        sort_keys=True, default=str,
    )  # fmt: skip
    digest = hashlib.sha256(changes.encode()).hexdigest()[:8]
    return f"{name[:90]}-o{digest}"


def _as_given(robot: str | Path, scenario: Scenario) -> str:
    """An MJCF path as the user gave it (relative to the working folder), written as the
    scenario's ``mujoco.model`` names a file: as given when absolute or when the scenario has
    no file, else the same file relative to the scenario's folder."""
    given = Path(robot)
    if given.is_absolute() or scenario.path is None:
        return str(robot)
    return os.path.relpath(given.resolve(), Path(scenario.path).resolve().parent)
