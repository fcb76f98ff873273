"""mjchain reproduce: a results folder rerun from the scenarios it names, and the verdict."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import PAPER

from mjchain.cli import main
from mjchain.diff import ResultsError
from mjchain.reproduce import MARK, reproduce, scenario_files
from mjchain.runner import OutputError
from mjchain.suite import run_suite


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A results folder of two short scenarios (3 s), made by the suite, its scenarios inside
    it (``results/scenarios/``: a results folder reruns only its own files)."""
    root = tmp_path_factory.mktemp("made")
    (root / "results" / "scenarios").mkdir(parents=True)
    files = []
    for stem in ("fig1-line-kexp", "point-practical"):
        text = PAPER[stem].read_text().replace("duration: 30.0", "duration: 3.0")
        assert "duration: 3.0" in text
        (root / "results" / "scenarios" / f"{stem}.yaml").write_text(text)
        files.append(root / "results" / "scenarios" / f"{stem}.yaml")
    run_suite(files, root / "results", jobs=1, plot=False, progress=False)
    return root


def _copy(made, target, edit=None) -> None:
    """The results folder ``made/results`` copied to ``target`` (its summaries through
    ``edit``)."""
    for p in (made / "results").rglob("*"):
        if p.is_file() and (p.name == "summary.json" or p.parent.name == "scenarios"):
            dest = target / p.relative_to(made / "results")
            dest.parent.mkdir(parents=True, exist_ok=True)
            if p.name == "summary.json" and edit is not None:
                s = json.loads(p.read_text())
                edit(s)
                dest.write_text(json.dumps(s))
            else:
                dest.write_bytes(p.read_bytes())


def test_a_rerun_of_unchanged_code_is_reproduced(made, tmp_path):
    v = reproduce(made / "results", tmp_path / "again", jobs=1, progress=False)
    assert v.reproduced and v.diff.compared > 150 and not v.changed
    assert (
        (tmp_path / "again" / MARK)
        .read_text()
        .rstrip()
        .splitlines()[-1]
        .startswith(f"reproduced: {tmp_path / 'again'} against {made / 'results'}")
    )
    # a second rerun replaces the first
    assert reproduce(made / "results", tmp_path / "again", jobs=1, progress=False).reproduced


def test_a_moved_figure_is_not_reproduced_exit_1(made, tmp_path, capsys):
    edited = tmp_path / "edited"

    def move(s):
        s["modes"]["sampled"]["final_position_error"] *= 1 + 1e-12  # bit-exact mode: moved

    _copy(made, edited, move)
    code = main(
        ["reproduce", "--against", str(edited), "--out", str(tmp_path / "b"), "--jobs", "1"]
    )
    out = capsys.readouterr().out
    assert code == 1
    assert "| paper-fig1-line-kexp | sampled | 1 | final_position_error:" in out
    assert f"NOT reproduced: {tmp_path / 'b'} against {edited}" in out


def test_an_edited_scenario_file_is_reported(made, tmp_path):
    files, changed = scenario_files(made / "results")
    assert sorted(f.name for f in files) == ["fig1-line-kexp.yaml", "point-practical.yaml"]
    assert changed == []
    copy = tmp_path / "results"
    # the scenarios named by their place in the folder (as a checkout's by scenarios/...)
    _copy(
        made,
        copy,
        lambda s: s["scenario"].update(
            file=f"scenarios/{Path(s['scenario']['file']).name}", sha256="0" * 64
        ),
    )
    files, changed = scenario_files(copy)
    assert len(changed) == 2 and all(f.is_relative_to(copy.resolve()) for f in files)


def test_outputs_it_must_not_touch_are_refused(made, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="expected an empty folder or a previous rerun"):
        reproduce(made / "results", other, jobs=1, progress=False)
    assert (other / "notes.txt").read_text() == "mine"
    with pytest.raises(OutputError, match="expected a folder other than the results"):
        reproduce(made / "results", made / "results", jobs=1, progress=False)


def test_a_folder_without_runs_is_exit_2(tmp_path, capsys):
    assert (
        main(["reproduce", "--against", str(tmp_path / "none"), "--out", str(tmp_path / "b")]) == 2
    )
    err = capsys.readouterr().err
    assert err.startswith(f"mjchain: error: {tmp_path / 'none'}: expected a results folder")
    with pytest.raises(ResultsError):
        scenario_files(tmp_path)
