"""Suites (parallel = serial, failures isolated) and the figure (real axes, real panels)."""

import csv
import json
import re

import pytest
from conftest import PAPER

from mjchain.plots import PANELS, plot_run, title_for
from mjchain.runner import run_scenario
from mjchain.suite import SUITE_COLUMNS, run_suite

SHORT = ("fig1-line-kexp", "fig4-circle-practical", "point-practical")


@pytest.fixture(scope="module")
def suite_dir(tmp_path_factory):
    """A folder of three short (3 s) paper scenarios and one broken file."""
    d = tmp_path_factory.mktemp("scen")
    for name in SHORT:
        text = re.sub(r"^duration: .*$", "duration: 3.0", PAPER[name].read_text(), flags=re.M)
        (d / f"{name}.yaml").write_text(text)
    (d / "broken.yaml").write_text("name: broken\nduration: -1\n")
    return d


def _rows(out):
    with open(out / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_time")
    return rows


@pytest.mark.slow
def test_parallel_equals_serial_and_failures_are_isolated(suite_dir, tmp_path):
    serial = run_suite([suite_dir], tmp_path / "serial", jobs=1, plot=False, progress=False)
    parallel = run_suite([suite_dir], tmp_path / "parallel", jobs=2, plot=False, progress=False)
    assert _rows(tmp_path / "serial") == _rows(tmp_path / "parallel")
    for result in (serial, parallel):
        assert [o.name for o in result.failed] == ["broken"]
        assert "duration" in result.failed[0].error
    rows = _rows(tmp_path / "parallel")
    assert list(rows[0]) == [c for c in SUITE_COLUMNS if c != "wall_time"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert {(r["scenario"], r["mode"]) for r in ok} == {
        (f"paper-{n}", m) for n in SHORT for m in ("ideal", "sampled", "mujoco")
    }
    # every finished scenario has its complete run folder
    for n in SHORT:
        run_dir = tmp_path / "parallel" / "runs" / f"paper-{n}"
        summary = json.loads((run_dir / "summary.json").read_text())
        assert set(summary["modes"]) == {"ideal", "sampled", "mujoco"}
        assert (run_dir / "run.mcap").stat().st_size > 0
    md = (tmp_path / "parallel" / "summary.md").read_text()
    assert "Failed:" in md and "broken" in md


def test_duplicate_names_are_reported(tmp_path):
    for i in range(2):
        (tmp_path / f"s{i}.yaml").write_text(
            re.sub(r"^duration: .*$", "duration: 1.0", PAPER["point-exp"].read_text(), flags=re.M)
        )
    result = run_suite(
        [tmp_path], tmp_path / "out", jobs=1, plot=False, progress=False, modes=("sampled",)
    )
    assert len(result.failed) == 1
    assert "unique" in result.failed[0].error


@pytest.mark.slow
def test_figure_has_the_paper_panels(tmp_path):
    from conftest import variant

    s = variant("fig2-circle-kexp", duration=8.0)
    run = run_scenario(s, ["ideal", "sampled", "mujoco"])
    summary = run.summary
    fig = plot_run(
        run.modes,
        title=title_for(summary),
        settle_time=5.0,
        peak_threshold=1.0,
    )
    axes = {a.get_gid(): a for a in fig.axes}
    assert set(axes) == set(PANELS)
    assert axes["c-locus"].get_xlabel() == "x (m)"
    assert axes["a-x1e"].get_ylabel() == "x1e (rad)"
    assert axes["d-rate"].get_yscale() == "log"
    # three modes plus the reference on the locus, and the legend names them
    labels = [t.get_text() for t in axes["c-locus"].get_legend().get_texts()]
    assert {"ideal", "sampled", "mujoco", "reference"} <= set(labels)
    assert "paper-fig2-circle-kexp" in fig._suptitle.get_text()
    path = tmp_path / "f.png"
    fig.savefig(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_workers_fork_only_from_a_single_threaded_main_thread():
    """Forking is fast but unsafe with other Python threads alive: then workers are spawned."""
    import sys
    import threading

    from mjchain.jobs import pool_context

    expected = "fork" if sys.platform == "linux" else "spawn"
    assert pool_context().get_start_method() == expected
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert pool_context().get_start_method() == "spawn"
    finally:
        release.set()
        other.join()
    box = []
    worker = threading.Thread(target=lambda: box.append(pool_context().get_start_method()))
    worker.start()
    worker.join()
    assert box == ["spawn"]


def test_a_signal_held_by_a_runs_gate_stops_the_orchestration_around_it():
    """A signal a run's gate held while it wrote (or turned into ``interrupted``) is handed to
    the orchestration's gate when the run ends: a suite with ``--jobs 1`` stops after it."""
    import os
    import signal

    from mjchain.jobs import stop_requested, stopping
    from mjchain.signals import InterruptGate

    with stopping() as stop:
        with InterruptGate() as run:
            os.kill(os.getpid(), signal.SIGTERM)  # while "writing": held, not raised
            assert run.pending == signal.SIGTERM and stop.received is None
        assert stop.received == signal.SIGTERM and stop_requested()
        os.kill(os.getpid(), signal.SIGTERM)  # the orchestration's gate never raises outside
        with InterruptGate() as run, pytest.raises(KeyboardInterrupt), run.interruptible():
            os.kill(os.getpid(), signal.SIGINT)  # inside a mode: raised there
    assert not stop_requested()


@pytest.mark.parametrize(
    "on_disk, statuses, kept",
    [
        ({"format": 3, "sha256": "a"}, ["ok", "diverged", "stalled"], True),
        ({"format": 3, "sha256": "a"}, ["ok", "interrupted"], False),
        ({"format": 2, "sha256": "a"}, ["ok"], False),
        ({"format": 3, "sha256": "b"}, ["ok"], False),
        ({"format": 3, "sha256": "a"}, [], False),
    ],
)
def test_the_resume_rule(on_disk, statuses, kept):
    from mjchain.jobs import keeps

    assert keeps(on_disk, {"format": 3, "sha256": "a"}, statuses) is kept
