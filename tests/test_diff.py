"""mjchain diff: what moved between two results folders, and its exit codes."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import ROOT

from mjchain.cli import main
from mjchain.diff import Tolerances, diff_folders

PEAKING = ROOT / "results" / "peaking"


def _copy(tmp_path, name="b"):
    out = tmp_path / name
    shutil.copytree(PEAKING, out, ignore=shutil.ignore_patterns("*.png", "*.mcap"))
    return out


def _edit(folder, run, mode, **figures):
    path = folder / "runs" / run / "summary.json"
    s = json.loads(path.read_text())
    s["modes"][mode].update(figures)
    path.write_text(json.dumps(s))


def test_a_folder_agrees_with_itself(capsys):
    assert main(["diff", str(PEAKING), str(PEAKING)]) == 0
    out = capsys.readouterr().out
    assert "0 moved, 0 beyond tolerance" in out and out.rstrip().endswith("agree")


def test_moved_figures_against_their_tolerances(tmp_path, capsys):
    b = _copy(tmp_path)
    versions = json.loads((b / "versions.json").read_text())
    versions["mujoco"] = "9.9.9"
    (b / "versions.json").write_text(json.dumps(versions))
    _edit(b, "peaking-circle-full", "mujoco", peaking_onset=25.32 + 0.4, status="ok")
    d = diff_folders(PEAKING, b)
    assert d.agree and [(c.figure, c.agrees) for c in d.changes] == [("peaking_onset", True)]
    _edit(b, "peaking-line-full", "mujoco", peaking_onset=23.89 + 0.6, final_position_error=1.0)
    _edit(b, "peaking-circle-no-saturation", "mujoco", status="diverged", peaking_onset=66.35)
    d = diff_folders(PEAKING, b)
    beyond = sorted((c.scenario, c.figure) for c in d.changes if not c.agrees)
    assert beyond == [
        ("peaking-circle-no-saturation", "peaking_onset"),
        ("peaking-circle-no-saturation", "status"),
        ("peaking-line-full", "final_position_error"),
        ("peaking-line-full", "peaking_onset"),
    ]
    assert main(["diff", str(PEAKING), str(b)]) == 1
    out = capsys.readouterr().out
    assert "| mujoco **≠** | 4.0.1 | 9.9.9 |" in out
    assert "| peaking-circle-no-saturation | mujoco | status | ok | diverged |  | **no** |" in out
    assert out.rstrip().endswith("differ")
    # a wider tolerance makes the onsets agree; the status still differs
    d = diff_folders(PEAKING, b, Tolerances(time=1.0, rtol=100.0))
    assert [c.figure for c in d.changes if not c.agrees] == ["status", "peaking_onset"]


def test_a_run_in_one_folder_only_differs(tmp_path):
    b = _copy(tmp_path)
    shutil.rmtree(b / "runs" / "peaking-line-full")
    d = diff_folders(PEAKING, b)
    assert not d.agree and d.only_a == [("peaking-line-full", "mujoco")]


@pytest.mark.parametrize("make", ["missing", "empty", "broken"])
def test_a_folder_that_is_not_results_is_exit_2(tmp_path, capsys, make):
    bad = tmp_path / "bad"
    if make != "missing":
        bad.mkdir()
    if make == "broken":
        (bad / "runs" / "x").mkdir(parents=True)
        (bad / "runs" / "x" / "summary.json").write_text("{not json")
    assert main(["diff", str(PEAKING), str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mjchain: error: {bad}") and "expected" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("option", [["--rtol", "-1"], ["--time-tol", "nan"], ["--atol", "inf"]])
def test_a_bad_tolerance_is_exit_2(capsys, option):
    assert main(["diff", str(PEAKING), str(PEAKING), *option]) == 2
    err = capsys.readouterr().err
    assert "expected a finite number ≥ 0" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "file, text, expected",
    [
        ("versions.json", "{broken", "expected versions"),
        ("versions.json", "[1, 2]", "expected a JSON object"),
        ("runs/peaking-line-full/summary.json", '{"scenario": {"name": "x"}, "modes": [1]}',
         "expected a run summary with scenario.name and modes"),
    ],
)  # fmt: skip
def test_a_broken_results_file_is_exit_2(tmp_path, capsys, file, text, expected):
    b = _copy(tmp_path)
    (b / file).write_text(text)
    assert main(["diff", str(PEAKING), str(b)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mjchain: error: {b / file}: {expected}") and "Traceback" not in err


def test_a_figure_null_in_one_folder_and_absent_in_the_other_moved(tmp_path):
    b = _copy(tmp_path)
    path = b / "runs" / "peaking-circle-no-saturation" / "summary.json"
    s = json.loads(path.read_text())
    assert s["modes"]["mujoco"]["peaking_onset"] is None
    del s["modes"]["mujoco"]["peaking_onset"]
    path.write_text(json.dumps(s))
    (c,) = diff_folders(PEAKING, b).changes
    assert (c.figure, c.a, c.b, c.agrees) == ("peaking_onset", None, "absent", False)
