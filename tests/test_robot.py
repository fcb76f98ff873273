"""Model checks and open-loop validation of the MuJoCo differential-drive robot.

Every number asserted here is MEASURED in simulation; the command values are open-loop wheel
speeds from :func:`mjchain.wheels.wheel_speeds`. From the repository root,
``python -c "from tests.test_robot import report; report()"`` prints the measured values (they
are recorded in docs/robot.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjchain.robot import DEFAULT_MODEL, DiffDriveRobot, RobotGeometry, RobotModelError
from mjchain.wheels import body_speeds, saturate, wheel_speeds

TICK = 0.01  # s, control period of the leaderboard's tasks (100 Hz)
G = 9.81  # m/s^2


@pytest.fixture(scope="module")
def robot():
    return DiffDriveRobot()


# ----------------------------------------------------------------------------- helpers
def command(robot, v, w, *, allow_saturation=False):
    """Open-loop command (v m/s, w rad/s) -> wheel speeds, saturated like a controller would."""
    g = robot.geometry
    wl, wr = wheel_speeds(v, w, g.wheel_radius, g.track_width)
    wl, wr, sat = saturate(wl, wr, g.wheel_speed_limit)
    assert allow_saturation or not sat, f"command ({v}, {w}) saturates the wheels"
    robot.set_wheel_speeds(wl, wr)


def drive(robot, v, w, duration, *, allow_saturation=False):
    """Hold a command for `duration` s; return samples (t, x, y, yaw_unwrapped) at 100 Hz."""
    command(robot, v, w, allow_saturation=allow_saturation)
    nsub = round(TICK / robot.timestep)
    n = round(duration / TICK)
    out = np.empty((n + 1, 4))
    x, y, yaw = robot.pose()
    out[0] = robot.time, x, y, yaw
    for i in range(1, n + 1):
        robot.step(nsub)
        x, y, yaw = robot.pose()
        out[i] = robot.time, x, y, yaw
    out[:, 3] = np.unwrap(out[:, 3])
    return out


def fit_circle(x, y):
    """Algebraic (Kasa) least-squares circle fit -> (xc, yc, radius, rms residual)."""
    a = np.column_stack([x, y, np.ones_like(x)])
    rhs = x * x + y * y
    (c0, c1, c2), *_ = np.linalg.lstsq(a, rhs, rcond=None)
    xc, yc = c0 / 2.0, c1 / 2.0
    radius = math.sqrt(c2 + xc * xc + yc * yc)
    resid = np.hypot(x - xc, y - yc) - radius
    return xc, yc, radius, float(np.sqrt(np.mean(resid**2)))


def measure_speeds(robot, v, w, *, settle=2.0, window=3.0):
    """Steady-state (forward speed m/s, yaw rate rad/s) from the pose track."""
    robot.reset(0.0, 0.0, 0.0)
    drive(robot, v, w, settle)
    s = drive(robot, v, w, window)
    dt = s[-1, 0] - s[0, 0]
    dx, dy = np.diff(s[:, 1]), np.diff(s[:, 2])
    heading = s[:-1, 3]
    forward = np.sum(dx * np.cos(heading) + dy * np.sin(heading))  # signed path length
    return forward / dt, (s[-1, 3] - s[0, 3]) / dt


def measure_straight(robot, v=0.5, distance=5.0, pose=(1.0, -2.0, 0.7)):
    """Drive straight from `pose`; return (max lateral drift m, distance m, heading drift rad)."""
    x0, y0, th0 = pose
    robot.reset(x0, y0, th0)
    s = drive(robot, v, 0.0, distance / abs(v) + 1.0)
    dx, dy = s[:, 1] - x0, s[:, 2] - y0
    lateral = -dx * math.sin(th0) + dy * math.cos(th0)
    along = dx * math.cos(th0) + dy * math.sin(th0)
    return float(np.max(np.abs(lateral))), float(along[-1]), float(s[-1, 3] - th0)


def measure_spin(robot, w=2.0, turns=5, pose=(0.3, 0.4, -1.0)):
    """Spin in place; return (max excursion m, net drift per turn m, turns completed)."""
    x0, y0, th0 = pose
    robot.reset(x0, y0, th0)
    s = drive(robot, 0.0, w, turns * 2.0 * math.pi / abs(w) + 0.5)
    dist = np.hypot(s[:, 1] - x0, s[:, 2] - y0)
    done = abs(s[-1, 3] - th0) / (2.0 * math.pi)
    return float(dist.max()), float(dist[-1] / done), float(done)


def measure_arc(robot, v, w, *, settle=1.0):
    """Constant-curvature command; return (fitted radius m, rms residual m) over one turn."""
    robot.reset(0.0, 0.0, 0.0)
    drive(robot, v, w, settle)
    s = drive(robot, v, w, 2.0 * math.pi / abs(w))
    _, _, radius, rms = fit_circle(s[:, 1], s[:, 2])
    return radius, rms


AGGRESSIVE = [  # (v m/s, w rad/s), each held 1.5 s: accelerate, turn, reverse, spin, swap
    (1.5, 0.0),
    (1.5, 3.0),
    (-1.5, 0.0),
    (1.0, -3.0),
    (0.0, 3.0),
    (0.0, -3.0),
    (-1.5, 3.0),
    (1.5, -3.0),
    (1.5, 0.0),
    (-1.5, -3.0),
    (0.0, 0.0),
    (-1.5, 0.0),
    (1.5, 0.0),
    (0.0, 0.0),
]


def measure_aggressive(robot, hold=1.5):
    """Step through AGGRESSIVE checking every physics step.

    Returns dict: max |roll|, max |pitch| (rad); min normal force (N) on left wheel, right
    wheel, caster; number of steps with a chassis-floor contact; max |z - z_rest| (m).
    """
    m, d = robot.model, robot.data
    robot.reset(0.0, 0.0, 0.0)
    z_rest = float(d.qpos[2])
    which = {
        m.geom("left_wheel_geom").id: 0,
        m.geom("right_wheel_geom").id: 1,
        m.geom("caster").id: 2,
    }
    f = np.zeros(6)
    min_n = [math.inf] * 3
    max_roll = max_pitch = max_dz = 0.0
    chassis_hits = 0
    for v, w in AGGRESSIVE:
        command(robot, v, w, allow_saturation=True)
        for _ in range(round(hold / robot.timestep)):
            robot.step(1)
            roll, pitch = robot.roll_pitch()
            max_roll = max(max_roll, abs(roll))
            max_pitch = max(max_pitch, abs(pitch))
            max_dz = max(max_dz, abs(float(d.qpos[2]) - z_rest))
            normal = [0.0, 0.0, 0.0]
            for i in range(d.ncon):
                j = which.get(int(d.contact.geom[i, 1]), which.get(int(d.contact.geom[i, 0])))
                if j is None:
                    chassis_hits += 1
                    continue
                mujoco.mj_contactForce(m, d, i, f)
                normal[j] += f[0]
            min_n = [min(a, b) for a, b in zip(min_n, normal, strict=True)]
    return {
        "max_roll": max_roll,
        "max_pitch": max_pitch,
        "min_normal": min_n,
        "chassis_hits": chassis_hits,
        "max_dz": max_dz,
    }


def mass_properties(robot):
    """(total mass kg, COM in the chassis frame (3,), COM height above the floor m) at rest."""
    m, d = robot.model, robot.data
    robot.reset(0.0, 0.0, 0.0)
    chassis = m.body("chassis").id
    com_world = d.subtree_com[chassis].copy()
    rot = d.xmat[chassis].reshape(3, 3)
    com_local = rot.T @ (com_world - d.xpos[chassis])
    return float(m.body_subtreemass[chassis]), com_local, float(com_world[2])


# ----------------------------------------------------------------------------- model
def test_geometry_is_read_from_model(robot):
    m = robot.model
    g = robot.geometry
    assert isinstance(g, RobotGeometry)
    for name in ("left_wheel_geom", "right_wheel_geom"):
        assert m.geom(name).type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert g.wheel_radius == m.geom(name).size[0]
    # the visible cylinders have the same radius as the collision spheres
    for name in ("left_wheel_visual", "right_wheel_visual"):
        assert m.geom(name).size[0] == g.wheel_radius
    pl, pr = m.body("left_wheel").pos, m.body("right_wheel").pos
    assert g.track_width == pytest.approx(float(np.linalg.norm(pl - pr)), rel=1e-15)
    # wheels symmetric about the axle midpoint = site "base" = chassis frame origin
    np.testing.assert_array_equal(m.site("base").pos, (pl + pr) / 2.0)
    assert pl[0] == pr[0] and pl[2] == pr[2] and pl[1] == -pr[1] > 0
    for name in ("left_wheel_motor", "right_wheel_motor"):
        act = m.actuator(name)
        assert g.wheel_speed_limit == act.ctrlrange[1] == -act.ctrlrange[0]
        assert g.torque_limit == act.forcerange[1] == -act.forcerange[0]
        assert act.forcelimited[0] and act.ctrllimited[0]
    # Pioneer 3-DX / TurtleBot class
    assert 0.033 <= g.wheel_radius <= 0.1
    assert 0.16 <= g.track_width <= 0.35
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep in (0.001, 0.002)


def test_wheel_joints_drive_forward(robot):
    """Positive wheel speeds move the robot forward; positive right-minus-left turns left."""
    robot.reset(0.0, 0.0, 0.0)
    robot.set_wheel_speeds(5.0, 5.0)
    robot.step(500)
    x, y, yaw = robot.pose()
    assert x > 0.3 and abs(y) < 1e-3 and abs(yaw) < 1e-3
    wl, wr = robot.wheel_speeds()
    assert wl == pytest.approx(5.0, rel=1e-3) and wr == pytest.approx(5.0, rel=1e-3)
    robot.reset(0.0, 0.0, 0.0)
    robot.set_wheel_speeds(-2.0, 2.0)
    robot.step(500)
    assert robot.pose()[2] > 0.5


def test_mass_and_com_not_on_axle(robot):
    mass, com, height = mass_properties(robot)
    assert 5.0 <= mass <= 15.0
    caster_x = robot.model.geom("caster").pos[0]
    # COM strictly between the axle (x = 0) and the caster, well clear of both, and low
    assert caster_x < 0.0
    assert caster_x + 0.1 < com[0] < -0.04
    assert abs(com[1]) < 1e-12
    assert 0.0 <= height < 0.15
    # distance from the COM to the tipping edges (wheel contact - caster contact lines)
    b2 = robot.geometry.track_width / 2.0
    edge = b2 * (com[0] - caster_x) / math.hypot(caster_x, b2)
    assert edge > 0.08


def test_caster_cannot_lift_under_torque_limited_braking(robot):
    """Quasi-static pitch balance: the max braking the motors can produce keeps the caster loaded.

    Caster load N_c * L = m g d - m a h - J a / r, with a the torque-limited deceleration and
    J a / r the reaction torque of spinning down the wheels (inertia + armature).
    """
    m = robot.model
    g = robot.geometry
    mass, com, height = mass_properties(robot)
    d = -com[0]
    length = -m.geom("caster").pos[0]
    jw = sum(
        m.body_inertia[m.body(n).id, 1] + m.dof_armature[m.joint(n).dofadr[0]]
        for n in ("left_wheel", "right_wheel")
    )
    accel = 2.0 * g.torque_limit / g.wheel_radius / (mass + jw / g.wheel_radius**2)
    caster_load = (mass * G * d - mass * accel * height - jw * accel / g.wheel_radius) / length
    assert accel > 2.0  # still a lively robot
    assert caster_load > 0.15 * mass * G * d / length


def test_rest_contacts_one_caster_two_wheels(robot):
    m, d = robot.model, robot.data
    robot.reset(0.0, 0.0, 0.0)
    robot.step(round(1.0 / robot.timestep))
    names = sorted(m.geom(int(g)).name for g in d.contact.geom[: d.ncon].ravel())
    assert names == sorted(["floor"] * 3 + ["caster", "left_wheel_geom", "right_wheel_geom"])
    assert robot.support_contacts() == (1, 1, 1)
    f = np.zeros(6)
    normals = {}
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f)
        normals[m.geom(int(d.contact.geom[i, 1])).name] = f[0]
    mass, _, _ = mass_properties(robot)
    assert sum(normals.values()) == pytest.approx(mass * G, rel=1e-3)
    assert 0.1 * mass * G < normals["caster"] < 0.4 * mass * G
    assert normals["left_wheel_geom"] == pytest.approx(normals["right_wheel_geom"], rel=1e-6)
    # the caster is frictionless (condim 1), the wheels frictional
    assert d.contact.dim[: d.ncon].tolist().count(1) == 1
    # at rest: level within 0.05 deg, not moving
    roll, pitch = robot.roll_pitch()
    assert abs(roll) < math.radians(0.05) and abs(pitch) < math.radians(0.05)
    assert np.max(np.abs(d.qvel)) < 1e-6


def test_reset_places_robot_at_pose(robot):
    for pose in [(0.0, 0.0, 0.0), (1.5, -2.0, 2.5), (-3.0, 4.0, -math.pi + 0.1)]:
        robot.reset(*pose)
        x, y, yaw = robot.pose()
        assert (x, y) == pytest.approx(pose[:2], abs=1e-12)
        assert yaw == pytest.approx(pose[2], abs=1e-9)
        assert robot.time == 0.0
        assert robot.support_contacts() == (1, 1, 1)
        np.testing.assert_array_equal(robot.data.qvel, 0.0)
        np.testing.assert_array_equal(robot.data.ctrl, 0.0)
        # stays put: already settled, no drop transient
        robot.step(250)
        assert robot.pose() == pytest.approx((*pose[:2], pose[2]), abs=1e-6)


def test_pose_matches_site_after_stepping(robot):
    robot.reset(0.2, 0.1, 0.3)
    drive(robot, 0.8, 1.2, 1.3)
    x, y, yaw = robot.pose()
    mujoco.mj_forward(robot.model, robot.data)  # refresh site_xpos for the current state
    site = robot.data.site("base").xpos
    assert (x, y) == pytest.approx((site[0], site[1]), abs=1e-12)
    xmat = robot.data.site("base").xmat.reshape(3, 3)
    assert yaw == pytest.approx(math.atan2(xmat[1, 0], xmat[0, 0]), abs=1e-9)
    assert -math.pi < yaw <= math.pi


def test_wheel_speed_limit_covers_paper_scenarios(robot):
    g = robot.geometry
    r, b, lim = g.wheel_radius, g.track_width, g.wheel_speed_limit
    # steady tracking of the reference circle (v = 1 m/s, R = 1 m): no saturation, with margin
    assert max(abs(s) for s in wheel_speeds(1.0, 1.0, r, b)) < 0.8 * lim
    assert not saturate(*wheel_speeds(1.5, 0.0, r, b), lim)[2]
    assert not saturate(*wheel_speeds(0.0, 3.0, r, b), lim)[2]
    # top straight-line speed 1.5-2 m/s (Pioneer 3-DX class)
    assert 1.5 <= lim * r <= 2.0
    # the extreme combined command (1.5 m/s, 3 rad/s) is scaled by less than 15 %
    wl, wr, sat = saturate(*wheel_speeds(1.5, 3.0, r, b), lim)
    assert sat and body_speeds(wl, wr, r, b)[0] > 0.85 * 1.5


# ----------------------------------------------------------------------------- open loop
@pytest.mark.parametrize(
    "v, w", [(0.5, 0.0), (0.5, 1.0), (1.0, 1.0), (0.0, 1.0), (-0.5, -0.5), (1.5, 0.0), (0.0, 3.0)]
)
def test_steady_speed_tracking(robot, v, w):
    """Forward speed and yaw rate within 2 % of the command.

    For a zero component (pure spin / straight line) "2 %" is taken of the wheel rim speed
    |v| + |w| b / 2 (i.e. of the wheel-speed command), converted to that component's units.
    """
    v_meas, w_meas = measure_speeds(robot, v, w)
    rim = abs(v) + abs(w) * robot.geometry.track_width / 2.0
    tol_v = 0.02 * (abs(v) if v else rim)
    tol_w = 0.02 * (abs(w) if w else rim / (robot.geometry.track_width / 2.0))
    assert abs(v_meas - v) <= tol_v, (v_meas, w_meas)
    assert abs(w_meas - w) <= tol_w, (v_meas, w_meas)


def test_straight_drive_lateral_drift(robot):
    drift, distance, heading = measure_straight(robot)
    assert distance >= 5.0
    assert drift < 0.01
    assert abs(heading) < 1e-3


@pytest.mark.parametrize("w", [2.0, -3.0])
def test_spin_in_place(robot, w):
    excursion, per_turn, turns = measure_spin(robot, w=w)
    assert turns >= 5.0
    assert excursion < 0.01
    assert per_turn < 0.01


@pytest.mark.parametrize("v, w", [(0.5, 0.5), (1.0, 1.0), (0.3, -0.6)])
def test_constant_curvature_arc_radius(robot, v, w):
    radius, rms = measure_arc(robot, v, w)
    assert radius == pytest.approx(abs(v / w), rel=0.02)
    assert rms < 0.002


def test_aggressive_manoeuvre_stays_flat_and_in_contact(robot):
    res = measure_aggressive(robot)
    assert res["max_roll"] < math.radians(3.0)
    assert res["max_pitch"] < math.radians(3.0)
    assert min(res["min_normal"]) > 2.0, res["min_normal"]  # N: no wheel/caster ever lifts
    assert res["chassis_hits"] == 0
    assert res["max_dz"] < 0.002
    assert robot.is_finite()
    assert not any(robot.warnings().values())


def test_timestep_override_is_stable_and_tracks():
    fine = DiffDriveRobot(timestep=0.001)
    assert fine.timestep == 0.001
    v_meas, w_meas = measure_speeds(fine, 1.0, 1.0, settle=1.5, window=1.0)
    assert v_meas == pytest.approx(1.0, rel=0.02)
    assert w_meas == pytest.approx(1.0, rel=0.02)


# ----------------------------------------------------------------------------- overrides
def test_force_and_friction_overrides():
    r = DiffDriveRobot(friction=0.3, force_limit=4.0)
    m = r.model
    assert r.geometry.torque_limit == 4.0
    for name in ("left_wheel_motor", "right_wheel_motor"):
        assert m.actuator(name).forcerange.tolist() == [-4.0, 4.0]
    for name in ("left_wheel_geom", "right_wheel_geom"):
        assert m.geom(name).friction[0] == 0.3
    # low friction + high torque: a step to 1.5 m/s spins the wheels (slip), the body lags
    r.reset(0.0, 0.0, 0.0)
    s = drive(r, 1.5, 0.0, 0.3)
    wl, wr = r.wheel_speeds()
    v_body = body_speeds(wl, wr, r.geometry.wheel_radius, r.geometry.track_width)[0]
    v_real = (s[-1, 1] - s[-2, 1]) / TICK
    assert v_real < 0.8 * v_body
    unlimited = DiffDriveRobot(force_limit=math.inf)
    assert unlimited.geometry.torque_limit == math.inf


@pytest.mark.parametrize(
    "kwargs",
    [
        {"timestep": 0.0},
        {"timestep": -1.0},
        {"friction": -0.1},
        {"friction": float("nan")},
        {"force_limit": 0.0},
        {"force_limit": -2.0},
    ],
)
def test_invalid_overrides_raise(kwargs):
    with pytest.raises(ValueError):
        DiffDriveRobot(**kwargs)


# ----------------------------------------------------------------------------- errors
def test_missing_model_raises_with_mujoco_message(tmp_path):
    path = tmp_path / "nope.xml"
    with pytest.raises(RobotModelError) as info:
        DiffDriveRobot(path)
    assert info.value.path == str(path)
    assert "Error opening file" in info.value.message
    assert str(path) in str(info.value)


def test_invalid_xml_raises_with_mujoco_message(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text("<mujoco><worldbody><bogus/></worldbody></mujoco>")
    with pytest.raises(RobotModelError) as info:
        DiffDriveRobot(path)
    assert "unrecognized element" in info.value.message
    assert "bogus" in str(info.value)
    path.write_text("<mujoco><worldbody>")
    with pytest.raises(RobotModelError, match="XML"):
        DiffDriveRobot(path)


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('name="caster"', 'name="castor"', "caster"),
        ('name="right_wheel_motor"', 'name="rmotor"', "right_wheel_motor"),
        ('<site name="base"', '<site name="origin"', "base"),
        ('name="left_wheel_geom"', 'name="lwg"', "left_wheel_geom"),
    ],
)
def test_missing_named_element_raises(tmp_path, old, new, needle):
    text = Path(DEFAULT_MODEL).read_text()
    assert old in text
    path = tmp_path / "renamed.xml"
    path.write_text(text.replace(old, new))
    with pytest.raises(RobotModelError, match=needle):
        DiffDriveRobot(path)


def test_error_is_a_value_error():
    assert issubclass(RobotModelError, ValueError)


# ----------------------------------------------------------------------------- health
def test_health_checks(robot, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    robot.reset(0.0, 0.0, 0.0)
    assert robot.is_finite()
    warnings = robot.warnings()
    assert set(warnings) >= {"BADQACC", "BADQPOS", "BADQVEL", "BADCTRL"}
    assert not any(warnings.values())
    robot.set_wheel_speeds(float("nan"), 0.0)  # MuJoCo zeroes bad controls and warns
    robot.step(1)
    assert robot.warnings()["BADCTRL"] >= 1
    assert robot.is_finite()
    robot.data.qvel[0] = float("nan")
    assert not robot.is_finite()
    robot.reset(0.0, 0.0, 0.0)
    assert robot.is_finite() and not any(robot.warnings().values())


def test_control_loop_speed(robot):
    """30 s at 100 Hz with 5 physics steps per tick runs well under a second of wall time."""
    import time

    g = robot.geometry
    robot.reset(0.0, 0.0, 0.0)
    nsub = round(TICK / robot.timestep)
    start = time.perf_counter()
    for _ in range(3000):
        robot.pose()
        robot.wheel_speeds()
        wl, wr = wheel_speeds(0.8, 0.5, g.wheel_radius, g.track_width)
        robot.set_wheel_speeds(*saturate(wl, wr, g.wheel_speed_limit)[:2])
        robot.step(nsub)
    elapsed = time.perf_counter() - start
    assert robot.time == pytest.approx(30.0)
    assert elapsed < 3.0  # generous for slow CI; ~0.2 s on a desktop


# ----------------------------------------------------------------------------- report
def report():  # pragma: no cover - used to fill in docs/robot.md
    r = DiffDriveRobot()
    g = r.geometry
    mass, com, height = mass_properties(r)
    print(f"geometry: {g}")
    print(f"mass {mass:.3f} kg, COM in chassis frame {np.round(com, 4)}, height {height:.4f} m")
    print(f"timestep {r.timestep}, integrator {mujoco.mjtIntegrator(r.model.opt.integrator).name}")
    print(f"kv {r.model.actuator('left_wheel_motor').gainprm[0]}")
    for v, w in [
        (0.5, 0.0),
        (0.5, 1.0),
        (1.0, 1.0),
        (0.0, 1.0),
        (-0.5, -0.5),
        (1.5, 0.0),
        (0.0, 3.0),
    ]:
        vm, wm = measure_speeds(r, v, w)
        ev = (vm - v) / v * 100 if v else float("nan")
        ew = (wm - w) / w * 100 if w else float("nan")
        print(
            f"speed cmd ({v:+.1f}, {w:+.1f}) -> v {vm:+.5f} ({ev:+.3f} %), "
            f"w {wm:+.5f} ({ew:+.3f} %)"
        )
    drift, dist, head = measure_straight(r)
    print(f"straight: lateral drift {drift:.2e} m over {dist:.3f} m, heading {head:.2e} rad")
    for w in (2.0, -3.0):
        exc, per, turns = measure_spin(r, w=w)
        print(
            f"spin w={w}: max excursion {exc * 1000:.4f} mm, drift/turn {per * 1000:.4f} mm "
            f"({turns:.2f} turns)"
        )
    for v, w in [(0.5, 0.5), (1.0, 1.0), (0.3, -0.6)]:
        rad, rms = measure_arc(r, v, w)
        print(
            f"arc ({v}, {w}): R {rad:.5f} m vs {abs(v / w):.3f} "
            f"({(rad / abs(v / w) - 1) * 100:+.3f} %), rms residual {rms:.1e} m"
        )
    for v in (0.5, 1.5):
        r.reset(0.0, 0.0, 0.0)
        s = drive(r, v, 0.0, 1.5)
        speed = np.diff(s[:, 1]) / TICK
        rise = s[1 + int(np.argmax(speed >= 0.98 * v)), 0]
        print(f"step 0 -> {v} m/s: 98 % of the speed after {rise:.2f} s")
    r.reset(0.0, 0.0, 0.0)
    d = r.data
    f = np.zeros(6)
    loads = {}
    for i in range(d.ncon):
        mujoco.mj_contactForce(r.model, d, i, f)
        loads[r.model.geom(int(d.contact.geom[i, 1])).name] = round(float(f[0]), 2)
    print(f"rest normal loads (N): {loads}")
    res = measure_aggressive(r)
    print(
        f"aggressive: roll {math.degrees(res['max_roll']):.4f} deg, pitch "
        f"{math.degrees(res['max_pitch']):.4f} deg, min normal (L, R, caster) "
        f"{np.round(res['min_normal'], 2)} N, chassis hits {res['chassis_hits']}, "
        f"max dz {res['max_dz'] * 1000:.3f} mm, warnings {r.warnings()}"
    )
