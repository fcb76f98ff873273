"""MCAP run logs: one ``run.mcap`` per run folder, viewable in Foxglove, read back exactly.

One module on purpose (about 620 lines): the log format is its schemas, the writer and the
reader, which share the tick layout and the non-finite encoding; split, each half would hold
the other's rules.

A log holds, in order (the topic table and how to view it: ``docs/log.md``):

- the metadata record ``mjchain.run``: scenario text and sha256, seed, versions;
- per mode ``M`` that ran: ``/M/tick``, one ``mjchain.Tick`` message per control tick holding
  all of that tick's channels, nested by group (Foxglove plots ``/M/tick.controller.rate``);
  ``/M/tf`` (``foxglove.FrameTransforms``: the robot and the reference) at about `VIEW_RATE`;
  ``/M/paths`` (``foxglove.SceneUpdate``: the reference path and the robot's trace so far) at
  `PATH_RATE`; then the metadata record ``mjchain.mode.M`` (status, end_time, info, …);
- the metadata record ``mjchain.summary`` (the run's ``summary.json``).

Messages are JSON written by orjson: a float is the shortest text that reads back to the same
double, so `read_run` gives back every series bit for bit. JSON has no NaN or infinity: a
non-finite value is written ``null`` and named in the tick's ``nonfinite`` object with its
value (``"nonfinite": {"controller.rate": "Infinity"}``), as the tick schema allows; ticks with
a non-finite pose publish no transform. ``log_time = publish_time`` = simulated time (ns),
``sequence`` = tick index. The file is written with mcap's public `Writer` (chunk and data
CRCs, profile `PROFILE`) in chunks of `CHUNK_SIZE`, so a file cut off mid-write loses at most
its last chunk: `read_run` and `iter_messages` read up to it.

Reading::

    run = read_run("results/runs/x/run.mcap")
    run.metadata, run.scenario_text, run.summary        # summary None if the file was cut off
    run.modes["sampled"].rate                           # a TimeSeries, as in the live run
    run.mode_info["sampled"]["status"]                  # per-mode status, end_time, info, …
    run.recompute_summary()                             # summary.json from the log alone
"""

from __future__ import annotations

import json
import math
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from . import __version__
from .errors import MjchainError, check_path
from .result import CHANNEL_UNITS, ModeResult, TimeSeries

__all__ = ["FORMAT", "LOG_NAME", "LogError", "LoggedRun", "RunLog", "iter_messages", "read_run"]

FORMAT = "mjchain-log/2"
PROFILE = "mjchain"  # the MCAP header's profile: JSON messages with jsonschema, simulated time
LOG_NAME = "run.mcap"
PART_SUFFIX = ".part"
CHUNK_SIZE = 1 << 18  # bytes (uncompressed) per chunk: a truncated file loses at most one
COMPRESSION = "lz4"  # chunk compression: "lz4", "zstd" (smaller files, slower) or "none"
VIEW_RATE = 30.0  # Hz (about): /M/tf, every round(control_rate / VIEW_RATE) ticks
PATH_RATE = 2.0  # Hz: /M/paths (each holds the whole trace so far), at most MAX_PATH_MESSAGES
PATH_POINT_PERIOD = 0.2  # s between path points, at most MAX_PATH_POINTS per line strip
MAX_PATH_MESSAGES = 600
MAX_PATH_POINTS = 500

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
# Metadata values are strings; these keys hold text as is, every other key holds JSON text.
_TEXT_KEYS = frozenset(
    {"format", "scenario_name", "scenario_sha256", "scenario_text", "mode", "status", "message"}
)


class LogError(MjchainError):
    """A log cannot be read (missing, not MCAP, or not an mjchain log) or written."""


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


# --------------------------------------------------------------------------- writing


def tick_layout(channels) -> list[tuple[str, tuple[str, ...]]]:
    """The groups of a mode's tick messages: ``(group, its channels)``, in series order."""
    layout: dict[str, list[str]] = {}
    for c in channels:
        if c != "t":
            layout.setdefault(GROUP_OF.get(c, "other"), []).append(c)
    return [(g, tuple(cs)) for g, cs in layout.items()]


def _nonfinite(series: TimeSeries, layout) -> dict[int, dict[str, str]]:
    """tick -> {"group.channel": "NaN" | "Infinity" | "-Infinity"} for the non-finite values."""
    out: dict[int, dict[str, str]] = {}
    for g, fields in layout:
        for c in fields:
            a = series[c]
            if a.dtype.kind == "f":
                for i in np.flatnonzero(~np.isfinite(a)).tolist():
                    v = a[i]
                    text = "NaN" if v != v else "Infinity" if v > 0 else "-Infinity"
                    out.setdefault(i, {})[f"{g}.{c}"] = text
    return out


def tick_messages(series: TimeSeries) -> list[bytes]:
    """The ``/M/tick`` messages of a series, one per tick (`tick_schema`)."""
    layout = tick_layout(series)
    bad = _nonfinite(series, layout)
    groups = [
        (g, cs, list(zip(*(series[c].tolist() for c in cs), strict=True))) for g, cs in layout
    ]
    dumps, out = orjson.dumps, []
    for i, t in enumerate(series["t"].tolist()):
        msg = {"t": t}
        for g, cs, rows in groups:
            msg[g] = dict(zip(cs, rows[i], strict=False))  # (rows are of cs)
        if i in bad:
            msg["nonfinite"] = bad[i]
        out.append(dumps(msg))
    return out


def _stamp(ns: int) -> dict[str, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _transform(stamp: dict, child: str, x: float, y: float, theta: float) -> dict:
    return {
        "timestamp": stamp,
        "parent_frame_id": "world",
        "child_frame_id": child,
        "translation": {"x": x, "y": y, "z": 0.0},
        "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)},
    }


def _line(ident: str, stamp: dict, points: list[dict], rgb: tuple, thickness: float) -> dict:
    """A ``foxglove.SceneEntity`` holding one line strip in frame ``world``."""
    r, g, b = rgb
    pose = {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}
    line = {
        "type": 0,  # LINE_STRIP
        "pose": pose,
        "thickness": thickness,
        "scale_invariant": False,
        "points": points,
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


def _points(x: np.ndarray, y: np.ndarray) -> list[dict]:
    """Line-strip points (mm: for display), the non-finite ones left out."""
    keep = np.isfinite(x) & np.isfinite(y)
    xs, ys = np.round(x[keep], 3).tolist(), np.round(y[keep], 3).tolist()
    return [{"x": a, "y": b, "z": 0.0} for a, b in zip(xs, ys, strict=True)]


class RunLog:
    """Writes one run's MCAP log at ``path`` (named ``path + ".part"`` until finalized).

    Args:
        path: the final name (``DIR/run.mcap``).
        scenario: the scenario that runs (its text, hash, name and seed are recorded).
        versions: `mjchain.runner.versions()`.
        modes: the modes requested (recorded).
        chunk_size: bytes per chunk (uncompressed).
        compression: "lz4", "zstd" or "none" (default `COMPRESSION`).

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
        chunk_size: int = CHUNK_SIZE,
        compression: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + PART_SUFFIX)
        self.scenario = scenario
        self._done = False
        try:
            self._file = open(self.part, "wb")
        except OSError as exc:
            raise LogError(f"{self.part}: cannot be written: {exc.strerror}") from None
        try:
            w = self._writer = Writer(
                self._file,
                chunk_size=chunk_size,
                compression=CompressionType[(compression or COMPRESSION).upper()],
                enable_data_crcs=True,
            )
            w.start(profile=PROFILE, library=f"mjchain/{__version__}; {LIBRARY_IDENTIFIER}")
            self._tick = w.register_schema(
                "mjchain.Tick", "jsonschema", orjson.dumps(tick_schema())
            )
            self._tf, self._scene = (
                w.register_schema(f"foxglove.{n}", "jsonschema", foxglove_schema(f"foxglove.{n}"))
                for n in ("FrameTransforms", "SceneUpdate")
            )
            spec = scenario.spec
            self._meta(
                "mjchain.run",
                format=FORMAT,
                scenario_name=scenario.name,
                scenario_file=str(scenario.path) if scenario.path is not None else None,
                scenario_sha256=scenario.sha256,
                scenario_text=scenario.text,
                seed=spec.seed,
                duration=spec.duration,
                control_rate=spec.control_rate,
                modes=list(modes),
                versions=versions,
            )
        except BaseException:
            self._file.close()
            raise

    def _meta(self, name: str, **values: Any) -> None:
        text = {k: v if k in _TEXT_KEYS else json.dumps(v) for k, v in values.items()}
        self._writer.add_metadata(name, text)

    def add_mode(self, result: ModeResult) -> None:
        """Log one finished mode: every tick of its series, its views and its outcome record."""
        m, series, w = result.mode, result.series, self._writer
        names = list(series)
        meta = {"mode": m, "channels": json.dumps(names)}
        tick = w.register_channel(f"/{m}/tick", "json", self._tick, metadata=meta)
        messages = tick_messages(series)
        lt = [round(t * 1e9) for t in series["t"].tolist()] if messages else []
        has_pose = messages and {"x", "y", "theta", "xr", "yr", "thetar"} <= set(names)
        views = self._views(m, series, lt) if has_pose else {}
        add = w.add_message
        for i, data in enumerate(messages):
            add(tick, lt[i], data, lt[i], i)
            for channel, view in views.get(i, ()):
                add(channel, lt[i], view, lt[i], i)
        dtypes = {c: str(series[c].dtype) for c in names}
        self._meta(
            f"mjchain.mode.{m}",
            mode=m,
            status=result.status,
            message=result.message,
            end_time=result.end_time,
            wall_time=result.wall_time,
            info=result.info,
            ticks=len(messages),
            channels=names,
            dtypes=dtypes,
        )

    def _views(self, m: str, s: TimeSeries, lt: list[int]) -> dict[int, list[tuple[int, bytes]]]:
        """tick -> the ``/M/tf`` and ``/M/paths`` messages published with it."""
        w, n, rate = self._writer, s.n, self.scenario.spec.control_rate
        tf = w.register_channel(f"/{m}/tf", "json", self._tf, metadata={"mode": m})
        paths = w.register_channel(f"/{m}/paths", "json", self._scene, metadata={"mode": m})
        out: dict[int, list[tuple[int, bytes]]] = {}
        # /M/tf at about VIEW_RATE: the robot and the reference (finite poses only)
        pose = np.column_stack([s[c] for c in ("x", "y", "theta", "xr", "yr", "thetar")])
        finite, rows = np.isfinite(pose).all(axis=1).tolist(), pose.tolist()
        for i in sorted({*range(0, n, max(1, round(rate / VIEW_RATE))), n - 1}):
            if finite[i]:
                x, y, th, xr, yr, thr = rows[i]
                stamp = _stamp(lt[i])
                robot = _transform(stamp, f"{m}/base_link", x, y, th)
                ref = _transform(stamp, f"{m}/reference", xr, yr, thr)
                out.setdefault(i, []).append((tf, orjson.dumps({"transforms": [robot, ref]})))
        # /M/paths at PATH_RATE: the reference over the planned horizon, the trace up to now
        sc = self.scenario
        every = max(1, round(rate * max(1.0 / PATH_RATE, sc.spec.duration / MAX_PATH_MESSAGES)))
        stride = max(1, round(rate * max(PATH_POINT_PERIOD, sc.spec.duration / MAX_PATH_POINTS)))
        planned = np.arange(0, sc.n_ticks + 1, stride) * sc.dt
        ref = sc.reference.at(planned)
        reference = _points(*(np.broadcast_to(a, planned.shape) for a in (ref.x, ref.y)))
        xs, ys = s.x[::stride], s.y[::stride]
        trace = _points(xs, ys)
        upto = np.cumsum(np.isfinite(xs) & np.isfinite(ys)).tolist()  # points kept so far
        color = MODE_COLORS.get(m, (0.6, 0.6, 0.6))
        for i in sorted({*range(0, n, every), n - 1}):
            stamp = _stamp(lt[i])
            here = _points(s.x[i : i + 1], s.y[i : i + 1]) if i % stride else []
            entities = [
                _line("reference", stamp, reference, REFERENCE_COLOR, 0.02),
                _line("trace", stamp, trace[: upto[i // stride]] + here, color, 0.03),
            ]
            scene = orjson.dumps({"deletions": [], "entities": entities})
            out.setdefault(i, []).append((paths, scene))
        return out

    def finish(self, summary: dict[str, Any] | None = None) -> Path:
        """Write ``summary`` (if given), finalize the file and rename it to ``path``."""
        if self._done:
            return self.path
        self._done = True
        try:
            if summary is not None:
                self._meta("mjchain.summary", summary=summary)
            self._writer.finish()
        finally:
            self._file.close()
        os.replace(self.part, self.path)
        return self.path

    def close(self) -> None:
        """Finalize without a summary (after an error); does nothing once finished."""
        if not self._done:
            self.finish(None)


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class LogMessage:
    """One message read back: ``topic``, ``log_time`` (ns), raw JSON ``data``."""

    topic: str
    log_time: int
    data: bytes


@dataclass(frozen=True)
class _Truncated:
    reason: str


def _records(path: Path) -> Iterator[Any]:
    """The file's records in order, chunks opened (CRC-checked); a `_Truncated` at a cut."""
    try:
        f = open(path, "rb")
    except FileNotFoundError:
        raise LogError(f"{path}: no such file") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot be read: {exc.strerror}") from None
    with f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise LogError(f"{path}: not an MCAP file")
        f.seek(0)
        try:
            for rec in StreamReader(f, emit_chunks=True, record_size_limit=1 << 31).records:
                if isinstance(rec, Chunk):
                    yield from breakup_chunk(rec, validate_crc=True)
                else:
                    yield rec
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            yield _Truncated(f"{type(exc).__name__}: {exc}".rstrip(": "))
        except Exception as exc:  # a decompression error in a chunk cut short
            yield _Truncated(f"{type(exc).__name__}: {exc}")


def iter_messages(path: Path | str) -> Iterator[LogMessage]:
    """Every message in file order, up to the last complete chunk of a truncated file."""
    topics: dict[int, str] = {}
    for rec in _records(Path(path)):
        if isinstance(rec, Channel):
            topics[rec.id] = rec.topic
        elif isinstance(rec, Message):
            yield LogMessage(topics.get(rec.channel_id, ""), rec.log_time, rec.data)


def _decode_meta(values: dict[str, str]) -> dict[str, Any]:
    return {k: v if k in _TEXT_KEYS else json.loads(v) for k, v in values.items()}


def _series(channels: list[str], dtypes: dict[str, str], ticks: list[dict]) -> TimeSeries:
    """The series of a mode from its decoded tick messages (`tick_messages` inverted)."""
    data = {"t": np.array([m["t"] for m in ticks], dtype=float)}
    for g, cs in tick_layout(channels):
        for c in cs:
            dtype = dtypes.get(c) or ("bool" if c == "saturated" else "float64")
            data[c] = np.array([m[g][c] for m in ticks], dtype=dtype)  # null -> nan
    for i, m in enumerate(ticks):
        for where, text in m.get("nonfinite", {}).items():
            data[where.split(".", 1)[1]][i] = float(text)
    return TimeSeries({c: data[c] for c in channels})


@dataclass
class LoggedRun:
    """A run read back from its log.

    Attributes:
        path: the file.
        metadata: the ``mjchain.run`` record (scenario_text, scenario_sha256, seed, versions, …).
        summary: the summary stored in the log (None if the file was cut off before it).
        modes: mode → `TimeSeries`, the same channels (names, order, dtypes, values) as live.
        mode_info: mode → its ``mjchain.mode.M`` record (status, end_time, message, info,
            wall_time, ticks, channels, dtypes); missing for a mode cut off mid-write.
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
        from .yamlsafe import ScenarioError

        try:
            return Scenario.from_text(self.scenario_text, self.metadata.get("scenario_file"))
        except ScenarioError as exc:  # a log of another program, or an edited one
            raise scenario_error(self.path, exc) from None

    def results(self) -> dict[str, ModeResult]:
        """`ModeResult`s of the modes, rebuilt from the logged series and per-mode records."""
        out = {}
        for m, series in self.modes.items():
            info = self.mode_info.get(m) or {
                "status": "interrupted",
                "end_time": float(series.t[-1]) if series.n else 0.0,
                "message": "log cut off before this mode's record",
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
        """The summary, recomputed from the log alone (`mjchain.summary.build_summary`)."""
        from .summary import build_summary

        summary = build_summary(self.scenario(), self.results())
        if "versions" in self.metadata:
            summary["versions"] = self.metadata["versions"]
        return summary


def scenario_error(path: Path, exc: Exception) -> LogError:
    """A log's scenario that does not load (a log of another program, or an edited one): one
    line naming the log, the first problem and how many there are."""
    lines = str(exc).splitlines() or [""]
    more = f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""
    return LogError(f"{path}: its scenario does not load: {lines[-1]}{more}")


def _mode_record(info: dict[str, Any]) -> dict[str, Any]:
    """A ``mjchain.mode.M`` record as read, checked for what the readers take from it."""
    if not isinstance(info.get("status"), str):
        raise ValueError(f"expected a status, got {info.get('status')!r:.60}")
    for key in ("end_time", "wall_time"):
        v = info.get(key, 0.0) if key == "wall_time" else info.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValueError(f"expected {key} a number of seconds, got {v!r:.60}")
    n = info.get("ticks")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 0):
        raise ValueError(f"expected ticks a count, got {n!r:.60}")
    if not isinstance(info.get("info", {}), dict) or not isinstance(info.get("dtypes", {}), dict):
        raise ValueError("expected info and dtypes, JSON objects")
    return info


def read_run(path: Path | str) -> LoggedRun:
    """Read a run's log; tolerates a file cut off mid-write (``complete`` is then False)."""
    path = check_path("path", path)
    channels: dict[int, Channel] = {}
    ticks: dict[int, list[bytes]] = {}
    metadata: dict[str, dict[str, str]] = {}
    complete, error = False, ""
    for rec in _records(path):
        if isinstance(rec, Message):
            if rec.channel_id in ticks:
                ticks[rec.channel_id].append(rec.data)
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
            if rec.topic.endswith("/tick") and "channels" in rec.metadata:
                ticks.setdefault(rec.id, [])  # (channels are repeated in the summary)
        elif isinstance(rec, Metadata):
            metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Footer):
            complete = True
        elif isinstance(rec, _Truncated):
            error = rec.reason
    if "mjchain.run" not in metadata:
        raise LogError(
            f"{path}: not an mjchain run log (no mjchain.run metadata)"
            + (f"; reading stopped: {error}" if error else "")
        )
    where = "mjchain.run"
    try:  # a log of another program with mjchain's names: what is not as written is an error
        metadata_run = _decode_meta(metadata["mjchain.run"])
        if metadata_run.get("format") != FORMAT:
            raise LogError(
                f"{path}: log format {metadata_run.get('format')!r}, expected {FORMAT!r} (written "
                "by another version of mjchain: run the scenario again)"
            )
        if not isinstance(metadata_run.get("scenario_text"), str):
            raise ValueError("expected scenario_text, the scenario's text, got none")
        mode_info = {}
        for name, v in metadata.items():
            if name.startswith("mjchain.mode."):
                where = name
                mode_info[name.removeprefix("mjchain.mode.")] = _mode_record(_decode_meta(v))
        modes: dict[str, TimeSeries] = {}
        for cid, datas in ticks.items():
            where = f"{channels[cid].topic} (channel {cid})"
            m = channels[cid].metadata["mode"]
            names = json.loads(channels[cid].metadata["channels"])
            if not isinstance(names, list) or not all(isinstance(c, str) for c in names):
                raise ValueError(f"expected channels, a list of names, got {names!r:.60}")
            decoded = orjson.loads(b"[" + b",".join(datas) + b"]")
            modes[m] = _series(names, mode_info.get(m, {}).get("dtypes", {}), decoded)
            n = mode_info.get(m, {}).get("ticks")
            if n is not None and n != modes[m].n:
                raise ValueError(f"its record says {n} ticks, the log holds {modes[m].n}")
        summary = None
        if "mjchain.summary" in metadata:
            where = "mjchain.summary"
            summary = json.loads(metadata["mjchain.summary"]["summary"])
            if not isinstance(summary, dict):
                raise ValueError(f"expected a summary (a JSON object), got {summary!r:.60}")
    except LogError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        what = f"{exc.args[0]!r} missing" if isinstance(exc, KeyError) else str(exc)
        raise LogError(
            f"{path}: not a run log mjchain can read: {where}: {what.splitlines()[0][:200]}"
        ) from None
    return LoggedRun(
        path,
        metadata_run,
        summary,
        modes,
        mode_info,
        complete and not error,
        error,
    )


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
    numbers = all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in (expected, actual)
    )
    nan = numbers and expected != expected and actual != actual
    if nan or (expected == actual and (numbers or type(expected) is type(actual))):
        return []
    return [f"{where}: {json.dumps(expected)} != {json.dumps(actual)}"]
