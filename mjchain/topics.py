"""The topics a run publishes, to its MCAP log and to a live view: schemas and messages.

For each mode ``M`` (the table and how to view them: ``docs/log.md``):

- ``/M/tick``: one ``mjchain.Tick`` message per control tick holding all of that tick's
  channels, nested by group (Foxglove plots ``/M/tick.controller.rate``);
- ``/M/tf`` (``foxglove.FrameTransforms``: the robot and the reference) at about `VIEW_RATE`;
- ``/M/paths`` (``foxglove.SceneUpdate``: the reference path and the robot's trace so far) at
  `PATH_RATE`.

`ModeTopics` turns a mode's ticks into those messages, all at once (the log, when the mode has
ended) or block after block (the live view, while it runs): the same messages either way.

Messages are JSON: a float is orjson's text of the double, the shortest that reads back to the
same double, so a reader gets every series back bit for bit. The ticks are encoded in bulk:
orjson writes each channel's column at once (``OPT_SERIALIZE_NUMPY``), and each tick's message
is the group template filled with that tick's numbers. JSON has no NaN or infinity: a
non-finite value is written ``null`` and named in the tick's ``nonfinite`` object with its
value (``"nonfinite": {"controller.rate": "Infinity"}``), as the tick schema allows; ticks with
a non-finite pose publish no transform.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
import orjson

from .result import CHANNEL_UNITS

__all__ = [
    "GROUPS",
    "SCHEMAS",
    "TOPICS",
    "ModeTopics",
    "foxglove_schema",
    "schema_data",
    "tick_layout",
    "tick_schema",
]

VIEW_RATE = 30.0  # Hz (about): /M/tf, every round(control_rate / VIEW_RATE) ticks
PATH_RATE = 2.0  # Hz: /M/paths (each holds the whole trace so far), at most MAX_PATH_MESSAGES
PATH_POINT_PERIOD = 0.2  # s between path points, at most MAX_PATH_POINTS per line strip
MAX_PATH_MESSAGES = 600
MAX_PATH_POINTS = 500

TOPICS = ("tick", "tf", "paths")  # /M/<topic>
SCHEMAS = {
    "tick": "mjchain.Tick",
    "tf": "foxglove.FrameTransforms",
    "paths": "foxglove.SceneUpdate",
}
POSE = ("x", "y", "theta", "xr", "yr", "thetar")  # a mode with these publishes /M/tf, /M/paths

# The groups of a tick message, each with its channels in order; "t" is at the top level and
# a channel in no group goes to "other" (so that every channel a mode records round-trips).
GROUPS: dict[str, tuple[str, ...]] = {
    "robot": ("x", "y", "theta"),
    "reference": ("xr", "yr", "thetar", "vr", "omegar"),
    "chained": ("x1", "x2", "x3", "x1r", "x2r", "x3r", "x1e", "x2e", "x3e"),
    "controller": ("x2d", "V", "W", "z", "e2", "rate"),
    "controls": ("u1", "u2", "u1r", "u2r", "v", "omega"),
    "wheels": ("wheel_l_cmd", "wheel_r_cmd", "wheel_l", "wheel_r", "saturated", "roll", "pitch"),
    "measured": ("x_meas", "y_meas", "theta_meas"),
}
GROUP_OF = {c: g for g, cs in GROUPS.items() for c in cs}
REQUIRED_GROUPS = ("robot", "reference", "chained", "controller", "controls")  # every mode's
DESCRIPTIONS = {
    "robot": "Robot pose (theta continuous, unwrapped); in mujoco mode the true pose",
    "reference": "Reference pose and inputs",
    "chained": "Chained state of robot and reference, errors xi - xir",
    "controller": "Universal controller internals; rate = k3 z / W is the oscillator rate",
    "controls": "Chained controls, reference chained controls, unicycle inputs",
    "wheels": "mujoco mode: wheel speeds (commanded after saturation, measured), chassis tilt",
    "measured": "mujoco mode: the pose the controller saw (true pose + seeded noise)",
    "other": "Further channels of this mode",
}
NONFINITE = ("NaN", "Infinity", "-Infinity")
MODE_COLORS = {
    "ideal": (0.20, 0.45, 0.95),
    "sampled": (0.15, 0.70, 0.30),
    "mujoco": (0.95, 0.5, 0.1),
}
REFERENCE_COLOR = (0.85, 0.85, 0.85)
_NUMPY = orjson.OPT_SERIALIZE_NUMPY


# --------------------------------------------------------------------------- schemas


def tick_schema() -> dict:
    """The ``mjchain.Tick`` jsonschema: every known channel, with its unit."""

    def field(c: str) -> dict:
        if c == "saturated":
            return {"type": "boolean", "description": "wheel command saturated at this tick"}
        unit = CHANNEL_UNITS[c]
        return {"type": ["number", "null"], "description": f"{c} ({unit}); null if not finite"}

    def group(g: str, fields: tuple[str, ...]) -> dict:
        props = {c: field(c) for c in fields}
        return {"type": "object", "description": DESCRIPTIONS[g], "properties": props}

    props: dict[str, Any] = {"t": {"type": "number", "description": "simulated time, s"}}
    props.update({g: {**group(g, cs), "required": list(cs)} for g, cs in GROUPS.items()})
    props["other"] = {
        "type": "object",
        "description": DESCRIPTIONS["other"],
        "additionalProperties": {"type": ["number", "null"]},
    }
    props["nonfinite"] = {
        "type": "object",
        "description": "The tick's non-finite values (written null), by path: 'group.channel'",
        "additionalProperties": {"enum": list(NONFINITE)},
    }
    return {
        "title": "mjchain.Tick",
        "description": "One control tick of one mode: every channel it records, by group",
        "type": "object",
        "properties": props,
        "required": ["t", *REQUIRED_GROUPS],
        "additionalProperties": False,
    }


@cache
def foxglove_schema(name: str) -> bytes:
    """Foxglove's published JSON Schema ``name`` (from @foxglove/schemas, in ``schemas/``)."""
    return resources.files(__package__).joinpath("schemas", f"{name}.json").read_bytes()


@cache
def schema_data(name: str) -> bytes:
    """The jsonschema text of schema ``name`` (one of `SCHEMAS`' values), as a log embeds it."""
    return orjson.dumps(tick_schema()) if name == "mjchain.Tick" else foxglove_schema(name)


def channel_metadata(mode: str, channels: Iterable[str]) -> dict[str, dict[str, str]]:
    """Each topic's channel metadata: ``mode``; the tick topic also its ``channels`` (names in
    order, JSON), so that a mode cut off before its record can still be read."""
    return {
        "tick": {"mode": mode, "channels": json.dumps(list(channels))},
        "tf": {"mode": mode},
        "paths": {"mode": mode},
    }


# --------------------------------------------------------------------------- messages


def tick_layout(channels) -> list[tuple[str, tuple[str, ...]]]:
    """The groups of a mode's tick messages: ``(group, its channels)``, in series order."""
    layout: dict[str, list[str]] = {}
    for c in channels:
        if c != "t":
            layout.setdefault(GROUP_OF.get(c, "other"), []).append(c)
    return [(g, tuple(cs)) for g, cs in layout.items()]


def _tokens(values: np.ndarray) -> list[bytes]:
    """orjson's JSON text of each value of a column (``null`` for a non-finite float)."""
    return orjson.dumps(np.ascontiguousarray(values), option=_NUMPY)[1:-1].split(b",")


def _text(value: str) -> str:
    return orjson.dumps(value).decode()


def _key(name: str) -> str:
    """A JSON object key in a ``%`` template."""
    return _text(name).replace("%", "%%")


def _stamp(ns: int) -> dict[str, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _line(ident: str, stamp: dict, points: bytes, rgb: tuple, thickness: float) -> dict:
    """A ``foxglove.SceneEntity`` holding one line strip in frame ``world`` (``points``: their
    JSON array, written as is)."""
    r, g, b = rgb
    pose = {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}
    line = {
        "type": 0,  # LINE_STRIP
        "pose": pose,
        "thickness": thickness,
        "scale_invariant": False,
        "points": orjson.Fragment(points),
        "color": {"r": r, "g": g, "b": b, "a": 1.0},
        "colors": [],
        "indices": [],
    }
    empty = ("arrows", "cubes", "spheres", "cylinders", "triangles", "texts", "models")
    return {
        "timestamp": stamp,
        "frame_id": "world",
        "id": ident,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        "lines": [line],
        **{k: [] for k in empty},
    }


def _points(x: np.ndarray, y: np.ndarray) -> list[bytes]:
    """Line-strip points (mm: for display) as JSON objects, the non-finite ones left out."""
    keep = np.isfinite(x) & np.isfinite(y)
    xs, ys = np.round(x[keep], 3).tolist(), np.round(y[keep], 3).tolist()
    return [orjson.dumps({"x": a, "y": b, "z": 0.0}) for a, b in zip(xs, ys, strict=True)]


# A transform of frame ``world`` to a child frame: stamp (s, ns), child, x, y, rotation z, w
_TRANSFORM = (
    b'{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world","child_frame_id":%s,'
    b'"translation":{"x":%s,"y":%s,"z":0.0},"rotation":{"x":0.0,"y":0.0,"z":%s,"w":%s}}'
)


class ModeTopics:
    """The messages of one mode's topics, encoded from its ticks in order.

    Args:
        scenario: the scenario that runs (its control rate, duration and reference).
        mode: the mode's name (``M`` in ``/M/tick``).
        channels: the mode's channel names, in series order (``t`` first).

    ``encode(block, last)`` takes the next ticks (a mapping channel → 1-D array, the block's
    ticks in order; the arrays of a `TimeSeries` or of a recorded block) and returns their
    messages in publishing order as ``(key, log_time, data)``, ``key`` one of `TOPICS`: each
    tick's ``/M/tick``, then the ``/M/tf`` and ``/M/paths`` published with it. ``last`` says
    the block ends the mode: its last tick publishes the views too. ``log_time`` is the
    simulated time ``round(t · 1e9)`` (ns). Encoding a series at once or block by block gives
    the same messages.
    """

    def __init__(self, scenario, mode: str, channels: Iterable[str]) -> None:
        self.mode = mode
        self.channels = tuple(channels)
        self.n = 0  # ticks encoded so far
        layout = tick_layout(self.channels)
        self._columns = ["t", *(c for _, cs in layout for c in cs)]
        self._where = {c: f"{g}.{c}" for g, cs in layout for c in cs}
        groups = "".join(
            f",{_key(g)}:{{" + ",".join(f"{_key(c)}:%s" for c in cs) + "}" for g, cs in layout
        )
        self._template = ('{"t":%s' + groups + "}").encode()
        spec = scenario.spec
        rate = spec.control_rate
        self._views = set(POSE) <= set(self.channels)
        self._tf_every = max(1, round(rate / VIEW_RATE))
        self._path_every = max(
            1, round(rate * max(1.0 / PATH_RATE, spec.duration / MAX_PATH_MESSAGES))
        )
        self._stride = max(1, round(rate * max(PATH_POINT_PERIOD, spec.duration / MAX_PATH_POINTS)))
        self._frames = (_text(f"{mode}/base_link").encode(), _text(f"{mode}/reference").encode())
        self._color = MODE_COLORS.get(mode, (0.6, 0.6, 0.6))
        self._trace: list[bytes] = []  # the robot's path points so far (every stride-th tick)
        self._reference = b""
        if self._views:
            planned = np.arange(0, scenario.n_ticks + 1, self._stride) * scenario.dt
            ref = scenario.reference.at(planned)
            xs, ys = (np.broadcast_to(a, planned.shape) for a in (ref.x, ref.y))
            self._reference = b"[" + b",".join(_points(xs, ys)) + b"]"

    def topics(self) -> dict[str, str]:
        """topic key (`TOPICS`) → the topic's name, ``/M/<key>``."""
        return {k: f"/{self.mode}/{k}" for k in TOPICS}

    def encode(
        self, block: Mapping[str, np.ndarray], last: bool = False
    ) -> list[tuple[str, int, bytes]]:
        """The messages of the next ticks ``block`` holds (see the class)."""
        t = block["t"]
        n = len(t)
        if n == 0:
            return []
        lo, self.n = self.n, self.n + n
        lt = [round(v * 1e9) for v in t.tolist()]
        tokens = {c: _tokens(block[c]) for c in self._columns}
        bad = self._nonfinite(block)
        template = self._template
        rows = zip(*(tokens[c] for c in self._columns), strict=True)
        ticks = [template % row for row in rows]
        for i, values in bad.items():
            ticks[i] = ticks[i][:-1] + b',"nonfinite":' + orjson.dumps(values) + b"}"
        views: dict[int, list[tuple[str, bytes]]] = {}
        if self._views:
            self._tf(block, tokens, lo, lt, last, views)
            self._paths(block, lo, lt, last, views)
        out: list[tuple[str, int, bytes]] = []
        append = out.append
        for i, data in enumerate(ticks):
            append(("tick", lt[i], data))
            if i in views:
                out.extend((key, lt[i], view) for key, view in views[i])
        return out

    def _nonfinite(self, block: Mapping[str, np.ndarray]) -> dict[int, dict[str, str]]:
        """tick (in the block) → {"group.channel": "NaN" | "Infinity" | "-Infinity"}."""
        out: dict[int, dict[str, str]] = {}
        for c in self._columns[1:]:
            a = block[c]
            if a.dtype.kind == "f":
                for i in np.flatnonzero(~np.isfinite(a)).tolist():
                    v = a[i]
                    text = "NaN" if v != v else "Infinity" if v > 0 else "-Infinity"
                    out.setdefault(i, {})[self._where[c]] = text
        return dict(sorted(out.items()))

    def _due(self, every: int, lo: int, n: int, last: bool) -> list[int]:
        """The block's ticks (0 … n−1) whose global index is a multiple of ``every``, and its
        last tick if the block ends the mode."""
        first = -lo % every
        due = list(range(first, n, every))
        if last and (not due or due[-1] != n - 1):
            due.append(n - 1)
        return due

    def _tf(self, block, tokens, lo: int, lt: list[int], last: bool, views) -> None:
        """/M/tf at about VIEW_RATE: the robot and the reference (finite poses only)."""
        pose = np.column_stack([block[c] for c in POSE])
        finite = np.isfinite(pose).all(axis=1)
        due = [i for i in self._due(self._tf_every, lo, len(lt), last) if finite[i]]
        if not due:
            return
        half = [v / 2 for v in pose[due][:, [2, 5]].ravel().tolist()]
        sines = orjson.dumps([math.sin(h) for h in half])[1:-1].split(b",")
        cosines = orjson.dumps([math.cos(h) for h in half])[1:-1].split(b",")
        x, y, xr, yr = (tokens[c] for c in ("x", "y", "xr", "yr"))
        robot, reference = self._frames
        for j, i in enumerate(due):
            sec, nsec = divmod(lt[i], 1_000_000_000)
            a = _TRANSFORM % (sec, nsec, robot, x[i], y[i], sines[2 * j], cosines[2 * j])
            b = _TRANSFORM % (
                sec, nsec, reference, xr[i], yr[i], sines[2 * j + 1], cosines[2 * j + 1]
            )  # fmt: skip
            views.setdefault(i, []).append(("tf", b'{"transforms":[' + a + b"," + b + b"]}"))

    def _paths(self, block, lo: int, lt: list[int], last: bool, views) -> None:
        """/M/paths at PATH_RATE: the reference over the planned horizon, the trace up to now."""
        stride, n = self._stride, len(lt)
        x, y = block["x"], block["y"]
        first = -lo % stride
        strided = range(first, n, stride)  # the block's trace points, with their ticks
        pts = _points_or_none(x[first::stride], y[first::stride])
        points = list(zip(strided, pts, strict=True))
        k = 0
        for i in self._due(self._path_every, lo, n, last):
            while k < len(points) and points[k][0] <= i:
                if points[k][1] is not None:
                    self._trace.append(points[k][1])
                k += 1
            here = _points(x[i : i + 1], y[i : i + 1]) if (lo + i) % stride else []
            stamp = _stamp(lt[i])
            trace = b"[" + b",".join(self._trace + here) + b"]"
            entities = [
                _line("reference", stamp, self._reference, REFERENCE_COLOR, 0.02),
                _line("trace", stamp, trace, self._color, 0.03),
            ]
            views.setdefault(i, []).append(
                ("paths", orjson.dumps({"deletions": [], "entities": entities}))
            )
        for _, p in points[k:]:
            if p is not None:
                self._trace.append(p)


def _points_or_none(x: np.ndarray, y: np.ndarray) -> list[bytes | None]:
    """Line-strip points (mm) as JSON objects, None where not finite."""
    keep = (np.isfinite(x) & np.isfinite(y)).tolist()
    xs, ys = np.round(x, 3).tolist(), np.round(y, 3).tolist()
    return [
        orjson.dumps({"x": a, "y": b, "z": 0.0}) if k else None
        for a, b, k in zip(xs, ys, keep, strict=True)
    ]
