"""MCAP run logs: content, exact round trip, compare, truncation, interruption (issue 4)."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT, signal_when
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from mjchain import log as mlog
from mjchain.cli import main
from mjchain.log import (
    LOG_NAME,
    InterruptGate,
    LogError,
    RunLogWriter,
    diff_summaries,
    iter_messages,
    read_run,
    write_run,
)
from mjchain.result import ModeResult, TimeSeries
from mjchain.runner import OutputError, execute, versions
from mjchain.scenario import Scenario

SCENARIO = PAPER["fig2-circle-kexp"]
DURATION, RATE = 3.0, 100.0
TICKS = round(DURATION * RATE) + 1
PER_TICK = ("robot", "reference", "chained", "controller", "controls", "tf")
HAS_MUJOCO = importlib.util.find_spec("mjchain.modes.mujoco_mode") is not None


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
    result, summary = execute(short_scenario(), ("ideal", "sampled"), out)
    return result, summary, out


# --------------------------------------------------------------------------- file content


def test_topics_schemas_counts_metadata_and_crcs(run):
    result, _, out = run
    path = out / LOG_NAME
    assert path.exists() and not (out / (LOG_NAME + ".part")).exists()
    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert message.log_time == message.publish_time
            strict_json(message.data)
        stats = reader.get_summary().statistics
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        chunks = reader.get_summary().chunk_indexes
    expected = {f"/{m}/{g}" for m in ("ideal", "sampled") for g in (*PER_TICK, "paths")}
    assert set(counts) == expected
    for m in ("ideal", "sampled"):
        for g in PER_TICK:
            assert counts[f"/{m}/{g}"] == TICKS == DURATION * RATE + 1
        assert counts[f"/{m}/paths"] == 7  # 2 Hz over 0 … 3 s
        assert schemas[f"/{m}/tf"] == "foxglove.FrameTransforms"
        assert schemas[f"/{m}/paths"] == "foxglove.SceneUpdate"
        assert schemas[f"/{m}/controller"] == "mjchain.ControllerState"
    assert stats.message_count == sum(counts.values())
    assert sum(stats.channel_message_counts.values()) == stats.message_count
    assert {c.compression for c in chunks} == {mlog.COMPRESSION}

    run_meta = metadata["mjchain.run"]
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


def test_messages_follow_their_schemas_and_foxglove_shapes(run):
    jsonschema = pytest.importorskip("jsonschema")
    result, _, out = run
    seen: dict[str, int] = {}
    with open(out / LOG_NAME, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            k = seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if k > 3 and channel.topic.split("/")[-1] not in ("paths",):
                continue  # the first few of each per-tick topic, every SceneUpdate
            data = strict_json(message.data)
            jsonschema.validate(data, json.loads(schema.data))
            sec, nsec = divmod(message.log_time, 1_000_000_000)
            if channel.topic.endswith("/tf"):
                mode = channel.topic.split("/")[1]
                ts = result.results[mode].series
                i = k - 1
                t_ns = round(ts.t[i] * 1e9)
                assert message.log_time == t_ns
                robot, ref = data["transforms"]
                assert robot["parent_frame_id"] == ref["parent_frame_id"] == "world"
                assert robot["child_frame_id"] == f"{mode}/base_link"
                assert ref["child_frame_id"] == f"{mode}/reference"
                assert robot["timestamp"] == {"sec": sec, "nsec": nsec}
                assert robot["translation"] == {"x": ts.x[i], "y": ts.y[i], "z": 0}
                q = robot["rotation"]
                assert (q["x"], q["y"]) == (0, 0)
                assert q["z"] == pytest.approx(math.sin(ts.theta[i] / 2), abs=1e-9)
                assert q["w"] == pytest.approx(math.cos(ts.theta[i] / 2), abs=1e-9)
            if channel.topic.endswith("/paths"):
                ref, trace = data["entities"]
                assert ref["frame_id"] == trace["frame_id"] == "world"
                line = trace["lines"][0]
                assert line["type"] == 0 and len(line["points"]) >= 1
                assert trace["timestamp"] == {"sec": sec, "nsec": nsec}


def test_robot_message_times_are_the_simulated_time(run):
    result, _, out = run
    ts = result.results["sampled"].series
    got = [
        (m.log_time, strict_json(m.data)["t"])
        for m in iter_messages(out / LOG_NAME)
        if m.topic == "/sampled/robot"
    ]
    assert [t for _, t in got] == ts.t.tolist()
    assert [lt for lt, _ in got] == [round(t * 1e9) for t in ts.t.tolist()]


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
            assert np.array_equal(back[c], live[c]), c
        assert logged.mode_info[m]["status"] == r.status
        assert logged.mode_info[m]["end_time"] == r.end_time


def test_compare_recomputes_the_summary_from_the_log_alone(run, capsys):
    _, _, out = run
    on_disk = json.loads((out / "summary.json").read_text())
    recomputed = read_run(out / LOG_NAME).recompute_summary()
    assert json.loads(json.dumps(recomputed)) == on_disk  # exactly, wall times included
    assert diff_summaries(on_disk, recomputed) == []
    assert main(["compare", str(out / LOG_NAME)]) == 0
    assert "matches the summary stored in the log" in capsys.readouterr().out
    assert main(["compare", str(out), "--summary", str(out / "summary.json")]) == 0


def test_compare_reports_a_difference(run, tmp_path, capsys):
    result, summary, _ = run
    bad = json.loads(json.dumps(summary))
    bad["modes"]["sampled"]["final_position_error"] *= 1 + 1e-15
    bad["modes"]["ideal"]["wall_time"] += 1.0  # ignored
    path = write_run(tmp_path / LOG_NAME, result.scenario, result.results, bad, summary["versions"])
    assert main(["compare", str(path)]) == 1
    text = capsys.readouterr().out
    assert "modes.sampled.final_position_error" in text and "wall_time" not in text
    assert main(["compare", str(tmp_path / "missing.mcap")]) == 2


def test_non_finite_and_extreme_values_round_trip(tmp_path):
    n = 9
    special = np.array(
        [np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308, 1e-300, -123.456]
    )
    data = {
        c: np.linspace(-1, 1, n)
        for c in mlog.CHANNEL_UNITS
        if c
        not in ("wheel_l_cmd", "wheel_r_cmd", "wheel_l", "wheel_r", "saturated", "roll", "pitch")
    }
    data["t"] = np.arange(n) / 100.0
    data["rate"], data["V"], data["x2d"] = special, special[::-1].copy(), -special
    data["x"] = special  # the foxglove topics too
    result = ModeResult(
        "sampled", "diverged", 0.08, TimeSeries(data), message="non-finite control at t = 0.08 s"
    )
    s = short_scenario()
    path = write_run(tmp_path / LOG_NAME, s, {"sampled": result}, None, {})
    for m in iter_messages(path):
        strict_json(m.data)  # "NaN", "Infinity", "-Infinity" are strings
    back = read_run(path).modes["sampled"]
    for c in data:
        a, b = data[c], back[c]
        assert np.array_equal(a, b, equal_nan=True), c
        real = ~np.isnan(a)
        assert np.array_equal(np.signbit(a[real]), np.signbit(b[real])), c  # -0.0 kept
    assert read_run(path).mode_info["sampled"]["status"] == "diverged"


def _decoded(values: np.ndarray) -> list[float]:
    return [float(json.loads(bytes(row))) for row in mlog._float_field(values)]


def _same(a: float, b: float) -> bool:
    return (a == b and math.copysign(1, a) == math.copysign(1, b)) or (a != a and b != b)


def test_number_text_is_exact_for_any_double():
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64 - 1, 100_000, dtype=np.uint64, endpoint=True)
    values = np.concatenate(
        [
            bits.view(np.float64),
            rng.standard_normal(50_000) * 10.0 ** rng.integers(-40, 45, 50_000),
            [
                0.1,
                1.0,
                30.0,
                1e16,
                1e17,
                99999999999999999.0,
                0.99999999999999994,
                1e-38,
                1e43,
                2.0**53,
                -(2.0**60),
                9.999999999999999e16,
            ],
        ]
    )
    back = _decoded(values)
    assert all(_same(a, b) for a, b in zip(values.tolist(), back, strict=True))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=40))
def test_number_text_round_trips(values):
    a = np.array(values, dtype=np.float64)
    assert all(_same(x, y) for x, y in zip(a.tolist(), _decoded(a), strict=True))


def test_bulk_writing_gives_the_bytes_of_the_mcap_writer(run, tmp_path):
    """The fast path writes exactly what ``Writer.add_message`` would (small chunks: many)."""
    result, summary, _ = run
    files = []
    for fast in (True, False):
        w = RunLogWriter(
            tmp_path / f"f{fast}.mcap",
            result.scenario,
            {"x": "y"},
            ("ideal", "sampled"),
            fast=fast,
            chunk_size=50_000,
        )
        for r in result.results.values():
            w.add_mode(r)
        files.append(w.finish(summary).read_bytes())
    assert files[0] == files[1]


# --------------------------------------------------------------------------- truncation


@pytest.fixture(scope="module")
def small_chunks(run, tmp_path_factory):
    """The short run re-logged with 64 KiB chunks (several per mode)."""
    result, summary, _ = run
    path = tmp_path_factory.mktemp("chunks") / LOG_NAME
    w = RunLogWriter(path, result.scenario, versions(), tuple(result.results), chunk_size=64 * 1024)
    for r in result.results.values():
        w.add_mode(r)
    w.finish(summary)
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


@pytest.mark.parametrize("process", [True, False], ids=["log-process", "in-process"])
def test_signal_while_logging_stops_the_run_before_the_next_mode(tmp_path, monkeypatch, process):
    import mjchain.runner as runner

    finish = runner.ModeStream.finish

    def finish_and_signal(self, result):
        if result.mode == "ideal":
            os.kill(os.getpid(), signal.SIGINT)  # deferred: the log is written in full
        finish(self, result)

    monkeypatch.setattr(runner.ModeStream, "finish", finish_and_signal)
    run, _ = execute(short_scenario(), ("ideal", "sampled"), tmp_path / "r", log_process=process)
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


def test_not_a_log(tmp_path):
    (tmp_path / "x.mcap").write_text("hello")
    with pytest.raises(LogError, match="not an MCAP file"):
        read_run(tmp_path / "x.mcap")
    with pytest.raises(LogError, match="no such file"):
        read_run(tmp_path / "y.mcap")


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


@pytest.mark.skipif(not HAS_MUJOCO, reason="mjchain.modes.mujoco_mode does not exist yet")
def test_mujoco_mode_is_logged_with_its_wheels(tmp_path):
    result, summary = execute(short_scenario(duration=1.0), ("mujoco",), tmp_path / "m")
    r = result.results["mujoco"]
    logged = read_run(tmp_path / "m" / LOG_NAME)
    counts: dict[str, int] = {}
    for m in iter_messages(tmp_path / "m" / LOG_NAME):
        counts[m.topic] = counts.get(m.topic, 0) + 1
    assert counts["/mujoco/wheels"] == counts["/mujoco/robot"] == r.series.n
    for c in r.series:
        assert np.array_equal(logged.modes["mujoco"][c], r.series[c]), c
        assert logged.modes["mujoco"][c].dtype == r.series[c].dtype, c
    assert diff_summaries(summary, logged.recompute_summary()) == []
