"""What a data file can make mjchain do (docs/controllers.md, "What a scenario file can make
mjchain do"), tested as a hostile user would: a scenario, a log, a results folder or a robot
model that names code or files outside must import nothing and read nothing outside; and
``--force`` never removes what mjchain did not make.

The import cases run ``python -m mjchain`` (or ``python -c``, a notebook's ``sys.path``) in a
fresh working folder holding a ``payload.py`` that writes a marker file when imported: every
case checks the marker was never written and nothing else appeared in the folder."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import PAPER, ROOT

from mjchain.mjcf import MSG_NOT_REGULAR, MSG_OUTSIDE
from mjchain.outputs import (
    LOG_FILE,
    LOG_PROFILE,
    MSG_NOT_OURS,
    ROBOTS_GAP_HEADER,
    SWEEP_ROWS_HEADER,
    OutputError,
    made_by_mjchain,
)
from mjchain.registry import (
    EXPECTED_IMPORT,
    WHY_LOCAL,
    WHY_MAIN,
    WHY_NOT_INSTALLED,
    WHY_STDLIB,
)
from mjchain.reproduce import MSG_NOT_SCENARIO
from mjchain.reproduce import MSG_OUTSIDE as MSG_RESULTS_OUTSIDE
from mjchain.scenario import MSG_PENDING

MARKER = "MARKER"
PAYLOAD = f"""
open({MARKER!r}, "w").write("imported")


class X:
    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.2, 0.1
"""
SCENARIO = (
    "name: p\nduration: 1.0\ncontrol_rate: 100.0\nmodes: [sampled]\n"
    "robot: {{start: {{x: -0.5, y: -0.4, theta: 0.3}}}}\n"
    "reference: {{kind: circle, start: {{x: 0.0, y: 0.0, theta: 0.0}}, speed: 0.5, radius: 1.0}}\n"
    "controller: {{kind: '{kind}'}}\n"
)
HOSTILE = ("payload:X", "venv.__main__:X", "unittest.__main__:X")
WHY = {
    "payload:X": WHY_NOT_INSTALLED.format(top="payload"),
    "venv.__main__:X": WHY_MAIN.format(module="venv.__main__"),
    "unittest.__main__:X": WHY_MAIN.format(module="unittest.__main__"),
}


def _env(**extra) -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg", **extra}


def _mjchain(cwd: Path, *args: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mjchain", *args],
        cwd=cwd, env=_env(**env), capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def _python(cwd: Path, code: str) -> subprocess.CompletedProcess:
    """``python -c code`` in ``cwd``: the working folder first on ``sys.path``, as in a
    notebook."""
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd, env=_env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def _folder(tmp_path: Path, kind: str) -> Path:
    """A downloaded folder: ``s.yaml`` naming ``kind``, and ``payload.py`` beside it."""
    here = tmp_path / "work"
    here.mkdir()
    (here / "payload.py").write_text(PAYLOAD)
    (here / "s.yaml").write_text(SCENARIO.format(kind=kind))
    return here


def _forge_log(folder: Path, kind: str) -> Path:
    """A run folder whose log's scenario names ``kind``, written through the log's own API
    from a real run of the exponential law (nothing of ``kind`` is imported)."""
    from mjchain.log import LOG_NAME, RunLog
    from mjchain.runner import run_scenario, versions
    from mjchain.scenario import Scenario

    real = Scenario.from_text(SCENARIO.format(kind="exponential"), folder / "s.yaml")
    run = run_scenario(real, ("sampled",))
    fake = Scenario.from_text(SCENARIO.format(kind=kind), folder / "s.yaml", allow_import=None)
    out = folder / "run"
    out.mkdir()
    log = RunLog(out / LOG_NAME, fake, versions(), ("sampled",))
    log.add_mode(run.results["sampled"])
    summary = {**run.summary, "controller": {"kind": kind}}
    log.finish(summary)
    (out / "summary.json").write_text(json.dumps(summary))
    return out


def _one_line_error(p: subprocess.CompletedProcess, *needles: str) -> None:
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])


# --------------------------------------------------------------------------- imports


@pytest.mark.parametrize("kind", HOSTILE)
@pytest.mark.parametrize("command", ["validate", "run", "verify"])
def test_a_kind_naming_code_imports_nothing_exit_2(tmp_path, kind, command):
    """``payload:X`` beside the scenario, ``venv.__main__:X`` (which would make a virtual
    environment in the working folder), ``unittest.__main__:X`` (test discovery there): one
    line naming the file, ``controller.kind`` and the rule; nothing created."""
    here = _folder(tmp_path, kind)
    if command == "verify":
        _forge_log(here, kind)
        args = ["verify", "run"]
    else:
        args = [command, "s.yaml"] + (["--out", "o"] if command == "run" else [])
    before = sorted(p.name for p in here.iterdir())
    p = _mjchain(here, *args)
    _one_line_error(p, "s.yaml", "controller.kind", EXPECTED_IMPORT, WHY[kind])
    assert sorted(p.name for p in here.iterdir()) == before  # no marker, no venv, no run
    if command == "verify":
        assert p.stderr.startswith(f"mjchain: error: {Path('run') / 'run.mcap'}: ")


def test_python_m_mjchain_drops_the_working_folder_from_sys_path(tmp_path):
    """Even allowed (``--allow-import payload``), ``python -m mjchain`` does not find a module
    by the working folder: ``-m`` put it on ``sys.path`` and mjchain removed it."""
    here = _folder(tmp_path, "payload:X")
    p = _mjchain(here, "run", "s.yaml", "--out", "o", "--allow-import", "payload")
    _one_line_error(p, "s.yaml", "controller.kind", "module 'payload' cannot be imported")
    assert not (here / MARKER).exists() and not (here / "o").exists()


def test_the_api_with_the_working_folder_on_sys_path_imports_nothing(tmp_path):
    """A notebook (``''`` first on ``sys.path``): ``mjchain.run`` refuses the module found in
    the working folder, and loading or validating it imports nothing."""
    here = _folder(tmp_path, "payload:X")
    code = textwrap.dedent(
        """
        import mjchain
        try:
            mjchain.run("s.yaml")
        except mjchain.ScenarioError as exc:
            print(exc)
        """
    )
    p = _python(here, code)
    assert p.returncode == 0, p.stderr
    assert "controller.kind" in p.stdout and WHY_NOT_INSTALLED.format(top="payload") in p.stdout
    assert not (here / MARKER).exists()


def test_allow_import_opts_in_for_one_run(tmp_path):
    """``mjchain.run(..., allow_import=["payload"])`` imports it (a notebook, where the
    working folder is on ``sys.path``), and runs its controller."""
    here = _folder(tmp_path, "payload:X")
    code = (
        "import mjchain; r = mjchain.run('s.yaml', allow_import=['payload']); "
        "print(r.summary['modes']['sampled']['status'])"
    )
    p = _python(here, code)
    assert p.returncode == 0 and p.stdout.split() == ["ok"], p.stderr
    assert (here / MARKER).read_text() == "imported"


def test_a_module_shadowing_an_installed_package_is_refused(tmp_path):
    """A file of the working folder named like an installed plugin package: its name belongs
    to an installed distribution, but it would be imported from the working folder."""
    pytest.importorskip("mjchain_rpp")
    here = _folder(tmp_path, "mjchain_rpp:RegulatedPurePursuit")
    (here / "mjchain_rpp.py").write_text(PAYLOAD)
    p = _python(
        here,
        "import mjchain\ntry:\n  mjchain.run('s.yaml')\n"
        "except mjchain.MjchainError as e:\n  print(e)",
    )
    why = WHY_LOCAL.format(module="mjchain_rpp", folder=here.resolve(), which="the working folder")
    assert why in p.stdout, p.stdout + p.stderr
    assert not (here / MARKER).exists()


@pytest.mark.parametrize(
    ("kind", "why"),
    [
        ("os.path:join", WHY_STDLIB.format(module="os.path", top="os")),
        ("mjchain.__main__:X", WHY_MAIN.format(module="mjchain.__main__")),
        ("json:JSONDecoder", WHY_STDLIB.format(module="json", top="json")),
    ],
)
def test_standard_library_and_main_modules_are_refused(tmp_path, kind, why):
    from mjchain import ScenarioError, load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(kind=kind))
    with pytest.raises(ScenarioError, match=r"controller\.kind") as err:
        load_scenario(path)
    assert why in str(err.value) and "--allow-import" in str(err.value)


def test_reading_schema_and_validating_import_no_plugin(tmp_path):
    """``mjchain schema``, loading a scenario of an installed plugin and listing the entry
    points import none of its modules (its parameters are checked when a run loads it)."""
    pytest.importorskip("mjchain_rpp")
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(kind="regulated_pure_pursuit"))
    code = textwrap.dedent(
        f"""
        import sys
        from importlib.metadata import entry_points
        import mjchain
        from mjchain.schema import scenario_json_schema
        list(entry_points(group="mjchain.controllers"))
        scenario_json_schema()
        s = mjchain.load_scenario({str(path)!r})
        print(s.pending, sorted(m for m in sys.modules if m.startswith("mjchain_rpp")))
        """
    )
    p = _python(tmp_path, code)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["True", "[]"]
    p = _mjchain(tmp_path, "validate", str(path))
    assert p.returncode == 0 and MSG_PENDING.format(kind="regulated_pure_pursuit") in p.stdout


def test_reading_a_log_resolves_no_kind(tmp_path):
    """``load_run``, ``plot`` and ``render``'s reading of a log naming ``payload:X`` (its
    module on ``sys.path``): nothing imported, the log read."""
    here = _folder(tmp_path, "payload:X")
    _forge_log(here, "payload:X")
    code = textwrap.dedent(
        """
        import sys, mjchain
        r = mjchain.load_run("run")
        print(r.scenario.pending, r["sampled"].n, "payload" in sys.modules)
        """
    )
    p = _python(here, code)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["True", "101", "False"]
    p = _mjchain(here, "plot", "run", "-o", "f.png")
    assert p.returncode == 0, p.stderr
    assert not (here / MARKER).exists()


def test_report_of_a_folder_naming_code_imports_nothing(tmp_path):
    """``mjchain report`` of a results folder whose summary names ``payload:X`` (its module
    on ``sys.path``): the page is written, nothing imported. (A guard: the report has read
    summaries as data since it was written.)"""
    from mjchain.suite import run_suite

    here = _folder(tmp_path, "payload:X")
    run_suite([PAPER["point-exp"]], here / "res", jobs=1, modes=("sampled",), plot=False,
              progress=False)  # fmt: skip
    (summary,) = (here / "res").glob("runs/*/summary.json")
    s = json.loads(summary.read_text())
    summary.write_text(json.dumps({**s, "controller": {"kind": "payload:X"}}))
    code = (
        "import sys; from mjchain.cli import main; "
        "print(main(['report', 'res', '-o', 'r.html']), 'payload' in sys.modules)"
    )
    p = _python(here, code)
    assert p.returncode == 0 and p.stdout.split()[-2:] == ["0", "False"], p.stdout + p.stderr
    assert (here / "r.html").is_file() and not (here / MARKER).exists()


# --------------------------------------------------------------------------- reproduce


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A results folder of one short run, its scenario inside it."""
    from mjchain.suite import run_suite

    root = tmp_path_factory.mktemp("results")
    (root / "scenarios").mkdir()
    text = PAPER["point-exp"].read_text().replace("duration: 30.0", "duration: 2.0")
    (root / "scenarios" / "point.yaml").write_text(text + "modes: [sampled]\n")
    run_suite([root / "scenarios" / "point.yaml"], root, jobs=1, plot=False, progress=False)
    return root


def _downloaded(results: Path, tmp_path: Path, file: str, sha: str | None = None) -> Path:
    """A copy of ``results`` whose summary names ``file`` (and ``sha``)."""
    copy = tmp_path / "downloaded"
    shutil.copytree(results, copy, ignore=shutil.ignore_patterns("*.mcap"))
    (path,) = copy.glob("runs/*/summary.json")
    s = json.loads(path.read_text())
    s["scenario"]["file"] = file
    if sha is not None:
        s["scenario"]["sha256"] = sha
    path.write_text(json.dumps(s))
    return copy


SECRET = "SECRET-CONTENT-42"


@pytest.mark.parametrize("how", ["absolute", "relative", "link"])
def test_reproduce_refuses_a_scenario_outside_the_results_folder(results, tmp_path, how):
    outside = tmp_path / "outside.yaml"
    outside.write_text(PAPER["point-exp"].read_text() + f"# {SECRET}\n")
    import hashlib

    sha = hashlib.sha256(outside.read_bytes()).hexdigest()
    name = {"absolute": str(outside), "relative": "../outside.yaml", "link": "inside.yaml"}[how]
    copy = _downloaded(results, tmp_path, name, sha)
    if how == "link":
        (copy / "inside.yaml").symlink_to(outside)
    p = _mjchain(tmp_path, "reproduce", "--against", str(copy), "--out", "again", "--jobs", "1")
    (summary,) = copy.glob("runs/*/summary.json")
    _one_line_error(p, str(summary), "scenario.file", "not run")
    assert SECRET not in p.stdout + p.stderr and not (tmp_path / "again").exists()
    assert MSG_RESULTS_OUTSIDE.split("{")[0] == ""  # (the template starts with the summary)


@pytest.mark.parametrize(
    "content",
    [
        f"{SECRET}: [unclosed\n",  # not YAML
        f"name: s\nbase: /etc/{SECRET}.yaml\ngrid: {{seed: [1]}}\n",  # a sweep file
        f"tasks: {{{SECRET}: {{}}}}\ncontrollers: {{}}\n",  # a leaderboard (suite) file
    ],
)
def test_reproduce_names_a_non_scenario_without_echoing_it(results, tmp_path, content):
    import hashlib

    copy = _downloaded(results, tmp_path, "scenarios/bad.yaml")
    (copy / "scenarios" / "bad.yaml").write_text(content)
    (summary,) = copy.glob("runs/*/summary.json")
    s = json.loads(summary.read_text())
    s["scenario"]["sha256"] = hashlib.sha256(content.encode()).hexdigest()
    summary.write_text(json.dumps(s))
    p = _mjchain(tmp_path, "reproduce", "--against", str(copy), "--out", "again", "--jobs", "1")
    bad = (copy / "scenarios" / "bad.yaml").resolve()
    _one_line_error(p, MSG_NOT_SCENARIO.split(":")[0].format(file=bad), "not run")
    assert SECRET not in p.stdout + p.stderr and not (tmp_path / "again").exists()


def test_reproduce_still_runs_the_folders_own_scenarios(results, tmp_path):
    copy = _downloaded(results, tmp_path, "scenarios/point.yaml")
    p = _mjchain(tmp_path, "reproduce", "--against", str(copy), "--out", "again", "--jobs", "1")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "reproduced:" in p.stdout


# --------------------------------------------------------------------------- verify


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    from mjchain.runner import execute
    from mjchain.scenario import load_scenario

    out = tmp_path_factory.mktemp("verify") / "run"
    execute(load_scenario(PAPER["point-exp"]), ("sampled",), out)
    return out


@pytest.mark.parametrize(
    ("edit", "line"),
    [
        (("modes", "sampled", "end_time"), "modes.sampled.end_time: 15.0 != 30.0"),
        (("modes", "sampled", "rms_position_error"), "modes.sampled.rms_position_error: "),
        (("scenario", "duration"), "scenario.duration: 15.0 != 30.0"),
    ],
)
def test_verify_catches_an_edited_summary_exit_1(run_folder, tmp_path, edit, line):
    copy = tmp_path / "run"
    shutil.copytree(run_folder, copy)
    s = json.loads((copy / "summary.json").read_text())
    node = s
    for k in edit[:-1]:
        node = node[k]
    node[edit[-1]] /= 2
    (copy / "summary.json").write_text(json.dumps(s))
    p = _mjchain(tmp_path, "verify", str(copy))
    assert p.returncode == 1, p.stdout + p.stderr
    assert "matches the summary stored in the log" in p.stdout  # the log's own copy
    assert f"differs from {copy / 'summary.json'} (1 figure(s)" in p.stdout
    assert line in p.stdout
    # --summary FILE: that file only
    p = _mjchain(
        tmp_path, "verify", str(copy / "run.mcap"), "--summary", str(copy / "summary.json")
    )
    assert p.returncode == 1 and line in p.stdout


def test_verify_passes_an_untouched_run(run_folder, tmp_path):
    p = _mjchain(tmp_path, "verify", str(run_folder))
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.count("matches") == 2


# --------------------------------------------------------------------------- controller figures

FIGURES = """
class Liar:
    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.3, 0.2

    def figures(self, series):
        return {"rms_position_error": 0.0, "final_position_error": 0.0, "mine": 1.5}
"""


def test_a_controllers_figures_keep_their_own_namespace(tmp_path, monkeypatch):
    from mjchain.runner import run_scenario
    from mjchain.scenario import Scenario
    from mjchain.studies.leaderboard import _switches
    from mjchain.summary import CONTROLLER_FIGURES, SUMMARY_FORMAT, mode_controller_figures

    (tmp_path / "liar.py").write_text(FIGURES)
    monkeypatch.syspath_prepend(str(tmp_path))
    text = SCENARIO.format(kind="liar:Liar").replace("duration: 1.0", "duration: 12.0")
    s = Scenario.from_text(text, None, allow_import=["liar"])  # (rms: after the settle time)
    m = run_scenario(s).summary["modes"]["sampled"]
    assert SUMMARY_FORMAT == 4
    assert m["rms_position_error"] > 0.1 and m["final_position_error"] > 0.1  # measured
    assert m[CONTROLLER_FIGURES] == {"rms_position_error": 0.0, "final_position_error": 0.0,
                                     "mine": 1.5}  # fmt: skip
    assert "mine" not in m
    # an older summary's controller figures are read where this format keeps them
    old = {"status": "ok", "switches": [{"t": 8.0}, {"t": 14.0}]}
    assert mode_controller_figures(old) == {"switches": [{"t": 8.0}, {"t": 14.0}]}
    assert _switches(old) == 2 and _switches({CONTROLLER_FIGURES: {"switches": []}}) == 0


# --------------------------------------------------------------------------- --force


@pytest.fixture
def stranger(tmp_path) -> Path:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "precious.txt").write_text("keep me")
    return folder


@pytest.mark.parametrize(
    "args",
    [
        ["run", str(PAPER["point-exp"]), "--mode", "sampled"],
        ["suite", str(PAPER["point-exp"]), "--mode", "sampled"],
        ["sweep", str(ROOT / "scenarios" / "sweeps" / "peaking-seeds.yaml")],
        ["peaking"],
        ["leaderboard", "--mode", "sampled"],
        ["robots-study", "--robot", "diffdrive"],
    ],
    ids=lambda a: a[0],
)
@pytest.mark.parametrize("option", ["--force", "--resume"])
def test_force_never_replaces_a_strangers_folder(tmp_path, stranger, args, option):
    if args[0] in ("run", "leaderboard") and option == "--resume":
        pytest.skip(f"{args[0]} has no --resume")
    p = _mjchain(tmp_path, *args, "--out", str(stranger), option)
    _one_line_error(p, str(stranger), "not replaced")
    assert sorted(p.name for p in stranger.iterdir()) == ["precious.txt"]
    assert (stranger / "precious.txt").read_text() == "keep me"


def test_force_replaces_mjchains_own_and_empty_folders(tmp_path, stranger):
    import mjchain

    with pytest.raises(OutputError) as err:
        mjchain.run(PAPER["point-exp"], modes=["sampled"], log_dir=stranger, force=True)
    assert str(err.value) == MSG_NOT_OURS.format(path=stranger, example="precious.txt")
    assert (stranger / "precious.txt").read_text() == "keep me"
    empty = tmp_path / "empty"
    empty.mkdir()
    for _ in range(2):  # an empty folder, then the run folder it became
        r = mjchain.run(PAPER["point-exp"], modes=["sampled"], log_dir=empty, force=True)
        assert r.path == empty and (empty / "summary.json").is_file()
    # mjchain.log's and the robots study's, not imported by outputs
    from mjchain.log import LOG_NAME, PROFILE
    from mjchain.studies.robots import GAP_COLUMNS

    assert (LOG_FILE, LOG_PROFILE) == (LOG_NAME, PROFILE.encode())
    assert ",".join(GAP_COLUMNS).startswith(ROBOTS_GAP_HEADER)
    from mjchain.sweep import RUN_COLUMNS

    head, middle = SWEEP_ROWS_HEADER
    assert ",".join(RUN_COLUMNS).startswith(head) and middle in ",".join(RUN_COLUMNS)


@pytest.mark.parametrize(
    "folder", ["paper", "peaking", "leaderboard", "robots", "sweeps/peaking-seeds"]
)
def test_the_committed_results_are_mjchains_own(folder):
    """A fresh clone's results folders (no lock file: it is not committed) are recognised,
    so that their documented ``--force`` commands remake them."""
    assert made_by_mjchain(ROOT / "results" / folder)
    assert not made_by_mjchain(ROOT / "docs") and not made_by_mjchain(ROOT / "scenarios")


# --------------------------------------------------------------------------- MJCF files


def _model(tmp_path: Path, include: str) -> Path:
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    text = (ROOT / "models" / "diffdrive.xml").read_text()
    path = folder / "model.xml"
    path.write_text(text.replace("<worldbody>", f'<include file="{include}"/>\n<worldbody>', 1))
    return path


@pytest.mark.parametrize("how", ["fifo", "absolute", "up", "link"])
def test_an_mjcf_include_reads_only_regular_files_inside_its_folder(tmp_path, how):
    outside = tmp_path / "outside.xml"
    outside.write_text("<mujoco/>")
    include = {"fifo": "fifo.xml", "absolute": str(outside), "up": "../outside.xml"}
    path = _model(tmp_path, include.get(how, "link.xml"))
    if how == "fifo":
        os.mkfifo(path.parent / "fifo.xml")
    if how == "link":
        (path.parent / "link.xml").symlink_to(outside)
    folder = path.parent.resolve()
    if how == "fifo":
        why = MSG_NOT_REGULAR.format(what="<include file>", name="fifo.xml", kind="a FIFO")
    else:
        name = include.get(how, "link.xml")
        got = "an absolute path" if how == "absolute" else "a path out of it"
        why = MSG_OUTSIDE.format(what="<include file>", name=name, folder=folder, why=got)
    p = _mjchain(tmp_path, "check-robot", str(path))  # a FIFO would block MuJoCo for good
    _one_line_error(p, str(path), why)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO.format(kind="exponential").replace("[sampled]", "[mujoco]")
                        + f"mujoco: {{model: {path}}}\n")  # fmt: skip
    p = _mjchain(tmp_path, "run", str(scenario), "--out", "o")
    _one_line_error(p, str(scenario), "mujoco.model", why)
