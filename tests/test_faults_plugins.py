"""Fault injection, hostile plugins: a controller that ends its process, never returns, raises
what is not an ``Exception``, returns what is not a number, writes into its inputs, keeps
state in its module or leaves a thread running. Each ends its own run (``error``,
``timeout`` or ``crashed``, with its message), never the command, and never another run.
Recorded in the table of docs/faults.md with the cases of tests/test_faults.py."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import ROOT
from test_faults import RECORD, TIMEOUT, Case, Result, table, text_of

FAMILY = "hostile plugins"
PLUGIN = '''
import math, os, threading, time
import numpy as np

class Good:
    def __init__(self, params, *, robot, reference, dt):
        pass
    def command(self, t, pose, ref):
        return 0.2, 0.1

class Exit7(Good):
    def command(self, t, pose, ref):
        if t > 0.1:
            raise SystemExit(7)
        return 0.2, 0.0

class Bare(Good):
    def command(self, t, pose, ref):
        raise BaseException("bare")

class GenExit(Good):
    def command(self, t, pose, ref):
        raise GeneratorExit("closed")

class Interrupt(Good):
    def command(self, t, pose, ref):
        raise KeyboardInterrupt("by the plugin")

class Overflow(Good):
    def command(self, t, pose, ref):
        return 10**400, 0.0

class Huge(Good):
    def command(self, t, pose, ref):
        return 1e308, -1e308

class OsExit(Good):
    def command(self, t, pose, ref):
        os._exit(0)

class Segfault(Good):
    def command(self, t, pose, ref):
        import ctypes
        ctypes.string_at(0)

class Forever(Good):
    def command(self, t, pose, ref):
        while True:
            pass

class Slow(Good):
    def command(self, t, pose, ref):
        time.sleep(0.02)
        return 0.2, 0.0

class Thread(Good):
    def __init__(self, *a, **k):
        threading.Thread(target=time.sleep, args=(3600,), daemon=False).start()

class Text(Good):
    def command(self, t, pose, ref):
        return "0.2", 0.0

class Bools(Good):
    def command(self, t, pose, ref):
        return True, False

_made = [0]
class Counted(Good):
    """The first instance of a process drives at 0.2 m/s, every later one at 0.3."""
    def __init__(self, *a, **k):
        _made[0] += 1
        self.v = 0.2 if _made[0] == 1 else 0.3
    def command(self, t, pose, ref):
        return self.v, 0.0

class Writes(Good):
    vectorized = True
    def command(self, t, pose, ref):
        x = pose.x
        x += 1.0
        return 0.1 + 0.0 * x, 0.0 * x
'''


@pytest.fixture(scope="module", autouse=True)
def _write_table():
    yield
    where = os.environ.get("MJCHAIN_FAULT_TABLE")
    if where and RECORD:
        Path(where).write_text(table())


@pytest.fixture(scope="module")
def plugins(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("plugins")
    (folder / "hostile.py").write_text(PLUGIN)
    return folder


def scenario(folder: Path, kind: str, name: str, duration: float = 2.0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(
        f"name: {name}\nduration: {duration}\ncontrol_rate: 100.0\n"
        "robot: {start: {x: -0.5, y: -0.4, theta: 0.3}}\n"
        "reference: {kind: circle, start: {x: 0.0, y: 0.0, theta: 0.0}, speed: 0.5, "
        "radius: 1.0}\n"
        f"controller: {{kind: 'hostile:{kind}'}}\n"
    )
    return path


def _opt_in() -> bool:
    """Whether this mjchain asks for ``--allow-import`` to import a module of no installed
    distribution (the rule of docs/controllers.md)."""
    p = subprocess.run([sys.executable, "-m", "mjchain", "run", "--help"],
                       capture_output=True, text=True, timeout=TIMEOUT)  # fmt: skip
    return "--allow-import" in p.stdout


OPT_IN = _opt_in()
IMPORTING = ("run", "suite", "sweep")  # (check-controller: the kind typed is the opt-in)


def mj(plugins: Path, *args, cwd: Path | None = None, timeout: float = TIMEOUT) -> Result:
    """``mjchain ARGS`` in a subprocess with the plugin module importable (and allowed)."""
    if OPT_IN and args[0] in IMPORTING:
        args = (*args, "--allow-import", "hostile")
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(plugins), env.get("PYTHONPATH")) if p)
    try:
        p = subprocess.run(
            [sys.executable, "-m", "mjchain", *map(str, args)],
            capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        RECORD.append(Case(FAMILY, " ".join(map(str, args[:2])), False, False, True))
        pytest.fail(f"{args}: no answer within {timeout} s")
    return Result(p.returncode, p.stdout, p.stderr)


def record(name: str, ok: bool, r: Result) -> None:
    tb = "Traceback" in r.err
    RECORD.append(Case(FAMILY, name, ok and not tb, tb, False))
    assert ok and not tb, f"{name}: exit {r.code}\n{r.out}\n{r.err}"


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------- a run

RAISES = {
    # class: what the modes' message says
    "Exit7": "SystemExit: 7",
    "Bare": "BaseException: bare",
    "GenExit": "GeneratorExit: closed",
    "Interrupt": "KeyboardInterrupt",
    "Overflow": "OverflowError",
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(RAISES))
def test_what_a_plugin_raises_ends_its_modes_error_never_the_command(plugins, tmp_path, kind):
    """Each mode ends ``error`` with the plugin's message in a complete run folder; the
    command exits 1 (every mode failed), with one line on stderr."""
    path = scenario(tmp_path, kind, "p")
    r = mj(plugins, "run", path, "--out", tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    modes = summary["modes"]
    ok = r.code == 1 and list(modes) == ["ideal", "sampled", "mujoco"]
    ok = ok and all(m["status"] == "error" and RAISES[kind] in m["message"] for m in modes.values())
    ok = ok and "every mode ended error" in r.err and len(r.err.strip().splitlines()) == 1
    record(f"run: {kind}", ok, r)


@pytest.mark.slow
def test_a_huge_command_ends_the_run_not_the_command(plugins, tmp_path):
    """(1e308, -1e308): cos(inf) in the ideal mode is that mode's error; no mode is ok."""
    path = scenario(tmp_path, "Huge", "p")
    r = mj(plugins, "run", path, "--out", tmp_path / "out")
    modes = json.loads((tmp_path / "out" / "summary.json").read_text())["modes"]
    ok = r.code in (0, 1) and modes["ideal"]["status"] == "error"
    ok = ok and "math domain error" in modes["ideal"]["message"]
    ok = ok and all(m["status"] in ("error", "diverged") for m in modes.values())
    record("run: (1e308, -1e308)", ok, r)


@pytest.mark.slow
def test_a_plugin_that_never_returns_ends_timeout(plugins, tmp_path):
    path = scenario(tmp_path, "Forever", "p")
    t0 = time.monotonic()
    r = mj(plugins, "run", path, "--out", tmp_path / "out", "--run-timeout", "1")
    wall = time.monotonic() - t0
    modes = json.loads((tmp_path / "out" / "summary.json").read_text())["modes"]
    ok = r.code == 1 and all(m["status"] == "timeout" for m in modes.values())
    ok = ok and all("wall-clock limit of 1 s" in m["message"] for m in modes.values())
    ok = ok and 3.0 <= wall < 30.0  # three modes of 1 s each, and the start-up
    record("run: never returns (--run-timeout 1)", ok, r)


@pytest.mark.slow
def test_a_plugin_thread_does_not_keep_the_command_alive(plugins, tmp_path):
    path = scenario(tmp_path, "Thread", "p")
    t0 = time.monotonic()
    r = mj(plugins, "run", path, "--out", tmp_path / "out", timeout=60)
    wall = time.monotonic() - t0
    ok = r.code == 0 and (tmp_path / "out" / "summary.json").is_file() and wall < 60
    record("run: a non-daemon thread left running", ok, r)


@pytest.mark.slow
def test_the_run_timeout_option_is_checked_at_the_door(plugins, tmp_path):
    path = scenario(tmp_path, "Good", "p")
    for bad in ("0", "-1", "nan", "soon"):
        r = mj(plugins, "run", path, "--out", tmp_path / "out", "--run-timeout", bad)
        ok = r.code == 2 and "--run-timeout" in r.err and len(r.err.strip().splitlines()) == 1
        ok = ok and "expected a number of seconds > 0" in r.err
        record(f"run --run-timeout {bad}", ok and not (tmp_path / "out").exists(), r)


# --------------------------------------------------------------------------- a suite


@pytest.mark.slow
def test_a_dead_worker_fails_its_own_run_only_and_resume_reruns_it(plugins, tmp_path):
    """--jobs 2: one plugin calls os._exit, one segfaults; four innocent scenarios end ok; the
    two are ``crashed`` with the exit code and the signal; --resume reruns just those two."""
    folder = tmp_path / "s"
    for i in range(4):
        scenario(folder, "Good", f"good{i}")
    scenario(folder, "OsExit", "exits")
    scenario(folder, "Segfault", "segfault")
    out = tmp_path / "out"
    r = mj(plugins, "suite", folder, "--out", out, "--jobs", "2", "--no-plots")
    got = {(row["scenario"], row["mode"]): row for row in rows(out / "summary.csv")}
    good = [v for (s, _), v in got.items() if s.startswith("good")]
    ok = r.code == 1 and len(good) == 12 and all(v["status"] == "ok" for v in good)
    ok = ok and got[("exits", "")]["status"] == "crashed"
    ok = ok and "exit code 0" in got[("exits", "")]["message"]
    ok = ok and got[("segfault", "")]["status"] == "crashed"
    ok = ok and "signal 11 (SIGSEGV)" in got[("segfault", "")]["message"]
    record("suite --jobs 2: os._exit and a segfault", ok, r)
    # the two fixed, --resume runs them (and only them)
    for name in ("exits", "segfault"):
        scenario(folder, "Good", name)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("good*")}
    stale = list((out / "runs").glob(".*.tmp-*"))  # what the dead workers were building
    r = mj(plugins, "suite", folder, "--out", out, "--jobs", "2", "--no-plots", "--resume")
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("good*")}
    statuses = {row["status"] for row in rows(out / "summary.csv")}
    ok = r.code == 0 and statuses == {"ok"} and "2 to run" in r.err
    ok = ok and after == before and len(before) == 4  # the good ones kept
    ok = ok and not stale  # (removed as their workers died)
    record("suite --resume reruns the crashed", ok, r)


@pytest.mark.slow
def test_a_suite_run_that_never_returns_ends_timeout_the_others_go_on(plugins, tmp_path):
    folder = tmp_path / "s"
    scenario(folder, "Forever", "forever")
    scenario(folder, "Good", "good")
    scenario(folder, "Exit7", "exit7")
    out = tmp_path / "out"
    r = mj(plugins, "suite", folder, "--out", out, "--jobs", "2", "--no-plots",
           "--run-timeout", "1")  # fmt: skip
    got = {(row["scenario"], row["mode"]): row["status"] for row in rows(out / "summary.csv")}
    ok = r.code == 0  # (a mode's error is a row of the suite, as a controller's raise is)
    ok = ok and all(got[("forever", m)] == "timeout" for m in ("ideal", "sampled", "mujoco"))
    ok = ok and all(got[("good", m)] == "ok" for m in ("ideal", "sampled", "mujoco"))
    ok = ok and all(got[("exit7", m)] == "error" for m in ("ideal", "sampled", "mujoco"))
    record("suite: never returns, SystemExit", ok, r)


@pytest.mark.slow
def test_jobs_never_start_more_workers_than_runs(tmp_path, monkeypatch):
    """--jobs 1000 for a 3-scenario suite: 3 worker processes."""
    from mjchain import processes
    from mjchain.suite import run_suite

    started = []
    real = processes._Worker.__init__

    def counted(self, *a, **k):
        started.append(1)
        real(self, *a, **k)

    monkeypatch.setattr(processes._Worker, "__init__", counted)
    folder = tmp_path / "s"
    folder.mkdir()
    for i in range(3):
        text = text_of("line-exp", 1.0).replace("name: paper-line-exp", f"name: l{i}")
        (folder / f"l{i}.yaml").write_text(text)
    res = run_suite(
        [folder], tmp_path / "out", jobs=1000, modes=("sampled",), plot=False, progress=False
    )
    ok = len(started) == 3 and not res.failed
    RECORD.append(Case(FAMILY, "suite --jobs 1000, 3 scenarios: 3 workers", ok, False, False))
    assert ok, (len(started), [o.error for o in res.failed])


# --------------------------------------------------------------------------- a sweep


def _sweep(folder: Path, kind: str, modes: str = "[ideal, sampled]") -> Path:
    scenario(folder, kind, "base")
    path = folder / "sweep.yaml"
    path.write_text(
        f"name: hostile\nbase: base.yaml\nmodes: {modes}\ngrid:\n  duration: [1.0, 1.5]\nseeds: 2\n"
    )
    return path


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "status", "says"),
    [
        ("Exit7", "error", "SystemExit: 7"),
        ("Forever", "timeout", "timeout"),
        ("OsExit", "crashed", "exit code 0"),
    ],
)
def test_a_sweep_keeps_its_rows_whatever_a_plugin_does(plugins, tmp_path, kind, status, says):
    """SystemExit (single and batched runs), a plugin that never returns and one that ends its
    worker process: every row says so; the sweep exits 1 (no row ran)."""
    modes = "[ideal]" if kind == "OsExit" else "[ideal, sampled]"  # (a batch runs in-process)
    path = _sweep(tmp_path, kind, modes)
    out = tmp_path / "out"
    r = mj(plugins, "sweep", path, "--out", out, "--jobs", "2", "--run-timeout", "1")
    got = rows(out / "runs.csv")
    n = 4 * (1 if kind == "OsExit" else 2)
    ok = r.code == 1 and len(got) == n
    ok = ok and all(g["status"] == status and says in g["message"] for g in got)
    record(f"sweep: {kind}", ok, r)


@pytest.mark.slow
def test_a_vectorized_plugin_writing_into_its_input_fails_naming_itself(plugins, tmp_path):
    """Before: 4/4 rows corrupted silently (status ok). The pose arrays are read-only."""
    path = _sweep(tmp_path, "Writes", "[sampled, mujoco]")
    out = tmp_path / "out"
    r = mj(plugins, "sweep", path, "--out", out, "--jobs", "1")
    got = rows(out / "runs.csv")
    ok = r.code == 1 and len(got) == 8 and all(g["status"] == "error" for g in got)
    ok = ok and all(
        g["message"].startswith("hostile:Writes.command raised ValueError") and "read-only"
        in g["message"] for g in got
    )  # fmt: skip
    record("sweep: a vectorized plugin writes into the pose", ok, r)


# --------------------------------------------------------------------------- check-controller


@pytest.fixture(scope="module")
def one_task(tmp_path_factory) -> Path:
    """The leaderboard with its circle task only."""
    data = yaml.safe_load((ROOT / "scenarios" / "leaderboard" / "leaderboard.yaml").read_text())
    data["tasks"] = {"circle": data["tasks"]["circle"]}
    path = tmp_path_factory.mktemp("board") / "leaderboard.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


CHECKS = {
    # class: what the failed finding says
    "OsExit": "the check's process crashed: its worker process ended (exit code 0)",
    "Forever": "the tick at t = 0 s had not returned after 5 s",
    "Slow": "slower than its control period: a tick takes 20",
    "Text": "returned (str '0.2', float 0.0)",
    "Bools": "returned (bool True, bool False)",
    "Counted": "state kept outside the instance",
    "Exit7": "SystemExit: 7",
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(CHECKS))
def test_check_controller_fails_what_would_fail_a_suite(plugins, one_task, kind):
    r = mj(plugins, "check-controller", f"hostile:{kind}", "--leaderboard", one_task)
    ok = r.code == 1 and CHECKS[kind] in r.out and "FAIL" in r.out
    record(f"check-controller: {kind}", ok, r)


def test_check_controller_passes_a_good_controller(plugins, one_task):
    r = mj(plugins, "check-controller", "hostile:Good", "--leaderboard", one_task)
    record("check-controller: a good one", r.code == 0 and "FAIL" not in r.out, r)
