"""The plants a batch advances (`mjchain.batch`): what a digital mode's robot is, behind one
interface, for ``n ≥ 1`` runs in lockstep.

`ArcPlant` (the ``sampled`` mode): the unicycle advanced in closed form over each hold
(`mjchain.kinematics.arc_step`), the pose the controller sees the true one. `MujocoPlant` (the
``mujoco`` mode): the MJCF robots stepped by `mjchain.physics.Physics`, the pose read as
`DiffDriveRobot.poses` reads it (the yaw unwrapped), each run's seeded pose noise on what its
controller sees (its single run's stream, ``default_rng([seed, NOISE_STREAM])``, three draws
per tick), the wheel mapping, curvature-preserving saturation, the command delay and MuJoCo's
instability warnings. Arrays are over the runs still going (`keep` drops the others); units
m, rad, m/s, rad/s.

The interface (what `mjchain.batch` calls each tick, in this order):

- ``block(live, ticks)``: the next block of ticks starts (the noise of ``ticks`` ticks drawn
  for the runs ``live``, original indices);
- ``fire(due, k)``: the disturbances of tick ``k``, ``due`` the ``(j, schedule)`` pairs of the
  runs going whose `mjchain.disturbances.Schedule` has an event at ``k`` (``j`` the run's
  position among those going, ``schedule`` its own);
- ``read(j)`` → ``(x, y, theta, xm, ym, theta_m)``: the true pose and the one the controllers
  see, at the block's tick ``j``;
- ``check(v, omega, x2d, live, k, sat)`` → which runs' command or state is not usable (bool
  array), telling ``sat(rows, k)`` the runs (original indices) whose command it saturated and
  keeping the command to hold; ``why(j)``: the status text of a run ``check`` flagged;
- ``keep(rows)``; ``step(v, omega)``: hold the command over one control period; ``close()``.
"""

from __future__ import annotations

import numpy as np

from .kinematics import arc_step
from .physics import NOISE_STREAM, CommandDelay, make_physics, state_spec
from .plugin import Robot
from .robot import DEFAULT_MODEL, DiffDriveRobot
from .transform import unwrap_step
from .wheels import saturate, wheel_speeds

__all__ = ["ROBOT_PARAMETERS", "ArcPlant", "MujocoPlant", "load_robot", "make_plant"]

# the robot parameters runs of one mujoco batch may differ in (each run has its own model)
ROBOT_PARAMETERS = ("friction", "force_limit", "mass", "motor_gain")


def load_robot(scenario) -> DiffDriveRobot:
    """The robot the scenario's ``mujoco`` block describes (raises `RobotModelError`)."""
    cfg = scenario.spec.mujoco
    return DiffDriveRobot(
        scenario.model_path() or DEFAULT_MODEL,
        timestep=cfg.timestep,
        friction=cfg.friction,
        force_limit=cfg.force_limit,
        wheel_speed_limit=cfg.wheel_speed_limit,
        mass=cfg.mass,
        motor_gain=cfg.motor_gain,
    )


class ArcPlant:
    """Exact kinematic arcs (the ``sampled`` mode), from each run's start (its heading the
    representative nearest ``θr(0)``: ``theta0``)."""

    geometry = None  # (each run's controller drives its scenario's robot)

    def __init__(self, runs, theta0: np.ndarray, dt: float) -> None:
        starts = [s.spec.robot.start for s, _ in runs]
        self.x = np.array([p.x for p in starts])
        self.y = np.array([p.y for p in starts])
        self.theta = theta0.copy()
        self.dt = dt

    def block(self, live, ticks: int) -> None:
        pass

    def fire(self, due, k: int) -> None:
        x, y, theta = self.x.copy(), self.y.copy(), self.theta.copy()
        self.x, self.y, self.theta = x, y, theta
        for j, schedule in due:
            x[j], y[j], theta[j] = schedule.kidnap(k, x[j], y[j], theta[j])

    def read(self, j: int):
        x, y, theta = self.x, self.y, self.theta
        return x, y, theta, x, y, theta

    def check(self, v, omega, x2d, live, k: int, sat) -> np.ndarray:
        # (an x2d that is NaN counts as 0: a controller that does not record one)
        if np.isfinite((v + omega + x2d).sum()):  # (finite: so is each term)
            return np.zeros(len(v), bool)
        x2d = np.where(np.asarray(x2d) == x2d, x2d, 0.0)
        return ~(np.isfinite(v) & np.isfinite(omega) & np.isfinite(x2d))

    def why(self, j: int) -> str:
        return "non-finite control"

    def keep(self, rows) -> None:
        self.x, self.y, self.theta = self.x[rows], self.y[rows], self.theta[rows]

    def step(self, v, omega) -> None:
        self.x, self.y, self.theta = arc_step(self.x, self.y, self.theta, v, omega, self.dt)

    def close(self) -> None:
        pass


class MujocoPlant:
    """The MJCF robots of the runs (each its own model where its `ROBOT_PARAMETERS` differ),
    stepped together by `mjchain.physics.Physics` on ``nthread`` threads."""

    def __init__(self, runs, theta0: np.ndarray, theta_r0: np.ndarray, nthread: int) -> None:
        self.phys, self.robot = _physics(runs, nthread)
        geo = self.robot.geometry
        self.r, self.b, self.limit = geo.wheel_radius, geo.track_width, geo.wheel_speed_limit
        self.geometry = Robot(self.r, self.b, self.limit)
        n = len(runs)
        self.true_theta = theta0.copy()
        self.theta_m = np.array(np.broadcast_to(theta_r0, (n,)), dtype=float)  # each θr(0)
        self.sp = np.array([s.spec.mujoco.pose_noise.position for s, _ in runs])
        self.sh = np.array([s.spec.mujoco.pose_noise.heading for s, _ in runs])
        noisy = (self.sp > 0) | (self.sh > 0)
        self.rngs = [
            np.random.default_rng([seed, NOISE_STREAM]) if noisy[i] else None
            for i, (_, seed) in enumerate(runs)
        ]
        latency = np.array([s.spec.mujoco.latency_ticks for s, _ in runs], dtype=np.int64)
        self.delay = CommandDelay(latency, np.zeros((n, 2)))  # (each run its own)
        self.going = np.arange(n)  # the runs going (indices as made: `Physics.run`)
        self.noise = np.zeros((n, 0, 3))

    def block(self, live, ticks: int) -> None:
        self.noise = np.zeros((len(live), ticks, 3))
        for j, i in enumerate(live.tolist()):
            if self.rngs[i] is not None:
                self.noise[j] = self.rngs[i].standard_normal((ticks, 3))

    def fire(self, due, k: int) -> None:
        for j, schedule in due:
            schedule.fire_mujoco(k, self.phys.run(int(self.going[j])))

    def read(self, j: int):
        self.q = q = self.phys.qpos
        self.x, self.y, yaw = x, y, _ = self.robot.poses(q)
        self.true_theta = unwrap_step(self.true_theta, yaw)
        e = self.noise[:, j]
        xm = x + self.sp * e[:, 0]
        ym = y + self.sp * e[:, 1]
        self.theta_m = unwrap_step(self.theta_m, yaw + self.sh * e[:, 2])
        return x, y, self.true_theta, xm, ym, self.theta_m

    def check(self, v, omega, x2d, live, k: int, sat) -> np.ndarray:
        phys, x, y, q = self.phys, self.x, self.y, self.q
        wl, wr = wheel_speeds(v, omega, self.r, self.b)
        state = q.sum(1) + phys.qvel.sum(1) + (wl + wr + x + y)
        finite = np.isfinite(state)
        if not finite.all():
            finite = np.isfinite(wl) & np.isfinite(wr) & np.isfinite(x) & np.isfinite(y)
            finite &= np.isfinite(q).all(1) & np.isfinite(phys.qvel).all(1)
        self.wl, self.wr, saturated = saturate(wl, wr, self.limit)
        if saturated.any():
            sat(live[saturated & finite], k)
        return ~finite | phys.unstable

    def why(self, j: int) -> str:
        if self.phys.unstable[j]:
            return "MuJoCo instability (the state was reset)"
        return "non-finite state or command"

    def keep(self, rows) -> None:
        self.true_theta, self.theta_m = self.true_theta[rows], self.theta_m[rows]
        self.sp, self.sh, self.noise = self.sp[rows], self.sh[rows], self.noise[rows]
        self.wl, self.wr = self.wl[rows], self.wr[rows]
        self.delay.keep(rows)
        self.going = self.going[rows]
        self.phys.keep(rows)

    def step(self, v, omega) -> None:
        self.phys.step(self.delay(np.stack([self.wl, self.wr], axis=1)))

    def close(self) -> None:
        self.phys.close()


def make_plant(mode: str, runs, theta0: np.ndarray, theta_r0: np.ndarray, nthread: int):
    """The plant of ``runs`` (``(scenario, seed)`` pairs of one batch) in ``mode``; ``theta0``
    each run's start heading, ``theta_r0`` its reference's at t = 0 (rad)."""
    if mode == "mujoco":
        return MujocoPlant(runs, theta0, theta_r0, nthread)
    return ArcPlant(runs, theta0, runs[0][0].dt)


def _physics(runs, nthread):
    """The batch's `mjchain.physics.Physics` from each run's robot reset at its start, and the
    first run's robot (its geometry and pose read-out)."""
    import mujoco

    from .robot import WHEEL_MOTORS
    from .scenario import steps_per_tick

    s0 = runs[0][0]
    robot = load_robot(s0)
    model = robot.model
    nstep = steps_per_tick(s0.dt, robot.timestep)
    if nstep is None:  # (a validated scenario's control period is whole physics steps)
        raise ValueError(f"{s0.dt:g} s is not a whole number of {robot.timestep:g} s steps")
    spec = state_spec()
    states = np.empty((len(runs), mujoco.mj_stateSize(model, spec)))
    # each run's robot, its parameters (ROBOT_PARAMETERS) its own; one per set, and one of
    # its own for a run with a slip (its wheels' friction changes in its own model)
    robots = {_robot_parameters(s0, 0): robot}
    models, of = [], []
    for i, (s, _) in enumerate(runs):
        key = _robot_parameters(s, i)
        if key not in robots:
            robots[key] = load_robot(s)
        r = robots[key]
        of.append(list(robots).index(key))
        p = s.spec.robot.start
        r.reset(p.x, p.y, p.theta)
        mujoco.mj_getState(r.model, r.data, states[i], spec)
        models.append(r.model)
    robot.poses(states[:1, 1 : 1 + model.nq])  # (raises for a base site off the chassis origin)
    order = [int(model.actuator(j).id) for j in WHEEL_MOTORS]
    if order != [0, 1] or model.nu != 2:
        raise ValueError("the batched mujoco mode needs the two wheel motors as controls 0, 1")
    return make_physics(models, states, nstep, nthread, list(robots.values()), of), robot


def _robot_parameters(scenario, i: int) -> tuple:
    cfg = scenario.spec.mujoco
    slips = any(d.kind == "slip" for d in scenario.spec.disturbances)
    return (*(getattr(cfg, k) for k in ROBOT_PARAMETERS), i if slips else None)
