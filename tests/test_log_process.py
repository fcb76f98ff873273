"""The log written by a child process while the modes run (`mjchain.log_process`).

Its file must be the in-process writer's, message for message; the child must finalize what it
received when the parent dies; its failures must reach the parent as `LogError`; and a mode
streamed to it must end at its runaway tick exactly as an unstreamed mode is cut there.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from mjchain import log_process
from mjchain.log import LOG_NAME, LogError, RunLogWriter, diff_summaries, iter_messages, read_run
from mjchain.log_process import LogProcess, fork_is_safe, open_log
from mjchain.runner import execute, run_scenario, versions
from mjchain.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper" / "fig2-circle-kexp.yaml"
RUNAWAY = ROOT / "scenarios" / "diverging" / "unproven-gains.yaml"
LINUX = pytest.mark.skipif(not fork_is_safe(), reason="the log process needs os.fork (Linux)")


@pytest.fixture
def fresh_server():
    """No log server forked before the test: one forked in it inherits its monkeypatches; and
    none left after it."""
    log_process.stop_servers()
    yield
    log_process.stop_servers()


@pytest.fixture
def opened(monkeypatch) -> list:
    """The writers `execute` opens (`runner.open_log`), in order; ``w.pid`` is the server's
    process id while the run is open, recorded as ``(writer, pid)``."""
    import mjchain.runner as runner

    made: list = []

    def spy(*args, **kwargs):
        w = open_log(*args, **kwargs)
        made.append((w, getattr(w, "pid", None)))
        return w

    monkeypatch.setattr(runner, "open_log", spy)
    return made


def short(path: Path = PAPER, duration: float = 4.0) -> Scenario:
    text = path.read_text()
    lines = [
        f"duration: {duration}" if ln.startswith("duration:") else ln for ln in text.splitlines()
    ]
    return Scenario.from_text("\n".join(lines) + "\n", path)


def messages(path: Path) -> list[tuple[str, int, object]]:
    """Topic, log time and parsed JSON of every message, in file order (the fixed-width number
    fields' padding depends on how the ticks were split into blocks; the values do not)."""
    return [(m.topic, m.log_time, json.loads(m.data)) for m in iter_messages(path)]


def metadata(path: Path) -> dict[str, dict]:
    run = read_run(path)
    return {
        m: {k: v for k, v in info.items() if k != "wall_time"} for m, info in run.mode_info.items()
    }


@LINUX
def test_the_runner_logs_through_a_child_process_where_it_can(tmp_path, opened):
    execute(short(), ("sampled",), tmp_path / "a")
    execute(short(), ("sampled",), tmp_path / "b", log_process=False)
    made = [w for w, _ in opened]
    assert [type(w) for w in made] == [LogProcess, RunLogWriter]
    assert made[0].pid is None  # the run is over; the server stays for the next one
    assert sum(srv.usable for srv in log_process._SERVERS) == 1


@LINUX
@pytest.mark.parametrize("path", [PAPER, RUNAWAY], ids=["paper", "runaway"])
def test_the_child_writes_the_in_process_file_message_for_message(tmp_path, path):
    s = short(path, 4.0 if path == PAPER else 12.0)
    modes = ("ideal", "sampled", "mujoco")
    runs = {}
    for process in (True, False):
        out = tmp_path / str(process)
        runs[process] = execute(s, modes, out, log_process=process)
    a, b = tmp_path / "True" / LOG_NAME, tmp_path / "False" / LOG_NAME
    ma, mb = messages(a), messages(b)
    assert len(ma) == len(mb) > 0
    assert ma == mb  # topics, log times and JSON values, in order
    assert metadata(a) == metadata(b)
    summary = json.loads((tmp_path / "True" / "summary.json").read_text())
    assert diff_summaries(summary, read_run(a).recompute_summary()) == []
    if path == RUNAWAY:  # the streamed digital modes were cut at their runaway tick
        for m in ("sampled", "mujoco"):
            res = runs[True][0].results[m]
            assert res.status == "diverged" and res.message.startswith("runaway")
            assert read_run(a).modes[m].n == res.series.n < 12 * 100 + 1


@pytest.mark.parametrize("mode", ["sampled", "mujoco"])
def test_streamed_runaway_cut_equals_the_cut_after_the_run(mode):
    """The sink ends the run at the runaway tick (block by block); `bound_runaway` on the whole
    unstreamed series cuts at the same tick with the same message."""
    from mjchain.modes import get_mode
    from mjchain.runner import bound_runaway

    s = load_scenario(RUNAWAY)
    streamed = run_scenario(s, (mode,)).results[mode]
    whole = get_mode(mode)(s)  # no sink: runs to its own end
    cut = bound_runaway(s, whole)
    assert whole.series.n > cut.series.n  # it did run past the runaway tick
    assert streamed.status == cut.status == "diverged"
    assert streamed.message == cut.message
    assert streamed.end_time == cut.end_time
    assert streamed.series.n == cut.series.n
    for c in cut.series:
        assert (streamed.series[c] == cut.series[c]).all(), c
    if mode == "mujoco":
        assert streamed.info["saturated_ticks"] == cut.info["saturated_ticks"]


@LINUX
def test_a_failure_in_the_child_reaches_the_parent(tmp_path, monkeypatch, fresh_server):
    def broken(self, m, table):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(RunLogWriter, "add_table", broken)  # inherited by the forked child
    with pytest.raises(LogError, match="No space left on device"):
        execute(short(), ("sampled",), tmp_path / "r", log_process=True)
    assert list(tmp_path.iterdir()) == []  # the temporary folder is gone
    assert not log_process._EXITING  # the failed server was waited for
    assert not any(srv.busy for srv in log_process._SERVERS)


@LINUX
def test_the_child_finalizes_what_it_received_when_the_parent_is_closed(tmp_path):
    s = short()
    path = tmp_path / LOG_NAME
    w = LogProcess(path, s, versions(), ("sampled",))
    result = run_scenario(s, ("sampled",)).results["sampled"]
    w.add_mode(result)
    w.close()  # no summary, as when the parent dies: the child finalizes and renames
    run = read_run(path)
    assert run.summary is None and run.modes["sampled"].n == result.series.n
    w.close()  # idempotent
    with pytest.raises(LogError, match="closed"):
        w.add_mode(result)


@LINUX
def test_a_killed_parent_leaves_a_finalized_log_of_what_it_streamed(tmp_path):
    """SIGKILL the parent in the middle of a mujoco mode: the child reads the end of the pipe
    and finalizes the ticks it received (the run folder stays a temporary one)."""
    out = tmp_path / "r"
    long = tmp_path / "long.yaml"  # 120 s: the kill comes long before the end
    long.write_text(PAPER.read_text().replace("duration: 30.0", "duration: 120.0"))
    assert "duration: 120.0" in long.read_text()
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        from mjchain.runner import execute
        from mjchain.scenario import load_scenario
        s = load_scenario({str(long)!r})
        print("start", flush=True)
        execute(s, ("mujoco",), Path({str(out)!r}), log_process=True)
    """)
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )

    def parts() -> list[Path]:
        return list(tmp_path.glob(".r.tmp-*/run.mcap*"))

    def streamed() -> bool:  # 1 MiB of chunks reached the file: the mode is running
        return any(p.stat().st_size > 1 << 20 for p in parts() if p.exists())

    try:
        deadline = time.monotonic() + 120
        while not streamed():
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".r.tmp-*/run.mcap")):  # the orphaned child renames it
        assert time.monotonic() < deadline, parts()
        time.sleep(0.05)
    assert not out.exists()
    run = read_run(next(tmp_path.glob(".r.tmp-*/run.mcap")))
    assert run.summary is None
    n = run.modes["mujoco"].n
    assert 0 < n < 12001 and n % log_process_block() == 0  # whole blocks, as streamed
    assert "mjchain.mode.mujoco" not in run.metadata


def log_process_block() -> int:
    from mjchain.result import BLOCK_TICKS

    return BLOCK_TICKS


@LINUX
@pytest.mark.parametrize("mode", ["sampled", "mujoco"])
def test_a_signal_while_a_block_is_handed_over_interrupts_the_run_cleanly(
    tmp_path, monkeypatch, mode
):
    """SIGINT arrives while the second block goes down the pipe: it is sent whole, the mode
    ends ``interrupted`` there, and the log, the summary and the series agree."""
    add_table = LogProcess.add_table
    calls = []

    def add_table_and_signal(self, m, table):
        calls.append(len(table))
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)  # deferred until the block is sent
        add_table(self, m, table)

    monkeypatch.setattr(LogProcess, "add_table", add_table_and_signal)
    run, summary = execute(short(PAPER, 30.0), (mode,), tmp_path / "r", log_process=True)
    res = run.results[mode]
    assert res.status == "interrupted"
    assert res.series.n == sum(calls[:2]) == 512  # the two blocks the log received
    logged = read_run(tmp_path / "r" / LOG_NAME)
    assert logged.complete and logged.modes[mode].n == 512
    assert logged.mode_info[mode]["status"] == "interrupted"
    assert diff_summaries(summary, logged.recompute_summary()) == []


@LINUX
def test_a_message_cut_off_by_a_second_signal_fails_the_run_without_a_hang(tmp_path, monkeypatch):
    """A second signal raises inside the pipe write (the escape hatch): the child finalizes
    what it received, the run fails with `LogError` and leaves nothing behind."""
    from multiprocessing.connection import Connection

    send_bytes = Connection.send_bytes
    calls = []

    def cut_off(self, data, *args):
        calls.append(1)
        if len(calls) == 2:  # the second block's header went out, its bytes never do
            raise KeyboardInterrupt("second signal")
        send_bytes(self, data, *args)

    monkeypatch.setattr(Connection, "send_bytes", cut_off)
    signal.alarm(60)  # a hang fails the test instead of blocking the suite
    try:
        with pytest.raises(LogError, match="cut off"):
            execute(short(PAPER, 30.0), ("sampled",), tmp_path / "r", log_process=True)
    finally:
        signal.alarm(0)
    assert list(tmp_path.iterdir()) == []
    assert not log_process._EXITING and not any(srv.busy for srv in log_process._SERVERS)


@LINUX
def test_the_child_keeps_the_blocks_before_a_message_cut_off_by_eof(tmp_path):
    """The parent dies in the middle of a block's bytes: the child keeps the blocks it had
    whole, finalizes and renames the file."""
    import struct

    s = short()
    res = run_scenario(s, ("sampled",)).results["sampled"]
    names = tuple(res.series)
    table = np.stack([res.series[c] for c in names], axis=1).astype(float)
    path = tmp_path / LOG_NAME
    w = LogProcess(path, s, versions(), ("sampled",))
    w.begin_mode("sampled", names, {c: "float64" for c in names})
    w.add_table("sampled", table[:100])
    w.add_table("sampled", table[100:200])
    w.server.conn.send(("table", "sampled", table[200:300].shape))
    payload = table[200:300].tobytes()
    os.write(w.server.conn.fileno(), struct.pack("!i", len(payload)) + payload[:1000])
    w._abandon()  # EOF mid-message, as when the parent is killed
    run = read_run(path)
    assert run.summary is None and run.modes["sampled"].n == 200
    assert (run.modes["sampled"].x == res.series["x"][:200]).all()


@LINUX
def test_a_finished_mode_goes_to_the_child_in_bounded_pieces(tmp_path, monkeypatch):
    """`LogProcess.add_mode` (the ideal mode) sends `ENCODE_TICKS` ticks at a time, so the
    child's memory stays bounded on long runs; the file holds every tick."""
    from mjchain.log import ENCODE_TICKS

    s = short(PAPER, 100.0)
    res = run_scenario(s, ("sampled",)).results["sampled"]
    assert res.series.n == 10001 > 2 * ENCODE_TICKS
    sizes = []
    add_table = LogProcess.add_table

    def spy(self, m, table):
        sizes.append(len(table))
        add_table(self, m, table)

    monkeypatch.setattr(LogProcess, "add_table", spy)
    w = LogProcess(tmp_path / LOG_NAME, s, versions(), ("sampled",))
    w.add_mode(res)
    w.finish({})
    assert max(sizes) == ENCODE_TICKS and sum(sizes) == res.series.n
    assert read_run(tmp_path / LOG_NAME).modes["sampled"].n == res.series.n


@LINUX
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_real_signal_during_a_streamed_sampled_mode(tmp_path, sig):
    """`mjchain run` of a long sampled mode, signalled while it streams (the parent mostly
    waits on a full pipe then): exit 130, a complete folder, and the log equals the summary."""
    from conftest import signal_when

    scen = tmp_path / "long.yaml"
    scen.write_text(PAPER.read_text().replace("duration: 30.0", "duration: 3000.0"))
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjchain", "run", str(scen), "--mode", "sampled", "--out", str(out)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )

    def streaming() -> bool:  # 2 MiB of the log written: blocks are flowing
        return any(
            p.stat().st_size > 2 << 20
            for p in tmp_path.glob(".r.tmp-*/run.mcap.part")
            if p.exists()
        )

    stdout, stderr = signal_when(proc, streaming, sig, timeout=60, settle=0.0, poll=0.01)
    assert proc.returncode == 130, (stdout, stderr)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["modes"]["sampled"]["status"] == "interrupted"
    logged = read_run(out / LOG_NAME)
    assert logged.complete and 0 < logged.modes["sampled"].n < 300001
    assert diff_summaries(summary, logged.recompute_summary()) == []


@LINUX
def test_a_log_that_cannot_be_written_is_a_clear_cli_error(
    tmp_path, monkeypatch, capsys, fresh_server
):
    """`mjchain run` whose log child fails: exit 2 with the cause, no traceback, no folder."""
    from mjchain.cli import main

    def broken(self, m, table):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(RunLogWriter, "add_table", broken)  # inherited by the forked child
    out = tmp_path / "r"
    assert main(["run", str(PAPER), "--mode", "sampled", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjchain: error: ") and "No space left on device" in err
    assert "Traceback" not in err and not out.exists()


@LINUX
def test_runs_share_one_server_and_a_forked_process_gets_its_own(tmp_path, opened):
    """One log server serves a process's runs one after another (one fork, not one per run);
    a process forked from it (a suite worker) forks a server of its own."""
    for name in ("a", "b"):
        execute(short(), ("sampled",), tmp_path / name, log_process=True)
    pids = [pid for _, pid in opened]
    assert pids[0] == pids[1] is not None
    assert messages(tmp_path / "a" / LOG_NAME) == messages(tmp_path / "b" / LOG_NAME)
    child = os.fork()
    if child == 0:  # a worker: its own server, its run logged in full
        code = 1
        try:
            execute(short(), ("sampled",), tmp_path / "c", log_process=True)
            (tmp_path / "pid").write_text(str(opened[-1][1]))
            code = 0
        finally:
            os._exit(code)
    assert os.waitpid(child, 0)[1] == 0
    assert int((tmp_path / "pid").read_text()) not in (pids[0], None)
    assert messages(tmp_path / "c" / LOG_NAME) == messages(tmp_path / "a" / LOG_NAME)


@LINUX
def test_the_server_follows_the_working_directory_and_the_defaults(tmp_path, monkeypatch):
    """The server was forked in another folder and with other module defaults: a relative run
    folder and the compression of the moment still apply."""
    from mjchain import log as mlog

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    execute(short(), ("sampled",), Path("out"), log_process=True)
    monkeypatch.chdir(tmp_path / "b")
    monkeypatch.setattr(mlog, "COMPRESSION", "none")
    execute(short(), ("sampled",), Path("out"), log_process=True)
    a, b = tmp_path / "a" / "out" / LOG_NAME, tmp_path / "b" / "out" / LOG_NAME
    assert messages(a) == messages(b)
    assert b.stat().st_size > 2 * a.stat().st_size  # uncompressed


@LINUX
def test_a_server_that_died_between_runs_is_replaced(tmp_path, opened):
    execute(short(), ("sampled",), tmp_path / "a", log_process=True)
    os.kill(opened[0][1], signal.SIGKILL)
    time.sleep(0.1)
    execute(short(), ("sampled",), tmp_path / "b", log_process=True)  # not a LogError
    assert opened[1][1] != opened[0][1]
    assert read_run(tmp_path / "b" / LOG_NAME).complete


@LINUX
def test_a_forked_sibling_does_not_hold_the_server_open(tmp_path):
    """A process forked while a server exists (a suite worker, any fork) closes its copies of
    the server's pipe: stopping the server does not wait for the sibling."""
    execute(short(), ("sampled",), tmp_path / "a", log_process=True)
    assert log_process._SERVERS
    sibling = os.fork()
    if sibling == 0:
        time.sleep(5)
        os._exit(0)
    try:
        t0 = time.monotonic()
        log_process.stop_servers()
        assert time.monotonic() - t0 < 2.0
    finally:
        os.kill(sibling, signal.SIGKILL)
        os.waitpid(sibling, 0)
