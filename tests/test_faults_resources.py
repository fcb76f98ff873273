"""Fault injection, resources and signals: work and memory bounded before they start, a full
disk, names too long, a matplotlib backend that does not exist, MuJoCo's log file, what a
kill -9 leaves, SIGHUP and SIGTERM at any phase. Recorded in the table of docs/faults.md with
the cases of tests/test_faults.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT
from test_faults import RECORD, TIMEOUT, Case, Result, table, text_of

FAMILY = "resources and signals"
DIFFDRIVE = ROOT / "models" / "diffdrive.xml"


@pytest.fixture(scope="module", autouse=True)
def _write_table():
    yield
    where = os.environ.get("MJCHAIN_FAULT_TABLE")
    if where and RECORD:
        Path(where).write_text(table())


def mj(*args, cwd: Path | None = None, env=None, timeout: float = TIMEOUT, stdout=None):
    """``mjchain ARGS`` in a subprocess."""
    try:
        p = subprocess.run(
            [sys.executable, "-m", "mjchain", *map(str, args)],
            stdout=stdout if stdout is not None else subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, timeout=timeout, cwd=cwd,
            env={**os.environ, "MPLBACKEND": "Agg", **(env or {})},
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        RECORD.append(Case(FAMILY, " ".join(map(str, args[:2])), False, False, True))
        pytest.fail(f"{args}: no answer within {timeout} s")
    return Result(p.returncode, p.stdout or "", p.stderr)


def one_line(r: Result, code: int, *says: str) -> bool:
    """Exit ``code``, one line on stderr saying each of ``says``, no traceback."""
    lines = [x for x in r.err.splitlines() if x.strip()]
    return (
        r.code == code
        and len(lines) == 1
        and "Traceback" not in r.err
        and all(s in lines[0] for s in says)
    )


def record(name: str, ok: bool, r: Result, lost: int = 0) -> None:
    tb = "Traceback" in r.err
    RECORD.append(Case(FAMILY, name, ok and not tb, tb, False, lost))
    assert ok and not tb, f"{name}: exit {r.code}\n{r.out}\n{r.err}"


@pytest.fixture(scope="module")
def line(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("line") / "line.yaml"
    path.write_text(text_of("line-exp", 2.0))
    return path


def model_with(folder: Path, name: str, *, timestep: str | None = None, extra: str = "") -> Path:
    text = DIFFDRIVE.read_text()
    if timestep is not None:
        text = text.replace('timestep="0.002"', f'timestep="{timestep}"')
    if extra:
        i = text.rindex("</worldbody>")
        text = text[:i] + extra + text[i:]
    path = folder / name
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- work bounded


@pytest.mark.slow
def test_a_tiny_timestep_is_refused_before_stepping(tmp_path, line):
    """timestep 1e-7 hung check-robot and run (10⁷ settling steps, 10⁵ a tick)."""
    tiny = model_with(tmp_path, "tiny.xml", timestep="1e-7")
    t0 = time.monotonic()
    r = mj("check-robot", tiny, timeout=60)
    record("check-robot: timestep 1e-7", one_line(r, 2, "tiny.xml", "timestep", "1e+07 steps"), r)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(line.read_text() + f"mujoco: {{model: {tiny}}}\n")
    r = mj("run", scenario, "--out", tmp_path / "out", timeout=60)
    ok = one_line(r, 2, "mujoco.model", "timestep") and not (tmp_path / "out").exists()
    record("run: a model of timestep 1e-7", ok and time.monotonic() - t0 < 60, r)


@pytest.mark.slow
def test_a_run_of_too_many_physics_steps_is_refused_with_the_count(tmp_path, line):
    """A timestep the settling takes (1e-6 s) on a 2000 s run: 2·10⁹ physics steps."""
    small = model_with(tmp_path, "small.xml", timestep="1e-5")
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        line.read_text().replace("duration: 2.0", "duration: 2000.0")
        + f"mujoco: {{model: {small}}}\n"
    )
    r = mj("run", scenario, "--out", tmp_path / "out", "--mode", "mujoco", timeout=60)
    ok = one_line(r, 2, "at most 1e+08 physics steps per run", "200001 ticks × 1000 steps")
    record("run: 2e8 physics steps", ok, r)


@pytest.mark.slow
def test_check_robot_refuses_a_validation_of_too_many_steps(tmp_path):
    r = mj("check-robot", model_with(tmp_path, "t.xml", timestep="2e-6"), timeout=60)
    record("check-robot: timestep 2e-6", one_line(r, 2, "at most 4e+06", "1e+07 steps"), r)


@pytest.mark.slow
def test_ten_thousand_extra_bodies_are_one_line(tmp_path, line):
    bodies = "".join(
        f'<body name="x{i}" pos="{10 + i * 0.01} 5 0.1"><geom type="sphere" size="0.001" '
        'contype="0" conaffinity="0"/></body>'
        for i in range(10_000)
    )
    many = model_with(tmp_path, "many.xml", extra=bodies)
    r = mj("check-robot", many, timeout=120)
    record("check-robot: 10,000 bodies", one_line(r, 2, "many.xml", "MuJoCo cannot simulate"), r)


# --------------------------------------------------------------------------- memory bounded


@pytest.mark.slow
def test_a_run_too_large_for_memory_is_refused_with_the_estimate(tmp_path, line):
    """10⁷ ticks grew to 9.5 GB; refused now with the estimate, before anything is built."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(line.read_text().replace("duration: 2.0", "duration: 100000.0"))
    r = mj("run", scenario, "--out", tmp_path / "out", env={"MJCHAIN_MEMORY_LIMIT": "4e9"})
    ok = one_line(r, 2, "fits in 4 GB (MJCHAIN_MEMORY_LIMIT)", "10000001 ticks", "about 82 GB")
    record("run: 10^7 ticks", ok and not (tmp_path / "out").exists(), r)


@pytest.mark.slow
def test_a_sweep_grid_too_large_for_memory_is_refused_before_a_point_is_built(tmp_path, line):
    """10⁶ grid points grew to 5.3 GB; refused in about a second now."""
    axis = ", ".join(f"{i + 1}.0" for i in range(100))
    rates = ", ".join(f"{10 * (i + 1)}.0" for i in range(100))
    starts = ", ".join(f"{i}.5" for i in range(100))
    sweep = tmp_path / "big.yaml"
    sweep.write_text(
        f"name: big\nbase: {line}\nmodes: [sampled]\ngrid:\n  duration: [{axis}]\n"
        f"  control_rate: [{rates}]\n  robot.start.x: [{starts}]\n"
    )
    t0 = time.monotonic()
    r = mj("sweep", sweep, "--out", tmp_path / "out", env={"MJCHAIN_MEMORY_LIMIT": "2e9"})
    ok = one_line(r, 2, "1000000 grid points", "about 8 GB") and time.monotonic() - t0 < 30
    record("sweep: 10^6 grid points", ok and not (tmp_path / "out").exists(), r)


def test_a_batch_shrinks_to_what_fits():
    from mjchain.limits import BATCH_BYTES_PER_RUN_TICK, ResourceError, batch_runs

    os.environ["MJCHAIN_MEMORY_LIMIT"] = str(1000 * 3001 * BATCH_BYTES_PER_RUN_TICK)
    try:
        assert batch_runs("x", 3000, 2000) == 1000
        assert batch_runs("x", 30, 2000) == 2000
        with pytest.raises(ResourceError, match=r"about 0\.64 GB a run in a batch"):
            batch_runs("x", 10**7, 2000)
    finally:
        del os.environ["MJCHAIN_MEMORY_LIMIT"]
    RECORD.append(Case(FAMILY, "sweep: a batch shrinks to the memory", True, False, False))


# --------------------------------------------------------------------------- outputs


@pytest.mark.slow
def test_stdout_on_a_full_device_is_one_line(tmp_path):
    with open("/dev/full", "w") as full:
        for args in (("schema",), ("controllers",)):
            r = mj(*args, stdout=full)
            record(f"{args[0]} > /dev/full", one_line(r, 2, "standard output", "No space"), r)


@pytest.mark.slow
def test_an_output_name_too_long_is_one_line(tmp_path, line):
    long = tmp_path / ("a" * 300)
    r = mj("run", line, "--mode", "sampled", "--out", long)
    record("run --out NAME(300)", one_line(r, 2, "(", "characters)", "File name too long"), r)


@pytest.mark.slow
def test_an_mplbackend_matplotlib_refuses_is_one_line_before_work(tmp_path, line):
    for args in (("plot", tmp_path / "nothing"), ("suite", line, "--out", tmp_path / "s")):
        r = mj(*args, env={"MPLBACKEND": "bogus"})
        ok = one_line(r, 2, "MPLBACKEND='bogus'", "Agg") and not (tmp_path / "s").exists()
        record(f"MPLBACKEND=bogus {args[0]}", ok, r)


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs (root only), unmounted after."""
    disk = tmp_path / "disk"
    disk.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(disk)],
                       capture_output=True)  # fmt: skip
    if p.returncode != 0:
        pytest.skip("cannot mount a tmpfs (not root?)")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def _fill(disk: Path) -> None:
    with open(disk / "filler", "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass


@pytest.mark.slow
def test_a_full_disk_keeps_the_old_run_and_leaves_nothing_partial(small_disk, line, tmp_path):
    old = small_disk / "run"
    r = mj("run", line, "--mode", "sampled", "--out", old)
    assert r.code == 0, r.err
    before = (old / "summary.json").read_bytes()
    _fill(small_disk)
    for args in (("run", line, "--out", small_disk / "new"),
                 ("run", line, "--out", old, "--force")):  # fmt: skip
        r = mj(*args)
        left = [p.name for p in small_disk.iterdir() if p.name not in ("run", "filler")]
        # exit 2 when the disk is full before the run starts (its log cannot be opened), 1
        # when it fills during the run
        ok = one_line(r, r.code, "cannot be written")  # (the cause as the log's writer says it)
        ok = ok and r.code in (1, 2) and not left
        ok = ok and (old / "summary.json").read_bytes() == before
        record(f"{' '.join(map(str, args[3:])) or 'run'} on a full disk", ok, r, lost=int(not ok))
    r = mj("plot", old, "-o", small_disk / "figure.png")
    ok = one_line(r, 1, "figure.png", "No space") and not (small_disk / "figure.png").exists()
    ok = ok and not list(small_disk.glob("*.part"))
    record("plot on a full disk", ok, r)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"name: full\nbase: {line}\nmodes: [sampled]\nseeds: 2\n")
    r = mj("sweep", sweep, "--out", small_disk / "sweep")
    ok = r.code == 1 and "No space left on device" in r.err and "Traceback" not in r.err
    ok = ok and not list((small_disk / "sweep").glob("*.part"))
    record("sweep on a full disk", ok, r)


# --------------------------------------------------------------------------- what a kill leaves


@pytest.mark.slow
def test_the_temporaries_of_a_dead_process_are_cleaned_by_the_next_command(tmp_path, line):
    """kill -9 left .NAME.tmp-PID-N (a folder being built) and .NAME.old-PID-N (one being
    replaced): the next command on that output removes them (PID dead), or puts the old one
    back when the kill came between the two renames; a live PID's and other names are kept."""
    dead = 2**22 + 12345  # above the kernel's pid_max: no live process has it
    live = os.getpid()
    out = tmp_path / "run"
    r = mj("run", line, "--mode", "sampled", "--out", out)
    assert r.code == 0, r.err
    stale = [tmp_path / f".run.tmp-{dead}-1", tmp_path / f".run.old-{dead}-2"]
    kept = [tmp_path / f".run.tmp-{live}-3", tmp_path / f".other.tmp-{dead}-4"]
    for p in stale + kept:
        p.mkdir()
        (p / "summary.json").write_text("{}")
    (tmp_path / ".precious.txt").write_text("not mjchain's")
    r = mj("run", line, "--mode", "sampled", "--out", out, "--force")
    ok = r.code == 0 and not any(p.exists() for p in stale) and all(p.exists() for p in kept)
    ok = ok and (tmp_path / ".precious.txt").exists()
    record("run: a killed run's .run.tmp-PID-*", ok, r)
    # killed between its renames: the old folder is put back, not removed
    out.rename(tmp_path / f".run.old-{dead}-5")
    r = mj("run", line, "--mode", "sampled", "--out", out)
    ok = r.code == 2 and "output folder exists" in r.err and (out / "run.mcap").is_file()
    record("run: a killed run's .run.old-PID-* put back", ok, r)


def test_a_killed_renders_temporary_is_cleaned(tmp_path):
    from mjchain.outputs import clean_stale

    dead = 2**22 + 12345
    video = tmp_path / "v.mp4"
    stale, other = tmp_path / f".v.tmp-{dead}.mp4", tmp_path / f".w.tmp-{dead}.mp4"
    stale.write_bytes(b"half a video")
    other.write_bytes(b"another's")
    removed = clean_stale(video)
    ok = removed == [stale] and not stale.exists() and other.exists()
    RECORD.append(Case(FAMILY, "render: a killed render's .v.tmp-PID.mp4", ok, False, False))
    assert ok, removed


@pytest.mark.slow
def test_mujoco_never_writes_its_log_file_in_the_working_folder(tmp_path):
    code = (
        "from mjchain.robot import DiffDriveRobot\n"
        "r = DiffDriveRobot()\n"
        "r.set_wheel_speeds(float('nan'), 0.0)\n"
        "r.step(5)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=TIMEOUT)  # fmt: skip
    r = Result(p.returncode, p.stdout, p.stderr)
    ok = r.code == 0 and not (tmp_path / "MUJOCO_LOG.TXT").exists() and "MuJoCo: Nan" in r.err
    record("MuJoCo warning: no MUJOCO_LOG.TXT", ok, r)


# --------------------------------------------------------------------------- signals


def _start(args, cwd=None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "mjchain", *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGTERM])
def test_a_signal_ends_a_run_as_sigint_does(tmp_path, sig):
    """SIGHUP was fatal (exit -1): it ends the mode interrupted, the folder complete, 130."""
    path = tmp_path / "long.yaml"
    path.write_text(  # a mujoco mode of about 30 s (10 Hz: 50 physics steps a tick)
        "name: long\nduration: 3000.0\ncontrol_rate: 10.0\n"
        "robot: {start: {x: -0.5, y: -0.4, theta: 0.3}}\n"
        "reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5, "
        "radius: 1.0}\ncontroller: {kind: practical}\n"
    )
    out = tmp_path / "out"
    p = _start(["run", path, "--out", out, "--mode", "mujoco"])
    t0 = time.monotonic()
    while not list(tmp_path.glob(".out.tmp-*")) and time.monotonic() - t0 < TIMEOUT:
        time.sleep(0.05)  # the run folder is being built: the mode starts
    time.sleep(1.5)
    p.send_signal(sig)
    _, err = p.communicate(timeout=TIMEOUT)
    r = Result(p.returncode, "", err)
    summary = json.loads((out / "summary.json").read_text()) if out.exists() else {}
    mode = summary.get("modes", {}).get("mujoco", {})
    ok = r.code == 130 and mode.get("status") == "interrupted" and mode["end_time"] < 3000.0
    record(f"run: {sig.name}", ok, r)


@pytest.mark.slow
def test_a_signal_in_the_leaderboards_last_phase_ends_130_and_resume_is_identical(tmp_path):
    """SIGTERM while the leaderboard's tables were written exited -15; now the tables are
    written whole, the command exits 130, and --resume writes the same tables."""
    from test_faults import _csv, _small_leaderboard

    board = _small_leaderboard(tmp_path / "board")
    args = ["leaderboard", "--scenarios", board, "--mode", "sampled", "--jobs", "1"]
    ref = tmp_path / "ref"
    r = mj(*args, "--out", ref)
    assert r.code == 0, r.err
    # the same, with a SIGTERM to itself as the last phase starts
    code = (
        "import os, signal, sys\n"
        "import mjchain.studies.leaderboard as lb\n"
        "real = lb.write_leaderboard\n"
        "def hit(*a, **k):\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    return real(*a, **k)\n"
        "lb.write_leaderboard = hit\n"
        "from mjchain.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-c", code, *map(str, args), "--out", str(out)],
                       capture_output=True, text=True, timeout=TIMEOUT,
                       env={**os.environ, "MPLBACKEND": "Agg"})  # fmt: skip
    r = Result(p.returncode, p.stdout, p.stderr)
    ok = r.code == 130 and "--resume" in r.err and (out / "leaderboard.csv").is_file()
    record("leaderboard: SIGTERM in its last phase", ok, r)
    r = mj(*args, "--out", out, "--resume")
    same = all(_csv(out / n) == _csv(ref / n) for n in ("summary.csv", "leaderboard.csv"))
    record("leaderboard --resume after it", r.code == 0 and same, r, lost=int(not same))
