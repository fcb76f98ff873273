"""The live view (``mjchain run --live``) and the replay (``mjchain serve``), tested with a real
WebSocket client speaking Foxglove's protocol (subprotocol ``foxglove.sdk.v1``)."""

from __future__ import annotations

import json
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import variant

import mjchain
from mjchain.cli import main
from mjchain.errors import ArgumentError
from mjchain.live import Live, LiveError
from mjchain.log import LOG_NAME, iter_messages, read_run
from mjchain.runner import execute
from mjchain.topics import SCHEMAS, ModeTopics, schema_data

websockets_sync = pytest.importorskip("websockets.sync.client")
jsonschema = pytest.importorskip("jsonschema")

PROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 1, 2  # the server's binary opcodes


class Client:
    """A Foxglove WebSocket client: records what the server says, subscribes by topic."""

    def __init__(self, port: int) -> None:
        self._connect = websockets_sync.connect(
            f"ws://127.0.0.1:{port}", subprotocols=[PROTOCOL], open_timeout=20, max_size=None
        )
        self.ws = self._connect.__enter__()
        assert self.ws.subprotocol == PROTOCOL
        self.info: dict | None = None
        self.channels: dict[int, dict] = {}  # advertised, by id
        self.subscriptions: dict[int, dict] = {}  # subscription id -> channel
        self.messages: list[tuple[str, int, bytes, float]] = []  # topic, log time, data, wall
        self.times: list[int] = []
        self.other: list[bytes] = []  # other binary messages (playback states)
        self.closed = False

    def pump(self, until=lambda: False, timeout: float = 30.0) -> None:
        """Read until ``until()`` holds, the connection closes, or ``timeout`` s pass."""
        deadline = time.monotonic() + timeout
        while not until() and not self.closed and time.monotonic() < deadline:
            try:
                m = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:  # the server went away
                self.closed = True
                break
            self._handle(m)

    def _handle(self, m) -> None:
        if isinstance(m, str):
            d = json.loads(m)
            if d["op"] == "serverInfo":
                self.info = d
            elif d["op"] == "advertise":
                self.channels.update({c["id"]: c for c in d["channels"]})
            return
        if m[0] == MESSAGE_DATA:
            sub, log_time = struct.unpack_from("<IQ", m, 1)
            topic = self.subscriptions[sub]["topic"]
            self.messages.append((topic, log_time, bytes(m[13:]), time.monotonic()))
        elif m[0] == TIME:
            self.times.append(struct.unpack_from("<Q", m, 1)[0])
        else:
            self.other.append(bytes(m))

    def topic(self, name: str) -> dict:
        return next(c for c in self.channels.values() if c["topic"] == name)

    def subscribe(self, *topics: str) -> None:
        """Subscribe once the topics are advertised and the server publishes (a live view's
        first Time message comes after its mode's channels are all in place: a request that
        races a channel being added is refused, "unknown channel", by the server)."""
        self.pump(lambda: all(any(c["topic"] == t for c in self.channels.values()) for t in topics))
        if "playbackControl" not in self.info["capabilities"]:
            self.pump(lambda: bool(self.times))
        subs = []
        for t in topics:
            sid = len(self.subscriptions) + 1
            self.subscriptions[sid] = self.topic(t)
            subs.append({"id": sid, "channelId": self.topic(t)["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        return [(lt, data) for t, lt, data, _ in self.messages if t == topic]


def start(args: list[str], tmp_path: Path) -> tuple[subprocess.Popen, int]:
    """``python -m mjchain ARGS`` (with ``--port 0``) and the port it says it serves on."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjchain", *args, "--port", "0"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stderr.readline()
    assert "ws://127.0.0.1:" in line, (line, proc.communicate())
    return proc, int(line.split("ws://127.0.0.1:")[1].split()[0])


def scenario_file(tmp_path: Path, duration: float) -> Path:
    path = tmp_path / "live.yaml"
    path.write_text(variant("fig2-circle-kexp", duration=duration).text)
    return path


def validator(client: Client, topic: str):
    """The advertised schema of ``topic``: a jsonschema validator (it must be the log's)."""
    channel = client.topic(topic)
    assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
    key = topic.rsplit("/", 1)[1]
    assert channel["schemaName"] == SCHEMAS[key]
    assert channel["schema"].encode() == schema_data(SCHEMAS[key])
    return jsonschema.Draft202012Validator(json.loads(channel["schema"]))


# --------------------------------------------------------------------------- live


def test_a_live_run_streams_every_tick_with_its_schemas_and_its_log(tmp_path, monkeypatch):
    """Two clients; the second leaves mid-run without closing. The first gets every tick from
    its subscription on, in order, decoding by the advertised schemas, time advancing at the
    pace asked for; the run ends normally and its log holds the very messages streamed."""
    out = tmp_path / "run"
    scen = scenario_file(tmp_path, 4.0)
    proc, port = start(
        ["run", str(scen), "--mode", "sampled", "--live", "--speed", "1.5", "--out", str(out)],
        tmp_path,
    )
    try:
        first = Client(port)
        first.pump(lambda: first.info is not None)
        assert first.info["name"] == "mjchain" and "time" in first.info["capabilities"]
        first.subscribe("/sampled/tick", "/sampled/tf")
        first.pump(lambda: len(first.channels) == 3, timeout=5)
        assert {c["topic"] for c in first.channels.values()} == {
            "/sampled/tick",
            "/sampled/tf",
            "/sampled/paths",
        }
        assert first.topic("/sampled/tick")["metadata"]["mode"] == "sampled"
        second = Client(port)
        second.subscribe("/sampled/tick")
        second.pump(lambda: len(second.received("/sampled/tick")) >= 20)
        assert len(second.received("/sampled/tick")) >= 20
        second.ws.socket.close()  # gone, without a closing handshake
        first.pump(timeout=60)  # to the end of the run: the server closes
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert first.closed

    ticks = first.received("/sampled/tick")
    tick_schema, tf_schema = validator(first, "/sampled/tick"), validator(first, "/sampled/tf")
    decoded = [json.loads(d) for _, d in ticks]
    for d in decoded:
        tick_schema.validate(d)
    k0 = round(decoded[0]["t"] * 100)
    assert k0 < 300 and [round(d["t"] * 100) for d in decoded] == list(range(k0, 401))
    assert [lt for lt, _ in ticks] == [round(d["t"] * 1e9) for d in decoded]
    transforms = first.received("/sampled/tf")
    assert len(transforms) >= (400 - k0) // 3
    for _, d in transforms:
        tf_schema.validate(json.loads(d))
    assert first.times == sorted(first.times) and first.times[-1] == 4_000_000_000
    walls = [w for t, _, _, w in first.messages if t == "/sampled/tick"]
    simulated = (ticks[-1][0] - ticks[0][0]) * 1e-9
    assert walls[-1] - walls[0] >= simulated / 1.5 - 0.2  # paced: never faster than asked

    logged = {(m.topic, m.log_time): m.data for m in iter_messages(out / LOG_NAME)}
    for topic, log_time, data, _ in first.messages + second.messages:
        assert logged[(topic, log_time)] == data  # the log holds the very bytes streamed
    run = read_run(out / LOG_NAME)
    assert run.complete and run.modes["sampled"].n == 401
    # the recorded wall time is the mode's own: the 2.7 s of pacing (4 s at 1.5x) not in it
    assert run.mode_info["sampled"]["wall_time"] < 1.5 < simulated / 1.5
    monkeypatch.chdir(tmp_path)  # where the run was (the summary names the scenario from there)
    assert main(["verify", str(out)]) == 0


def test_a_port_in_use_is_one_line_and_exit_2_before_any_work(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        out = tmp_path / "run"
        scen = scenario_file(tmp_path, 1.0)
        args = ["run", str(scen), "--mode", "sampled", "--live", "--port", str(port)]
        assert main([*args, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert (
            err
            == f"mjchain: error: --live: cannot serve on 127.0.0.1:{port}: address already in use\n"
        )
        assert not out.exists() and list(tmp_path.iterdir()) == [scen]
        with pytest.raises(LiveError, match=f"127.0.0.1:{port}: address already in use"):
            mjchain.run(scen, modes="sampled", live=Live(port=port))


def test_live_options_are_checked(tmp_path, capsys):
    scen = scenario_file(tmp_path, 1.0)
    assert main(["run", str(scen), "--port", "9000"]) == 2
    assert capsys.readouterr().err == (
        "mjchain: error: --port: expected with --live, got it without\n"
    )
    assert main(["run", str(scen), "--live", "--speed", "-1"]) == 2
    assert "--speed: expected a finite number ≥ 0, got '-1'" in capsys.readouterr().err
    with pytest.raises(ArgumentError, match=r"live: expected a bool or a mjchain\.live\.Live"):
        mjchain.run(scen, live="yes")
    with pytest.raises(ArgumentError, match=r"live.port: expected a port 0 … 65535, got 70000"):
        Live(port=70000)
    with pytest.raises(ArgumentError, match=r"live.speed: expected a finite number ≥ 0"):
        Live(speed=float("inf"))


def test_the_api_runs_live_with_the_same_result(tmp_path):
    scenario = variant("fig2-circle-kexp", duration=1.0)
    live = mjchain.run(scenario, modes=["sampled", "ideal"], live=Live(port=0, speed=0))
    plain = mjchain.run(scenario, modes=["sampled", "ideal"])
    for m in ("sampled", "ideal"):
        for c in plain[m]:
            assert np.array_equal(live[m][c], plain[m][c]), (m, c)
        assert live.summary["modes"][m] == plain.summary["modes"][m] | {
            "wall_time": live.summary["modes"][m]["wall_time"]
        }
    walls = {m: live.summary["modes"][m]["wall_time"] for m in ("sampled", "ideal")}
    assert live.summary | {"modes": None} == plain.summary | {"modes": None}
    assert all(0.0 < w < 30.0 for w in walls.values()), walls


def test_sigint_ends_the_server_and_keeps_the_log_complete(tmp_path, monkeypatch):
    out = tmp_path / "run"
    scen = scenario_file(tmp_path, 60.0)
    proc, port = start(
        ["run", str(scen), "--mode", "sampled", "--live", "--out", str(out)], tmp_path
    )
    try:
        client = Client(port)
        client.subscribe("/sampled/tick")
        client.pump(lambda: len(client.received("/sampled/tick")) >= 50)
        assert len(client.received("/sampled/tick")) >= 50
        proc.send_signal(signal.SIGINT)
        client.pump(timeout=30)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert client.closed  # the server ended with the run
    run = read_run(out / LOG_NAME)
    assert run.complete and run.mode_info["sampled"]["status"] == "interrupted"
    last = client.received("/sampled/tick")[-1][0]
    assert run.modes["sampled"].n > round(last * 1e-7)  # every tick shown is in the log
    assert json.loads((out / "summary.json").read_text()) == run.summary
    monkeypatch.chdir(tmp_path)
    assert main(["verify", str(out)]) == 0


def test_sigint_while_the_ideal_mode_is_shown_stops_the_run_with_130(tmp_path, monkeypatch):
    """The ideal mode is solved, then shown at real time; a Ctrl-C while it is shown keeps its
    result, records the next mode stopped before it started, and exits 130."""
    out = tmp_path / "run"
    scen = scenario_file(tmp_path, 60.0)
    args = ["run", str(scen), "--mode", "ideal", "--mode", "sampled", "--live", "--out", str(out)]
    proc, port = start(args, tmp_path)
    try:
        client = Client(port)
        client.subscribe("/ideal/tick")
        client.pump(lambda: len(client.received("/ideal/tick")) >= 50)
        assert len(client.received("/ideal/tick")) >= 50
        proc.send_signal(signal.SIGINT)
        client.pump(timeout=30)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["modes"]["ideal"]["status"] == "ok"
    assert summary["modes"]["ideal"]["end_time"] == pytest.approx(60.0, abs=1e-9)
    assert summary["modes"]["sampled"]["status"] == "interrupted"
    assert summary["modes"]["sampled"]["end_time"] == 0.0
    assert re.search(r"^  sampled +interrupted ", stdout, re.M), stdout
    run = read_run(out / LOG_NAME)
    assert run.complete and run.mode_info["sampled"]["ticks"] == 0
    assert run.modes["ideal"].n == 6001
    monkeypatch.chdir(tmp_path)
    assert main(["verify", str(out)]) == 0


def test_sigterm_stops_a_live_run_without_a_folder_with_130(tmp_path):
    """Without --out the run is inside the same gate: SIGTERM ends the mode interrupted, the
    summary is printed, exit 130 (not killed by the signal)."""
    scen = scenario_file(tmp_path, 60.0)
    proc, port = start(["run", str(scen), "--mode", "sampled", "--live"], tmp_path)
    try:
        client = Client(port)
        client.subscribe("/sampled/tick")
        client.pump(lambda: len(client.received("/sampled/tick")) >= 50)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert re.search(r"^  sampled +interrupted ", stdout, re.M), stdout
    assert list(tmp_path.iterdir()) == [scen]  # nothing written


def _listening_addresses(port: int) -> set[str]:
    """The local addresses of the TCP sockets listening on ``port`` (Linux: /proc/net/tcp*)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                raw = bytes.fromhex(address)
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
                family = socket.AF_INET if len(raw) == 4 else socket.AF_INET6
                found.add(socket.inet_ntop(family, words))
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's socket table")
def test_the_live_view_and_serve_listen_on_loopback_only(tmp_path, run_log):
    scenario = variant("fig2-circle-kexp", duration=1.0)
    from mjchain.live import LiveView

    with LiveView(scenario, Live(port=0, speed=0)) as view:
        assert _listening_addresses(view.port) == {"127.0.0.1"}
    proc, port = start(["serve", str(run_log)], tmp_path)
    try:
        deadline = time.monotonic() + 20
        while not _listening_addresses(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _listening_addresses(port) == {"127.0.0.1"}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert proc.returncode == 0


def test_a_port_beyond_16_bits_is_one_line_and_exit_2(tmp_path, capsys, run_log):
    scen = scenario_file(tmp_path, 1.0)
    for args in (["serve", str(run_log)], ["run", str(scen), "--live"]):
        for port in ("70000", "-1", "x"):
            assert main([*args, "--port", port]) == 2
            err = capsys.readouterr().err
            assert err.startswith(f"mjchain {args[0]}: error: argument --port: expected a port ")
            assert err.count("\n") == 1 and "Traceback" not in err
    import foxglove

    from mjchain.live import start_server

    with pytest.raises(LiveError, match=r"^serve: cannot serve on 127.0.0.1:70000: no such port$"):
        start_server("serve", "127.0.0.1", 70000, foxglove.Context())
    assert list(tmp_path.iterdir()) == [scen]


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    """A short sampled run's log."""
    out = tmp_path_factory.mktemp("logged") / "run"
    execute(variant("fig2-circle-kexp", duration=0.5), ("sampled",), out)
    return out / LOG_NAME


@pytest.mark.parametrize("mode", ["sampled", "mujoco"])
def test_blocks_encode_as_the_whole_series_does(mode):
    """The live view encodes each block as it comes; the log, the series at once: the same
    messages, in the same order (mujoco: with the wheels' boolean ``saturated``)."""
    scenario = variant("fig2-circle-kexp", duration=3.0)
    series = mjchain.run(scenario, modes=mode)[mode]
    whole = ModeTopics(scenario, mode, list(series)).encode(series.data, last=True)
    assert [k for k, _, _ in whole].count("tick") == series.n == 301
    for sizes in ([1, 2, 3, 50, 100], [7] * 42, [256, 256]):
        topics = ModeTopics(scenario, mode, list(series))
        parts, lo = [], 0
        for n in [*sizes, series.n]:
            hi = min(lo + n, series.n)
            block = {c: series[c][lo:hi] for c in series}
            parts += topics.encode(block, last=hi == series.n)
            lo = hi
            if hi == series.n:
                break
        assert parts == whole, sizes


# --------------------------------------------------------------------------- replay


def playback_request(play: bool, speed: float, seek: int | None, request: str) -> bytes:
    """A playbackControlRequest (binary opcode 3): command, speed, seek flag and time, id."""
    head = struct.pack("<BBfBQI", 3, 0 if play else 1, speed, seek is not None, seek or 0, 0)
    return head[:-4] + struct.pack("<I", len(request)) + request.encode()


PLAYBACK_STATE = 5  # the server's binary opcode, then status, time, speed, seek, request id
PLAYING, PAUSED, ENDED = 0, 1, 3


def playback_states(client: Client) -> list[tuple[int, int, float, bool, str]]:
    out = []
    for m in client.other:
        if m[0] == PLAYBACK_STATE:
            status, now, speed, seek, n = struct.unpack_from("<BQfBI", m, 1)
            out.append((status, now, speed, bool(seek), m[19 : 19 + n].decode()))
    return out


def test_serve_replays_a_run_with_play_pause_seek_and_speed(tmp_path):
    out = tmp_path / "run"
    execute(variant("fig2-circle-kexp", duration=3.0), ("sampled",), out)
    in_file = [(m.topic, m.log_time, m.data) for m in iter_messages(out / LOG_NAME)]
    ticks = [(lt, d) for t, lt, d in in_file if t == "/sampled/tick"]
    proc, port = start(["serve", str(out)], tmp_path)
    try:
        c = Client(port)
        c.pump(lambda: c.info is not None)
        assert {"playbackControl", "time"} <= set(c.info["capabilities"])
        assert (c.info.get("dataStartTime"), c.info.get("dataEndTime")) in (
            ({"sec": 0, "nsec": 0}, {"sec": 3, "nsec": 0}),
            (0, 3_000_000_000),
        )
        c.subscribe("/sampled/tick", "/sampled/paths")
        c.pump(timeout=0.5)
        assert c.messages == []  # paused at the start until asked to play
        c.ws.send(playback_request(True, 2.0, None, "play"))
        c.pump(lambda: len(c.received("/sampled/tick")) >= 60, timeout=30)
        c.ws.send(playback_request(False, 2.0, None, "pause"))
        c.pump(timeout=0.5)
        paused = len(c.received("/sampled/tick"))
        c.pump(timeout=0.7)
        assert len(c.received("/sampled/tick")) == paused  # paused: nothing more
        assert c.received("/sampled/tick") == ticks[:paused]  # the file's ticks, in order
        assert 60 <= paused < 250
        c.messages.clear()
        c.ws.send(playback_request(True, 4.0, 2_000_000_000, "seek"))
        c.pump(lambda: any(m[0] == "/sampled/tick" and m[1] == 3_000_000_000 for m in c.messages))
        after = c.received("/sampled/tick")
        assert after == ticks[200:]  # from the seek to the end
        c.pump(lambda: any(state[0] == ENDED for state in playback_states(c)), timeout=10)
        assert c.times[-1] == 3_000_000_000
        states = playback_states(c)
        assert states[:3] == [
            (PLAYING, 0, 2.0, False, "play"),
            (PAUSED, states[1][1], 2.0, False, "pause"),
            (PLAYING, 2_000_000_000, 4.0, True, "seek"),
        ]
        last = ticks[paused - 1][0]
        assert last <= states[1][1] <= last + 200_000_000  # paused where the ticks stopped
        assert states[-1] == (ENDED, 3_000_000_000, 4.0, False, "")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert proc.returncode == 0


def test_serve_refuses_what_it_cannot_replay_in_one_line(tmp_path, capsys):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not a log at all")
    assert main(["serve", str(garbage)]) == 2
    assert capsys.readouterr().err == f"mjchain: error: {garbage}: not an MCAP file\n"
    out = tmp_path / "run"
    execute(variant("fig2-circle-kexp", duration=1.0), ("sampled",), out)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["serve", str(out), "--port", str(port)]) == 2
    assert capsys.readouterr().err == (
        f"mjchain: error: serve: cannot serve on 127.0.0.1:{port}: address already in use\n"
    )
