"""MCAP run logs: content, exact round trip, verify, truncation, interruption."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT, leaderboard_data, signal_when
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from mjchain import log as mlog
from mjchain.cli import main
from mjchain.log import LOG_NAME, LogError, RunLog, diff_summaries, iter_messages, read_run
from mjchain.result import CHANNEL_UNITS, ModeResult, TimeSeries
from mjchain.runner import OutputError, execute, versions
from mjchain.scenario import Scenario
from mjchain.signals import InterruptGate

SCENARIO = PAPER["fig2-circle-kexp"]
DURATION, RATE = 3.0, 100.0
TICKS = round(DURATION * RATE) + 1
VIEW_TICKS = len(range(0, TICKS, round(RATE / mlog.VIEW_RATE)))  # /M/tf: every 3rd tick, 101
LAYOUT = ROOT / "mjchain" / "foxglove" / "mjchain-layout.json"


def scenario_text(**changes) -> str:
    text = SCENARIO.read_text()
    for key, value in {"duration": DURATION, **changes}.items():
        text, n = re.subn(rf"^{key}: .*$", f"{key}: {value}", text, flags=re.M)
        if n == 0:
            text += f"{key}: {value}\n"
    return text


def short_scenario(**changes) -> Scenario:
    return Scenario.from_text(scenario_text(**changes), SCENARIO)


def no_nan_tokens(token: str):
    raise ValueError(f"not strict JSON: {token}")


def strict_json(data: bytes):
    return json.loads(data, parse_constant=no_nan_tokens)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A short ideal + sampled run written by `execute`: (RunResult, summary, run folder)."""
    out = tmp_path_factory.mktemp("runs") / "short"
    result = execute(short_scenario(), ("ideal", "sampled"), out)
    summary = result.summary
    return result, summary, out


# --------------------------------------------------------------------------- file content


def write_log(path: Path, scenario: Scenario, results: dict, summary=None, **kw) -> Path:
    """A log written by `RunLog` itself (what `execute` does, without running anything)."""
    w = RunLog(path, scenario, versions(), tuple(results), **kw)
    for r in results.values():
        w.add_mode(r)
    return w.finish(summary)


def test_topics_schemas_counts_metadata_and_crcs(run):
    result, _, out = run
    path = out / LOG_NAME
    assert path.exists() and not (out / (LOG_NAME + ".part")).exists()
    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    sequences: dict[str, list[int]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            sequences.setdefault(channel.topic, []).append(message.sequence)
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert message.log_time == message.publish_time
            strict_json(message.data)
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == mlog.PROFILE == "mjchain"
    assert header.library.startswith("foxglove-sdk-python/")  # the writer (mjchain: metadata)
    expected = {f"/{m}/{g}" for m in ("ideal", "sampled") for g in ("tick", "tf", "paths")}
    assert set(counts) == expected
    for m in ("ideal", "sampled"):
        assert counts[f"/{m}/tick"] == TICKS == DURATION * RATE + 1
        assert counts[f"/{m}/tf"] == VIEW_TICKS == 101  # about 30 Hz: every 3rd tick
        assert counts[f"/{m}/paths"] == 7  # 2 Hz over 0 … 3 s
        assert schemas[f"/{m}/tick"] == "mjchain.Tick"
        assert schemas[f"/{m}/tf"] == "foxglove.FrameTransforms"
        assert schemas[f"/{m}/paths"] == "foxglove.SceneUpdate"
        # sequence counts a channel's messages from 1 (on /M/tick: tick index + 1)
        for g in ("tick", "tf", "paths"):
            assert sequences[f"/{m}/{g}"] == list(range(1, counts[f"/{m}/{g}"] + 1))
    stats = summary.statistics
    assert stats.message_count == sum(counts.values())
    assert sum(stats.channel_message_counts.values()) == stats.message_count
    assert {c.compression for c in summary.chunk_indexes} == {mlog.COMPRESSION}

    run_meta = metadata["mjchain.run"]
    assert run_meta["format"] == mlog.FORMAT
    assert run_meta["scenario_text"] == scenario_text()
    assert run_meta["scenario_sha256"] == result.scenario.sha256
    assert json.loads(run_meta["seed"]) == 0
    v = json.loads(run_meta["versions"])
    assert v == versions() and {"mjchain", "mujoco", "numpy", "scipy"} <= set(v)
    assert json.loads(metadata["mjchain.summary"]["summary"]) == json.loads(
        (out / "summary.json").read_text()
    )
    for m in ("ideal", "sampled"):
        info = metadata[f"mjchain.mode.{m}"]
        assert info["status"] == "ok" and json.loads(info["end_time"]) == DURATION
        assert json.loads(info["wall_time"]) == result.results[m].wall_time
        assert json.loads(info["info"]) == result.results[m].info


def test_the_data_section_crc_is_written(run):
    """The DataEnd record holds the CRC-32 of every byte before it (0 would mean "none")."""
    from mcap.records import DataEnd
    from mcap.stream_reader import StreamReader

    data = (run[2] / LOG_NAME).read_bytes()
    with open(run[2] / LOG_NAME, "rb") as f:
        end = next(r for r in StreamReader(f).records if isinstance(r, DataEnd))
    offset = data.rindex(b"\x0f" + (4).to_bytes(8, "little"))  # DataEnd: opcode, length 4
    assert end.data_section_crc != 0
    assert end.data_section_crc == zlib.crc32(data[:offset])


def test_foxglove_schemas_are_the_published_ones(run):
    """The file embeds @foxglove/schemas' JSON Schemas byte for byte, `required` lists and all."""
    with open(run[2] / LOG_NAME, "rb") as f:
        got = {s.name: s.data for s in make_reader(f).get_summary().schemas.values()}
    for name in ("foxglove.FrameTransforms", "foxglove.SceneUpdate"):
        published = (ROOT / "mjchain" / "schemas" / f"{name}.json").read_bytes()
        assert got[name] == published
        schema = json.loads(published)
        assert schema["title"] == name and schema["required"]
    tick = json.loads(got["mjchain.Tick"])
    assert tick["required"] == ["t", "robot", "reference", "chained", "controller", "controls"]


def validate_messages(path: Path) -> int:
    """Check every message of a log against its schema; returns how many there are."""
    jsonschema = pytest.importorskip("jsonschema")
    validators = {}
    n = 0
    with open(path, "rb") as f:
        for schema, _, message in make_reader(f).iter_messages():
            if schema.id not in validators:
                validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            validators[schema.id].validate(strict_json(message.data))
            n += 1
    return n


def test_every_message_follows_its_schema(run):
    assert validate_messages(run[2] / LOG_NAME) == 2 * (TICKS + VIEW_TICKS + 7)


def test_ticks_hold_the_series_nested_by_group(run):
    """``/M/tick`` at tick k: ``t`` and every channel under its group (``controller.rate``), the
    same doubles as the live series; log time = round(t · 1e9) ns."""
    result, _, out = run
    ts = result.results["sampled"].series
    ticks = [
        (m.log_time, strict_json(m.data))
        for m in iter_messages(out / LOG_NAME)
        if m.topic == "/sampled/tick"
    ]
    assert [d["t"] for _, d in ticks] == ts.t.tolist()
    assert [lt for lt, _ in ticks] == [round(t * 1e9) for t in ts.t.tolist()]
    for k in (0, 1, 150, TICKS - 1):
        d = ticks[k][1]
        assert set(d) == {"t", "robot", "reference", "chained", "controller", "controls"}
        assert d["controller"]["rate"] == ts.rate[k] and d["robot"]["theta"] == ts.theta[k]
        assert d["controls"] == {c: ts[c][k] for c in ("u1", "u2", "u1r", "u2r", "v", "omega")}


def test_transforms_place_the_robot_and_the_reference(run):
    result, _, out = run
    for topic, mode in (("/ideal/tf", "ideal"), ("/sampled/tf", "sampled")):
        ts = result.results[mode].series
        msgs = [m for m in iter_messages(out / LOG_NAME) if m.topic == topic]
        for j, m in enumerate(msgs):
            i = 3 * j
            assert m.log_time == round(ts.t[i] * 1e9)
            robot, ref = strict_json(m.data)["transforms"]
            sec, nsec = divmod(m.log_time, 1_000_000_000)
            assert robot["parent_frame_id"] == ref["parent_frame_id"] == "world"
            assert robot["child_frame_id"] == f"{mode}/base_link"
            assert ref["child_frame_id"] == f"{mode}/reference"
            assert robot["timestamp"] == {"sec": sec, "nsec": nsec}
            assert robot["translation"] == {"x": ts.x[i], "y": ts.y[i], "z": 0}
            assert ref["translation"] == {"x": ts.xr[i], "y": ts.yr[i], "z": 0}
            q = robot["rotation"]
            assert (q["x"], q["y"]) == (0, 0)
            assert q["z"] == pytest.approx(math.sin(ts.theta[i] / 2), abs=1e-15)
            assert q["w"] == pytest.approx(math.cos(ts.theta[i] / 2), abs=1e-15)


def test_paths_hold_the_reference_and_the_trace_so_far(run):
    result, _, out = run
    ts = result.results["sampled"].series
    msgs = [m for m in iter_messages(out / LOG_NAME) if m.topic == "/sampled/paths"]
    for j, m in enumerate(msgs):
        i = 50 * j
        ref, trace = strict_json(m.data)["entities"]
        assert ref["frame_id"] == trace["frame_id"] == "world"
        assert [e["id"] for e in (ref, trace)] == ["reference", "trace"]
        points = trace["lines"][0]["points"]
        assert len(points) == i // 20 + 1 + (i % 20 > 0)  # one per 0.2 s up to now, and now
        assert points[-1] == {"x": round(ts.x[i], 3), "y": round(ts.y[i], 3), "z": 0}
        assert len(ref["lines"][0]["points"]) == TICKS // 20 + 1  # the planned horizon


# --------------------------------------------------------------------------- round trip


def test_logged_series_equal_the_live_series_exactly(run):
    result, _, out = run
    logged = read_run(out / LOG_NAME)
    assert logged.complete and logged.error == ""
    assert logged.summary == json.loads((out / "summary.json").read_text())
    assert logged.scenario_text == result.scenario.text
    assert list(logged.modes) == list(result.results)
    for m, r in result.results.items():
        live, back = r.series, logged.modes[m]
        assert list(back) == list(live)
        for c in live:
            assert back[c].dtype == live[c].dtype, c
            assert np.array_equal(back[c].view(np.int64), live[c].view(np.int64)), c
        assert logged.mode_info[m]["status"] == r.status
        assert logged.mode_info[m]["end_time"] == r.end_time


def test_verify_recomputes_the_summary_from_the_log_alone(run, capsys):
    _, _, out = run
    on_disk = json.loads((out / "summary.json").read_text())
    recomputed = read_run(out / LOG_NAME).recompute_summary()
    assert json.loads(json.dumps(recomputed)) == on_disk  # exactly, wall times included
    assert diff_summaries(on_disk, recomputed) == []
    capsys.readouterr()
    assert main(["verify", str(out / LOG_NAME)]) == 0
    verified = capsys.readouterr()
    assert "matches the summary stored in the log" in verified.out and verified.err == ""
    assert main(["verify", str(out), "--summary", str(out / "summary.json")]) == 0


def test_verify_reports_a_difference(run, tmp_path, capsys):
    result, summary, _ = run
    bad = json.loads(json.dumps(summary))
    bad["modes"]["sampled"]["final_position_error"] *= 1 + 1e-15
    bad["modes"]["ideal"]["wall_time"] += 1.0  # ignored
    path = write_log(tmp_path / LOG_NAME, result.scenario, result.results, bad)
    assert main(["verify", str(path)]) == 1
    text = capsys.readouterr().out
    assert "modes.sampled.final_position_error" in text and "wall_time" not in text
    assert main(["verify", str(tmp_path / "missing.mcap")]) == 2


SPECIAL = [np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308, 1e-300, -123.456]


def _special_result(n: int = 9) -> ModeResult:
    kinematic = [
        c for c in CHANNEL_UNITS if c not in mlog.GROUPS["wheels"] + mlog.GROUPS["measured"]
    ]
    data = {c: np.linspace(-1, 1, n) for c in kinematic}
    special = np.array(SPECIAL)
    data["t"] = np.arange(n) / 100.0
    data["rate"], data["V"], data["x2d"] = special, special[::-1].copy(), -special
    data["x"] = special  # a non-finite pose: no transform at that tick
    data["extra"] = special  # a channel in no group: "/M/tick.other.extra"
    return ModeResult(
        "sampled", "diverged", 0.08, TimeSeries(data), message="non-finite control at t = 0.08 s"
    )


def test_non_finite_and_extreme_values_round_trip_within_the_schema(tmp_path):
    """NaN, ±Infinity: ``null`` in the message, named in its ``nonfinite`` object, both allowed
    by the file's own schema; read back bit for bit (NaN as NaN), −0.0 and subnormals kept."""
    jsonschema = pytest.importorskip("jsonschema")
    result = _special_result()
    path = write_log(tmp_path / LOG_NAME, short_scenario(), {"sampled": result})
    with open(path, "rb") as f:
        msgs = [(s, c, m) for s, c, m in make_reader(f).iter_messages()]
    ticks = [strict_json(m.data) for _, c, m in msgs if c.topic == "/sampled/tick"]
    for s, _, m in msgs:
        jsonschema.validate(strict_json(m.data), json.loads(s.data))
    assert ticks[0]["controller"]["rate"] is None and ticks[0]["robot"]["x"] is None
    assert ticks[0]["nonfinite"] == {
        "robot.x": "NaN",
        "controller.x2d": "NaN",
        "controller.rate": "NaN",
        "other.extra": "NaN",
    }
    assert ticks[1]["nonfinite"]["controller.x2d"] == "-Infinity"
    assert ticks[8]["nonfinite"] == {"controller.V": "NaN"}
    assert "nonfinite" not in ticks[4] and ticks[3]["robot"]["x"] == -0.0
    tf_ticks = [round(m.log_time * 1e-7) for _, c, m in msgs if c.topic == "/sampled/tf"]
    assert tf_ticks == [3, 6, 8]  # every 3rd tick and the last, but tick 0 (x NaN)
    back = read_run(path).modes["sampled"]
    for c, a in result.series.items():
        b = back[c]
        assert np.array_equal(a, b, equal_nan=True), c
        real = ~np.isnan(a)
        assert np.array_equal(a[real].view(np.int64), b[real].view(np.int64)), c  # -0.0 kept
    assert read_run(path).mode_info["sampled"]["status"] == "diverged"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=30))
def test_any_double_round_trips(tmp_path_factory, values):
    n = len(values)
    data = {"t": np.arange(n) / 100.0, "x2d": np.array(values), "z": -np.array(values)}
    result = ModeResult("sampled", "ok", (n - 1) / 100, TimeSeries(data))
    path = write_log(tmp_path_factory.mktemp("any") / LOG_NAME, short_scenario(), {"s": result})
    back = read_run(path).modes["sampled"]
    for c in data:
        a, b = data[c], back[c]
        same = (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))
        assert same.all(), (c, a[~same], b[~same])


# --------------------------------------------------------------------------- truncation


@pytest.fixture(scope="module")
def small_chunks(run, tmp_path_factory):
    """The short run re-logged with 32 KiB chunks (several per mode)."""
    result, summary, _ = run
    path = tmp_path_factory.mktemp("chunks") / LOG_NAME
    write_log(path, result.scenario, result.results, summary, chunk_size=32 * 1024)
    return result, path


def test_truncated_files_read_up_to_the_cut(small_chunks, tmp_path):
    result, path = small_chunks
    with open(path, "rb") as f:
        official = [
            (c.topic, m.log_time, m.data)
            for _, c, m in make_reader(f, validate_crcs=True).iter_messages(log_time_order=False)
        ]
    full = [(m.topic, m.log_time, m.data) for m in iter_messages(path)]
    assert full == official
    data = path.read_bytes()
    chunk_starts = [
        c.chunk_start_offset for c in make_reader(open(path, "rb")).get_summary().chunk_indexes
    ]
    assert len(chunk_starts) >= 6
    cuts = sorted(
        {
            9,
            100,
            2000,
            *(s + d for s in chunk_starts[1:5] for d in (-1, 0, 1, 777)),
            len(data) // 2,
            len(data) - 1,
            len(data) - 100,
        }
    )
    counts = []
    for cut in cuts:
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        got = [(m.topic, m.log_time, m.data) for m in iter_messages(p)]
        assert got == full[: len(got)], cut
        counts.append(len(got))
        try:
            logged = read_run(p)
        except LogError:
            assert cut < 2000  # cut inside the first records: no run metadata yet
            continue
        assert not logged.complete
        for m, series in logged.modes.items():
            live = result.results[m].series
            assert list(series) == list(live)
            for c in live:
                assert np.array_equal(series[c], live[c][: series.n]), (cut, m, c)
    assert counts == sorted(counts) and counts[-1] == len(full)  # nothing lost but the tail
    assert counts[cuts.index(chunk_starts[4])] > counts[cuts.index(chunk_starts[1])] > 0


# --------------------------------------------------------------------------- interruption


def _start_run(tmp_path: Path, out: Path) -> subprocess.Popen:
    text = scenario_text(duration=300.0) + "ideal: {max_evaluations: 100000000}\n"
    scen = tmp_path / "long.yaml"
    scen.write_text(text)
    return subprocess.Popen(
        [sys.executable, "-m", "mjchain", "run", str(scen), "--mode", "ideal", "--out", str(out)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_run_leaves_a_finalized_log(sig, tmp_path):
    out = tmp_path / "run"
    proc = _start_run(tmp_path, out)
    stdout, stderr = signal_when(  # once the mode is running
        proc,
        lambda: list(tmp_path.glob(f".{out.name}.tmp-*/{LOG_NAME}.part")),
        sig,
        timeout=30,
        settle=1.0,
        poll=0.02,
    )
    assert proc.returncode == 130, (stdout, stderr)
    assert (out / "summary.json").exists() and not list(tmp_path.glob(".run.tmp-*"))
    with open(out / LOG_NAME, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        n = sum(1 for _ in reader.iter_messages())
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert n > 0 and meta["mjchain.mode.ideal"]["status"] == "interrupted"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["modes"]["ideal"]["status"] == "interrupted"
    logged = read_run(out / LOG_NAME)
    assert logged.complete and 0 < logged.modes["ideal"].n < 300 * RATE
    assert diff_summaries(summary, logged.recompute_summary()) == []


def test_signal_while_logging_stops_the_run_before_the_next_mode(tmp_path, monkeypatch):
    add_mode = RunLog.add_mode

    def add_mode_and_signal(self, result):
        if result.mode == "ideal":
            os.kill(os.getpid(), signal.SIGINT)  # deferred: the log is written in full
        add_mode(self, result)

    monkeypatch.setattr(RunLog, "add_mode", add_mode_and_signal)
    run = execute(short_scenario(), ("ideal", "sampled"), tmp_path / "r")
    assert run.interrupted
    assert run.results["ideal"].status == "ok" and run.results["sampled"].status == "interrupted"
    logged = read_run(tmp_path / "r" / LOG_NAME)
    assert logged.complete and logged.modes["ideal"].n == TICKS
    assert logged.mode_info["sampled"]["status"] == "interrupted"
    assert logged.summary == json.loads((tmp_path / "r" / "summary.json").read_text())


def test_interrupt_gate():
    with InterruptGate() as gate:
        os.kill(os.getpid(), signal.SIGTERM)
        assert gate.pending == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt), gate.interruptible():
            pass  # a pending signal stops the next mode at once
    with InterruptGate() as gate, pytest.raises(KeyboardInterrupt), gate.interruptible():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_error_removes_the_temporary_folder(tmp_path, monkeypatch):
    import mjchain.runner as runner

    real = runner.get_mode

    def get_mode(name):
        if name == "sampled":

            def broken(scenario, sink=None):
                raise RuntimeError("boom")

            return broken
        return real(name)

    monkeypatch.setattr(runner, "get_mode", get_mode)
    with pytest.raises(RuntimeError, match="boom"):
        execute(short_scenario(), ("ideal", "sampled"), tmp_path / "r")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_run_folder_is_kept_without_force(run, tmp_path):
    out = tmp_path / "r"
    shutil.copytree(run[2], out)
    before = (out / LOG_NAME).read_bytes()
    with pytest.raises(OutputError):
        execute(short_scenario(), ("sampled",), out)
    assert (out / LOG_NAME).read_bytes() == before
    execute(short_scenario(), ("sampled",), out, force=True)
    assert list(read_run(out / LOG_NAME).modes) == ["sampled"]


def test_not_a_log(tmp_path, capsys):
    (tmp_path / "x.mcap").write_text("hello")
    with pytest.raises(LogError, match="not an MCAP file"):
        read_run(tmp_path / "x.mcap")
    with pytest.raises(LogError, match="no such file"):
        read_run(tmp_path / "y.mcap")
    from mcap.writer import Writer

    with open(tmp_path / "old.mcap", "wb") as f:  # a log of the format before this one
        w = Writer(f)
        w.start()
        w.add_metadata("mjchain.run", {"format": "mjchain-log/1"})
        w.finish()
    with pytest.raises(LogError, match=r"log format 'mjchain-log/1', expected 'mjchain-log/3'"):
        read_run(tmp_path / "old.mcap")
    assert main(["verify", str(tmp_path / "old.mcap")]) == 2
    err = capsys.readouterr().err
    assert "old.mcap: log format" in err and "Traceback" not in err


def test_diff_summaries():
    a = {"modes": {"x": {"v": 1.0, "wall_time": 2.0, "l": [1, 2]}}, "k": None}
    assert diff_summaries(a, json.loads(json.dumps(a))) == []
    b = {"modes": {"x": {"v": 1.5, "wall_time": 9.0, "l": [1]}}, "extra": 1}
    assert diff_summaries(a, b) == [
        "modes.x.v: 1.0 != 1.5",
        "modes.x.l: 2 items != 1 items",
        "k: null != (missing)",
        "extra: (missing) != 1",
    ]


# --------------------------------------------------------------------------- mujoco


def test_mujoco_mode_is_logged_with_its_wheels(tmp_path):
    result = execute(short_scenario(duration=1.0), ("mujoco",), tmp_path / "m")
    summary = result.summary
    r = result.results["mujoco"]
    logged = read_run(tmp_path / "m" / LOG_NAME)
    ticks = [strict_json(m.data) for m in iter_messages(tmp_path / "m" / LOG_NAME)]
    ticks = [d for d in ticks if "t" in d]
    assert len(ticks) == r.series.n == 101
    assert ticks[50]["wheels"]["wheel_l_cmd"] == r.series.wheel_l_cmd[50]
    assert ticks[50]["wheels"]["saturated"] is bool(r.series.saturated[50])
    assert ticks[50]["measured"]["theta_meas"] == r.series.theta_meas[50]
    for c in r.series:
        assert np.array_equal(logged.modes["mujoco"][c], r.series[c]), c
        assert logged.modes["mujoco"][c].dtype == r.series[c].dtype, c
    assert diff_summaries(summary, logged.recompute_summary()) == []


# ------------------------------------------------------------------- baselines, disturbances


def _round_trip(scenario: Scenario, out: Path) -> tuple[dict, object]:
    """Run ``scenario`` in every mode; the log's series equal the live ones bit for bit and
    the summary recomputed from the log alone equals ``summary.json`` exactly."""
    result = execute(scenario, ("ideal", "sampled", "mujoco"), out)
    summary = json.loads((out / "summary.json").read_text())
    logged = read_run(out / LOG_NAME)
    for m, r in result.results.items():
        for c in r.series:
            back, live = logged.modes[m][c], r.series[c]
            assert back.dtype == live.dtype, c
            if live.dtype == np.float64:  # bit for bit, NaN included
                back, live = back.view(np.int64), live.view(np.int64)
            assert np.array_equal(back, live), c
    assert json.loads(json.dumps(logged.recompute_summary())) == summary
    assert diff_summaries(summary, logged.recompute_summary()) == []
    assert main(["verify", str(out / LOG_NAME)]) == 0
    assert validate_messages(out / LOG_NAME) > 0  # NaN channels, disturbances: still the schema
    return summary, logged


def test_a_baseline_run_round_trips_with_its_switches(tmp_path):
    """A switching baseline on the stop-and-go reference: its NaN universal-only channels, its
    switch events and motion figures come back from the log alone."""
    data = {**leaderboard_data("stop-and-go", "switching"), "duration": 10.0}
    summary, logged = _round_trip(Scenario.from_data(data, None, "s.yaml"), tmp_path / "b")
    for m in ("ideal", "sampled", "mujoco"):
        entry = summary["modes"][m]
        assert [e["to"] for e in entry["controller_figures"]["switches"]] == ["polar"], m  # at 8 s
        assert entry["controller_figures"]["switches"][0]["t"] == 8.0
        assert entry["rms_position_error"] is not None and entry["control_effort"] > 0
        assert np.all(np.isnan(logged.modes[m]["V"])), m  # no universal-only state
    assert "K" not in summary["controller"]


def test_a_disturbed_run_round_trips_with_its_disturbance_figures(tmp_path):
    """A kidnap, a push and a slip: what each mode applied (its logged info) and the
    per-disturbance figures come back from the log alone."""
    data = {**leaderboard_data("kidnap", "kanayama"), "duration": 6.0}
    data["disturbances"] = [
        {**data["disturbances"][0], "at": 2.0},
        {"kind": "push", "at": 3.0, "duration": 0.2, "force": {"x": 0.0, "y": 80.0}},
        {"kind": "slip", "start": 4.0, "end": 5.0, "friction": 0.2},
    ]
    summary, logged = _round_trip(Scenario.from_data(data, None, "d.yaml"), tmp_path / "d")
    assert [d["kind"] for d in summary["disturbances"]] == ["kidnap", "push", "slip"]
    for m, applied in (("ideal", [True, False, False]), ("mujoco", [True, True, True])):
        recs = summary["modes"][m]["disturbances"]
        assert [d["applied"] for d in recs] == applied, m
        assert (
            logged.mode_info[m]["info"]["disturbances"]
            == summary["modes"][m]["info"]["disturbances"]
        )
        assert recs[0]["time"] == 2.0 and recs[0]["peak_position_error"] > 0.05, m
    assert summary["modes"]["sampled"]["disturbances"][1]["note"].startswith("not applied")


# --------------------------------------------------------------------------- Foxglove layout


def _message_paths(node) -> list[str]:
    """Every message path a Foxglove layout's panels plot (``"value"`` of plot series)."""
    if isinstance(node, dict):
        out = [node["value"]] if isinstance(node.get("value"), str) else []
        return out + [p for v in node.values() for p in _message_paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in _message_paths(v)]
    return []


def test_the_foxglove_layout_plots_fields_the_log_has(run):
    """Every plotted path of the shipped layout is ``/M/tick.group.channel`` of a real mode and
    a channel of that group (a typo would plot nothing); the 3D panel shows frame ``world``
    and topics the log has; the oscillator rate is plotted as ``log10 |rate|`` (Foxglove's
    Plot panel has no log axis: its ``.@abs.@log10`` modifiers are the log scale)."""
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    paths = _message_paths(panels)
    assert len(paths) >= 10
    for p in paths:
        m = re.fullmatch(r"/(\w+)/tick\.(\w+)\.(\w+)((?:\.@\w+)*)", p)
        assert m is not None, p
        mode, group, channel, _ = m.groups()
        assert mode in ("ideal", "sampled", "mujoco") and channel in mlog.GROUPS[group], p
    assert {"rate.@abs.@log10", "x1e", "x2e", "x3e", "v", "vr", "omega", "omegar"} <= {
        p.split(".", 2)[-1] for p in paths
    }
    three_d = [v for k, v in panels.items() if k.startswith("3D!")]
    assert len(three_d) == 1 and three_d[0]["followTf"] == "world"
    with open(run[2] / LOG_NAME, "rb") as f:
        logged = {c.topic for c in make_reader(f).get_summary().channels.values()}
    shown = {t.replace("/mujoco/", "/sampled/") for t in three_d[0]["topics"]}
    assert shown <= logged  # the run has no mujoco mode: its topics are named alike


def test_a_write_that_fails_is_one_line_and_leaves_nothing(tmp_path):
    """The file-size limit hit mid-log (as a full disk would be): foxglove-sdk's writer reports
    each failed message as a warning and raises later; the run says it once, with the cause,
    exits 2 and leaves no folder."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (200 * 1024, 200 * 1024))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    out = tmp_path / "run"
    args = ["run", str(SCENARIO), "--mode", "sampled", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "mjchain", *args],
        preexec_fn=limit,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
        check=False,
    )
    assert done.returncode == 2
    assert re.fullmatch(
        r"mjchain: error: \S+/\.run\.tmp-[\d-]+/run\.mcap\.part: cannot be written: "
        r"File too large\n",
        done.stderr,
    ), done.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_log_of_format_2_is_still_read(run, tmp_path, monkeypatch):
    """Format 3 changed only two header fields (``sequence`` from 1, ``library``): a log of
    format 2 reads to the same series and summary."""
    result, summary, _ = run
    assert mlog.FORMAT == "mjchain-log/3" and mlog.READ_FORMATS == (
        "mjchain-log/2",
        "mjchain-log/3",
    )
    monkeypatch.setattr(mlog, "FORMAT", "mjchain-log/2")
    path = write_log(tmp_path / LOG_NAME, result.scenario, dict(result.results), summary)
    logged = read_run(path)
    assert logged.metadata["format"] == "mjchain-log/2" and logged.complete
    for m in ("ideal", "sampled"):
        for c in result[m]:
            assert np.array_equal(logged.modes[m][c], result[m][c], equal_nan=True), (m, c)
    assert logged.summary == summary


def test_iter_records_reads_the_file_in_order(run):
    """The public record iterator: the header first, the ``mjchain.run`` record before any
    message, the footer last."""
    from mcap.records import Footer, Header, Message, Metadata

    records = list(mlog.iter_records(run[2] / LOG_NAME))
    assert isinstance(records[0], Header) and isinstance(records[-1], Footer)
    kinds = [type(r) for r in records]
    first_meta = next(i for i, r in enumerate(records) if isinstance(r, Metadata))
    assert records[first_meta].name == "mjchain.run" and first_meta < kinds.index(Message)
    assert records[0].library.startswith("foxglove-sdk")
