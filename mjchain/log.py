"""MCAP run logs: one ``run.mcap`` per run folder, viewable in Foxglove, readable back exactly.

Layout of a log (details and the topic table in ``docs/log.md``):

- a metadata record ``mjchain.run`` (written first): scenario text and sha256, seed, versions;
- per mode ``M`` that ran, at every control tick, the topics ``/M/robot``, ``/M/reference``,
  ``/M/chained``, ``/M/controller``, ``/M/controls`` (``/M/wheels`` and ``/M/measured`` for
  mujoco) with mjchain jsonschemas, ``/M/tf`` (``foxglove.FrameTransforms``) and, at 2 Hz,
  ``/M/paths`` (``foxglove.SceneUpdate`` line strips: the reference path and the robot's trace);
  then a metadata record ``mjchain.mode.M`` (status, end_time, message, info, wall_time, …);
- a metadata record ``mjchain.summary`` (the run's ``summary.json``), written last.

Messages are JSON (``message_encoding="json"``), ``log_time = publish_time`` = simulated time in
ns. A float is written as its correctly rounded 17-significant-digit decimal, in a fixed-width
field (``" 1.2345678901234567e-03"``; leading spaces are JSON whitespace), which reads back to
the same double bit for bit; zeros, non-finite and extreme values are written with ``repr``, a
non-finite one as the JSON string ``"NaN"``, ``"Infinity"`` or ``"-Infinity"`` (JSON has no NaN),
restored by the reader. Fixed widths make every message of a topic the same size, so a whole
mode is encoded with numpy, column by column, without per-value Python. Chunks are 256 KiB,
lz4-compressed by default (`COMPRESSION`), so a file cut off mid-write loses at most its last
chunk: `read_run` and `iter_messages` tolerate truncation.

Reader API::

    run = read_run("results/runs/x/run.mcap")
    run.metadata, run.scenario_text, run.summary        # dicts / text (summary None if cut off)
    run.modes["sampled"].rate                           # a TimeSeries, as in the live run
    run.mode_info["sampled"]["status"]                  # per-mode status, end_time, info, …
    run.recompute_summary()                             # summary.json from the log alone
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from . import __version__
from .result import CHANNEL_UNITS, ModeResult, TimeSeries

__all__ = [
    "FORMAT",
    "LOG_NAME",
    "TOPIC_GROUPS",
    "InterruptGate",
    "LogError",
    "LoggedRun",
    "RunLogWriter",
    "SignalRoute",
    "diff_summaries",
    "iter_messages",
    "read_run",
    "write_run",
]

FORMAT = "mjchain-log/1"
LOG_NAME = "run.mcap"
PART_SUFFIX = ".part"
CHUNK_SIZE = 1 << 18  # bytes (uncompressed) per chunk: a truncated file loses at most one
PATH_RATE = 2.0  # Hz: /M/paths messages (at most MAX_PATH_MESSAGES per mode)
PATH_POINT_PERIOD = 0.2  # s between path points (at most MAX_PATH_POINTS per line strip)
MAX_PATH_MESSAGES = 600
MAX_PATH_POINTS = 500
COMPRESSION = "lz4"  # chunk compression: "lz4" (fastest), "zstd" (files ~40 % smaller), "none"
ENCODE_TICKS = 4096  # ticks of a finished mode encoded at a time (bounds memory)

# Per-tick topics: group -> channels, in order. Channels of a mode's series that are in no
# group go to "/M/other" (so that every channel round-trips, whatever a mode records).
# The simulated time "t" is in the first topic only (/M/robot); every message's log time is it.
TOPIC_GROUPS: dict[str, tuple[str, ...]] = {
    "robot": ("t", "x", "y", "theta"),
    "reference": ("xr", "yr", "thetar", "vr", "omegar"),
    "chained": ("x1", "x2", "x3", "x1r", "x2r", "x3r", "x1e", "x2e", "x3e"),
    "controller": ("x2d", "V", "W", "z", "e2", "rate"),
    "controls": ("u1", "u2", "u1r", "u2r", "v", "omega"),
    "wheels": ("wheel_l_cmd", "wheel_r_cmd", "wheel_l", "wheel_r", "saturated", "roll", "pitch"),
    "measured": ("x_meas", "y_meas", "theta_meas"),
}
SCHEMA_TITLES = {
    "robot": ("mjchain.RobotPose", "Robot pose (theta continuous, unwrapped)"),
    "reference": ("mjchain.ReferencePose", "Reference pose and inputs"),
    "chained": ("mjchain.ChainedState", "Chained state of robot and reference, errors xi - xir"),
    "controller": ("mjchain.ControllerState", "Universal controller internals"),
    "controls": ("mjchain.Controls", "Chained controls, reference controls, unicycle inputs"),
    "wheels": ("mjchain.Wheels", "Wheel speeds (commanded after saturation, measured), tilt"),
    "measured": ("mjchain.MeasuredPose", "The pose the controller saw (true pose + noise)"),
    "other": ("mjchain.Other", "Further channels of this mode"),
}
DESCRIPTIONS = {
    "t": "simulated time",
    "x": "robot x",
    "y": "robot y",
    "theta": "robot heading, continuous",
    "xr": "reference x",
    "yr": "reference y",
    "thetar": "reference heading",
    "vr": "reference forward speed",
    "omegar": "reference yaw rate",
    "x1": "chained x1 = theta",
    "x2": "chained x2 = x cos(theta) + y sin(theta)",
    "x3": "chained x3 = x sin(theta) - y cos(theta)",
    "x1r": "reference x1",
    "x2r": "reference x2",
    "x3r": "reference x3",
    "x1e": "error x1 - x1r",
    "x2e": "error x2 - x2r",
    "x3e": "error x3 - x3r",
    "x2d": "introduced state x2d",
    "V": "V = (x1e^2 + x2d^2)/2",
    "W": "W = V + K",
    "z": "z = 2 x3e - x1e x2e - 2 x2r x1e",
    "e2": "e2 = x2e - x2d",
    "rate": "oscillator rate k3 z / W",
    "u1": "chained control u1 (= omega)",
    "u2": "chained control u2",
    "u1r": "reference chained control u1r",
    "u2r": "reference chained control u2r",
    "v": "forward speed command",
    "omega": "yaw rate command",
    "wheel_l_cmd": "left wheel speed, commanded (after saturation)",
    "wheel_r_cmd": "right wheel speed, commanded (after saturation)",
    "wheel_l": "left wheel speed, measured",
    "wheel_r": "right wheel speed, measured",
    "saturated": "wheel command saturated at this tick",
    "roll": "chassis roll",
    "pitch": "chassis pitch",
    "x_meas": "measured x (what the controller saw)",
    "y_meas": "measured y",
    "theta_meas": "measured heading, continuous",
}
NONFINITE_NOTE = 'Non-finite values are the strings "NaN", "Infinity", "-Infinity".'
MODE_COLORS = {
    "ideal": (0.20, 0.45, 0.95),
    "sampled": (0.15, 0.70, 0.30),
    "mujoco": (0.95, 0.50, 0.10),
}
REFERENCE_COLOR = (0.85, 0.85, 0.85)
_NONFINITE = {"nan": '"NaN"', "inf": '"Infinity"', "-inf": '"-Infinity"'}
# Metadata values are strings; these keys hold text as is, every other key holds JSON text.
_TEXT_KEYS = frozenset(
    {"format", "scenario_name", "scenario_sha256", "scenario_text", "mode", "status", "message"}
)


class LogError(Exception):
    """A log cannot be read (missing, not MCAP, or not an mjchain log) or written."""

    exit_code = 2


# --------------------------------------------------------------------------- schemas


def _num(desc: str) -> dict:
    return {"type": "number", "description": desc}


def _obj(title: str, desc: str, props: dict) -> dict:
    return {"title": title, "description": desc, "type": "object", "properties": props}


_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}
_DURATION = {
    "type": "object",
    "title": "duration",
    "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}


def _vec3(desc: str) -> dict:
    return _obj(
        "foxglove.Vector3",
        desc,
        {
            "x": _num("x coordinate length"),
            "y": _num("y coordinate length"),
            "z": _num("z coordinate length"),
        },
    )


def _quat(desc: str) -> dict:
    return _obj("foxglove.Quaternion", desc, {k: _num(f"{k} value") for k in "xyzw"})


def _pose(desc: str) -> dict:
    return _obj(
        "foxglove.Pose",
        desc,
        {
            "position": _vec3("Point denoting position in 3D space"),
            "orientation": _quat("Quaternion denoting orientation in 3D space"),
        },
    )


def _color(desc: str) -> dict:
    return _obj(
        "foxglove.Color",
        desc,
        {
            "r": _num("Red value between 0 and 1"),
            "g": _num("Green value between 0 and 1"),
            "b": _num("Blue value between 0 and 1"),
            "a": _num("Alpha value between 0 and 1"),
        },
    )


def _array(items: dict, desc: str) -> dict:
    return {"type": "array", "items": items, "description": desc}


def _point3() -> dict:
    return _obj(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        {
            "x": _num("x coordinate position"),
            "y": _num("y coordinate position"),
            "z": _num("z coordinate position"),
        },
    )


def _frame_transform() -> dict:
    return _obj(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        {
            "timestamp": {**_TIME, "description": "Timestamp of transform"},
            "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
            "child_frame_id": {"type": "string", "description": "Name of the child frame"},
            "translation": _vec3("Translation component of the transform"),
            "rotation": _quat("Rotation component of the transform"),
        },
    )


def frame_transforms_schema() -> dict:
    """The ``foxglove.FrameTransforms`` jsonschema."""
    return _obj(
        "foxglove.FrameTransforms",
        "An array of FrameTransform messages",
        {"transforms": _array(_frame_transform(), "Array of transforms")},
    )


def scene_update_schema() -> dict:
    """The ``foxglove.SceneUpdate`` jsonschema (foxglove/schemas shapes)."""
    line_type = {
        "title": "foxglove.LineType",
        "description": "Drawing primitive to use for lines",
        "oneOf": [
            {
                "title": "LINE_STRIP",
                "const": 0,
                "description": "Connected line segments: 0-1, 1-2, ..., (n-1)-n",
            },
            {
                "title": "LINE_LOOP",
                "const": 1,
                "description": "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0",
            },
            {
                "title": "LINE_LIST",
                "const": 2,
                "description": "Individual line segments: 0-1, 2-3, 4-5, ...",
            },
        ],
    }
    indices = _array({"type": "integer", "minimum": 0}, "Indices into points and colors")
    colors = _array(_color("A color in RGBA format"), "Per-point colors")
    prim = {
        "arrows": (
            "foxglove.ArrowPrimitive",
            "A primitive representing an arrow",
            {
                "pose": _pose("Position of the arrow's tail and orientation of the arrow"),
                "shaft_length": _num("Length of the arrow shaft"),
                "shaft_diameter": _num("Diameter of the arrow shaft"),
                "head_length": _num("Length of the arrow head"),
                "head_diameter": _num("Diameter of the arrow head"),
                "color": _color("Color of the arrow"),
            },
        ),
        "cubes": (
            "foxglove.CubePrimitive",
            "A primitive representing a cube",
            {
                "pose": _pose("Position of the center of the cube and orientation of the cube"),
                "size": _vec3("Size of the cube along each axis"),
                "color": _color("Color of the cube"),
            },
        ),
        "spheres": (
            "foxglove.SpherePrimitive",
            "A primitive representing a sphere",
            {
                "pose": _pose("Position of the center of the sphere and orientation"),
                "size": _vec3("Size (diameter) of the sphere along each axis"),
                "color": _color("Color of the sphere"),
            },
        ),
        "cylinders": (
            "foxglove.CylinderPrimitive",
            "A primitive representing a cylinder",
            {
                "pose": _pose("Position of the center of the cylinder and orientation"),
                "size": _vec3("Size of the cylinder's bounding box"),
                "bottom_scale": _num("0-1, ratio of the diameter of the cylinder's bottom face"),
                "top_scale": _num("0-1, ratio of the diameter of the cylinder's top face"),
                "color": _color("Color of the cylinder"),
            },
        ),
        "lines": (
            "foxglove.LinePrimitive",
            "A primitive representing a series of points connected by lines",
            {
                "type": line_type,
                "pose": _pose("Origin of lines relative to reference frame"),
                "thickness": _num("Line thickness"),
                "scale_invariant": {
                    "type": "boolean",
                    "description": "Whether thickness is a fixed size in screen pixels",
                },
                "points": _array(_point3(), "Points along the line"),
                "color": _color("Solid color to use for the whole line"),
                "colors": colors,
                "indices": indices,
            },
        ),
        "triangles": (
            "foxglove.TriangleListPrimitive",
            "A primitive representing triangles",
            {
                "pose": _pose("Origin of triangles relative to reference frame"),
                "points": _array(_point3(), "Vertices to use for triangles"),
                "color": _color("Solid color to use for the whole shape"),
                "colors": colors,
                "indices": indices,
            },
        ),
        "texts": (
            "foxglove.TextPrimitive",
            "A primitive representing a text label",
            {
                "pose": _pose("Position of the center of the text box and orientation"),
                "billboard": {
                    "type": "boolean",
                    "description": "Whether the text faces the camera",
                },
                "font_size": _num("Font size (height of one line of text)"),
                "scale_invariant": {
                    "type": "boolean",
                    "description": "Whether font_size is a fixed size in screen pixels",
                },
                "color": _color("Color of the text"),
                "text": {"type": "string", "description": "Text"},
            },
        ),
        "models": (
            "foxglove.ModelPrimitive",
            "A primitive representing a 3D model file",
            {
                "pose": _pose("Origin of model relative to reference frame"),
                "scale": _vec3("Scale factor to apply to the model along each axis"),
                "color": _color("Solid color to use for the whole model"),
                "override_color": {"type": "boolean", "description": "Whether to use color"},
                "url": {"type": "string", "description": "URL pointing to model file"},
                "media_type": {"type": "string", "description": "Model file media type"},
                "data": {
                    "type": "string",
                    "contentEncoding": "base64",
                    "description": "Embedded model",
                },
            },
        ),
    }
    entity_props: dict[str, Any] = {
        "timestamp": {**_TIME, "description": "Timestamp of the entity"},
        "frame_id": {"type": "string", "description": "Frame of reference"},
        "id": {"type": "string", "description": "Identifier for the entity"},
        "lifetime": {**_DURATION, "description": "Zero: visible until replaced or deleted"},
        "frame_locked": {"type": "boolean", "description": "Whether to follow frame_id"},
        "metadata": _array(
            _obj(
                "foxglove.KeyValuePair",
                "A key with its associated value",
                {
                    "key": {"type": "string", "description": "Key"},
                    "value": {"type": "string", "description": "Value"},
                },
            ),
            "Additional metadata",
        ),
    }
    for key, (title, desc, props) in prim.items():
        entity_props[key] = _array(_obj(title, desc, props), f"{key} primitives")
    deletion = _obj(
        "foxglove.SceneEntityDeletion",
        "Command to remove published entities",
        {
            "timestamp": {**_TIME, "description": "Only matching entities earlier are deleted"},
            "type": {
                "title": "foxglove.SceneEntityDeletionType",
                "description": "Deletion type",
                "oneOf": [
                    {"title": "MATCHING_ID", "const": 0, "description": "Matching id"},
                    {"title": "ALL", "const": 1, "description": "All entities"},
                ],
            },
            "id": {"type": "string", "description": "Identifier for MATCHING_ID"},
        },
    )
    return _obj(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        {
            "deletions": _array(deletion, "Scene entities to delete"),
            "entities": _array(
                _obj("foxglove.SceneEntity", "A visual element in a 3D scene", entity_props),
                "Scene entities to add or replace",
            ),
        },
    )


def group_schema(group: str, fields: tuple[str, ...], dtypes: dict[str, str]) -> dict:
    """The jsonschema of a per-tick mjchain topic (units in each field's description)."""
    title, desc = SCHEMA_TITLES[group]
    props = {}
    for f in fields:
        unit = CHANNEL_UNITS.get(f, "")
        text = f"{DESCRIPTIONS.get(f, f)} ({unit})" if unit else DESCRIPTIONS.get(f, f)
        if dtypes.get(f) == "bool":
            props[f] = {"type": "boolean", "description": text}
        else:
            props[f] = {"type": "number", "description": text}
    schema = _obj(title, f"{desc}. {NONFINITE_NOTE}", props)
    schema["required"] = list(fields)
    return schema


# --------------------------------------------------------------------------- encoding


# JSON text is produced for whole columns at once, as byte matrices: a *field* is a uint8
# array ``(n, width)`` whose row i is the JSON text of value i, padded to the column's fixed
# width with leading spaces (JSON whitespace). Every message of a topic then has the same size,
# and the records of a block of ticks are one matrix of fields, literals and record heads side
# by side, written out as is: no per-value Python.

NUMBER_WIDTH = 23  # " D.DDDDDDDDDDDDDDDDe+XX": %.16e, as C prints it
_DIGITS3 = (
    np.array([[ord(c) for c in f"{i:03d}"] for i in range(1000)], dtype=np.uint8)
    .view(np.dtype((np.void, 3)))
    .ravel()
)  # "000" … "999", one 3-byte item each


def _json_float(v: float) -> str:
    """JSON text of one float: ``repr`` (exact), non-finite as a string."""
    text = repr(v)
    return _NONFINITE.get(text, text)


def _strings_field(strings: list[str], width: int) -> np.ndarray:
    data = "".join(s.rjust(width) for s in strings).encode()
    return np.frombuffer(data, dtype=np.uint8).reshape(len(strings), width)


@functools.lru_cache(maxsize=4096)
def _literal(text: str, n: int) -> np.ndarray:
    """``text`` on each of ``n`` rows (a read-only broadcast; blocks of one size share it)."""
    row = np.frombuffer(text.encode(), dtype=np.uint8)
    return np.broadcast_to(row, (n, len(row)))


def _digits(values: np.ndarray) -> np.ndarray:
    """The 18 decimal digits (ASCII, leading zeros) of ints in [0, 1e18)."""
    hi, lo = np.divmod(values, 1_000_000_000)
    out = np.empty((len(values), 6), dtype=np.int64)
    for j, half in ((0, hi), (3, lo)):
        h = half.astype(np.float64)  # < 1e9: exact, and so are these float quotients
        g0 = np.floor(h / 1e6)
        rest = h - g0 * 1e6
        g1 = np.floor(rest / 1e3)
        out[:, j], out[:, j + 1], out[:, j + 2] = g0, g1, rest - g1 * 1e3
    return _DIGITS3.take(out).view(np.uint8).reshape(len(values), 18)


def _split(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dekker's split of float64 values into two halves of 26 bits (exact: hi + lo = a)."""
    c = 134217729.0 * a  # 2**27 + 1
    hi = c - (c - a)
    return hi, a - hi


def _p10_table(kmin: int, kmax: int) -> tuple[np.ndarray, np.ndarray]:
    """``10**k`` as double-doubles (hi + lo, relative error ~1e-32), k = kmin … kmax."""
    from fractions import Fraction

    hi, lo = [], []
    for k in range(kmin, kmax + 1):
        x = Fraction(10) ** k
        hi.append(float(x))
        lo.append(float(x - Fraction(hi[-1])))
    return np.array(hi), np.array(lo)


_K_MIN, _K_MAX = -30, 60  # scalings used for magnitudes in [1e-38, 1e43)
_P10_HI, _P10_LO = _p10_table(_K_MIN, _K_MAX)


def _scaled_rint(v: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``rint(v · 10**k)`` as int64, for results below 2**62.

    The product is formed as a double-double (Dekker's exact two-product of ``v`` and the high
    part of ``10**k``, plus ``v`` times its low part): its relative error is ~1e-31, so the
    integer is the correctly rounded one except within ~1e-14 of a tie (harmless here).
    """
    ph, pl = _P10_HI[k - _K_MIN], _P10_LO[k - _K_MIN]
    p = v * ph
    ah, al = _split(v)
    bh, bl = _split(ph)
    err = ((ah * bh - p) + ah * bl + al * bh) + al * bl + v * pl  # v·10^k = p + err
    r = np.rint(p)  # p itself, once |p| ≥ 2**53
    return r.astype(np.int64) + np.rint((p - r) + err).astype(np.int64)


def _float_field(a: np.ndarray) -> np.ndarray:
    """Exact JSON text of float64 values: ``±D.DDDDDDDDDDDDDDDDe±XX`` (23 bytes; a space for +).

    The 17 digits are the correctly rounded 17-significant-digit decimal of the value (up to
    a last-digit tie), which reads back to the same double: 17 digits always do, with a margin
    of 0.055 units of the last digit that the scaling's error (~1e-14 units) cannot use up.
    Zeros, non-finite values and magnitudes outside [1e-38, 1e43) are written with ``repr``.
    """
    a = np.asarray(a, dtype=np.float64)
    n = len(a)
    if n > 1 and a[0] == a[0] and (a == a[0]).all() and (np.signbit(a) == np.signbit(a[0])).all():
        one = _float_field(a[:1])  # a constant column
        return np.broadcast_to(one, (n, one.shape[1]))
    mag = np.abs(a)
    fast = (mag >= 1e-38) & (mag < 1e43)
    all_fast = bool(fast.all())
    v = a if all_fast else a[fast]
    chars = np.empty((len(v), NUMBER_WIDTH), dtype=np.uint8, order="F")  # column writes
    if len(v):
        e = np.floor(np.log10(mag if all_fast else mag[fast])).astype(np.int64)
        mant = _scaled_rint(v, 16 - e)  # 17 significant digits
        for sel, step in ((np.abs(mant) < 10**16, -1), (np.abs(mant) >= 10**17, 1)):
            idx = np.flatnonzero(sel)  # log10 was off by one, or rint reached 10^17
            if idx.size:
                e[idx] += step
                mant[idx] = _scaled_rint(v[idx], 16 - e[idx])
        idx = np.flatnonzero(np.abs(mant) >= 10**17)  # 99999999999999999.5 and up
        if idx.size:
            mant[idx] = np.sign(mant[idx]) * 10**16
            e[idx] += 1
        ax = np.abs(e)  # value = D.DDDDDDDDDDDDDDDD · 10^e
        digits = _digits(np.abs(mant))
        chars[:, 0] = np.where(mant < 0, ord("-"), ord(" "))
        chars[:, 1] = digits[:, 1]
        chars[:, 2] = ord(".")
        chars[:, 3:19] = digits[:, 2:]
        chars[:, 19] = ord("e")
        chars[:, 20] = np.where(e < 0, ord("-"), ord("+"))
        chars[:, 21], chars[:, 22] = ax // 10 + 48, ax % 10 + 48
    if all_fast:
        return chars
    slow = np.flatnonzero(~fast)
    texts = [_json_float(x) for x in a[slow].tolist()]  # up to 24 bytes ("-1.79…e+308")
    width = max(NUMBER_WIDTH, *map(len, texts))
    out = np.full((n, width), ord(" "), dtype=np.uint8)
    out[fast, width - NUMBER_WIDTH :] = chars
    out[slow] = _strings_field(texts, width)
    return out


def _uint_field(a: np.ndarray, width: int = 1) -> np.ndarray:
    """JSON text of non-negative integers below 1e18, right-aligned (leading spaces), at least
    ``width`` characters wide."""
    a = np.asarray(a, dtype=np.int64)
    width = max(width, len(str(int(a.max()))) if len(a) else 1)
    chars = _digits(a)[:, 18 - width :].copy()
    lead = np.cumsum(chars != ord("0"), axis=1) == 0  # leading zeros
    lead[:, -1] = False  # "0" itself
    chars[lead] = ord(" ")
    return chars


def _unit_field(a: np.ndarray) -> np.ndarray:
    """Display text of values in [-1, 1] with 9 decimals, ``±D.DDDDDDDDD`` (quaternions)."""
    a = np.nan_to_num(np.asarray(a, dtype=np.float64), nan=0.0, posinf=1.0, neginf=-1.0)
    q = np.rint(np.abs(np.clip(a, -1.0, 1.0)) * 1e9).astype(np.int64)
    digits = _digits(q)[:, 8:]  # 10 digits: the unit and 9 decimals
    chars = np.empty((len(a), 12), dtype=np.uint8)
    chars[:, 0] = np.where(np.signbit(a) & (q > 0), ord("-"), ord(" "))
    chars[:, 1] = digits[:, 0]
    chars[:, 2] = ord(".")
    chars[:, 3:] = digits[:, 1:]
    return chars


def _bool_field(a: np.ndarray) -> np.ndarray:
    table = _strings_field(["false", "true"], 5)
    return table[np.asarray(a, dtype=bool).astype(np.intp)]


def _value_field(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == bool:
        return _bool_field(a)
    return _float_field(a.astype(np.float64, copy=False))


def _value_fields(columns: list[np.ndarray]) -> list[np.ndarray]:
    """`_value_field` of each column, batched: identical columns are encoded once, constants
    once, and all other float columns in one call (numpy's per-call cost paid once)."""
    out: list[np.ndarray | None] = [None] * len(columns)
    first: dict[tuple[str, bytes], int] = {}
    same: list[int] = []  # index of the first identical column
    batch: list[int] = []
    for i, col in enumerate(columns):
        col = np.ascontiguousarray(col)
        key = (col.dtype.str, col.tobytes())
        same.append(first.setdefault(key, i))
        if same[i] != i:
            continue
        if (
            col.dtype == bool
            or len(col) < 2
            or (
                col[0] == col[0]
                and (col == col[0]).all()
                and (np.signbit(col) == np.signbit(col[0])).all()
            )
        ):
            out[i] = _value_field(col)  # booleans; a constant: one value's text, broadcast
        else:
            batch.append(i)
    if batch:
        n = len(columns[batch[0]])
        chars = _float_field(
            np.concatenate([np.asarray(columns[i], dtype=np.float64) for i in batch])
        )
        for j, i in enumerate(batch):
            out[i] = chars[j * n : (j + 1) * n]
    return [out[j] for j in same]  # type: ignore[misc]


def _message_row(parts: list[str], values: list[np.ndarray], n: int) -> list[np.ndarray]:
    """The pieces of ``parts[0] values[0] parts[1] … parts[-1]``, per row."""
    out = []
    for i, p in enumerate(parts):
        if p:
            out.append(_literal(p, n))
        if i < len(values):
            out.append(values[i])
    return out


def _object_parts(fields: tuple[str, ...]) -> list[str]:
    return [f'{{"{fields[0]}":', *(f',"{f}":' for f in fields[1:]), "}"]


def _tf_parts(m: str) -> list[str]:
    """Literal parts of a two-transform ``foxglove.FrameTransforms`` message (10 values)."""

    def one(child: str) -> list[str]:
        return [
            '{"timestamp":',
            f',"parent_frame_id":"world","child_frame_id":"{child}","translation":{{"x":',
            ',"y":',
            ',"z":0},"rotation":{"x":0,"y":0,"z":',
            ',"w":',
            "}}",
        ]

    a, b = one(f"{m}/base_link"), one(f"{m}/reference")
    return ['{"transforms":[' + a[0], *a[1:-1], a[-1] + "," + b[0], *b[1:-1], b[-1] + "]}"]


def _rows(pieces: list[np.ndarray], n: int) -> np.ndarray:
    """The pieces side by side, ``(n, Σ widths)``: pieces that are the same on every row
    (literals, constants: stride 0) are laid once in a template row that fills the matrix."""
    widths = [p.shape[1] for p in pieces]
    ends = np.cumsum(widths).tolist()
    template = np.zeros(ends[-1], dtype=np.uint8)
    variable = []
    for p, end, w in zip(pieces, ends, widths, strict=True):
        if p.strides[0] == 0:
            template[end - w : end] = p[0]
        else:
            variable.append((end - w, end, p))
    out = np.empty((n, ends[-1]), dtype=np.uint8)
    out[:] = template
    for a, b, p in variable:
        out[:, a:b] = p
    return out


def _stamp_field(log_times: np.ndarray, sec_width: int = 1) -> np.ndarray:
    """``{"sec":S,"nsec":N}`` of times in ns (S up to 11 digits, at least ``sec_width`` wide;
    N 9 wide): the same width in every block of a run, however its ticks are split."""
    sec, nsec = np.divmod(log_times, 1_000_000_000)
    pieces = _message_row(
        ['{"sec":', ',"nsec":', "}"],
        [_uint_field(sec, sec_width), _uint_field(nsec, 9)],
        len(log_times),
    )
    return _rows(pieces, len(log_times))


def _stamp_text(ns: int) -> str:
    sec, nsec = divmod(ns, 1_000_000_000)
    return f'{{"sec":{sec},"nsec":{nsec}}}'


def _points(x: np.ndarray, y: np.ndarray) -> list[str]:
    """``foxglove.Point3`` texts (mm), one per point, "" where a coordinate is not finite."""
    return [
        f'{{"x":{a:.3f},"y":{b:.3f},"z":0}}' if math.isfinite(a) and math.isfinite(b) else ""
        for a, b in zip(np.asarray(x).tolist(), np.asarray(y).tolist(), strict=True)
    ]


def _join_points(*parts: str) -> str:
    return ",".join(p for p in parts if p)


def _line_entity(ident: str, points: str, rgb: tuple, thickness: float) -> str:
    """A ``foxglove.SceneEntity`` in frame ``world`` holding one line strip, without its
    leading ``{"timestamp":STAMP`` (the caller prefixes it)."""
    r, g, b = rgb
    return (
        f',"frame_id":"world","id":"{ident}","lifetime":{{"sec":0,"nsec":0}},'
        '"frame_locked":false,"metadata":[],"arrows":[],"cubes":[],"spheres":[],"cylinders":[],'
        '"lines":[{"type":0,"pose":{"position":{"x":0,"y":0,"z":0},'
        f'"orientation":{{"x":0,"y":0,"z":0,"w":1}}}},"thickness":{thickness!r},'
        f'"scale_invariant":false,"points":[{points}],'
        f'"color":{{"r":{r!r},"g":{g!r},"b":{b!r},"a":1}},"colors":[],"indices":[]}}],'
        '"triangles":[],"texts":[],"models":[]}'
    )


@dataclass
class _Topic:
    group: str
    fields: tuple[str, ...]
    channel_id: int


# --------------------------------------------------------------------------- per-tick records

_POSE = ("x", "y", "theta", "xr", "yr", "thetar")


def tick_groups(channels) -> list[tuple[str, tuple[str, ...]]]:
    """The per-tick topics of a mode recording ``channels`` (in order): ``(group, fields)``.

    `TOPIC_GROUPS` in order, each with the channels present; ``t`` in the first one only; the
    channels in no group last, as ``other``.
    """
    present = list(channels)
    have = set(present)
    used: set[str] = set()
    groups: list[tuple[str, tuple[str, ...]]] = []
    for g, chans in TOPIC_GROUPS.items():
        fields = tuple(c for c in dict.fromkeys(("t", *chans)) if c in have and c not in used)
        if [c for c in fields if c != "t"]:
            groups.append((g, fields))
            used.update(fields)  # "t" goes to the first topic only (/M/robot)
    rest = tuple(c for c in present if c not in used)
    if rest:
        groups.append(("other", rest))
    return groups


def _has_pose(channels) -> bool:
    """Whether a mode gets ``/M/tf`` and ``/M/paths`` (it records both poses)."""
    return all(c in channels for c in _POSE)


@dataclass
class _Block:
    """The per-tick records of ticks ``lo … hi − 1`` of a mode: row ``i`` of ``rows`` holds the
    Message records (head and JSON body) of tick ``lo + i`` for every per-tick topic, ``/M/tf``
    last, with the channel ids still 0 (`_set_channels`); ``sizes`` are the record sizes in that
    order (every row alike), ``lts`` the log times (ns)."""

    lo: int
    hi: int
    rows: np.ndarray
    sizes: list[int]
    lts: np.ndarray


def _sec_width(duration: float) -> int:
    """Digits of the seconds of the stamps in a run of ``duration`` s (fixed for the run)."""
    return len(str(int(duration) + 1)) if math.isfinite(duration) else 1


def _encode_block(
    m: str,
    groups,
    tf: bool,
    names: tuple[str, ...],
    columns: list[np.ndarray],
    lo: int,
    sec_width: int,
) -> _Block:
    """`_Block` of the ticks ``lo …`` of mode ``m`` whose channel ``names[i]`` is ``columns[i]``
    (``sec_width``: `_sec_width` of the run)."""
    col = dict(zip(names, columns, strict=True))
    nb = len(columns[0])
    lts = np.rint(np.asarray(col["t"], dtype=float) * 1e9).astype(np.int64)  # round(t · 1e9)
    encoded = dict(zip(names, _value_fields(columns), strict=True))
    rows = [(_object_parts(fields), [encoded[f] for f in fields]) for _, fields in groups]
    if tf:
        stamp = _stamp_field(lts, sec_width)
        half = (
            np.concatenate(
                [np.asarray(col["theta"], dtype=float), np.asarray(col["thetar"], dtype=float)]
            )
            / 2
        )
        q = _unit_field(np.concatenate([np.sin(half), np.cos(half)]))
        qz, qzr, qw, qwr = (q[j * nb : (j + 1) * nb] for j in range(4))
        rows.append(
            (
                _tf_parts(m),
                [
                    stamp,
                    encoded["x"],
                    encoded["y"],
                    qz,
                    qw,
                    stamp,
                    encoded["xr"],
                    encoded["yr"],
                    qzr,
                    qwr,
                ],
            )
        )
    pieces, sizes = [], []
    for parts, values in rows:
        body = _message_row(parts, values, nb)
        body_size = sum(p.shape[1] for p in body)  # the same for every tick
        pieces += [_record_heads(0, lts, body_size), *body]
        sizes.append(body_size + _HEAD_SIZE)
    return _Block(lo, lo + nb, _rows(pieces, nb), sizes, lts)


_CHANNEL_AT = 9  # byte offset of the channel id (u16 LE) in a Message record: after op, length


def _set_channels(block: _Block, channel_ids: list[int]) -> None:
    """Write the channel ids into the records of ``block`` (one per topic, in order)."""
    at = np.cumsum([0, *block.sizes[:-1]]) + _CHANNEL_AT
    ids = np.array(channel_ids, dtype="<u2").view(np.uint8)  # low, high byte of each
    block.rows[:, np.stack([at, at + 1], axis=1).ravel()] = ids


# --------------------------------------------------------------------------- writing


_MESSAGE_OPCODE = int(Opcode.MESSAGE)
# A Message record's head: opcode, record length, channel, sequence, log time, publish time.
_MESSAGE_HEAD = np.dtype(
    [
        ("op", "u1"),
        ("length", "<u8"),
        ("channel", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
    ]
)
_HEAD_SIZE = _MESSAGE_HEAD.itemsize  # 31
_HEAD = struct.Struct("<BQHIQQ")  # the same, for one record
assert _HEAD_SIZE == 31


class _MessageIndex(MessageIndex):
    """`MessageIndex` that also takes entries as arrays and packs them at once (same bytes)."""

    def __init__(self, channel_id: int, records: list) -> None:
        super().__init__(channel_id=channel_id, records=records)
        self.blocks: list[np.ndarray] = []  # (m, 2) uint64: log time, offset

    def write(self, stream) -> None:
        entries = np.concatenate(
            [*self.blocks, np.array(self.records, dtype=np.uint64).reshape(-1, 2)]
        )
        if self.records and self.blocks:  # offsets increase within a chunk
            entries = entries[np.argsort(entries[:, 1], kind="stable")]
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(entries) * 16)
        stream.write(entries.astype("<u8").tobytes())
        stream.finish_record()


class _BulkWriter(Writer):
    """`mcap.writer.Writer` with a bulk path for many messages at once.

    `add_messages` writes exactly the bytes that calling ``add_message`` on each message would
    (same records, same chunk boundaries, indexes and statistics; a test asserts it), without
    its per-message Python overhead, by filling the writer's own chunk builder (the layout of
    mcap 1.x). If that layout is not found it falls back to ``add_message``.
    """

    def _internals(self):
        try:
            cb = self._Writer__chunk_builder  # type: ignore[attr-defined]
            stats = self._Writer__statistics  # type: ignore[attr-defined]
            parts = (
                stats,
                cb,
                self._Writer__chunk_size,  # type: ignore[attr-defined]
                self._Writer__finalize_chunk,
            )  # type: ignore[attr-defined]
            cb.record_writer._buffer.tell, cb.message_indices, cb.num_messages  # noqa: B018
            cb.message_start_time, cb.message_end_time  # noqa: B018
            stats.channel_message_counts, stats.message_count, stats.message_start_time  # noqa: B018
        except AttributeError:
            return None
        return parts if isinstance(cb.message_indices, dict) else None

    def add_records(
        self,
        channels: np.ndarray,
        log_times: np.ndarray,
        sizes: np.ndarray,
        blob: list,
        *,
        fast: bool = True,
    ) -> None:
        """Add Message records, ``blob`` being their bytes end to end (``sizes`` each, heads
        included; a list of buffers, concatenated) for ``channels`` and ``log_times``
        (= publish times)."""
        n = len(sizes)
        if n == 0:
            return
        chain = _ByteChain(blob)
        channels = np.asarray(channels, dtype=np.int64)
        log_times = np.asarray(log_times, dtype=np.int64)
        ends = np.cumsum(sizes)
        parts = self._internals() if fast else None
        if parts is None:
            view = memoryview(chain.bytes())
            add = self.add_message
            starts = (ends - sizes).tolist()
            for ch, t, a, b in zip(
                channels.tolist(), log_times.tolist(), starts, ends.tolist(), strict=True
            ):
                add(ch, t, bytes(view[a + _HEAD_SIZE : b]), t)
            return
        stats, cb, chunk_size, finalize = parts
        # statistics, in first-seen channel order (as add_message counts them)
        counts = stats.channel_message_counts
        chans, first, per = np.unique(channels, return_index=True, return_counts=True)
        for j in np.argsort(first, kind="stable").tolist():
            counts[int(chans[j])] += int(per[j])
        lo_t, hi_t = int(log_times.min()), int(log_times.max())
        stats.message_start_time = (
            lo_t if stats.message_count == 0 else min(stats.message_start_time, lo_t)
        )
        stats.message_end_time = max(stats.message_end_time, hi_t)
        stats.message_count += n
        a = 0
        while a < n:
            buf = cb.record_writer._buffer
            p0 = buf.tell()
            base = int(ends[a - 1]) if a else 0
            # add_message closes the chunk after the first message that takes it past the size
            over = max(a, int(np.searchsorted(ends, chunk_size - p0 + base, side="right")))
            b = min(n, over + 1)
            seg_ch, seg_t = channels[a:b], log_times[a:b]
            offsets = p0 - base + (ends[a:b] - sizes[a:b])
            indices = cb.message_indices
            for ch in dict.fromkeys(seg_ch.tolist()):
                sel = seg_ch == ch
                idx = indices.get(ch)
                if idx is None:
                    idx = indices[ch] = _MessageIndex(channel_id=ch, records=[])
                elif not isinstance(idx, _MessageIndex):  # started by add_message
                    idx.records.extend(zip(seg_t[sel].tolist(), offsets[sel].tolist(), strict=True))
                    continue
                idx.blocks.append(np.stack([seg_t[sel], offsets[sel]], axis=1).astype(np.uint64))
            seg_lo, seg_hi = int(seg_t.min()), int(seg_t.max())
            if cb.num_messages == 0:
                cb.message_start_time = seg_lo
            else:
                cb.message_start_time = min(cb.message_start_time, seg_lo)
            cb.message_end_time = max(cb.message_end_time, seg_hi)
            cb.num_messages += b - a
            chain.write(buf.write, base, int(ends[b - 1]))
            if buf.tell() > chunk_size:
                finalize()
            a = b


class _ByteChain:
    """Buffers seen as their concatenation, written out by byte range without joining them."""

    def __init__(self, pieces: list) -> None:
        self.pieces = [memoryview(p).cast("B") for p in pieces]
        self.ends = np.cumsum([len(p) for p in self.pieces]).tolist()

    def bytes(self) -> bytes:
        return b"".join(self.pieces)

    def slices(self, a: int, b: int) -> list[memoryview]:
        """The bytes ``a … b − 1`` of the concatenation, as views of the pieces."""
        out: list[memoryview] = []
        self.write(out.append, a, b)
        return out

    def write(self, write, a: int, b: int) -> None:
        start = 0
        for p, end in zip(self.pieces, self.ends, strict=True):
            if end > a and start < b:
                write(p[max(a, start) - start : min(b, end) - start])
            start = end
            if start >= b:
                break


def _record_heads(channel: int, log_times: np.ndarray, body_sizes) -> np.ndarray:
    n = len(log_times)
    head = np.empty(n, dtype=_MESSAGE_HEAD)
    head["op"] = _MESSAGE_OPCODE
    head["length"] = body_sizes + 22
    head["channel"] = channel
    head["sequence"] = 0
    head["log_time"] = log_times
    head["publish_time"] = log_times
    return head.view(np.uint8).reshape(n, _HEAD_SIZE)


def _meta(values: dict[str, Any]) -> dict[str, str]:
    return {k: v if k in _TEXT_KEYS else json.dumps(v) for k, v in values.items()}


def path_plan(scenario) -> tuple[list[int], np.ndarray, str]:
    """Where ``/M/paths`` goes over the scenario's planned ticks ``0 … n_ticks``: the ticks that
    publish it, the ticks of the trace's points, and the reference polyline (all modes alike).

    A run that ends early publishes its last tick too (`_ModeLog.end`)."""
    n = scenario.n_ticks + 1
    rate, duration = scenario.spec.control_rate, scenario.spec.duration
    every = max(1, round(rate * max(1.0 / PATH_RATE, duration / MAX_PATH_MESSAGES)))
    path_ticks = list(range(0, n, every))
    if path_ticks[-1] != n - 1:
        path_ticks.append(n - 1)
    stride = max(1, round(rate * max(PATH_POINT_PERIOD, duration / MAX_PATH_POINTS)))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    ref = scenario.reference.at(idx * scenario.dt)
    return path_ticks, idx, _join_points(*_points(ref.x, ref.y))


class _ModeLog:
    """One mode's per-tick topics being written, block by block as the ticks come."""

    def __init__(
        self, w: RunLogWriter, m: str, names: tuple[str, ...], dtypes: dict[str, str]
    ) -> None:
        self.w, self.m, self.names, self.dtypes = w, m, names, dtypes
        self.topics = w._topics(m, names, dtypes)
        self.groups, self.tf = tick_groups(names), _has_pose(names)
        self.sec_width = _sec_width(w.scenario.spec.duration)
        self.n = 0  # ticks written
        self.last_path = -1  # tick of the last /M/paths message
        self.channel_ids = [tp.channel_id for tp in self.topics]
        self.path_id = None
        if self.tf:
            tf_id = w._channel(
                f"/{m}/tf",
                "foxglove.FrameTransforms",
                frame_transforms_schema(),
                {"mode": m, "group": "tf"},
            )
            self.channel_ids.append(tf_id)
            self.path_id = w._channel(
                f"/{m}/paths",
                "foxglove.SceneUpdate",
                scene_update_schema(),
                {"mode": m, "group": "paths"},
            )
            self.path_ticks, self.trace_idx, reference = w._plan()
            self.ref_entity = _line_entity("reference", reference, REFERENCE_COLOR, 0.02)
            self.rgb = MODE_COLORS.get(m, (0.8, 0.2, 0.8))
            self.trace_pts: list[str] = []  # the trace's points received so far
            self.joined = {0: ""}  # the first k points, joined (grown incrementally)
            self.last_xy = ""  # the point of tick k while its path record is made
            self.last_lt = 0  # log time of the last tick written (ns)

    def _trace_text(self, k: int) -> str:
        j = max(i for i in self.joined if i <= k)
        text = self.joined[j]
        if k > j:
            text = self.joined[k] = _join_points(text, *self.trace_pts[j:k])
        return text

    def _path_record(self, k: int, lt: int) -> bytes:
        """The ``/M/paths`` Message record of tick ``k`` (log time ``lt`` ns)."""
        n_pts = int(np.searchsorted(self.trace_idx, k, side="right"))  # all received
        pts = self._trace_text(n_pts)
        if n_pts == 0 or self.trace_idx[n_pts - 1] != k:
            pts = _join_points(pts, self.last_xy)  # the trace ends at tick k
        stamp_text = _stamp_text(lt)
        trace_entity = _line_entity("trace", pts, self.rgb, 0.03)
        data = (
            f'{{"deletions":[],"entities":[{{"timestamp":{stamp_text}'
            f'{self.ref_entity},{{"timestamp":{stamp_text}{trace_entity}]}}'
        ).encode()
        self.last_path = k
        return _HEAD.pack(_MESSAGE_OPCODE, len(data) + 22, self.path_id, 0, lt, lt) + data

    def write(self, columns: list[np.ndarray]) -> None:
        """The next ticks: one array per channel, in ``names`` order."""
        nb = len(columns[0]) if columns else 0
        if nb == 0:
            return
        lo, hi = self.n, self.n + nb
        block = _encode_block(self.m, self.groups, self.tf, self.names, columns, lo, self.sec_width)
        _set_channels(block, self.channel_ids)
        blob: list = [memoryview(block.rows).cast("B")]  # tick-major records
        k_topics = len(self.channel_ids)
        sizes = np.tile(np.array(block.sizes, dtype=np.int64), nb)
        cids = np.tile(np.array(self.channel_ids, dtype=np.int64), nb)
        times = np.repeat(block.lts, k_topics)
        if self.path_id is not None:
            col = dict(zip(self.names, columns, strict=True))
            x, y = np.asarray(col["x"], dtype=float), np.asarray(col["y"], dtype=float)
            a, b = np.searchsorted(self.trace_idx, [lo, hi])
            self.trace_pts += _points(x[self.trace_idx[a:b] - lo], y[self.trace_idx[a:b] - lo])
            ks = [k for k in self.path_ticks if lo <= k < hi]
            recs = []
            for k in ks:
                self.last_xy = _points(x[k - lo : k - lo + 1], y[k - lo : k - lo + 1])[0]
                recs.append(self._path_record(k, int(block.lts[k - lo])))
            self.last_xy = _points(x[-1:], y[-1:])[0]
            self.last_lt = int(block.lts[-1])
            if recs:  # each after the records of its tick
                at = [(k - lo + 1) * k_topics for k in ks]
                cuts = np.cumsum(sizes)[np.array(at) - 1].tolist()
                chain, blob, prev = _ByteChain(blob), [], 0
                for cut, rec in zip(cuts, recs, strict=True):
                    blob += chain.slices(prev, cut)
                    blob.append(rec)
                    prev = cut
                blob += chain.slices(prev, chain.ends[-1])
                sizes = np.insert(sizes, at, [len(r) for r in recs])
                cids = np.insert(cids, at, self.path_id)
                times = np.insert(times, at, block.lts[[k - lo for k in ks]])
        self.w._writer.add_records(cids, times, sizes, blob, fast=self.w.fast)
        self.n = hi

    def end(self) -> int:
        """Publish the last tick's path if the plan did not (a run that ended early); the
        number of ticks written."""
        if self.path_id is not None and self.n and self.last_path != self.n - 1:
            rec = self._path_record(self.n - 1, self.last_lt)
            self.w._writer.add_records(
                np.array([self.path_id]),
                np.array([self.last_lt]),
                np.array([len(rec)]),
                [rec],
                fast=self.w.fast,
            )
        return self.n


class RunLogWriter:
    """Writes one run's MCAP log at ``path`` (under ``path + ".part"`` until finalized).

    Args:
        path: the final name (``DIR/run.mcap``).
        scenario: the scenario that runs (its text, hash, name and seed are recorded).
        versions: `mjchain.runner.versions()`.
        modes: the modes requested (recorded).
        fast: use the bulk message path (same bytes, less overhead).

    ``add_mode(result)`` logs a finished mode; ``finish(summary)`` writes the summary, finalizes
    the file and renames it into place; ``close()`` finalizes without a summary (idempotent).
    """

    def __init__(
        self,
        path: Path | str,
        scenario,
        versions: dict[str, str],
        modes: tuple[str, ...] = (),
        *,
        fast: bool = True,
        chunk_size: int = CHUNK_SIZE,
        compression: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + PART_SUFFIX)
        self.scenario = scenario
        self.fast = fast
        self._file = open(self.part, "wb")  # closed in finish()
        self._done = False
        try:
            self._writer = _BulkWriter(
                self._file,
                chunk_size=chunk_size,
                compression=CompressionType[(compression or COMPRESSION).upper()],
            )
            self._writer.start(profile="", library=f"mjchain/{__version__}; {LIBRARY_IDENTIFIER}")
            self._schemas: dict[tuple[str, str], int] = {}
            self._modes: dict[str, _ModeLog] = {}
            self._path_plan: tuple | None = None
            spec = scenario.spec
            self._writer.add_metadata(
                "mjchain.run",
                _meta(
                    {
                        "format": FORMAT,
                        "scenario_name": scenario.name,
                        "scenario_file": str(scenario.path) if scenario.path is not None else None,
                        "scenario_sha256": scenario.sha256,
                        "scenario_text": scenario.text,
                        "seed": spec.seed,
                        "duration": spec.duration,
                        "control_rate": spec.control_rate,
                        "modes": list(modes),
                        "versions": versions,
                    }
                ),
            )
        except BaseException:
            self._file.close()
            raise

    def _schema(self, name: str, schema: dict) -> int:
        data = json.dumps(schema, separators=(",", ":"))
        key = (name, data)
        if key not in self._schemas:
            self._schemas[key] = self._writer.register_schema(name, "jsonschema", data.encode())
        return self._schemas[key]

    def _plan(self) -> tuple[list[int], np.ndarray, str]:
        """`path_plan` of the scenario (computed once per run)."""
        if self._path_plan is None:
            self._path_plan = path_plan(self.scenario)
        return self._path_plan

    def _channel(self, topic: str, schema_name: str, schema: dict, meta: dict[str, str]) -> int:
        return self._writer.register_channel(
            topic, "json", self._schema(schema_name, schema), metadata=meta
        )

    def add_mode(self, result: ModeResult) -> None:
        """Log one finished mode: its series (all ticks, all channels) and its outcome."""
        series = result.series
        names = tuple(series)
        self.begin_mode(result.mode, names, {c: str(series[c].dtype) for c in names})
        for lo in range(0, series.n, ENCODE_TICKS):
            self.add_columns(result.mode, [series[c][lo : lo + ENCODE_TICKS] for c in names])
        self.end_mode(result)

    def begin_mode(self, m: str, channels: tuple[str, ...], dtypes: dict[str, str]) -> None:
        """Start logging mode ``m``, which records ``channels`` (of numpy ``dtypes``)."""
        if m in self._modes:
            raise LogError(f"{self.path}: mode {m!r} is logged twice")
        self._modes[m] = _ModeLog(self, m, tuple(channels), dict(dtypes))

    def add_columns(self, m: str, columns: list[np.ndarray]) -> None:
        """Log the next ticks of mode ``m``: one array per channel, in `begin_mode` order."""
        self._modes[m].write(columns)

    def add_table(self, m: str, table: np.ndarray) -> None:
        """`add_columns` from a float table, one row per tick (`mjchain.result.Recorder`)."""
        log = self._modes[m]
        self.add_columns(
            m, [table[:, i].astype(log.dtypes[c], copy=False) for i, c in enumerate(log.names)]
        )

    def end_mode(self, result: ModeResult) -> None:
        """Close mode ``result.mode``: its last path message, its chunk and its outcome record.

        The ticks logged must be ``result.series``'s (`LogError` otherwise)."""
        m = result.mode
        log = self._modes[m]
        n = log.end()
        if n != result.series.n:
            raise LogError(
                f"{self.path}: mode {m!r} logged {n} ticks, its series has {result.series.n}"
            )
        flush = getattr(self._writer, "flush", None)
        if flush is not None:  # close the chunk: this mode survives a later truncation
            flush()
        self._writer.add_metadata(
            f"mjchain.mode.{m}",
            _meta(
                {
                    "mode": m,
                    "status": result.status,
                    "message": result.message,
                    "end_time": result.end_time,
                    "wall_time": result.wall_time,
                    "info": result.info,
                    "ticks": n,
                    "channels": list(log.names),
                    "dtypes": log.dtypes,
                    "topics": {tp.group: f"/{m}/{tp.group}" for tp in log.topics},
                }
            ),
        )

    def _topics(self, m: str, channels: tuple[str, ...], dtypes) -> list[_Topic]:
        topics = []
        for g, fields in tick_groups(channels):
            schema = group_schema(g, fields, dtypes)
            cid = self._channel(
                f"/{m}/{g}",
                schema["title"],
                schema,
                {"mode": m, "group": g, "fields": json.dumps(list(fields))},
            )
            topics.append(_Topic(g, fields, cid))
        return topics

    def finish(self, summary: dict[str, Any] | None = None) -> Path:
        """Write ``summary`` (if given), finalize the file and rename it to ``path``."""
        if self._done:
            return self.path
        self._done = True
        try:
            if summary is not None:
                self._writer.add_metadata("mjchain.summary", {"summary": json.dumps(summary)})
            self._writer.finish()
        finally:
            self._file.close()
        os.replace(self.part, self.path)
        return self.path

    def close(self) -> None:
        """Finalize without a summary (after an error); does nothing once finished."""
        if not self._done:
            self.finish(None)

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_run(
    path: Path | str,
    scenario,
    results: dict[str, ModeResult],
    summary: dict[str, Any] | None,
    versions: dict[str, str],
    *,
    fast: bool = True,
) -> Path:
    """Write a whole run's log at once (the runner writes mode by mode instead)."""
    w = RunLogWriter(path, scenario, versions, tuple(results), fast=fast)
    try:
        for r in results.values():
            w.add_mode(r)
        return w.finish(summary)
    finally:
        w.close()


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class LogMessage:
    """One message read back: ``topic``, ``log_time`` (ns), raw JSON ``data``."""

    topic: str
    log_time: int
    data: bytes


@dataclass
class _Scan:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    messages: dict[int, list[bytes]] = field(default_factory=dict)
    complete: bool = False
    error: str = ""


def _records(path: Path) -> Iterator[Any]:
    """The file's records in order; chunks opened (CRC-checked). Stops at a truncation."""
    try:
        f = open(path, "rb")
    except FileNotFoundError:
        raise LogError(f"{path}: no such file") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot be read: {exc.strerror}") from None
    with f:
        try:
            magic = f.read(8)
            if magic != b"\x89MCAP0\r\n":
                raise LogError(f"{path}: not an MCAP file")
            f.seek(0)
            reader = StreamReader(f, emit_chunks=True, record_size_limit=1 << 31)
            for rec in reader.records:
                if isinstance(rec, Chunk):
                    yield from breakup_chunk(rec, validate_crc=True)
                else:
                    yield rec
        except LogError:
            raise
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            yield _Truncated(f"{type(exc).__name__}: {exc}".rstrip(": "))
        except Exception as exc:  # e.g. a zstd error on a chunk cut short
            yield _Truncated(f"{type(exc).__name__}: {exc}")


@dataclass(frozen=True)
class _Truncated:
    reason: str


def _scan(path: Path) -> _Scan:
    s = _Scan()
    for rec in _records(Path(path)):
        if isinstance(rec, Message):
            s.messages.setdefault(rec.channel_id, []).append(rec.data)
        elif isinstance(rec, Channel):
            s.channels[rec.id] = rec
        elif isinstance(rec, Schema):
            s.schemas[rec.id] = rec
        elif isinstance(rec, Metadata):
            s.metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Footer):
            s.complete = True
        elif isinstance(rec, _Truncated):
            s.error = rec.reason
    s.complete = s.complete and not s.error  # the footer and the closing magic
    return s


def iter_messages(path: Path | str) -> Iterator[LogMessage]:
    """Every message in file order, up to the last complete chunk of a truncated file."""
    channels: dict[int, str] = {}
    for rec in _records(Path(path)):
        if isinstance(rec, Channel):
            channels[rec.id] = rec.topic
        elif isinstance(rec, Message):
            yield LogMessage(channels.get(rec.channel_id, ""), rec.log_time, rec.data)


def _decode_meta(values: dict[str, str]) -> dict[str, Any]:
    return {k: v if k in _TEXT_KEYS else json.loads(v) for k, v in values.items()}


def _column(values: list, dtype: str) -> np.ndarray:
    if dtype == "bool":
        return np.array(values, dtype=bool)
    if any(isinstance(v, str) for v in values):  # "NaN", "Infinity", "-Infinity"
        return np.array(values, dtype=object).astype(float)
    return np.array(values, dtype=dtype if dtype else float)


@dataclass
class LoggedRun:
    """A run read back from its log.

    Attributes:
        path: the file.
        metadata: the ``mjchain.run`` record (scenario_text, scenario_sha256, seed, versions, …).
        summary: the summary stored in the log (None if the file was cut off before it).
        modes: mode → `TimeSeries`, the same channels (names, order, dtypes, values) as live.
        mode_info: mode → its ``mjchain.mode.M`` record (status, end_time, message, info,
            wall_time, ticks, channels, dtypes, topics); missing for a mode cut off mid-write.
        complete: the file was finalized (its footer was read).
        error: why reading stopped early ("" when complete).
    """

    path: Path
    metadata: dict[str, Any]
    summary: dict[str, Any] | None
    modes: dict[str, TimeSeries]
    mode_info: dict[str, dict[str, Any]]
    complete: bool
    error: str = ""

    @property
    def scenario_text(self) -> str:
        return self.metadata["scenario_text"]

    def scenario(self):
        """The `Scenario`, rebuilt from the logged text (and the original file name)."""
        from .scenario import Scenario

        return Scenario.from_text(self.scenario_text, self.metadata.get("scenario_file"))

    def results(self) -> dict[str, ModeResult]:
        """`ModeResult`s of the modes, rebuilt from the logged series and per-mode records."""
        out = {}
        for m, series in self.modes.items():
            info = self.mode_info.get(m)
            if info is None:
                info = {
                    "status": "interrupted",
                    "end_time": float(series.t[-1]) if series.n else 0.0,
                    "message": "log cut off before this mode's record",
                    "info": {},
                    "wall_time": 0.0,
                }
            out[m] = ModeResult(
                m,
                info["status"],
                info["end_time"],
                series,
                info=info.get("info", {}),
                message=info.get("message", ""),
                wall_time=info.get("wall_time", 0.0),
            )
        return out

    def recompute_summary(self) -> dict[str, Any]:
        """The summary, recomputed from the log alone (`mjchain.runner.build_summary`)."""
        from .runner import build_summary

        summary = build_summary(self.scenario(), self.results())
        if "versions" in self.metadata:
            summary["versions"] = self.metadata["versions"]
        return summary


def read_run(path: Path | str) -> LoggedRun:
    """Read a run's log; tolerates a file cut off mid-write (``complete`` is then False)."""
    path = Path(path)
    s = _scan(path)
    if "mjchain.run" not in s.metadata:
        raise LogError(
            f"{path}: not an mjchain run log (no mjchain.run metadata)"
            + (f"; reading stopped: {s.error}" if s.error else "")
        )
    metadata = _decode_meta(s.metadata["mjchain.run"])
    mode_info = {
        name.removeprefix("mjchain.mode."): _decode_meta(v)
        for name, v in s.metadata.items()
        if name.startswith("mjchain.mode.")
    }
    summary = None
    if "mjchain.summary" in s.metadata:
        summary = json.loads(s.metadata["mjchain.summary"]["summary"])
    # mode -> channel -> values, and the tick count each topic reached
    columns: dict[str, dict[str, list]] = {}
    lengths: dict[str, list[int]] = {}
    order: list[str] = []
    for cid, ch in s.channels.items():
        meta = ch.metadata
        if "fields" not in meta or "mode" not in meta:
            continue
        m = meta["mode"]
        if m not in order:
            order.append(m)
        fields = json.loads(meta["fields"])
        datas = s.messages.get(cid, [])
        msgs = json.loads(b"[" + b",".join(datas) + b"]") if datas else []
        cols = columns.setdefault(m, {})
        for f in fields:
            if f not in cols:
                cols[f] = [msg[f] for msg in msgs]
        lengths.setdefault(m, []).append(len(msgs))
    modes: dict[str, TimeSeries] = {}
    for m in order:
        info = mode_info.get(m, {})
        n = min(lengths[m])  # a truncated mode: the ticks every topic reached
        names = info.get("channels") or list(columns[m])
        dtypes = info.get("dtypes", {})
        modes[m] = TimeSeries({c: _column(columns[m][c][:n], dtypes.get(c, "")) for c in names})
    for m, info in mode_info.items():  # a mode that recorded no tick
        if m not in modes:
            modes[m] = TimeSeries(
                {
                    c: np.empty(0, dtype=info.get("dtypes", {}).get(c, float))
                    for c in info.get("channels", [])
                }
            )
    return LoggedRun(path, metadata, summary, modes, mode_info, s.complete, s.error)


def diff_summaries(
    expected: Any, actual: Any, *, ignore: tuple[str, ...] = ("wall_time",), where: str = ""
) -> list[str]:
    """Differences between two summaries (JSON-like), as ``path: expected != actual`` lines.

    Keys in ``ignore`` are skipped at any depth. Floats must be equal exactly (NaN equals NaN).
    """
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = []
        for k in list(dict.fromkeys([*expected, *actual])):
            if k in ignore:
                continue
            p = f"{where}.{k}" if where else str(k)
            if k not in actual:
                out.append(f"{p}: {json.dumps(expected[k])} != (missing)")
            elif k not in expected:
                out.append(f"{p}: (missing) != {json.dumps(actual[k])}")
            else:
                out += diff_summaries(expected[k], actual[k], ignore=ignore, where=p)
        return out
    if isinstance(expected, list | tuple) and isinstance(actual, list | tuple):
        if len(expected) != len(actual):
            return [f"{where}: {len(expected)} items != {len(actual)} items"]
        out = []
        for i, (a, b) in enumerate(zip(expected, actual, strict=True)):
            out += diff_summaries(a, b, ignore=ignore, where=f"{where}[{i}]")
        return out
    same = expected == actual or (
        isinstance(expected, float)
        and isinstance(actual, float)
        and math.isnan(expected)
        and math.isnan(actual)
    )
    if same and type(expected) is type(actual):
        return []
    if (
        same
        and isinstance(expected, int | float)
        and isinstance(actual, int | float)
        and not isinstance(expected, bool)
        and not isinstance(actual, bool)
    ):
        return []
    return [f"{where}: {json.dumps(expected)} != {json.dumps(actual)}"]


# --------------------------------------------------------------------------- signals


class SignalRoute:
    """Within a ``with`` block, SIGINT and SIGTERM go to ``self._handler``; the previous handlers
    are given back after. A signal whose handler was SIG_IGN stays ignored (e.g. under
    ``nohup``); outside the main thread this does nothing (signals are not ours to handle)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self._previous: dict[int, Any] = {}

    def _handler(self, signum, frame) -> None:  # pragma: no cover - subclasses define it
        raise NotImplementedError

    def __enter__(self):
        for sig in self.SIGNALS:
            try:
                prev = signal.getsignal(sig)
                if prev is signal.SIG_IGN:
                    continue
                signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                break
            self._previous[sig] = prev
        return self

    def __exit__(self, *exc) -> None:
        for sig, prev in self._previous.items():
            signal.signal(sig, prev if prev is not None else signal.SIG_DFL)
        self._previous.clear()


class InterruptGate(SignalRoute):
    """SIGINT/SIGTERM that arrive while a run is being written are deferred, not fatal.

    Within the ``with`` block the two signals raise `KeyboardInterrupt` only inside
    ``interruptible()`` (where a mode runs; modes turn it into status ``interrupted``). Elsewhere
    (logging, summary, finalization) the first signal is remembered in ``pending`` and the next
    ``interruptible()`` raises at once; a second one while pending raises (an escape hatch).
    A signal whose handler was SIG_IGN stays ignored. Outside the main thread this does nothing.
    """

    def __init__(self) -> None:
        super().__init__()
        self.pending: int | None = None
        self._live = False

    def _handler(self, signum, frame) -> None:
        if self._live or self.pending is not None:
            raise KeyboardInterrupt(f"signal {signum}")
        self.pending = signum

    @contextmanager
    def interruptible(self) -> Iterator[None]:
        """Signals raise `KeyboardInterrupt` in this block (at once if one is pending)."""
        if self.pending is not None:
            raise KeyboardInterrupt(f"signal {self.pending} (received while writing)")
        self._live = True
        try:
            yield
        finally:
            self._live = False

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """Within ``interruptible()``: a block that must not be cut in the middle (handing a
        block to the log). A signal that arrives in it raises when it ends, as it would have
        raised at once."""
        live, before, self._live = self._live, self.pending, False
        try:
            yield
        finally:
            self._live = live
        if live and before is None and self.pending is not None:
            signum, self.pending = self.pending, None
            raise KeyboardInterrupt(f"signal {signum}")
