"""Task families: the distributions a leaderboard task declares for its parameters, and the
instances drawn from them by a seed (docs/leaderboard.md, "Task families").

A task's ``family:`` block maps a scenario key (a dotted path into the task's mapping, list
items by their index: ``robot.start.x``, ``reference.radius``, ``disturbances.0.at``,
``mujoco.friction``) to a distribution:

- ``{uniform: [lo, hi]}``: a float uniform in [lo, hi); with ``either_sign: true`` its sign is
  drawn too (+ or − with probability 1/2 each, drawn first): a circle's direction;
- ``{integers: [lo, hi]}``: an integer uniform in [lo, hi] (both included): a seed, a latency;
- ``{choice: [a, b, ...]}``: one of the values, each with the same probability.

Instance ``i`` of task ``t`` under seed ``S`` is drawn by
``numpy.random.default_rng([S, crc32(t), i])``, the keys in the order the file writes them:
instance ``i`` is the same whatever the number of instances, the other tasks or the
controllers (every controller meets the same instances). Pure: nothing here runs.
"""

from __future__ import annotations

import copy
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Distribution", "draw", "get_key", "instance_rng", "parse_family", "set_key"]

_KINDS = ("uniform", "integers", "choice")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (module docstring): ``kind`` one of uniform, integers,
    choice; ``values`` its bounds ``(lo, hi)`` or its choices; ``either_sign`` (uniform)."""

    kind: str
    values: tuple[Any, ...]
    either_sign: bool = False

    def sample(self, rng: np.random.Generator) -> Any:
        if self.kind == "uniform":
            sign = 1.0
            if self.either_sign:
                sign = 1.0 if rng.integers(0, 2) == 1 else -1.0
            return sign * float(rng.uniform(self.values[0], self.values[1]))
        if self.kind == "integers":
            return int(rng.integers(self.values[0], self.values[1], endpoint=True))
        return copy.deepcopy(self.values[int(rng.integers(0, len(self.values)))])


def get_key(data: Any, path: list[str]) -> Any:
    """The value at ``path`` (a dotted key split at its dots) of ``data`` (KeyError if none)."""
    node = data
    for part in path:
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise KeyError(part)
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise KeyError(part)
    return node


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` (module docstring) of ``data`` to ``value``, in place (the key
    must exist: `parse_family` checked it)."""
    path = key.split(".")
    parent = get_key(data, path[:-1])
    last = path[-1]
    if isinstance(parent, list):
        parent[int(last)] = value
    else:
        parent[last] = value


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def parse_family(block: Any, task: Mapping[str, Any], where: str, fail) -> dict[str, Distribution]:
    """A task's ``family:`` block checked against its task mapping ``task``; ``fail(field,
    expected, got)`` makes the error (a `LeaderboardError` naming the file), ``where`` the
    field's prefix (``tasks.<name>.family``)."""
    if block is None:
        return {}
    if not isinstance(block, dict):
        raise fail(where, "a mapping of scenario keys to distributions", block)
    out = {}
    for key, spec in block.items():
        field = f"{where}.{key}"
        if not isinstance(key, str):
            raise fail(where, "scenario keys (dotted paths such as robot.start.x)", key)
        try:
            current = get_key(task, key.split("."))
        except KeyError:
            raise fail(
                field, "a key the task writes (its value is what the family draws)", key
            ) from None
        if key == "name" or key.startswith(("controller", "leaderboard")):
            raise fail(field, "a key of the task, not its name, controller or leaderboard", key)
        if isinstance(current, dict | list):
            raise fail(field, "a key of a single value (a number)", current)
        if not isinstance(spec, dict):
            raise fail(
                field,
                "a distribution: {uniform: [lo, hi]}, {integers: [lo, hi]} or {choice: [...]}",
                spec,
            )
        kinds = [k for k in _KINDS if k in spec]
        extra = sorted(set(spec) - {*_KINDS, "either_sign"})
        if len(kinds) != 1 or extra:
            raise fail(
                field,
                "exactly one of uniform, integers, choice (and either_sign with uniform)",
                sorted(spec),
            )
        kind, values = kinds[0], spec[kinds[0]]
        either = spec.get("either_sign", False)
        if not isinstance(either, bool) or (either and kind != "uniform"):
            raise fail(f"{field}.either_sign", "true or false, with uniform only", either)
        if kind == "choice":
            if not isinstance(values, list) or not values:
                raise fail(f"{field}.choice", "a non-empty list of values", values)
        else:
            ok = (
                isinstance(values, list)
                and len(values) == 2
                and all(_number(v) for v in values)
                and values[0] <= values[1]
                and (kind == "uniform" or all(isinstance(v, int) for v in values))
            )
            if not ok:
                what = "numbers" if kind == "uniform" else "integers"
                raise fail(f"{field}.{kind}", f"[lo, hi], two {what} with lo <= hi", values)
        out[key] = Distribution(kind, tuple(values), either)
    return out


def instance_rng(seed: int, task: str, instance: int) -> np.random.Generator:
    """The generator of instance ``instance`` of ``task`` under ``seed``."""
    return np.random.default_rng([seed, zlib.crc32(task.encode("utf-8")), instance])


def draw(family: Mapping[str, Distribution], seed: int, task: str, instance: int) -> dict[str, Any]:
    """Instance ``instance`` of ``task``: its drawn value of each key, in the family's order."""
    rng = instance_rng(seed, task, instance)
    return {key: d.sample(rng) for key, d in family.items()}
