"""Watch a run in Foxglove as it runs, and replay a logged one: foxglove-sdk's WebSocket server.

`LiveView` serves a run's topics (the channels and schemas of its MCAP log, `mjchain.topics`)
while its modes run: each recorded block of ticks is published tick by tick, stamped with its
simulated time (``broadcast_time``) and paced to ``speed`` × real time (0: as fast as the run
goes). `serve` replays a logged run (``run.mcap``) with Foxglove's playback control: play,
pause, seek and speed over the file's time range. Both listen on loopback unless told
otherwise; watch with Foxglove → *Open connection* → ``ws://localhost:8765`` (``docs/log.md``).

The view is a second sink of the same messages: the log is still written from each mode's
result when it ends (`mjchain.log.RunLog`), so a client that connects, lags or leaves changes
nothing in the run or its log.
"""

from __future__ import annotations

import math
import threading
import time
from bisect import bisect_left
from dataclasses import dataclass, replace
from pathlib import Path

import foxglove
import numpy as np
from foxglove.websocket import (
    Capability,
    PlaybackCommand,
    PlaybackControlRequest,
    PlaybackState,
    PlaybackStatus,
    ServerListener,
)

from .errors import MSG_ARGUMENT, ArgumentError, MjchainError
from .log import open_channels
from .result import ModeResult, channel_dtype
from .topics import ModeTopics

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "Live", "LiveError", "LiveView", "serve"]

DEFAULT_HOST = "127.0.0.1"  # loopback: nothing leaves the machine unless --host says so
DEFAULT_PORT = 8765  # Foxglove's default for a WebSocket connection
MSG_SERVE = "{where}: cannot serve on {host}:{port}: {reason}"
_BACKLOG = 1 << 14  # messages buffered per client (a slow client loses the oldest)


class LiveError(MjchainError):
    """A live view or a replay cannot start (the port is taken, the host is unknown)."""


@dataclass(frozen=True)
class Live:
    """Where and how fast a run is shown live.

    Attributes:
        host: the address to listen on (``127.0.0.1``: this machine only).
        port: the TCP port (0: any free one; `LiveView.port` says which).
        speed: simulated seconds per real second (1: real time; 0: as fast as it runs).
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    speed: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host:
            raise ArgumentError(
                MSG_ARGUMENT.format(name="live.host", expected="a host name", got=repr(self.host))
            )
        port = self.port
        if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
            raise ArgumentError(
                MSG_ARGUMENT.format(name="live.port", expected="a port 0 … 65535", got=repr(port))
            )
        speed = self.speed
        number = isinstance(speed, int | float) and not isinstance(speed, bool)
        if not number or not math.isfinite(speed) or speed < 0:
            raise ArgumentError(
                MSG_ARGUMENT.format(
                    name="live.speed", expected="a finite number ≥ 0", got=repr(speed)
                )
            )

    @classmethod
    def of(cls, value: Live | bool | None) -> Live | None:
        """The `Live` an API argument asks for: True → the defaults, False or None → none."""
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        if isinstance(value, cls):
            return value
        raise ArgumentError(
            MSG_ARGUMENT.format(
                name="live", expected="a bool or a mjchain.live.Live", got=repr(value)
            )
        )


def start_server(where: str, host: str, port: int, context, **options):
    """foxglove-sdk's server on ``host:port`` for ``context``, or a `LiveError`."""
    try:
        return foxglove.start_server(
            name="mjchain",
            host=host,
            port=port,
            context=context,
            supported_encodings=["json"],
            message_backlog_size=_BACKLOG,
            **options,
        )
    except OverflowError:  # a port beyond 16 bits (`Live` and the CLI refuse one before)
        message = MSG_SERVE.format(where=where, host=host, port=port, reason="no such port")
        raise LiveError(message) from None
    except RuntimeError as exc:
        reason = str(exc).removeprefix("FoxgloveError: ").removeprefix("Failed to bind port: ")
        reason = reason.split(" (os error")[0].lower()
        message = MSG_SERVE.format(where=where, host=host, port=port, reason=reason)
        raise LiveError(message) from None


class LiveView:
    """A run's topics served live while its modes run.

    Started before any work (a port in use is a `LiveError` at once). The runner hands it each
    block a mode records (``block``) and each mode's result when the mode ends (``end_mode``:
    the ticks not shown yet, e.g. the whole of the ideal mode, and the mode's last views);
    ``close()`` stops the server. A block is shown tick by tick at ``speed`` × real time, so
    the run waits for its view; a signal (Ctrl-C) during the wait stops the run as it would
    stop a mode.
    """

    def __init__(self, scenario, live: Live) -> None:
        self.scenario = scenario
        self.live = live
        self.context = foxglove.Context()  # the view's own: the log writes through another
        self.server = start_server(
            "--live", live.host, live.port, self.context, capabilities=[Capability.Time]
        )
        self.port = self.server.port
        self._mode: str | None = None
        self._topics: ModeTopics | None = None
        self._channels: dict = {}
        self._held: dict[str, np.ndarray] | None = None  # the last tick, shown with the next
        self._clock: tuple[float, int] | None = None  # (wall s, log time ns) of the pace
        self._modes = 0
        self._spent = 0.0  # wall s this mode's blocks took to show (while the mode ran)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the server (clients see the connection close); idempotent."""
        for channel in self._channels.values():
            channel.close()
        self._channels = {}
        self.server.stop()

    def _start_mode(self, mode: str, channels) -> None:
        for channel in self._channels.values():
            channel.close()
        if self._modes:
            self.server.clear_session()  # simulated time starts again at 0
        self._modes += 1
        self._mode = mode
        self._topics = ModeTopics(self.scenario, mode, channels)
        self._channels = open_channels(self.context, self._topics)
        self._held, self._clock, self._spent = None, None, 0.0

    def block(self, mode: str, channels: tuple[str, ...], table: np.ndarray) -> None:
        """Show a recorded block (a float table, one row per tick, columns ``channels``)."""
        start = time.perf_counter()  # the modes' wall clock
        try:
            self._block(mode, channels, table)
        finally:
            self._spent += time.perf_counter() - start

    def unshown(self, result: ModeResult) -> ModeResult:
        """``result`` with the wall time its blocks took to show (`block`, called while the
        mode ran) taken out: a mode's recorded ``wall_time`` is its own, as without a view,
        for every mode (the ideal mode, shown after it is solved, spent none)."""
        if result.mode != self._mode or self._spent == 0.0:
            return result
        return replace(result, wall_time=max(result.wall_time - self._spent, 0.0))

    def _block(self, mode: str, channels: tuple[str, ...], table: np.ndarray) -> None:
        if mode != self._mode:
            self._start_mode(mode, channels)
        if len(table) == 0:
            return
        data = {c: table[:, i].astype(channel_dtype(c)) for i, c in enumerate(channels)}
        if self._held is not None:
            data = {c: np.concatenate([self._held[c], data[c]]) for c in data}
        self._held = {c: v[-1:] for c, v in data.items()}
        self._show({c: v[:-1] for c, v in data.items()}, last=False)

    def end_mode(self, result: ModeResult) -> None:
        """Show what of ``result`` was not shown yet, and the mode's last views."""
        series = result.series
        if result.mode != self._mode:
            self._start_mode(result.mode, list(series))
        assert self._topics is not None
        shown = self._topics.n
        if series.n > shown:
            self._show({c: series[c][shown:] for c in series}, last=True)
        self._held = None

    def _show(self, block: dict[str, np.ndarray], last: bool) -> None:
        assert self._topics is not None
        logs = {key: channel.log for key, channel in self._channels.items()}
        speed, server = self.live.speed, self.server
        for key, log_time, data in self._topics.encode(block, last):
            if key == "tick":
                if speed > 0:
                    self._wait(log_time, speed)
                server.broadcast_time(log_time)
            logs[key](data, log_time=log_time)

    def _wait(self, log_time: int, speed: float) -> None:
        """Sleep until ``log_time`` is due at ``speed`` × real time (a late tick goes at once,
        and the pace restarts from it)."""
        now = time.monotonic()
        if self._clock is None:
            self._clock = (now, log_time)
            return
        wall0, t0 = self._clock
        due = wall0 + (log_time - t0) * 1e-9 / speed
        if due > now:
            time.sleep(due - now)
        elif now - due > 0.1:
            self._clock = (now, log_time)


# --------------------------------------------------------------------------- replay


class _Player(ServerListener):
    """A logged run's messages, played at a speed from a position; Foxglove's playback bar
    drives it (``on_playback_control_request``, from the server's thread)."""

    def __init__(self, times: list[int], messages: list[tuple[object, int, bytes]]) -> None:
        self.times, self.messages = times, messages
        self.start, self.end = times[0], times[-1]
        self.lock = threading.Lock()
        self.status = PlaybackStatus.Paused
        self.speed = 1.0
        self.position = self.start  # log time (ns) of the playhead
        self.next = 0  # the next message to publish
        self._wall: float | None = None  # wall time the playhead was at ``position``

    def on_playback_control_request(self, request: PlaybackControlRequest) -> PlaybackState:
        with self.lock:
            self._advance()
            did_seek = request.seek_time is not None
            if did_seek:
                self.position = min(max(request.seek_time, self.start), self.end)
                self.next = bisect_left(self.times, self.position)
                if self.status == PlaybackStatus.Ended:
                    self.status = PlaybackStatus.Paused
            speed = request.playback_speed
            if math.isfinite(speed) and speed > 0:
                self.speed = speed
            if request.playback_command == PlaybackCommand.Play:
                if self.status != PlaybackStatus.Ended:
                    self.status = PlaybackStatus.Playing
            elif self.status == PlaybackStatus.Playing:
                self.status = PlaybackStatus.Paused
            self._wall = time.monotonic() if self.status == PlaybackStatus.Playing else None
            return self.state(did_seek, request.request_id)

    def state(self, did_seek: bool = False, request_id: str | None = None) -> PlaybackState:
        return PlaybackState(
            status=self.status,
            current_time=self.position,
            playback_speed=self.speed,
            did_seek=did_seek,
            request_id=request_id,
        )

    def _advance(self) -> None:
        """Move the playhead to now (when playing)."""
        if self.status == PlaybackStatus.Playing and self._wall is not None:
            now = time.monotonic()
            ahead = round((now - self._wall) * self.speed * 1e9)
            self.position, self._wall = min(self.position + ahead, self.end), now

    def step(self, server) -> float:
        """Publish what is due; returns how long to sleep (s) before the next step. What is due
        is gathered under the lock and published after it is released (the server's thread
        takes the lock for a playback request)."""
        with self.lock:
            if self.status != PlaybackStatus.Playing:
                return 0.02
            self._advance()
            first = self.next
            while self.next < len(self.times) and self.times[self.next] <= self.position:
                self.next += 1
            due, position = self.messages[first : self.next], self.position
            ended = None
            if self.next >= len(self.times):
                self.status, self._wall = PlaybackStatus.Ended, None
                ended = self.state()
                wait = 0.02
            else:
                wait = min(max((self.times[self.next] - position) * 1e-9 / self.speed, 0.0), 0.05)
        for channel, log_time, data in due:
            channel.log(data, log_time=log_time)
        server.broadcast_time(position)
        if ended is not None:
            server.broadcast_playback_state(ended)
        return wait


def _load(path: Path, context) -> tuple[list[int], list[tuple[object, int, bytes]]]:
    """A log's messages in log-time order (file order among equal times), on channels of
    ``context`` named as in the file (topic, schema, encoding, metadata); a file cut off
    mid-write is read up to its last complete chunk. One pass over the file
    (`mjchain.log.iter_records`); its ``mjchain.run`` record must say it is an mjchain run log
    (`mjchain.log.check_run_record`)."""
    from mcap.records import Channel, Message, Metadata, Schema

    from .log import check_run_record, iter_records

    schemas: dict[int, Schema] = {}
    channels: dict[int, foxglove.Channel] = {}
    out: list[tuple[int, int, object, bytes]] = []
    run_record: dict[str, str] | None = None
    for rec in iter_records(path):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel) and rec.id not in channels:
            schema = schemas.get(rec.schema_id)
            channels[rec.id] = foxglove.Channel(
                rec.topic,
                schema=foxglove.Schema(name=schema.name, encoding=schema.encoding, data=schema.data)
                if schema is not None
                else None,
                message_encoding=rec.message_encoding,
                context=context,
                metadata=dict(rec.metadata),
            )
        elif isinstance(rec, Message) and rec.channel_id in channels:
            out.append((rec.log_time, len(out), channels[rec.channel_id], rec.data))
        elif isinstance(rec, Metadata) and rec.name == "mjchain.run" and run_record is None:
            run_record = dict(rec.metadata)
    check_run_record(path, run_record)
    out.sort(key=lambda m: (m[0], m[1]))
    return [m[0] for m in out], [(m[2], m[0], m[3]) for m in out]


def serve(
    path: Path | str, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, ready=None
) -> None:
    """Replay the logged run ``path`` (a ``run.mcap``) to Foxglove until interrupted.

    The server offers playback control over the file's time range (``playback_time_range``):
    it starts paused at the first message; play, pause, seek and speed come from the client.
    ``ready(port)`` is called once the server listens. Returns on `KeyboardInterrupt`.

    Raises:
        LogError: the file is not an mjchain run log, or holds no message.
        LiveError: the server cannot listen on ``host:port``.
    """
    from .log import LogError

    path = Path(path)
    context = foxglove.Context()
    times, messages = _load(path, context)
    if not times:
        raise LogError(f"{path}: the log holds no message to replay")
    player = _Player(times, messages)
    server = start_server(
        "serve",
        host,
        port,
        context,
        capabilities=[Capability.PlaybackControl, Capability.Time],
        playback_time_range=(player.start, player.end),
        server_listener=player,
    )
    try:
        if ready is not None:
            ready(server.port)
        while True:
            time.sleep(player.step(server))
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
