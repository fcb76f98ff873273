"""MCAP run logs: one ``run.mcap`` per run folder, viewable in Foxglove, read back exactly.

The log format is its topics (`mjchain.topics`: schemas, and how ticks become messages), the
writer `RunLog` and the reader `read_run`, which share the tick layout and the non-finite
encoding.

A log holds, in order (the topic table and how to view it: ``docs/log.md``):

- the metadata record ``mjchain.run``: scenario text and sha256, seed, versions;
- per mode ``M`` that ran: ``/M/tick``, one ``mjchain.Tick`` message per control tick holding
  all of that tick's channels, nested by group (Foxglove plots ``/M/tick.controller.rate``);
  ``/M/tf`` (``foxglove.FrameTransforms``: the robot and the reference) at about `VIEW_RATE`;
  ``/M/paths`` (``foxglove.SceneUpdate``: the reference path and the robot's trace so far) at
  `PATH_RATE`; then the metadata record ``mjchain.mode.M`` (status, end_time, info, …);
- the metadata record ``mjchain.summary`` (the run's ``summary.json``).

Messages are JSON written by orjson: a float is the shortest text that reads back to the same
double, so `read_run` gives back every series bit for bit; a non-finite value is written
``null`` and named in the tick's ``nonfinite`` object. ``log_time = publish_time`` = simulated
time (ns); ``sequence`` counts a channel's messages from 1 (on ``/M/tick``: the tick index + 1).
The file is written by foxglove-sdk's MCAP writer (Rust; `foxglove.open_mcap` on a context of
the log's own, each topic a `foxglove.Channel`), with chunk and data-section CRCs, profile
`PROFILE`, in chunks of `CHUNK_SIZE`, so a file cut off mid-write loses at most its last
chunk: `read_run` and `iter_messages` read up to it (with the `mcap` package's reader).

Reading::

    run = read_run("results/runs/x/run.mcap")
    run.metadata, run.scenario_text, run.summary        # summary None if the file was cut off
    run.modes["sampled"].rate                           # a TimeSeries, as in the live run
    run.mode_info["sampled"]["status"]                  # per-mode status, end_time, info, …
    run.recompute_summary()                             # summary.json from the log alone
"""

from __future__ import annotations

import errno
import json
import logging
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
import orjson
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

from .errors import MjchainError, check_path
from .result import ModeResult, TimeSeries
from .topics import (  # noqa: F401 - the log's layout, named here as before
    GROUP_OF,
    GROUPS,
    MAX_PATH_MESSAGES,
    MAX_PATH_POINTS,
    MODE_COLORS,
    NONFINITE,
    PATH_POINT_PERIOD,
    PATH_RATE,
    REQUIRED_GROUPS,
    SCHEMAS,
    VIEW_RATE,
    ModeTopics,
    channel_metadata,
    foxglove_schema,
    schema_data,
    tick_layout,
    tick_schema,
)

__all__ = [
    "FORMAT",
    "LOG_NAME",
    "READ_FORMATS",
    "LogError",
    "LoggedRun",
    "RunLog",
    "check_run_record",
    "iter_messages",
    "iter_records",
    "read_run",
]

FORMAT = "mjchain-log/3"  # 3: ``sequence`` counts from 1, ``library`` foxglove-sdk (docs/log.md)
READ_FORMATS = ("mjchain-log/2", FORMAT)  # the formats `read_run` reads (the same channels)
PROFILE = "mjchain"  # the MCAP header's profile: JSON messages with jsonschema, simulated time
LOG_NAME = "run.mcap"
PART_SUFFIX = ".part"
CHUNK_SIZE = 1 << 18  # bytes (uncompressed) per chunk: a truncated file loses at most one
COMPRESSION = "lz4"  # chunk compression: "lz4", "zstd" (smaller files, slower) or "none"
COMPRESSIONS = {"lz4": MCAPCompression.Lz4, "zstd": MCAPCompression.Zstd, "none": None}
# Metadata values are strings; these keys hold text as is, every other key holds JSON text.
_TEXT_KEYS = frozenset(
    {"format", "scenario_name", "scenario_sha256", "scenario_text", "mode", "status", "message"}
)


class LogError(MjchainError):
    """A log cannot be read (missing, not MCAP, or not an mjchain log) or written."""


# --------------------------------------------------------------------------- writing


def open_channels(context: foxglove.Context, topics: ModeTopics) -> dict[str, foxglove.Channel]:
    """A mode's topics as channels of ``context``: topic key → `foxglove.Channel` (the same
    names, schemas and metadata for the log and for a live view)."""
    meta = channel_metadata(topics.mode, topics.channels)
    return {
        key: foxglove.Channel(
            topic,
            schema=foxglove.Schema(
                name=SCHEMAS[key], encoding="jsonschema", data=schema_data(SCHEMAS[key])
            ),
            message_encoding="json",
            context=context,
            metadata=meta[key],
        )
        for key, topic in topics.topics().items()
    }


# foxglove-sdk forwards its own messages to Python's logging, under the package's name
# (`foxglove.set_log_level`): a write that failed (a full disk) is one warning per message
# logged after it, and the writer raises (RuntimeError) only at the next metadata record or at
# close. While a log is open those warnings are held below ERROR; the one `LogError` says why.
_SDK_LOGGER = logging.getLogger("foxglove")
_open_logs: list[int] = []  # the level before the first open log, while logs are open


def _hush_sdk() -> None:
    if not _open_logs:
        _open_logs.append(_SDK_LOGGER.level)
        _SDK_LOGGER.setLevel(max(_SDK_LOGGER.getEffectiveLevel(), logging.ERROR))
    else:
        _open_logs.append(_open_logs[0])


def _unhush_sdk() -> None:
    if _open_logs:
        level = _open_logs.pop()
        if not _open_logs:
            _SDK_LOGGER.setLevel(level)


def _why_not_written(part: Path, exc: RuntimeError, margin: int) -> str:
    """Why the writer failed: the disk is full (`os.statvfs`), the file reached the process's
    file-size limit (``RLIMIT_FSIZE``), or else the writer's own words. ``margin``: bytes the
    writer may have held back (a chunk)."""
    try:
        disk = os.statvfs(part.parent)
        if disk.f_bavail * disk.f_frsize < 2 * margin:
            return os.strerror(errno.ENOSPC)
    except OSError:
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY and part.stat().st_size + 2 * margin >= soft:
            return os.strerror(errno.EFBIG)
    except (ImportError, OSError):
        pass
    return str(exc).removeprefix("FoxgloveError: ")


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
        self._context = foxglove.Context()  # the log's own: no other sink sees its channels
        self._margin = chunk_size
        options = MCAPWriteOptions(
            compression=COMPRESSIONS[compression or COMPRESSION],
            profile=PROFILE,
            chunk_size=chunk_size,
            compression_threads=0,  # no thread of its own (zstd): the process may fork
        )
        _hush_sdk()
        try:
            self._writer = foxglove.open_mcap(
                self.part, allow_overwrite=True, context=self._context, writer_options=options
            )
        except OSError as exc:
            _unhush_sdk()
            raise LogError(f"{self.part}: cannot be written: {exc.strerror or exc}") from None
        try:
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
            self._close_writer()
            raise

    def _meta(self, name: str, **values: Any) -> None:
        text = {k: v if k in _TEXT_KEYS else json.dumps(v) for k, v in values.items()}
        try:
            self._writer.write_metadata(name, text)
        except RuntimeError as exc:  # a write failed (disk full): the writer says so here
            why = _why_not_written(self.part, exc, self._margin)
            raise LogError(f"{self.part}: cannot be written: {why}") from None

    def add_mode(self, result: ModeResult) -> None:
        """Log one finished mode: every tick of its series, its views and its outcome record."""
        m, series = result.mode, result.series
        names = list(series)
        topics = ModeTopics(self.scenario, m, names)
        channels = open_channels(self._context, topics)
        logs = {key: channel.log for key, channel in channels.items()}
        for key, log_time, data in topics.encode(series.data, last=True):
            logs[key](data, log_time=log_time)
        for channel in channels.values():
            channel.close()
        dtypes = {c: str(series[c].dtype) for c in names}
        self._meta(
            f"mjchain.mode.{m}",
            mode=m,
            status=result.status,
            message=result.message,
            end_time=result.end_time,
            wall_time=result.wall_time,
            info=result.info,
            ticks=topics.n,
            channels=names,
            dtypes=dtypes,
        )

    def _close_writer(self) -> None:
        try:
            self._writer.close()
        except RuntimeError as exc:
            why = _why_not_written(self.part, exc, self._margin)
            raise LogError(f"{self.part}: cannot be written: {why}") from None
        finally:
            _unhush_sdk()

    def finish(self, summary: dict[str, Any] | None = None) -> Path:
        """Write ``summary`` (if given), finalize the file and rename it to ``path``."""
        if self._done:
            return self.path
        self._done = True
        try:
            if summary is not None:
                self._meta("mjchain.summary", summary=summary)
        finally:
            self._close_writer()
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


def iter_records(path: Path | str) -> Iterator[Any]:
    """The file's MCAP records in file order (the `mcap` package's ``mcap.records`` types:
    ``Header``, ``Schema``, ``Channel``, ``Message``, ``Metadata``, …, ``Footer``), chunks opened
    and CRC-checked; a file cut off mid-write is read up to its last complete chunk."""
    for rec in _records(Path(path)):
        if not isinstance(rec, _Truncated):
            yield rec


def check_run_record(path: Path, values: dict[str, str] | None, error: str = "") -> dict[str, Any]:
    """The decoded ``mjchain.run`` record of the log ``path`` (its raw ``values``, None if the
    file holds none), or a `LogError`: no such record (``error``: why reading stopped), or a
    format this version does not read (`READ_FORMATS`)."""
    if values is None:
        raise LogError(
            f"{path}: not an mjchain run log (no mjchain.run metadata)"
            + (f"; reading stopped: {error}" if error else "")
        )
    record = _decode_meta(values)
    if record.get("format") not in READ_FORMATS:
        raise LogError(
            f"{path}: log format {record.get('format')!r}, expected {FORMAT!r} (written by "
            "another version of mjchain: run the scenario again)"
        )
    return record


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

    def scenario(self, allow_import=None):
        """The `Scenario`, rebuilt from the logged text (and the original file name), its
        controller not loaded unless mjchain's own; ``allow_import`` (None: not checked) as
        `mjchain.scenario.Scenario.from_text`'s."""
        from .scenario import Scenario

        return Scenario.from_text(
            self.scenario_text, self.metadata.get("scenario_file"), allow_import
        )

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

    def recompute_summary(self, scenario=None) -> dict[str, Any]:
        """The summary, recomputed from the log alone (`mjchain.summary.build_summary`;
        ``scenario``: the log's, `scenario`, if given)."""
        from .summary import build_summary

        summary = build_summary(scenario or self.scenario(), self.results())
        if "versions" in self.metadata:
            summary["versions"] = self.metadata["versions"]
        return summary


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
    metadata_run = check_run_record(path, metadata.get("mjchain.run"), error)
    mode_info = {
        name.removeprefix("mjchain.mode."): _decode_meta(v)
        for name, v in metadata.items()
        if name.startswith("mjchain.mode.")
    }
    modes: dict[str, TimeSeries] = {}
    for cid, datas in ticks.items():
        m, names = channels[cid].metadata["mode"], json.loads(channels[cid].metadata["channels"])
        decoded = orjson.loads(b"[" + b",".join(datas) + b"]")
        modes[m] = _series(names, mode_info.get(m, {}).get("dtypes", {}), decoded)
    for m, info in mode_info.items():  # a mode of no tick (stopped before it started) has no
        if m not in modes:  # channel in the file: its series is empty, named by its record
            modes[m] = _series(info.get("channels", []), info.get("dtypes", {}), [])
    order = [*mode_info, *(m for m in modes if m not in mode_info)]  # the order they ran
    modes = {m: modes[m] for m in order}
    summary = None
    if "mjchain.summary" in metadata:
        summary = json.loads(metadata["mjchain.summary"]["summary"])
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
