"""The committed reference results (results/) are what the code computes today, on any CPU.

Parts of the paper suite, the peaking study and the leaderboard are rerun and diffed with their
committed ``summary.json`` by `mjchain.diff.diff_folders` under the `Reproduction` tolerances
(docs/reproducibility.md: sampled and mujoco bit-exact but for least-squares fits, the ideal
mode within 1e5 × its solver tolerances, an ideal run stopped by its work bound by status,
onsets and end time). These exact tests run only with the locked versions (constraints.txt,
which results/*/versions.json agree with) and skip otherwise, naming both;
tests/test_science_regression.py checks what must hold on any supported version.
`test_the_exact_tier_holds_on_a_baseline_cpu` reruns them on an emulated baseline x86-64 CPU
(numpy held to its baseline SIMD, OpenBLAS's Nehalem kernel), so that a tolerance that holds
only on this machine's kind of CPU fails here, not on a user's machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import LOCKED, NUMERICAL, PAPER, ROOT, exact

from mjchain.diff import Reproduction, diff_folders
from mjchain.runner import run_scenario
from mjchain.scenario import load_scenario

RESULTS = ROOT / "results" / "paper"
PEAKING = ROOT / "results" / "peaking"
LEADERBOARD = ROOT / "results" / "leaderboard"
SUBSET = ("fig1-line-kexp", "fig4-circle-practical", "point-practical")
# two of the peaking study's 90 s runs (the sampled loop's and the noisy MuJoCo one's onsets
# are the README's headline figures)
PEAKING_RUNS = (("circle-dynamics", "sampled"), ("circle-full", "mujoco"))
# instance 0 of the leaderboard's disturbance cells: a baseline through a kidnap (all three
# modes) and a push (mujoco), and the universal law through the kidnap
LEADERBOARD_RUNS = (("kidnap", "switching"), ("push", "switching"), ("kidnap", "k_exponential"))


def _restrict(summary: dict, modes) -> dict:
    """``summary`` with only ``modes`` and the comparisons between them."""
    s = dict(summary)
    s["modes"] = {m: e for m, e in summary["modes"].items() if m in modes}
    s["comparison"] = {
        k: v for k, v in summary.get("comparison", {}).items() if set(k.split("_vs_")) <= set(modes)
    }
    return s


def _diff(tmp_path, pairs) -> None:
    """``pairs`` of (committed summary.json, rerun summary) diffed as two results folders."""
    for committed, rerun in pairs:
        name = rerun["scenario"]["name"]
        ref = _restrict(json.loads(committed.read_text()), rerun["modes"])
        for side, summary in (("a", ref), ("b", rerun)):
            (tmp_path / side / "runs" / name).mkdir(parents=True)
            (tmp_path / side / "runs" / name / "summary.json").write_text(json.dumps(summary))
    d = diff_folders(tmp_path / "a", tmp_path / "b", Reproduction())
    assert d.compared > 0 and d.agree, d.report()
    return d


@pytest.mark.parametrize("folder", ["paper", "peaking", "leaderboard"])
def test_committed_results_were_made_with_the_locked_versions(folder):
    if folder == "leaderboard":  # a board: its versions are in its submission
        made = json.loads((ROOT / "results" / folder / "submission.json").read_text())["versions"]
    else:
        made = json.loads((ROOT / "results" / folder / "versions.json").read_text())
    for lib in NUMERICAL:
        assert made[lib] == LOCKED[lib], (
            f"results/{folder} was made with {lib} {made[lib]}, constraints.txt locks "
            f"{LOCKED[lib]}: regenerate the results or the lock"
        )


@exact
def test_rerun_matches_committed_summary(tmp_path):
    """Three paper scenarios, three modes each, every figure."""
    pairs = [
        (
            RESULTS / "runs" / f"paper-{stem}" / "summary.json",
            run_scenario(load_scenario(PAPER[stem])).summary,
        )
        for stem in SUBSET
    ]
    d = _diff(tmp_path, pairs)
    assert d.compared > 250


@exact
@pytest.mark.parametrize("name, mode", PEAKING_RUNS)
def test_rerun_matches_committed_peaking_study(tmp_path, name, mode):
    s = load_scenario(ROOT / "scenarios" / "peaking" / f"{name}.yaml")
    committed = PEAKING / "runs" / s.name / "summary.json"
    _diff(tmp_path, [(committed, run_scenario(s, [mode]).summary)])


@exact
def test_rerun_matches_committed_leaderboard(tmp_path):
    """Instance 0 of three cells of results/leaderboard rerun: every figure of their rows, as
    two boards diffed (`mjchain diff`'s reproduction tolerances; an ideal run that ends at the
    solver's work bound by its status, onsets and end time)."""
    import shutil

    from mjchain.studies.board import board_runs, read_instances, run_board
    from mjchain.studies.rankings import csv_text
    from mjchain.studies.tasks import load_leaderboard, robot_scales

    board = load_leaderboard()
    runs = [
        r
        for r in board_runs(board, robot_scales(None), board.seed, 1, ["kidnap", "push"])
        if (r.task, r.controller) in LEADERBOARD_RUNS
    ]
    rerun = run_board(board, runs, jobs=1, progress=False).rows
    keys = {(r["task"], r["controller"], r["mode"], str(r["instance"])) for r in rerun}
    committed = [
        r
        for r in read_instances(LEADERBOARD / "instances.csv")
        if (r["task"], r["controller"], r["mode"], r["instance"]) in keys
    ]
    columns = list(committed[0])
    for side, rows in (("a", committed), ("b", rerun)):
        (tmp_path / side).mkdir()
        shutil.copy(LEADERBOARD / "submission.json", tmp_path / side / "submission.json")
        (tmp_path / side / "instances.csv").write_text(csv_text(columns, rows))
    assert len(committed) == len(rerun) == 7  # kidnap: 3 modes each; push: mujoco
    d = diff_folders(tmp_path / "a", tmp_path / "b", Reproduction())
    assert d.compared > 100 and d.agree, d.report()


def _above_baseline() -> list[str]:
    """numpy's SIMD extensions in use beyond its build's baseline (none once disabled)."""
    simd = np.show_config(mode="dicts")["SIMD Extensions"]
    return [f for f in simd.get("found", []) if f not in simd["baseline"]]


@exact
@pytest.mark.skipif(
    os.environ.get("OPENBLAS_CORETYPE") == "Nehalem", reason="this is the emulated run itself"
)
def test_the_exact_tier_holds_on_a_baseline_cpu():
    """The tests above, rerun with numpy's SIMD held to its baseline (x86-64-v2) and OpenBLAS's
    Nehalem kernels: a CPU of another kind than this one, whatever this one is. The ideal mode's
    figures move there (its integrator's sums go through OpenBLAS), the others must not."""
    env = dict(os.environ, OPENBLAS_CORETYPE="Nehalem")
    disabled = os.environ.get("NPY_DISABLE_CPU_FEATURES", "").split()
    if _above_baseline():
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(disabled + _above_baseline())
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", __file__, "-k", "rerun"],
        cwd=ROOT / "tests",
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "4 passed" in proc.stdout, proc.stdout[-2000:]


def test_results_doc_shows_the_committed_tables():
    """The claims and onset tables of docs/results.md (moved there from the README) are the
    generated ones, verbatim."""
    doc = (ROOT / "docs" / "results.md").read_text()
    for table in (RESULTS / "claims.md", PEAKING / "onsets.md"):
        assert table.read_text().strip() in doc, f"docs/results.md is out of date with {table}"


def test_the_lock_pins_every_dependency_and_extra():
    """constraints.txt covers pyproject.toml: a dependency added without `bash .ci/lock`
    would be installed at whatever version the index holds."""
    import re
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        wanted += extra
    names = {re.match(r"[A-Za-z0-9_.-]+", w).group(0).lower().replace("_", "-") for w in wanted}
    missing = sorted(n for n in names if n not in LOCKED)
    assert not missing, f"not in constraints.txt (run bash .ci/lock): {missing}"
