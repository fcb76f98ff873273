"""Fault injection: every command and API entry given what a hostile user gives it.

Each case runs the real command line (a subprocess) or the public API and records what came
out: clean (the expected exit code, a short error naming what is wrong, no traceback), a
traceback, a hang (no answer within its bound), or finished work lost (a run killed with
SIGKILL at a random point, then resumed, compared with an uninterrupted run). The table of
docs/faults.md is this module's record (``MJCHAIN_FAULT_TABLE=FILE pytest tests/test_faults.py``
writes it).
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import random
import re
import signal
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import PAPER, ROOT

import mjchain
from mjchain.cli import main
from mjchain.errors import MjchainError
from mjchain.outputs import LOCK_NAME
from mjchain.render import MAX_FRAMES

DIVERGING = ROOT / "scenarios" / "diverging"
LEADERBOARD = ROOT / "scenarios" / "leaderboard"
ROOT_USER = os.geteuid() == 0
TIMEOUT = 120  # s, any one command
RNG = random.Random(23)  # the kill points: random, and the same on every run
INTERNALS = ("Traceback", "constrained-int", "Tuple should have", "List should have", "pydantic")

# --------------------------------------------------------------------------- the record


@dataclass
class Case:
    family: str
    name: str
    clean: bool
    traceback: bool
    hang: bool
    lost: int = 0


RECORD: list[Case] = []
FAMILIES = (
    "bad sweep and scenario files",
    "sweep faults",
    "render",
    "diff / verify / load_run / plot",
    "Python API",
    "leaderboard and suites",
    "outputs unwritable",
)


def table() -> str:
    """The record as the Markdown table of docs/faults.md."""
    out = "| family | cases | clean | tracebacks | hangs | work lost |\n"
    out += "| --- | --- | --- | --- | --- | --- |\n"
    others = [f for f in dict.fromkeys(c.family for c in RECORD) if f not in FAMILIES]
    for fam in (*FAMILIES, *others):  # others: the families of tests/test_newuser.py
        cases = [c for c in RECORD if c.family == fam]
        if cases:
            lost = sum(c.lost for c in cases)
            out += (
                f"| {fam} | {len(cases)} | {sum(c.clean for c in cases)} | "
                f"{sum(c.traceback for c in cases)} | {sum(c.hang for c in cases)} | "
                f"{lost or 0} |\n"
            )
    return out


@pytest.fixture(scope="module", autouse=True)
def _write_table():
    yield
    where = os.environ.get("MJCHAIN_FAULT_TABLE")
    if where and RECORD:
        Path(where).write_text(table())


@dataclass
class Result:
    code: int | None
    out: str
    err: str

    @property
    def lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


def cli(family: str, name: str, *args, code: int = 2, sub: bool = False, env=None):
    """Run ``mjchain ARGS`` and record and check the case: exit ``code``; for an error, one
    short line on stderr (no traceback, no library internals).

    In this process (`mjchain.cli.main`, stdout and stderr captured: an exception out of it is
    the traceback a user would see), or with ``sub`` as a subprocess (a command whose
    processes, environment or signals matter).
    """
    if sub:
        try:
            p = subprocess.run(
                [sys.executable, "-m", "mjchain", *map(str, args)],
                capture_output=True,
                text=True,
                timeout=TIMEOUT,
                env={**os.environ, **(env or {})},
            )
        except subprocess.TimeoutExpired:
            RECORD.append(Case(family, name, False, False, True))
            pytest.fail(f"{name}: no answer within {TIMEOUT} s")
        r = Result(p.returncode, p.stdout, p.stderr)
    else:
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main([str(a) for a in args])
            except BaseException:
                rc = None
                err.write("Traceback (most recent call last):\n" + traceback.format_exc())
        r = Result(rc, out.getvalue(), err.getvalue())
    tb = "Traceback" in r.err
    ok = r.code == code and not tb
    if code == 2:
        ok = ok and len(r.lines) == 1 and len(r.lines[0]) < 600
        ok = ok and not any(s in r.err for s in INTERNALS)
    RECORD.append(Case(family, name, ok, tb, False))
    assert ok, f"{name}: exit {r.code}\n{r.err}"
    return r


def api(name: str, call, error=MjchainError):
    """Call the Python API; record and check that it raises ``error`` with a one-line message."""
    try:
        call()
    except error as exc:
        clean = "\n" not in str(exc) and not any(s in str(exc) for s in INTERNALS)
        RECORD.append(Case("Python API", name, clean, False, False))
        assert clean, str(exc)
        return exc
    except Exception as exc:  # a raw error: the case is a defect
        RECORD.append(Case("Python API", name, False, True, False))
        raise AssertionError(f"{name}: {type(exc).__name__}: {exc}") from exc
    RECORD.append(Case("Python API", name, False, False, False))
    pytest.fail(f"{name}: no error")


def text_of(name: str, duration: float, **changes) -> str:
    text = PAPER[name].read_text()
    for key, value in {"duration": duration, **changes}.items():
        text, n = re.subn(rf"^{key}: .*$", f"{key}: {value}", text, flags=re.M)
        if n == 0:
            text += f"{key}: {value}\n"
    return text


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("faults")


@pytest.fixture(scope="module")
def afile(work) -> Path:
    """A plain file, where a folder is expected (``--out FILE/sub``)."""
    f = work / "a-file"
    f.write_text("not a folder\n")
    return f


@pytest.fixture(scope="module")
def readonly(work) -> Path:
    """A folder this process cannot write in (chmod for a user; a read-only system folder for
    root, whom chmod does not stop)."""
    if not ROOT_USER:
        d = work / "read-only"
        d.mkdir()
        d.chmod(0o555)
        return d
    for d in (Path("/sys/kernel"), Path("/proc/sys")):
        try:
            (d / ".mjchain-probe").touch()
        except OSError:
            return d
    pytest.skip("no folder root cannot write")


@pytest.fixture(scope="module")
def scenario(work) -> Path:
    p = work / "line.yaml"
    p.write_text(text_of("line-exp", 3.0))
    return p


@pytest.fixture(scope="module")
def logged(work, scenario) -> Path:
    """A run folder with a sampled and a mujoco mode (3 s)."""
    run = mjchain.run(scenario, modes=["sampled", "mujoco"], log_dir=work / "logged")
    return run.path


# --------------------------------------------------------------------------- files


def _nested(depth: int) -> str:
    return "[" * depth + "]" * depth


BAD_FILES = {
    # name: (file text, what the one line must say)
    "nested-list-500": (
        "name: x\nbase: b.yaml\nseeds: " + _nested(500) + "\n",
        "levels of nested lists and mappings",
    ),
    "nested-list-300": (
        "name: x\nbase: b.yaml\nseeds: " + _nested(300) + "\n",
        "levels of nested lists and mappings",
    ),
    "nested-mapping-60": (
        "name: x\nbase: b.yaml\ngrid: " + "{a: " * 60 + "1" + "}" * 60 + "\n",
        "levels of nested lists and mappings",
    ),
    "seeds-negative": ("name: x\nbase: {base}\nseeds: [-1, 2]\n", "seeds.0"),
    "seeds-zero": ("name: x\nbase: {base}\nseeds: 0\n", "seeds"),
    "seeds-text": ("name: x\nbase: {base}\nseeds: abc\n", "expected an integer or a list"),
    "modes-unknown": ("name: x\nbase: {base}\nmodes: [warp]\n", "modes.0"),
    "modes-empty": ("name: x\nbase: {base}\nmodes: []\n", "at least 1 item"),
    "modes-int": ("name: x\nbase: {base}\nmodes: 5\n", "modes"),
    "grid-list": ("name: x\nbase: {base}\ngrid: [1, 2]\n", "grid"),
    "grid-empty-axis": ("name: x\nbase: {base}\ngrid:\n  duration: []\n", "at least 1 item"),
    "duration-1e12": (
        "name: x\nbase: {base}\ngrid:\n  duration: [1.0e12]\n",
        "duration × control_rate ≤ 10000000 control ticks",
    ),
    "huge-grid": (
        "name: x\nbase: {base}\ngrid:\n  duration: [1.0, 2.0]\nseeds: 1000000\n",
        "expected at most 1000000 runs",
    ),
    "binary": ("\x00\x01\x02\xff", "x"),
    "not-a-mapping": ("- 1\n- 2\n", "expected a YAML mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_sweep_files_are_one_line_exit_2(case, work):
    text, says = BAD_FILES[case]
    path = work / f"sweep-{case}.yaml"
    if case == "binary":
        path.write_bytes(text.encode("latin-1"))
    else:
        path.write_text(text.replace("{base}", str(PAPER["line-exp"])))
    r = cli(FAMILIES[0], case, "sweep", path, "--out", work / f"out-{case}")
    assert str(path) in r.err and says in r.err, r.err
    assert not (work / f"out-{case}").exists()


def test_bad_scenario_files(work):
    fam = FAMILIES[0]
    deep = work / "deep.yaml"
    deep.write_text(text_of("line-exp", 3.0, description=_nested(500)))
    r = cli(fam, "scenario nested 500", "validate", deep)
    assert "levels of nested" in r.err
    huge = work / "huge.yaml"
    huge.write_text(text_of("line-exp", 3.0) + "# " + "x" * (1 << 20) + "\n")
    r = cli(fam, "scenario huge", "run", huge, "--out", work / "huge-out")
    assert "expected at most 1048576 bytes" in r.err and not (work / "huge-out").exists()
    cut = work / "cut.yaml"
    full = text_of("line-exp", 3.0)
    cut.write_text(full[: len(full) // 3])
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["validate", str(cut)])  # every missing field, one line each
    ok = (
        rc == 2
        and err.getvalue()
        and all(line.startswith(str(cut)) for line in err.getvalue().splitlines())
    )
    RECORD.append(Case(fam, "scenario truncated", bool(ok), False, False))
    assert ok, err.getvalue()
    wrong = work / "wrong.yaml"
    wrong.write_text(text_of("line-exp", "[1, 2]"))
    r = cli(fam, "scenario wrong type", "validate", wrong)
    assert "duration" in r.err and "expected a number" in r.err
    exp = work / "exponent.yaml"  # YAML 1.2 numbers: 1e-3 is a float
    exp.write_text(text_of("line-exp", 3.0).replace("settle_time: 5.0", "settle_time: 1e0"))
    cli(fam, "scenario 1e0 is a number", "validate", exp, code=0)


# --------------------------------------------------------------------------- arguments


def test_options_out_of_range_are_refused_at_the_door(work, scenario, logged):
    fam = FAMILIES[1]
    sweep = ROOT / "scenarios" / "sweeps" / "smoke.yaml"
    r = cli(fam, "--jobs -4", "sweep", sweep, "--jobs", "-4", "--out", work / "j")
    assert "--jobs: expected an integer ≥ 1, got '-4'" in r.err
    r = cli(fam, "--log -1", "sweep", sweep, "--log", "-1", "--out", work / "j")
    assert "--log: expected an integer ≥ 0, got '-1'" in r.err
    cli(fam, "--dask not a url", "sweep", sweep, "--dask", "not a url", "--out", work / "j")
    cli(FAMILIES[5], "suite --jobs 0", "suite", scenario, "--jobs", "0", "--out", work / "j")
    cli(FAMILIES[5], "leaderboard --jobs x", "leaderboard", "--jobs", "x", "--out", work / "j")
    cli(FAMILIES[3], "diff --rtol -1", "diff", work, work, "--rtol", "-1")
    assert not (work / "j").exists()


def test_the_python_api_refuses_bad_arguments_with_its_own_error(work, scenario, logged):
    from mjchain.render import render_run
    from mjchain.suite import run_suite
    from mjchain.sweep import load_sweep, run_sweep

    e = api("run(modes=5)", lambda: mjchain.run(scenario, modes=5))
    assert isinstance(e, TypeError | ValueError) and "modes" in str(e)
    api("run(modes=['warp'])", lambda: mjchain.run(scenario, modes=["warp"]))
    api("run(3)", lambda: mjchain.run(3))
    api("run(log_dir=3)", lambda: mjchain.run(scenario, log_dir=3))
    api("load_run(3)", lambda: mjchain.load_run(3))
    api("load_run(missing)", lambda: mjchain.load_run(work / "missing"))
    api("load_scenario(None)", lambda: mjchain.load_scenario(None))
    api("run_suite(jobs=-4)", lambda: run_suite([scenario], work / "s", jobs=-4))
    api("run_suite(path)", lambda: run_suite(scenario, work / "s"))
    api("run_suite(modes='x')", lambda: run_suite([scenario], work / "s", modes=("warp",)))
    sweep = load_sweep(ROOT / "scenarios" / "sweeps" / "smoke.yaml")
    api("run_sweep(jobs=0)", lambda: run_sweep(sweep, work / "w", jobs=0))
    api("run_sweep(log_runs=-1)", lambda: run_sweep(sweep, work / "w", log_runs=-1))
    api("render_run(fps='x')", lambda: render_run(logged, work / "x.gif", fps="x"))
    api("render_run(size=3)", lambda: render_run(logged, work / "x.gif", size=3))
    garbage = work / "garbage.mcap"
    garbage.write_bytes(os.urandom(4096))
    api("load_run(garbage)", lambda: mjchain.load_run(garbage))
    assert not (work / "s").exists() and not (work / "w").exists()


# --------------------------------------------------------------------------- outputs


def test_every_commands_outputs_unwritable_are_refused_before_work(
    work, afile, readonly, scenario, logged
):
    fam = FAMILIES[6]
    sub = afile / "sub"
    cases = {
        "run --out FILE/sub": ("run", scenario, "--out", sub),
        "run --out read-only": ("run", scenario, "--out", readonly / "r"),
        "suite --out FILE/sub": ("suite", scenario, "--out", sub),
        "suite --out read-only": ("suite", scenario, "--out", readonly / "s"),
        "sweep --out FILE/sub": ("sweep", ROOT / "scenarios/sweeps/smoke.yaml", "--out", sub),
        "sweep --out FILE": ("sweep", ROOT / "scenarios/sweeps/smoke.yaml", "--out", afile),
        "leaderboard --out FILE/sub": ("leaderboard", "--out", sub),
        "peaking --out FILE/sub": ("peaking", "--out", sub),
        "reproduce --out FILE/sub": ("reproduce", "--out", sub),
        "plot -o /nonexistent": ("plot", logged, "-o", "/nonexistent/p.png"),
        "plot -o FILE/p.png": ("plot", logged, "-o", afile / "p.png"),
        "plot -o read-only": ("plot", logged, "-o", readonly / "p.png"),
        "render -o FILE/x.gif": ("render", logged, "-o", afile / "x.gif"),
        "render -o read-only": ("render", logged, "-o", readonly / "x.mp4"),
        "render -o a folder": ("render", logged, "-o", work),
        "claims --out FILE/c.md": ("claims", "--paper", work / "paper", "--out", sub / "c.md"),
    }
    (work / "paper" / "runs").mkdir(parents=True)
    for name, args in cases.items():
        r = cli(fam, name, *args)
        assert "cannot be written" in r.err or "expected" in r.err, (name, r.err)
    assert afile.read_text() == "not a folder\n"
    assert sorted(p.name for p in logged.iterdir()) == ["run.mcap", "summary.json"]


# --------------------------------------------------------------------------- render


def test_render_bounds_its_work_and_refuses_before_it(work, logged):
    fam = FAMILIES[2]
    out = work / "r.gif"
    r = cli(fam, "--speed 1e-6", "render", logged, "-o", out, "--speed", "0.000001")
    assert f"expected at most {MAX_FRAMES} frames" in r.err
    r = cli(fam, "GIF too big", "render", logged, "-o", out, "--size", "4096x4096", "--fps", "60")
    assert "a GIF holds every frame" in r.err
    cli(fam, "--fps 0", "render", logged, "-o", out, "--fps", "0")
    cli(fam, "--speed nan", "render", logged, "-o", out, "--speed", "nan")
    cli(fam, "--size 3x3", "render", logged, "-o", out, "--size", "3x3")
    cli(fam, "--from after the end", "render", logged, "-o", out, "--from", "100")
    cli(fam, "not a run", "render", work / "nothing", "-o", out)
    r = cli(fam, "MUJOCO_GL=none", "render", logged, "-o", out, sub=True, env={"MUJOCO_GL": "none"})
    assert "MUJOCO_GL='none'" in r.err
    r = cli(
        fam, "a small GIF", "render", logged, "-o", out, "--size", "64x48", "--fps", "5", code=0
    )
    assert out.stat().st_size > 0 and "15 frames" in r.out
    assert not [p for p in work.iterdir() if ".tmp-" in p.name]


# --------------------------------------------------------------------------- logs, figures


def test_non_finite_runs_record_every_mode_and_plot_what_is_finite(work):
    fam = FAMILIES[3]
    out = work / "diverging"
    cli(
        FAMILIES[5], "suite scenarios/diverging", "suite", DIVERGING, "--out", out, code=0, sub=True
    )
    with open(out / "summary.csv") as f:
        rows = {(r["scenario"], r["mode"]): r["status"] for r in csv.DictReader(f)}
    assert rows[("diverging-non-finite", "ideal")] == "stalled"
    assert rows[("diverging-non-finite", "sampled")] == "diverged"
    assert rows[("diverging-non-finite", "mujoco")] == "diverged"
    assert "error" not in rows.values()
    run = out / "runs" / "diverging-non-finite"
    assert (run / "figure.png").stat().st_size > 10_000
    cli(fam, "plot a non-finite run", "plot", run, "-o", work / "nf.png", code=0)
    assert (work / "nf.png").stat().st_size > 10_000


def test_logs_cut_garbage_and_folders(work, logged):
    fam = FAMILIES[3]
    cut = work / "cut.mcap"
    data = (logged / "run.mcap").read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    r = subprocess.run(
        [sys.executable, "-m", "mjchain", "plot", str(cut), "-o", str(work / "cut.png")],
        capture_output=True,
        text=True,
    )
    ok = r.returncode in (0, 2) and "Traceback" not in r.stderr
    RECORD.append(Case(fam, "plot a cut log", ok, "Traceback" in r.stderr, False))
    assert ok, r.stderr
    garbage = work / "g.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + os.urandom(2000))
    cli(fam, "verify garbage", "verify", garbage)
    cli(fam, "plot garbage", "plot", garbage, "-o", work / "g.png")
    cli(fam, "verify a folder without a log", "verify", work)
    cli(fam, "diff not results", "diff", work / "nothing", logged)


# --------------------------------------------------------------------------- processes


def group(pgid: int) -> list[int]:
    """The live processes of process group ``pgid`` (a command and every descendant it made:
    the commands are started in a session of their own)."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            out.append(int(d))
    return out


def kill9(cmd: list, at: float, ready) -> int:
    """Start ``mjchain CMD``, SIGKILL it ``at`` s after ``ready()``; the processes of its group
    still alive 2 s later."""
    p = subprocess.Popen(
        [sys.executable, "-m", "mjchain", *map(str, cmd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not ready() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(at)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
        deadline = time.monotonic() + 2.0
        while group(p.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = group(p.pid)
        for pid in left:  # do not leave them to the next test
            os.kill(pid, signal.SIGKILL)
        return len(left)
    finally:
        if p.poll() is None:
            p.kill()


def _csv(path: Path, drop=("wall_time",)) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


SMALL_SWEEP = """\
name: faults
base: {base}
modes: [ideal, sampled]
grid:
  duration: [2.0]
  controller.k1: [0.5, 0.6]
seeds: 4
"""


@pytest.mark.skipif(sys.platform != "linux", reason="counts processes through /proc")
def test_sweep_killed_at_random_points_resumes_to_the_uninterrupted_rows(work):
    fam = FAMILIES[1]
    sweep = work / "faults-sweep.yaml"
    sweep.write_text(SMALL_SWEEP.format(base=PAPER["line-exp"]))
    ref = work / "sweep-ref"
    # the uninterrupted run, and meanwhile a second sweep with --force on its folder
    t0 = time.monotonic()
    p = subprocess.Popen(
        [sys.executable, "-m", "mjchain", "sweep", str(sweep), "--out", str(ref), "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    while not (ref / "sweep.json").exists() and p.poll() is None:
        time.sleep(0.02)
    r = cli(fam, "a second sweep --force on one --out", "sweep", sweep, "--out", ref, "--force")
    assert "in use by another mjchain process" in r.err
    assert p.wait(timeout=120) == 0, p.stderr.read()
    wall = time.monotonic() - t0
    expected = (ref / "runs.csv").read_text()
    assert len(expected.splitlines()) == 1 + 16
    for i, at in enumerate(sorted(RNG.uniform(0.0, 0.8 * wall) for _ in range(2))):
        out = work / f"sweep-killed-{i}"
        left = kill9(["sweep", sweep, "--out", out, "--jobs", "2"], at, lambda: True)
        RECORD.append(Case(fam, f"kill -9 at {at:.2f} s: orphans", left == 0, False, False))
        assert left == 0, f"{left} process(es) outlived the killed sweep"
        r = cli(
            fam,
            f"kill -9 at {at:.2f} s, --resume",
            "sweep",
            sweep,
            "--out",
            out,
            "--resume",
            "--jobs",
            "2",
            code=0,
        )
        got = (out / "runs.csv").read_text()
        lost = int(got != expected)
        RECORD.append(Case(fam, f"kill -9 at {at:.2f} s: rows", not lost, False, False, lost))
        assert got == expected
    # what is on disk counts without sweep.json too (a folder of an older version)
    out = work / "sweep-no-json"
    out.mkdir()
    cut = expected[: len(expected) * 2 // 3]
    (out / "runs.csv").write_text(cut)  # its last line cut mid-row
    r = cli(
        fam,
        "runs.csv without sweep.json, --resume",
        "sweep",
        sweep,
        "--out",
        out,
        "--resume",
        code=0,
    )
    kept = cut[: cut.rfind("\n") + 1].count("\n") - 1  # whole rows, the header aside
    assert f", {kept} kept" in r.out
    assert (out / "runs.csv").read_text() == expected


def _small_leaderboard(folder: Path) -> Path:
    """Two tasks × two controllers of the leaderboard, 3 s each, as scenario files."""
    import yaml

    from mjchain.studies.leaderboard import load_leaderboard

    board = load_leaderboard(LEADERBOARD / "leaderboard.yaml")
    for task in ("circle", "point"):
        (folder / task).mkdir(parents=True)
        for c in ("k_exponential", "kanayama"):
            data = {**board.scenario_data(task, c), "duration": 3.0}
            (folder / task / f"{c}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder


@pytest.mark.skipif(sys.platform != "linux", reason="counts processes through /proc")
def test_leaderboard_killed_leaves_no_orphan_and_resumes(work):
    fam = FAMILIES[5]
    board = _small_leaderboard(work / "board")
    args = ["leaderboard", "--scenarios", board, "--mode", "sampled", "--mode", "mujoco"]
    ref = work / "board-ref"
    t0 = time.monotonic()
    cli(fam, "leaderboard", *args, "--out", ref, "--jobs", "2", code=0, sub=True)
    wall = time.monotonic() - t0
    out = work / "board-killed"
    at = RNG.uniform(0.3 * wall, 0.8 * wall)
    left = kill9([*args, "--out", out, "--jobs", "2"], at, lambda: (out / LOCK_NAME).exists())
    RECORD.append(Case(fam, f"leaderboard kill -9 at {at:.2f} s: orphans", left == 0, False, False))
    assert left == 0, f"{left} worker(s) outlived the killed leaderboard"
    cli(
        fam,
        "leaderboard --resume",
        *args,
        "--out",
        out,
        "--jobs",
        "2",
        "--resume",
        code=0,
        sub=True,
    )
    for name in ("summary.csv", "leaderboard.csv"):
        same = _csv(out / name) == _csv(ref / name)
        RECORD.append(Case(fam, f"resumed {name}", same, False, False, int(not same)))
        assert same, name
    # a scenario without its leaderboard: line is an error, not a dropped row
    lost = work / "board-missing"
    _small_leaderboard(lost)
    f = lost / "point" / "kanayama.yaml"
    text = re.sub(r"^leaderboard:\n(?:  .*\n)+", "", f.read_text(), flags=re.M)
    assert "leaderboard" not in text
    f.write_text(text)
    r = cli(
        fam,
        "leaderboard without leaderboard:",
        "leaderboard",
        "--scenarios",
        lost,
        "--out",
        work / "board-missing-out",
    )
    assert str(f) in r.err and "leaderboard: expected a leaderboard: {task, controller}" in r.err
    assert not (work / "board-missing-out").exists()


def test_a_second_suite_on_a_folder_in_use_exits_2(work):
    from mjchain.outputs import output_lock

    out = work / "locked"
    with output_lock(out):  # held by this process, as a running suite holds it
        r = cli(
            FAMILIES[5],
            "suite --force on a folder in use",
            "suite",
            DIVERGING,
            "--out",
            out,
            "--force",
            sub=True,
        )
    assert f"pid {os.getpid()}" in r.err
    assert not out.exists()  # nothing written into it; the folder it made removed


DASK_PROBE = """
import sys, time
from mjchain import sweep as s
s.DASK_TIMEOUT = 1.0
sweep = s.load_sweep(sys.argv[1])
t0 = time.monotonic()
try:
    s.run_sweep(sweep, sys.argv[2], dask="tcp://127.0.0.1:1", progress=False)
except s.SweepError as exc:
    print(f"{time.monotonic() - t0:.1f}", exc, sep="\\n")
"""


def test_dask_unreachable_is_one_line_in_bounded_time(work):
    """In a process of its own: dask.distributed leaves its event-loop thread running, and a
    process with threads spawns its workers instead of forking them."""
    pytest.importorskip("dask.distributed")
    out = work / "dask-out"
    p = subprocess.run(
        [sys.executable, "-c", DASK_PROBE, ROOT / "scenarios" / "sweeps" / "smoke.yaml", out],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    lines = p.stdout.splitlines()
    ok = p.returncode == 0 and len(lines) == 2 and "Traceback" not in p.stderr
    ok = ok and float(lines[0]) < 15 and "no scheduler answered within 1 s" in lines[1]
    RECORD.append(
        Case("Python API", "run_sweep(dask=unreachable)", ok, "Traceback" in p.stderr, False)
    )
    assert ok, (p.stdout, p.stderr)
    assert not out.exists()


def test_the_table(capsys):
    """The record so far (the module's other tests ran first) holds no traceback, hang or loss."""
    assert RECORD
    assert not [c for c in RECORD if c.traceback or c.hang or c.lost or not c.clean]
    with capsys.disabled():
        print("\n" + table())
