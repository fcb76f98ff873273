"""The mujoco mode: closed loop, physics vs kinematics, saturation, determinism, latency, errors.

Every bound asserted here was MEASURED first (mujoco 4.0.1, the bundled ``models/diffdrive.xml``)
and is asserted with a modest margin; the measured values are in the docstrings and in
docs/mujoco_validation.md. ``python tests/test_mujoco_mode.py`` prints them again, with the
peaking table (not asserted yet).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, ROOT, variant

from mjchain.cli import main
from mjchain.metrics import compare_series, mode_metrics
from mjchain.modes import get_mode
from mjchain.robot import RobotModelError
from mjchain.runner import run_scenario
from mjchain.scenario import Scenario, load_scenario, steps_per_tick
from mjchain.wheels import body_speeds, wheel_speeds
from mjchain.yamlsafe import ScenarioError

VALIDATION = ROOT / "scenarios" / "validation"
GENTLE = {p.stem: p for p in sorted(VALIDATION.glob("*.yaml"))}
MAX_TILT = math.radians(3.0)
NOISE = "{pose_noise: {position: 0.001, heading: 0.001}}"


# ----------------------------------------------------------------------------- helpers


def scenario(name: str, **changes) -> Scenario:
    """A paper scenario (``fig1-line-kexp``) or a validation one (``line-gentle``), varied."""
    if name in PAPER:
        return variant(name, **changes)
    path = GENTLE[name]
    text = path.read_text()
    for key, value in changes.items():  # top-level scalars only, as conftest.variant
        head = f"{key}: "
        lines = [f"{key}: {value}" if ln.startswith(head) else ln for ln in text.splitlines()]
        if lines == text.splitlines():
            lines.append(f"{key}: {value}")
        text = "\n".join(lines) + "\n"
    return Scenario.from_text(text, path)


@functools.cache
def _run(mode: str, name: str, changes: tuple = ()):
    return get_mode(mode)(scenario(name, **dict(changes)))


def run(mode: str, name: str, **changes):
    """Cached run of ``scenario(name, **changes)`` in ``mode`` (results are read-only)."""
    return _run(mode, name, tuple(sorted(changes.items())))


def final_position_error(series) -> float:
    return float(np.hypot(series["x"][-1] - series["xr"][-1], series["y"][-1] - series["yr"][-1]))


def assert_physically_clean(result) -> None:
    """Status ok, no MuJoCo warnings, chassis roll and pitch below 3° at every tick."""
    assert result.status == "ok", result.message
    assert result.info["mujoco_warnings"] == []
    ts = result.series
    assert np.max(np.abs(ts["roll"])) < MAX_TILT
    assert np.max(np.abs(ts["pitch"])) < MAX_TILT


def first_10s(series):
    n = int(np.searchsorted(series["t"], 10.0 + 1e-9))
    return type(series)({k: v[:n] for k, v in series.items()})


# ----------------------------------------------------------------------------- closed loop


@pytest.mark.parametrize(
    ("name", "bound"),
    [
        ("point-exp", 0.004),
        ("point-kexp", 0.004),
        ("point-practical", 0.010),
        ("fig3-line-practical", 0.025),
    ],
)
def test_closed_loop_converges_in_physics(name, bound):
    """The paper's start, 30 s, mujoco mode: the final position error is below ``bound``.

    Measured final position error (m): point-exp 0.00278, point-kexp 0.00270, point-practical
    0.00711, fig3-line-practical 0.0171 (sampled mode: 0.00375, 0.00369, 0.00875, 0.0483).
    Max roll 0.005–0.024°, max pitch 0.056° (the resting tilt) — asserted < 3°. No warnings.
    """
    r = run("mujoco", name)
    assert_physically_clean(r)
    assert r.end_time == pytest.approx(30.0)
    assert r.series.n == 3001
    assert final_position_error(r.series) < bound


# ------------------------------------------------------------------------- physics vs kinematics


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "bound", "saturated"),
    [("fig1-line-kexp", 2.5, 324), ("fig3-line-practical", 3.0, 388)],
)
def test_paper_line_physics_vs_kinematics_is_saturation_dominated(name, bound, saturated):
    """First 10 s of the paper's line scenario, mujoco vs sampled: max position deviation < bound.

    Measured: fig1-line-kexp 2.230 m (rms 1.47 m, heading rms 1.19 rad), fig3-line-practical
    2.654 m (rms 1.53 m, heading rms 0.96 rad). The deviation is saturation-dominated: the
    controller's first command is v ≈ 8 m/s (fig3: 7 m/s) against a 1.755 m/s rim-speed limit,
    so the very first tick is saturated and the runs are 1 cm apart after 0.01 s. Measured:
    324 (fig1) / 388 (fig3) saturated ticks, all within the first 3.4 s / 5.04 s (81 % / 71 %
    of the ticks of the first 4 s); no tick saturates afterwards. Compare the gentle validation
    scenarios below (no saturation): < 2 cm.
    """
    s = variant(name, duration=10.0)
    m, k = run("mujoco", name, duration=10.0), run("sampled", name, duration=10.0)
    assert_physically_clean(m)
    cmp = compare_series(m.series, k.series)
    assert cmp["ticks"] == s.n_ticks + 1
    assert cmp["position_max"] < bound
    # saturation-dominated: many saturated ticks, from the first tick on, none after 6 s
    sat = m.series["saturated"]
    assert m.info["saturated_ticks"] == saturated
    assert sat[0]
    assert not sat[m.series["t"] > 6.0].any()
    assert cmp["first_exceeds_1cm"] == pytest.approx(s.dt)
    # the same first 10 s as the 30 s run (the runs are causal)
    full = compare_series(
        first_10s(run("mujoco", name).series), first_10s(run("sampled", name).series)
    )
    assert full["position_max"] == cmp["position_max"]


@pytest.mark.parametrize(
    ("name", "pos_max", "pos_rms", "heading_rms"),
    [("line-gentle", 0.025, 0.008, 0.008), ("circle-gentle", 0.025, 0.012, 0.008)],
)
def test_gentle_scenarios_physics_agrees_with_kinematics(name, pos_max, pos_rms, heading_rms):
    """Where the commands are feasible, physics agrees with kinematics (30 s, mujoco vs sampled).

    ``scenarios/validation/line-gentle.yaml`` (exponential, x2d0 0.5, line at 0.3 m/s) and
    ``circle-gentle.yaml`` (practical, k4 0.1, x2d0 0.1, circle R 2 m at 0.3 m/s); both start at
    rest with v(0) ≈ 0 and small errors. Measured (line / circle): 0 saturated ticks; max |v|
    0.372 / 0.383 m/s, max |ω| 0.459 / 0.264 rad/s, max wheel command 4.07 / 3.95 rad/s (limit
    18), max |Δv|/dt after the first tick 1.09 / 0.52 m/s²; deviation max 0.0167 / 0.0161 m,
    rms 0.0044 / 0.0083 m, heading rms 0.0039 / 0.0043 rad. For scale, the sampling effect
    (sampled vs ideal) is 0.0056 / 0.0086 m max. Final position error mujoco 0.00145 / 0.0274 m,
    sampled 0.00128 / 0.0331 m (the practical controller's steady offset).
    """
    m, k = run("mujoco", name), run("sampled", name)
    assert_physically_clean(m)
    assert k.status == "ok"
    assert m.info["saturated_ticks"] == 0
    assert np.max(np.abs(k.series["v"])) < 0.5
    assert np.max(np.abs(m.series["v"])) < 0.5
    assert np.max(np.abs(k.series["omega"])) < 0.6
    limit = m.info["wheel_speed_limit"]
    for ch in ("wheel_l_cmd", "wheel_r_cmd"):
        assert np.max(np.abs(m.series[ch])) < 0.3 * limit
    cmp = compare_series(m.series, k.series)
    assert cmp["position_max"] < pos_max
    assert cmp["position_rms"] < pos_rms
    assert cmp["heading_rms"] < heading_rms
    assert cmp["first_exceeds_10cm"] is None
    assert abs(final_position_error(m.series) - final_position_error(k.series)) < 0.01


def test_physics_deviation_grows_with_control_demand():
    """``line-gentle`` (10 s) with a growing lateral offset: 0.05, 0.1, 0.2 m.

    Measured: max |ω| commanded (sampled) 0.459, 0.787, 1.941 rad/s; saturated ticks 0, 0, 90;
    max position deviation mujoco vs sampled 0.0167, 0.0392, 0.520 m. Asserted: both grow
    monotonically and the deviation grows more than tenfold. (Further out, 0.3 and 0.5 m give
    0.994 and 0.875 m: once saturated, the deviation is no longer monotone in the offset.)
    """
    path = GENTLE["line-gentle"]
    devs, demands, sats = [], [], []
    for c in (0.05, 0.1, 0.2):
        text = path.read_text().replace("duration: 30.0", "duration: 10.0")
        text = text.replace("y: 0.05, theta: 0.1", f"y: {c}, theta: 0.1")
        assert f"y: {c}," in text
        s = Scenario.from_text(text, path)
        m, k = get_mode("mujoco")(s), get_mode("sampled")(s)
        assert_physically_clean(m)
        devs.append(compare_series(m.series, k.series)["position_max"])
        demands.append(float(np.max(np.abs(k.series["omega"]))))
        sats.append(m.info["saturated_ticks"])
    assert np.all(np.diff(demands) > 0), demands
    assert np.all(np.diff(devs) > 0), devs
    assert devs[-1] > 10 * devs[0], devs
    assert sats[0] == 0 and sats[-1] > 0, sats


# ----------------------------------------------------------------------------- saturation


def test_saturation_is_counted_bounded_and_keeps_curvature():
    """fig1-line-kexp, 30 s: 324 saturated ticks (measured), counted in the summary.

    Commanded wheel speeds never exceed the limit; on saturated ticks both wheels are scaled by
    the same factor ``limit / max(|ωL|, |ωR|)`` of the unsaturated command (recomputed from the
    ``v``, ``omega`` channels), so the commanded curvature ω/v is kept; unsaturated ticks carry
    the unsaturated command exactly.
    """
    s = variant("fig1-line-kexp")
    result = run_scenario(s, ["mujoco"])
    m = result.results["mujoco"]
    ts, info = m.series, m.info
    summary = result.summary["modes"]["mujoco"]
    sat = ts["saturated"]
    assert summary["saturated_ticks"] == int(sat.sum()) == info["saturated_ticks"] == 324
    limit, r, b = info["wheel_speed_limit"], info["wheel_radius"], info["track_width"]
    assert limit == 18.0
    cl, cr = ts["wheel_l_cmd"], ts["wheel_r_cmd"]
    assert np.all(np.abs(cl) <= limit + 1e-12)
    assert np.all(np.abs(cr) <= limit + 1e-12)
    wl, wr = wheel_speeds(ts["v"], ts["omega"], r, b)
    peak = np.maximum(np.abs(wl), np.abs(wr))
    assert np.array_equal(sat, peak > limit)
    # unsaturated ticks: the command itself
    assert np.array_equal(cl[~sat], wl[~sat]) and np.array_equal(cr[~sat], wr[~sat])
    # saturated ticks: the larger wheel at the limit, both scaled by the same factor
    np.testing.assert_allclose(np.maximum(np.abs(cl), np.abs(cr))[sat], limit, rtol=1e-15)
    scale = limit / peak[sat]
    np.testing.assert_allclose(cl[sat], scale * wl[sat], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cr[sat], scale * wr[sat], rtol=1e-12, atol=1e-12)
    # hence the same curvature: v_cmd ω − ω_cmd v = 0, and ω_cmd / v_cmd = ω / v
    v_cmd, w_cmd = body_speeds(cl, cr, r, b)
    v, w = ts["v"][sat], ts["omega"][sat]
    np.testing.assert_allclose(v_cmd[sat] * w - w_cmd[sat] * v, 0.0, atol=1e-12 * np.max(v * v))
    moving = np.abs(v) > 1e-3
    assert moving.sum() > 300
    np.testing.assert_allclose(
        w_cmd[sat][moving] / v_cmd[sat][moving], w[moving] / v[moving], rtol=1e-9
    )
    # and a pure speed reduction along the path
    assert np.all(np.sign(v_cmd[sat][moving]) == np.sign(v[moving]))
    assert np.all(np.abs(v_cmd[sat]) <= np.abs(v) * (1 + 1e-12))


# ----------------------------------------------------------------------------- determinism


def _summary_without_wall(s: Scenario) -> tuple[dict, dict]:
    result = run_scenario(s, ["mujoco"])
    summary = result.summary
    for m in summary["modes"].values():
        m.pop("wall_time")
    return summary, result.results["mujoco"].series


def _assert_same_series(a, b) -> None:
    assert list(a) == list(b)
    for ch in a:
        assert np.array_equal(a[ch], b[ch]), ch


@pytest.mark.slow
@pytest.mark.parametrize("noise", [None, NOISE], ids=["no-noise", "pose-noise"])
def test_same_scenario_and_seed_give_identical_runs(noise):
    """Two runs of one scenario (10 s, seed 7): identical summaries and bit-identical series."""
    changes = {"duration": 10.0, "seed": 7}
    if noise:
        changes["mujoco"] = noise
    s1, s2 = variant("fig3-line-practical", **changes), variant("fig3-line-practical", **changes)
    (sum1, ts1), (sum2, ts2) = _summary_without_wall(s1), _summary_without_wall(s2)
    assert sum1 == sum2
    _assert_same_series(ts1, ts2)
    if noise:
        assert sum1["modes"]["mujoco"]["info"]["pose_noise"] == {
            "position": 0.001,
            "heading": 0.001,
        }


@pytest.mark.slow
def test_pose_noise_is_seeded():
    """With pose noise the seed matters (and only then); the noise has the stated size.

    Measured (10 s, 1001 ticks): std of x_meas − x, y_meas − y, theta_meas − theta within 10 %
    of 0.001 (m, m, rad).
    """
    base = {"duration": 10.0}
    noisy = {**base, "mujoco": NOISE}
    a = run("mujoco", "fig3-line-practical", seed=1, **noisy).series
    b = run("mujoco", "fig3-line-practical", seed=2, **noisy).series
    assert not np.array_equal(a["x_meas"], b["x_meas"])
    assert not np.array_equal(a["x"], b["x"])  # the controller saw different poses
    for ts in (a, b):
        for meas, true in (("x_meas", "x"), ("y_meas", "y"), ("theta_meas", "theta")):
            std = float(np.std(ts[meas] - ts[true]))
            assert 0.0009 < std < 0.0011, (meas, std)
    # noise off: the seed is irrelevant and the controller sees the true pose
    c = run("mujoco", "fig3-line-practical", seed=1, **base).series
    d = run("mujoco", "fig3-line-practical", seed=2, **base).series
    _assert_same_series(c, d)
    for meas, true in (("x_meas", "x"), ("y_meas", "y"), ("theta_meas", "theta")):
        assert np.array_equal(c[meas], c[true])


def reference_loop(s: Scenario) -> dict[str, np.ndarray]:
    """The mujoco mode's loop written plainly: the robot's read-outs one at a time (`pose`,
    `wheel_speeds`, `roll_pitch`), the plain controller (`conftest.PlainController`), noise
    drawn per tick. Returns the channels of the series (no divergence handling)."""
    from collections import deque

    from conftest import PlainController, law

    from mjchain.modes.mujoco_mode import NOISE_STREAM, load_robot
    from mjchain.result import CHANNELS, MUJOCO_CHANNELS
    from mjchain.transform import unwrap_step
    from mjchain.wheels import saturate

    cfg = s.spec.mujoco
    robot = load_robot(s)
    nstep = steps_per_tick(s.dt, robot.timestep)
    g = robot.geometry
    start = s.spec.robot.start
    robot.reset(start.x, start.y, start.theta)
    ctrl = PlainController(law(s), s.reference, s.dt)
    true_theta = PlainController(law(s), s.reference, s.dt).unwrap(start.theta)
    rng = np.random.default_rng([s.spec.seed, NOISE_STREAM])
    sp, sh = cfg.pose_noise.position, cfg.pose_noise.heading
    pending = deque([(0.0, 0.0)] * cfg.latency_ticks)
    rows = []
    for k in range(s.n_ticks + 1):
        t = k * s.dt
        x, y, yaw = robot.pose()
        true_theta = unwrap_step(true_theta, yaw)
        if sp > 0 or sh > 0:
            ex, ey, eh = rng.standard_normal(3).tolist()
            xm, ym, yawm = x + sp * ex, y + sp * ey, yaw + sh * eh
        else:
            xm, ym, yawm = x, y, yaw
        theta_m = ctrl.unwrap(yawm)
        ev, row = ctrl.tick(t, xm, ym, theta_m)
        wl, wr, sat = saturate(
            *wheel_speeds(ev.v, ev.omega, g.wheel_radius, g.track_width), g.wheel_speed_limit
        )
        rows.append(
            (
                t,
                x,
                y,
                true_theta,
                *row[4:],
                wl,
                wr,
                *robot.wheel_speeds(),
                sat,
                *robot.roll_pitch(),
                xm,
                ym,
                theta_m,
            )
        )
        if k == s.n_ticks:
            break
        pending.append((wl, wr))
        robot.set_wheel_speeds(*pending.popleft())
        robot.step(nstep)
    table = np.array(rows, dtype=float)
    return {c: table[:, i] for i, c in enumerate(CHANNELS + MUJOCO_CHANNELS)}


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        ("fig2-circle-kexp", {"duration": 4.0}),
        (
            "fig3-line-practical",
            {
                "duration": 4.0,
                "seed": 3,
                "mujoco": "{pose_noise: {position: 0.001, heading: 0.001}, latency_ticks: 2}",
            },
        ),
    ],
    ids=["circle-kexp", "line-practical-noise-latency"],
)
def test_fast_loop_equals_the_reference_loop(name, changes):
    """The mode's loop (`DigitalController.tick`, one `DiffDriveRobot.state` read per tick,
    noise drawn per block) gives the same doubles as the plain loop."""
    m = get_mode("mujoco")(variant(name, **changes))
    assert m.status == "ok" and m.info["saturated_ticks"] > 0  # saturation is exercised
    expected = reference_loop(variant(name, **changes))
    assert list(m.series) == list(expected)
    for c, values in expected.items():
        assert np.array_equal(m.series[c].astype(float), values), c


def test_pose_noise_drawn_per_block_is_the_per_tick_stream():
    """The mode draws its pose noise a block at a time, from one flush to the next
    (`mjchain.result.next_flush`: 256-tick blocks and a short tail): the same doubles, in the
    same order, as three draws per tick, over 4 blocks, the cut-short one and the tail."""
    from mjchain.modes.mujoco_mode import NOISE_STREAM
    from mjchain.result import BLOCK_TICKS, TAIL_TICKS, next_flush

    n = 4 * BLOCK_TICKS + 17 + TAIL_TICKS  # ticks 0 … n
    per_tick = np.random.default_rng([7, NOISE_STREAM])
    blocks = np.random.default_rng([7, NOISE_STREAM])
    expected = [per_tick.standard_normal(3).tolist() for _ in range(n + 1)]
    got, k, sizes = [], -1, []
    while len(got) < n + 1:
        nxt = next_flush(k, n)
        sizes.append(nxt - k)
        got += blocks.standard_normal((nxt - k, 3)).tolist()
        k = nxt
    assert sizes[:6] == [BLOCK_TICKS] * 4 + [18, BLOCK_TICKS]  # ticks 1024 … n − 32: cut short
    assert got[: n + 1] == expected
    assert abs(expected[0][0]) > 0.0 and len({tuple(r) for r in got}) == len(got)  # real draws


# ----------------------------------------------------------------------------- latency


@pytest.mark.parametrize("latency", [1, 2, 3])
def test_latency_delays_the_command_by_whole_ticks(latency):
    """``latency_ticks: L`` applies the command of tick k over tick k + L.

    The robot starts at rest, so with latency L it is still at rest at ticks 0 … L (measured
    |wheel speed| ≤ 1.0e-10 rad/s), and the first measured wheel response — to the same tick-0
    command, which is identical in both runs — appears at tick L + 1 instead of tick 1, with the
    same value (measured difference ≤ 5.5e-10 rad/s: the rest state's tiny drift).
    """
    mj = f"{{latency_ticks: {latency}}}"
    d0 = run("mujoco", "fig1-line-kexp", duration=1.0).series
    dl = run("mujoco", "fig1-line-kexp", duration=1.0, mujoco=mj)
    assert dl.info["latency_ticks"] == latency
    dl = dl.series
    assert dl["wheel_l_cmd"][0] == d0["wheel_l_cmd"][0]
    assert dl["wheel_r_cmd"][0] == d0["wheel_r_cmd"][0]
    for ch in ("wheel_l", "wheel_r"):
        assert np.max(np.abs(dl[ch][: latency + 1])) < 1e-8
        first0 = int(np.flatnonzero(np.abs(d0[ch]) > 0.1)[0])
        first = int(np.flatnonzero(np.abs(dl[ch]) > 0.1)[0])
        assert first0 == 1
        assert first == first0 + latency
        assert dl[ch][latency + 1] == pytest.approx(d0[ch][1], abs=1e-8)


# ----------------------------------------------------------------------------- bad input


def _write_scenario(tmp_path: Path, mujoco_block: str) -> Path:
    text = PAPER["point-kexp"].read_text().replace("duration: 30.0", "duration: 1.0")
    path = tmp_path / "s.yaml"
    path.write_text(text + mujoco_block)
    return path


def _run_cli_expecting_usage_error(tmp_path, capsys, path) -> str:
    out = tmp_path / "o"
    try:
        rc = main(["run", str(path), "--mode", "mujoco", "--out", str(out)])
    except RobotModelError as exc:  # required behaviour: cli.py must catch it (exit code 2)
        pytest.fail(f"the CLI must turn RobotModelError into exit code 2, it raised: {exc}")
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".o")]  # no temp dir
    return err


def test_missing_model_file_is_a_usage_error(tmp_path, capsys):
    path = _write_scenario(tmp_path, "mujoco:\n  model: no-such-robot.xml\n")
    with pytest.raises(RobotModelError, match="Error opening file"):
        get_mode("mujoco")(load_scenario(path))
    err = _run_cli_expecting_usage_error(tmp_path, capsys, path)
    assert "no-such-robot.xml" in err
    assert "Error opening file" in err  # MuJoCo's own message


def test_invalid_model_xml_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "bad.xml").write_text(
        '<mujoco><worldbody><body name="b"><geom type="sphere" size="oops"/></body>'
        "</worldbody></mujoco>\n"
    )
    path = _write_scenario(tmp_path, "mujoco:\n  model: bad.xml\n")
    with pytest.raises(RobotModelError, match="bad format in attribute 'size'"):
        get_mode("mujoco")(load_scenario(path))
    err = _run_cli_expecting_usage_error(tmp_path, capsys, path)
    assert "bad format in attribute 'size'" in err  # MuJoCo's own message


def test_timestep_must_divide_the_control_period(tmp_path, capsys):
    """0.003 s physics at 100 Hz control (3.33 steps per tick) is refused; 0.001 s gives 10."""
    path = _write_scenario(tmp_path, "mujoco:\n  timestep: 0.003\n")
    with pytest.raises(ScenarioError, match=r"mujoco\.timestep"):
        get_mode("mujoco")(load_scenario(path))
    err = _run_cli_expecting_usage_error(tmp_path, capsys, path)
    assert "mujoco.timestep" in err
    ok = _write_scenario(tmp_path, "mujoco:\n  timestep: 0.001\n")
    assert get_mode("mujoco")(load_scenario(ok)).info["nstep"] == 10
    fast = variant("point-kexp", duration=0.1, control_rate=500.0, mujoco="{timestep: 0.002}")
    assert steps_per_tick(fast.dt, 0.002) == 1 and steps_per_tick(0.01, 0.003) is None
    assert get_mode("mujoco")(fast).info["nstep"] == 1


# ----------------------------------------------------------------------------- report

PEAKING_VARIANTS = {
    "base": {},
    "noise 1e-3": {"mujoco": NOISE},
    "latency 1": {"mujoco": "{latency_ticks: 1}"},
    "latency 2": {"mujoco": "{latency_ticks: 2}"},
    "latency 3": {"mujoco": "{latency_ticks: 3}"},
    "500 Hz": {"control_rate": 500.0, "mujoco": "{timestep: 0.002}"},
    "no saturation": {"mujoco": "{wheel_speed_limit: 1000.0, force_limit: 2.0}"},
}


def peaking_row(name: str, **changes) -> str:
    """One line of the peaking table: onset and max rate at settle_time 5, 10, 20 s."""
    s = variant(name, **changes)
    m = get_mode("mujoco")(s)
    ts = m.series
    cells = [f"{name} {s.spec.duration:g}s", m.status, str(m.info["saturated_ticks"])]
    for settle in (5.0, 10.0, 20.0):
        mm = mode_metrics(ts, settle, s.spec.analysis.peak_threshold)
        onset = mm["peaking_onset"]
        cells.append("none" if onset is None else f"{onset:.2f}")
        cells.append(f"{mm['max_oscillator_rate']:.3g}")
    rate, t = np.abs(ts["rate"]), ts["t"]
    big = np.flatnonzero((rate > 10.0) & (t >= 10.0))
    cells.append("none" if not big.size else f"{t[big[0]]:.2f}")
    return " | ".join(cells)


def actuator_limited_kinematics(s: Scenario, accel: float, substeps: int = 20) -> np.ndarray:
    """Diagnostic (report only): the digital controller on unicycle kinematics whose wheels obey
    the model's speed limit (curvature-keeping saturation) and a rim-acceleration limit
    ``accel`` (m/s²), integrated with ``substeps`` arcs per tick. Returns the (x, y) per tick."""
    from conftest import PlainController, law

    from mjchain.kinematics import arc_step
    from mjchain.robot import DiffDriveRobot
    from mjchain.wheels import saturate

    g = DiffDriveRobot().geometry
    r, b = g.wheel_radius, g.track_width
    ctrl = PlainController(law(s), s.reference, s.dt)
    start = s.spec.robot.start
    x, y, th = start.x, start.y, ctrl.unwrap(start.theta)
    h = s.dt / substeps
    dw = accel / r * h
    wl = wr = 0.0
    out = []
    for k in range(s.n_ticks + 1):
        ev, _ = ctrl.tick(k * s.dt, x, y, th)
        out.append((x, y))
        cl, cr = wheel_speeds(ev.v, ev.omega, r, b)
        cl, cr, _ = saturate(cl, cr, g.wheel_speed_limit)
        for _ in range(substeps):
            wl += min(max(cl - wl, -dw), dw)
            wr += min(max(cr - wr, -dw), dw)
            x, y, th = arc_step(x, y, th, *body_speeds(wl, wr, r, b), h)
    return np.array(out)


def report(peaking: bool = True) -> None:  # pragma: no cover - fills docs/mujoco_validation.md
    for name in ("point-exp", "point-kexp", "point-practical", "fig3-line-practical"):
        m, k = run("mujoco", name), run("sampled", name)
        print(
            f"closed loop {name}: final position error mujoco "
            f"{final_position_error(m.series):.4g} m, sampled {final_position_error(k.series):.4g}"
            f" m; max roll {np.degrees(np.max(np.abs(m.series['roll']))):.3f} deg, max pitch "
            f"{np.degrees(np.max(np.abs(m.series['pitch']))):.3f} deg; {m.info['mujoco_warnings']}"
        )
    for name in ("fig1-line-kexp", "fig3-line-practical", "line-gentle", "circle-gentle"):
        changes = {"duration": 10.0} if name in PAPER else {}
        m, k = run("mujoco", name, **changes), run("sampled", name, **changes)
        cmp = compare_series(m.series, k.series)
        print(
            f"mujoco vs sampled {name} {m.end_time:g}s: saturated {m.info['saturated_ticks']}, "
            f"max|v| {np.max(np.abs(k.series['v'])):.3f} m/s, max|w| "
            f"{np.max(np.abs(k.series['omega'])):.3f} rad/s, dev max {cmp['position_max']:.4g} m, "
            f"rms {cmp['position_rms']:.4g} m, heading rms {cmp['heading_rms']:.4g} rad"
        )
    for name in ("fig1-line-kexp", "fig3-line-practical"):
        m = run("mujoco", name, duration=10.0).series
        for accel in (2.0, 2.9, 4.0):
            p = actuator_limited_kinematics(variant(name, duration=10.0), accel)
            d = np.hypot(m["x"] - p[:, 0], m["y"] - p[:, 1])
            print(
                f"mujoco vs speed- and {accel} m/s^2-limited kinematics {name} 10s: "
                f"dev max {d.max():.3f} m, rms {np.sqrt(np.mean(d**2)):.3f} m"
            )
    path = GENTLE["line-gentle"]
    for c in (0.05, 0.1, 0.2, 0.3, 0.5):
        text = path.read_text().replace("duration: 30.0", "duration: 10.0")
        s = Scenario.from_text(text.replace("y: 0.05, theta: 0.1", f"y: {c}, theta: 0.1"), path)
        m, k = get_mode("mujoco")(s), get_mode("sampled")(s)
        cmp = compare_series(m.series, k.series)
        print(
            f"line-gentle 10s lateral offset {c} m: max|w| {np.max(np.abs(k.series['omega'])):.3f}"
            f" rad/s, max|v| {np.max(np.abs(k.series['v'])):.3f} m/s, saturated "
            f"{m.info['saturated_ticks']}, dev max {cmp['position_max']:.4g} m"
        )
    if not peaking:
        return
    print(
        "scenario | status | saturated | onset st5 | max rate st5 | onset st10 | "
        "max rate st10 | onset st20 | max rate st20 | first |rate|>10 after 10 s"
    )
    for name in sorted(PAPER):
        print(peaking_row(name))
    for name in (
        "fig1-line-kexp",
        "fig3-line-practical",
        "fig2-circle-kexp",
        "fig4-circle-practical",
    ):
        for duration in (60.0, 120.0):
            for label, changes in PEAKING_VARIANTS.items():
                print(f"[{label}] " + peaking_row(name, duration=duration, **changes))


if __name__ == "__main__":  # pragma: no cover
    import sys

    report(peaking="--no-peaking" not in sys.argv)


def test_the_rest_is_settled_once_per_model_and_is_the_same():
    """`DiffDriveRobot` settles each compiled model once per process: a second robot of the
    same model reuses the rest (the same doubles as settling again from scratch); another
    timestep is another model, settled on its own (its rest differs in the last digits)."""
    import mjchain.robot as robot_module
    from mjchain.robot import DiffDriveRobot

    robot_module._SETTLED.clear()
    fresh = DiffDriveRobot(timestep=0.002)
    assert len(robot_module._SETTLED) == 1
    reused = DiffDriveRobot(timestep=0.002)
    assert len(robot_module._SETTLED) == 1
    assert (reused._rest_z, reused._rest_tilt) == (fresh._rest_z, fresh._rest_tilt)
    assert 0.09 < fresh._rest_z < 0.1  # real resting height (m): wheel radius 0.0975 m
    other = DiffDriveRobot(timestep=0.001)
    assert len(robot_module._SETTLED) == 2 and other._rest_z != fresh._rest_z
    reused.reset(0.5, -0.25, 1.0)
    fresh.reset(0.5, -0.25, 1.0)
    assert np.array_equal(reused.data.qpos, fresh.data.qpos)
    assert np.array_equal(reused.data.qacc, fresh.data.qacc)
