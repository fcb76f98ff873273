"""The benchmark script: a quick run writes the expected rows; the peer is the same system."""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys

import numpy as np
import pytest
from conftest import PAPER, ROOT

from mjchain.modes import get_mode

# the benchmark harness is a script of the checkout, not a module of the package
_spec = importlib.util.spec_from_file_location("bench", ROOT / "benchmarks" / "bench.py")
bench = sys.modules["bench"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser.parse_args(argv)


def _row(text: str, label: str) -> list[str]:
    rows = [line for line in text.splitlines() if line.startswith(f"| {label} |")]
    assert len(rows) == 1, f"expected one row '{label}' in the report, got {len(rows)}"
    return [c.strip() for c in rows[0].strip("|").split("|")]


def _positive(cell: str) -> float:
    value = float(cell.rstrip("×"))
    assert math.isfinite(value) and value > 0, cell
    return value


def test_quick_physics_and_sampled(tmp_path, capsys):
    out = tmp_path / "bench.md"
    args = _parse(["--quick", "--only", "physics", "--only", "sampled", "--out", str(out)])
    assert bench.main(args) == 0
    text = out.read_text()
    assert "Quick smoke run" in text
    assert "## 7. Sweeps" in text  # whatever the parts, from results/sweeps/bench.md
    for key in (
        "CPU",
        "cores",
        "OS",
        "python",
        "mjchain",
        "mujoco",
        "numpy",
        "scipy",
        "mcap",
        "control",
    ):
        assert _row(text, key)[1]
    physics = _row(text, "physics limit")
    assert int(physics[1]) > 0  # steps
    for cell in physics[2:4] + physics[5:]:
        _positive(cell)
    sampled = _row(text, "sampled mode")
    for cell in sampled[1:3] + sampled[4:]:
        _positive(cell)
    # the sampled target needs mujoco mode, which did not run: reported, not failed
    for what in ("the modes", "whole runs with MCAP logs"):
        target = _row(text, f"sampled mode vs mujoco mode (per sim-s), {what}")
        assert target[3] == "n/a"
    assert "n/a" in capsys.readouterr().out


def test_reps_below_five_need_quick(tmp_path):
    args = _parse(["--reps", "3", "--only", "physics", "--out", str(tmp_path / "b.md")])
    assert bench.main(args) == 2
    assert not (tmp_path / "b.md").exists()


def test_variant_replaces_duration_and_ideal_block():
    s = bench.variant(
        PAPER["fig1-line-kexp"], duration=3.0, ideal={"method": "RK45", "rtol": 1e-6, "atol": 1e-8}
    )
    assert s.spec.duration == 3.0
    assert (s.spec.ideal.method, s.spec.ideal.rtol, s.spec.ideal.atol) == ("RK45", 1e-6, 1e-8)
    again = bench.variant(PAPER["fig1-line-kexp"], ideal={"rtol": 1e-9})  # replaces, no dup
    assert again.spec.ideal.rtol == 1e-9 and again.spec.ideal.method == "DOP853"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig2-circle-kexp", "fig3-line-practical"])
def test_peer_is_the_same_closed_loop(name):
    pytest.importorskip("control")
    scenario = bench.variant(PAPER[name], duration=3.0)
    ours = bench.mjchain_final_state(get_mode("ideal")(scenario))
    theirs = bench.peer_final_state(scenario, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(ours - theirs)) < 1e-6, (ours, theirs)


def test_the_sweep_section_is_results_sweeps_bench_md_as_generated():
    """Section 7 of results/bench.md is made by bench.py from results/sweeps/bench.md (the report
    of benchmarks/bench_sweep.py), not edited by hand: regenerating the file keeps it."""
    s = bench.sweep_section()
    section = "\n".join([f"## {s.title}", "", *s.lines]) + "\n"
    sweeps = (ROOT / bench.SWEEP_BENCH).read_text()
    assert sweeps.rstrip("\n") in section and "docs/sweeps.md" in section
    committed = (ROOT / "results" / "bench.md").read_text()
    assert committed.endswith("\n" + section)
    assert committed.count("## 7. Sweeps") == 1
