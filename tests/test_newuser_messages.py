"""What a new user meets: the messages of a controller's likely mistakes, figures of laws
without an oscillator rate, a large sweep's heatmap, and the names removed in 0.3.0 (the
families and helpers: tests/test_newuser.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from test_faults import _write_table, cli  # noqa: F401 (the table's fixture)
from test_newuser import CIRCLE, FIGURES, MESSAGES, REMOVED, raises, record

import mjchain

# --------------------------------------------------------------------------- controller mistakes


class Three:
    def __init__(self, params, *, robot, reference, dt):
        pass

    def command(self, t, pose, ref):
        return 0.1, 0.0, ()


class Nothing(Three):
    def command(self, t, pose, ref):
        self.last = 0.1


class Mutate(Three):
    def command(self, t, pose, ref):
        pose.x = 0.0
        return 0.1, 0.0


def _tick(cls) -> None:
    """One control tick of ``cls`` through the adapter and the sampled mode's digital
    controller (the two paths a command takes)."""
    from mjchain.digital import DigitalController
    from mjchain.plugin import Controller, Pose
    from mjchain.references import Line

    ref = Line(0.0, 0.0, 0.0, 0.5)
    instance = cls({}, robot=None, reference=ref, dt=0.01)
    msgs = []
    for call in (
        lambda: Controller(instance).command(0.0, Pose(0.1, 0.2, 0.3), ref.at(0.0)),
        lambda: DigitalController(Controller(instance), ref, 0.01).tick(0, 0.1, 0.2, 0.3),
    ):
        from mjchain.plugin import ControllerFailure

        try:
            call()
        except ControllerFailure as exc:
            msgs.append(str(exc))
    assert len(msgs) == 2 and msgs[0] == msgs[1], msgs
    raise ControllerFailure(msgs[0])


@pytest.mark.parametrize(
    ("cls", "expected"),
    [
        (
            Three,
            "test_newuser_messages:Three.command at t = 0 s: expected (v, omega) (plugin API 1), "
            "got 3 values (0.1, 0.0, ()): a command that returns (v, omega, internals) is written "
            "to plugin API 2; say so in the class: plugin_api = 2",
        ),
        (
            Nothing,
            "test_newuser_messages:Nothing.command at t = 0 s returned None: expected (v, omega) "
            "(does the method end without its return?)",
        ),
        (Mutate, "(the pose and the reference sample are read-only named tuples: make a new "),
    ],
)
def test_a_controllers_likely_mistakes_say_what_to_change(cls, expected):
    from mjchain.plugin import ControllerFailure

    text = raises(MESSAGES, cls.__name__, lambda: _tick(cls), ControllerFailure, match=expected)
    assert text.startswith(f"test_newuser_messages:{cls.__name__}.command")


def test_a_mistyped_kind_names_the_closest_registered_one():
    from mjchain.registry import RegistryError, resolve

    raises(
        MESSAGES,
        "kind k_exponentail",
        lambda: resolve("k_exponentail"),
        RegistryError,
        match="'k_exponentail' is not a registered controller (did you mean 'k_exponential'? ",
    )
    text = raises(MESSAGES, "kind zzz", lambda: resolve("zzz"), RegistryError)
    assert "did you mean" not in text


def test_the_ideal_solver_failure_gives_its_reason(monkeypatch):
    from scipy import integrate

    from mjchain.modes import ideal

    why = "Required step size is less than spacing between numbers."

    class Fails(integrate.DOP853):
        def _step_impl(self):
            return (False, why) if self.t > 0.5 else super()._step_impl()

    monkeypatch.setitem(ideal.SOLVERS, "DOP853", Fails)
    m = mjchain.run(CIRCLE, "ideal", sets={"duration": 2}).summary["modes"]["ideal"]
    t = float(m["message"].split("t = ")[1].split(" s")[0])
    expected = ideal.MSG_SOLVER.format(t=t, method="DOP853", rtol=1e-10, why=why)
    record(MESSAGES, "ideal solver failed", m["status"] == "diverged" and m["message"] == expected)
    assert 0.5 < t < 0.6


def test_the_non_finite_messages_docs_quote_are_the_modes(tmp_path):
    """docs/controllers.md quotes each mode's message of a non-finite command as it runs
    (scenarios/diverging/non-finite.yaml: the law overflows)."""
    docs = " ".join((ROOT / "docs" / "controllers.md").read_text().split())
    run = mjchain.run(ROOT / "scenarios" / "diverging" / "non-finite.yaml", ["sampled", "mujoco"])
    for mode, quoted in (
        ("sampled", "non-finite control at t = "),
        ("mujoco", "non-finite state or command at t = "),
    ):
        m = run.summary["modes"][mode]
        assert m["status"] == "diverged" and m["message"].startswith(quoted), m
        assert f"the {mode} mode `{quoted}… s`" in docs


# --------------------------------------------------------------------------- figures


def test_a_law_without_an_oscillator_rate_draws_no_onset_panel_and_no_footnote():
    from mjchain.plots import plot_run

    without = mjchain.run(CIRCLE, ["sampled"], controller="kanayama", sets={"duration": 3})
    assert np.isnan(without["sampled"].rate).all()
    with_rate = mjchain.run(CIRCLE, ["sampled"], sets={"duration": 3})
    kw = {"title": "t", "settle_time": 1.0, "peak_threshold": 1.0}
    fig = plot_run(without.modes, **kw)
    gids = {a.get_gid() for a in fig.axes}
    notes = [t.get_text() for t in fig.texts if "not drawn" in t.get_text()]  # the footnote
    ok = "d-rate" not in gids and "d-deviation" in gids and not notes
    record(FIGURES, "plot: no rate recorded", ok, f"{gids} {[t.get_text() for t in fig.texts]}")
    assert "no onset" in next(a for a in fig.axes if a.get_gid() == "d-deviation").get_title()
    fig = plot_run(with_rate.modes, **kw)
    assert "d-rate" in {a.get_gid() for a in fig.axes}


def test_the_overlay_reads_n_a_for_a_controller_without_a_rate():
    from mjchain.render import NO_RATE, rate_text

    record(FIGURES, "render overlay: no rate", rate_text(math.nan) == f"rate {NO_RATE}")
    assert NO_RATE == "n/a" and rate_text(0.25) == "rate +0.25 rad/s"
    # a rate that diverged is not a missing one: ±inf is printed as such
    assert rate_text(math.inf) == "rate +inf rad/s" and rate_text(-math.inf) == "rate -inf rad/s"


def _grid_sweep(folder: Path, n0: int, n1: int):
    from mjchain.sweepfile import load_sweep

    (folder / "base.yaml").write_text(CIRCLE.read_text())
    k1 = [round(0.1 + 0.01 * i, 3) for i in range(n0)]
    k2 = [round(1.0 + 0.05 * i, 3) for i in range(n1)]
    (folder / "s.yaml").write_text(
        f"name: s\nbase: base.yaml\nmodes: [sampled]\ngrid:\n  controller.k1: {k1}\n"
        f"  controller.k2: {k2}\n"
    )
    sweep = load_sweep(folder / "s.yaml")
    rows = [
        {"run": p.index, "point": p.index, "mode": "sampled", "status": "ok"}
        | {"peaking_onset": 5 + 0.01 * p.index, "final_position_error": 1e-3 * (p.index + 1)}
        for p in sweep.points
    ]
    return sweep, rows


@pytest.mark.parametrize(("n0", "n1"), [(20, 10), (10, 20)])
def test_heatmap_numbers_do_not_overlap_at_20_by_10(tmp_path, n0, n1):
    """Every cell of a 20 × 10 heatmap holds its number, sized to its cell (at least
    `CELL_FONT_MIN` pt) where it fits, and no two numbers overlap; where they would be smaller
    they are dropped."""
    from mjchain.plots_sweep import CELL_FONT_MIN, sweep_figure

    sweep, rows = _grid_sweep(tmp_path, n0, n1)
    fig = sweep_figure(sweep, rows)
    renderer = fig.canvas.get_renderer()
    for gid in ("onset-sampled", "error-sampled"):
        a = next(a for a in fig.axes if a.get_gid() == gid)
        texts = [t for t in a.texts if t.get_gid() == "cell"]
        boxes = [t.get_window_extent(renderer) for t in texts]
        overlaps = sum(
            boxes[i].overlaps(boxes[j]) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
        )
        sizes = {t.get_fontsize() for t in texts}
        ok = overlaps == 0 and (not texts or min(sizes) >= CELL_FONT_MIN)
        record(FIGURES, f"heatmap {n0} × {n1}: {gid}", ok, f"{overlaps} overlaps, {sizes}")
        if gid == "onset-sampled" or n1 == 10:  # the 10 columns hold the errors' numbers too
            assert len(texts) == n0 * n1


def test_cell_font_size_rule():
    from mjchain.plots_sweep import CELL_FILL, CELL_FONT_MAX, CELL_FONT_MIN, cell_font_size

    assert cell_font_size(100.0, 100.0, 2.0) == CELL_FONT_MAX
    assert cell_font_size(20.0, 100.0, 3.0) == pytest.approx(CELL_FILL * 20.0 / 3.0)
    assert cell_font_size(CELL_FONT_MIN * 3.0 / CELL_FILL * 0.99, 100.0, 3.0) is None


# --------------------------------------------------------------------------- removed names


def test_the_removed_names_are_errors(tmp_path):
    for argv in (
        ["compare", "run.mcap"],
        ["leaderboard", "--benchmark", "f.yaml"],
        ["check-controller", "kanayama", "--benchmark", "f.yaml"],
        ["robots-study", "--benchmark", "f.yaml"],
    ):
        cli(REMOVED, " ".join(argv[:2]), *argv)
    old = tmp_path / "old.yaml"
    old.write_text(CIRCLE.read_text() + "benchmark: {task: circle, controller: k_exponential}\n")
    r = cli(REMOVED, "a benchmark: block", "validate", old)
    assert "expected leaderboard: (the block's name since 0.3.0; rename it)" in r.err
    record(REMOVED, "mjchain.RunData", not hasattr(mjchain, "RunData"))


def test_diff_reads_the_committed_older_summaries(tmp_path):
    """A summary made before 0.3.0 (the leaderboard cell under ``benchmark``, as the single-run
    results/leaderboard had them) is read by ``mjchain diff`` as before: a folder agrees with
    itself."""
    import shutil

    from mjchain.diff import diff_folders

    folder = tmp_path / "old"
    run = ROOT / "results" / "paper" / "runs" / "paper-fig2-circle-kexp"
    shutil.copytree(run, folder / "runs" / run.name, ignore=shutil.ignore_patterns("*.mcap"))
    first = folder / "runs" / run.name / "summary.json"
    data = json.loads(first.read_text())
    data["benchmark"] = {"task": "circle", "controller": "k_exponential"}
    first.write_text(json.dumps(data))
    result = diff_folders(folder, folder)
    record(REMOVED, "diff of a 0.2.0 folder", result.agree)
