"""Thin stateful wrapper around the MuJoCo differential-drive robot (the "physics" object).

One class, `DiffDriveRobot`, on purpose (about 640 lines): loading and overriding a model,
reading its geometry, resting it, and the per-tick reads and writes of every mode all work on
the same ``MjModel``/``MjData`` pair and its resolved element ids; the element names and their
check are `mjchain.conventions`.

The robot's physical parameters live ONLY in the MJCF file (``models/diffdrive.xml``); this
module reads them by element name:

* wheel radius, m      -- ``size[0]`` of the collision geoms ``left_wheel_geom`` and
  ``right_wheel_geom``;
* track width, m       -- distance between the bodies ``left_wheel`` and ``right_wheel``;
* wheel-speed limit    -- ``ctrlrange`` of the velocity servos ``left_wheel_motor``/
  ``right_wheel_motor``, rad/s;
* torque limit, N m    -- ``forcerange`` of the same actuators.

The robot's reference point is the midpoint of the wheel axle (site ``base``), which is also the
origin of the ``chassis`` body frame moved by the free joint ``root``.

Typical control loop (100 Hz control, 500 Hz physics)::

    robot = DiffDriveRobot()
    robot.reset(0.0, 0.0, 0.0)
    nsub = round(0.01 / robot.timestep)
    while robot.time < 30.0:
        x, y, yaw = robot.pose()
        robot.set_wheel_speeds(omega_l, omega_r)
        robot.step(nsub)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .assets import DEFAULT_MODEL
from .conventions import (
    BASE_SITE,
    CASTER_GEOM,
    CHASSIS_BODY,
    FOLLOWS_TEXT,
    MSG_TIPS,
    MSG_WHEEL_SHAPE,
    ROOT_JOINT,
    WHEEL_BODIES,
    WHEEL_GEOMS,
    WHEEL_JOINTS,
    WHEEL_MOTORS,
    WHEEL_SHAPES,
    convention_problems,
    extra_wheels,
    physics_problems,
    wheel_geom_name,
)
from .errors import ArgumentError, MjchainError

__all__ = [
    "DEFAULT_MODEL",
    "DiffDriveRobot",
    "OverrideError",
    "RobotGeometry",
    "RobotModelError",
]


# Seconds of passive simulation used once in __init__ to find the resting height/tilt.
_SETTLE_TIME = 1.0
_SETTLE_CHUNK = 50  # steps between looks at the warnings (an unstable model warns each step)
# The rests already computed (`DiffDriveRobot._settle`): (compiled model bytes, (rest z, rest
# tilt)), the most recently used last, at most _SETTLED_MODELS of them.
_SETTLED: list[tuple[bytes, tuple[float, tuple[float, float, float, float]]]] = []
_SETTLED_MODELS = 4

_WARNING_NAMES = tuple(
    (name[len("mjWARN_") :], int(value))
    for name, value in mujoco.mjtWarning.__members__.items()
    if name != "mjNWARNING"
)


_TIPS = MSG_TIPS.split("{")[0]  # "the robot tips over: its centre of mass, "


class RobotModelError(MjchainError, ValueError):
    """The robot model could not be loaded, or lacks an element/property the code needs.

    Attributes:
        path: the model file (as given).
        message: the underlying reason -- MuJoCo's own error text when loading failed --, its
            whitespace collapsed to single spaces (one line).
    """

    def __init__(self, path, message: str):
        self.path = str(path)
        self.message = " ".join(str(message).split())  # one line (MuJoCo's XML errors are not)
        super().__init__(f"robot model {self.path}: {self.message}")


class OverrideError(ArgumentError):
    """An override of `DiffDriveRobot` (``timestep``, ``friction``, ``force_limit``,
    ``wheel_speed_limit``, ``mass``, ``motor_gain``) outside what the robot model can take.

    Attributes:
        name: the keyword (a scenario's ``mujoco.<name>`` field).
        expected, got: what the bound admits and the value given (the message's two halves).
    """

    def __init__(self, name: str, expected: str, got: str):
        self.name, self.expected, self.got = name, expected, got
        super().__init__(f"{name} must be {expected}, got {got}")


# Bounds of the overrides (`DiffDriveRobot`): a sweep varies a robot of its class, not another
# machine. Mass and motor gain at most this factor of the model's own; friction at most
# MAX_FRICTION (tyres on floors stay below about 2); a timestep at most MAX_TIMESTEP s.
OVERRIDE_FACTOR = 100.0
MAX_FRICTION = 10.0
MAX_TIMESTEP = 0.05


@dataclass(frozen=True)
class RobotGeometry:
    """Robot parameters read from the model.

    Attributes:
        wheel_radius: m.
        track_width: distance between the two wheels (contact points), m.
        wheel_speed_limit: symmetric actuator ctrlrange bound, rad/s.
        torque_limit: symmetric actuator forcerange bound, N m (``inf`` if not force-limited).
    """

    wheel_radius: float
    track_width: float
    wheel_speed_limit: float
    torque_limit: float


def _quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


_atan2, _asin = math.atan2, math.asin  # (`DiffDriveRobot.state` runs at every control tick)


def _yaw(w, x, y, z) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class DiffDriveRobot:
    """A differential-drive robot simulated in MuJoCo.

    Args:
        model_path: MJCF file (default: the packaged ``models/diffdrive.xml``).
        timestep: override of the physics timestep, s.
        friction: override of the wheel-floor sliding friction coefficient (dimensionless, >= 0).
            The wheel geoms have contact priority, so this is exactly the contact's coefficient.
        force_limit: override of the actuator torque limit, N m (> 0; ``math.inf`` = unlimited).
        wheel_speed_limit: override of the actuators' symmetric ctrlrange, rad/s (> 0).

    Raises:
        RobotModelError: missing/invalid file (carrying MuJoCo's message), a folder, a required
            named element missing or of the wrong kind, or a model that does not come to rest.
        OverrideError: an override value out of its bounds (a ValueError; its ``name`` is the
            keyword).

    Attributes:
        model, data: the underlying ``mujoco.MjModel`` / ``mujoco.MjData`` (read-only use
            recommended; e.g. for rendering).
        geometry: :class:`RobotGeometry` read from the (overridden) model.
        model_path: the file loaded.
    """

    def __init__(
        self,
        model_path=DEFAULT_MODEL,
        *,
        timestep=None,
        friction=None,
        force_limit=None,
        wheel_speed_limit=None,
        mass=None,
        motor_gain=None,
    ):
        self.model_path = Path(model_path)
        if self.model_path.exists() and not self.model_path.is_file():  # MuJoCo: a log file
            kind = "a folder" if self.model_path.is_dir() else "not a regular file"
            raise RobotModelError(model_path, f"expected an MJCF file, got {kind}")
        from .mjcf import file_problem

        problem = file_problem(self.model_path)  # before MuJoCo reads anything
        if problem is not None:
            raise RobotModelError(model_path, problem)
        try:
            model = mujoco.MjModel.from_xml_path(str(model_path))
        except ValueError as exc:  # MuJoCo reports parse/compile errors as ValueError
            raise RobotModelError(model_path, str(exc)) from exc
        self.model = model
        self._resolve_elements()
        a = self._motors[0]  # the file's wheel speed limit (rad/s), before any override
        limited = model.actuator_ctrllimited[a]
        file_limit = float(model.actuator_ctrlrange[a, 1]) if limited else None
        self._apply_overrides(timestep, friction, force_limit)
        self._apply_mass_and_gain(mass, motor_gain)
        if wheel_speed_limit is not None:
            limit = float(wheel_speed_limit)
            if not (math.isfinite(limit) and limit > 0.0):
                raise OverrideError("wheel_speed_limit", "> 0 rad/s", f"{limit}")
            for a in self._motors:
                model.actuator_ctrllimited[a] = 1
                model.actuator_ctrlrange[a] = (-limit, limit)
        given = (timestep, friction, force_limit, wheel_speed_limit, mass, motor_gain)
        if any(v is not None for v in given):  # the model as it runs, overrides applied
            problems = physics_problems(model, top_limit=file_limit)
            problems = [p for p in problems if not p.startswith(_TIPS)]
            if problems:  # (stronger motors than the robot can hold: the experiment asked for)
                raise RobotModelError(model_path, "; ".join(problems))
        self.geometry = self._read_geometry()
        self.data = mujoco.MjData(model)
        # Cached views into MjData (valid for the lifetime of self.data).
        d = self.data
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._ctrl = d.ctrl
        self._warning = d.warning
        self._settle()
        self.reset(0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ setup
    def _resolve_elements(self) -> None:
        m, path = self.model, self.model_path
        problems = convention_problems(m) or physics_problems(m)  # names, then physics
        if problems:
            raise RobotModelError(path, "; ".join(problems))
        obj = mujoco.mjtObj
        chassis = mujoco.mj_name2id(m, obj.mjOBJ_BODY, CHASSIS_BODY)
        self._chassis = chassis
        root = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, ROOT_JOINT)
        site = mujoco.mj_name2id(m, obj.mjOBJ_SITE, BASE_SITE)
        self._caster_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, CASTER_GEOM)  # -1: none
        self._wheel_bodies = tuple(mujoco.mj_name2id(m, obj.mjOBJ_BODY, n) for n in WHEEL_BODIES)
        self._wheel_geoms = tuple(mujoco.mj_name2id(m, obj.mjOBJ_GEOM, n) for n in WHEEL_GEOMS)
        joints = tuple(mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in WHEEL_JOINTS)
        motors = tuple(mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, n) for n in WHEEL_MOTORS)
        # every wheel's collision geom (the driven ones first), per side: (left, right)
        extra = extra_wheels(m)
        self.wheels = (*WHEEL_BODIES, *extra)
        self._side_geoms = tuple(
            frozenset(
                mujoco.mj_name2id(m, obj.mjOBJ_GEOM, wheel_geom_name(n))
                for n in (WHEEL_BODIES[i], *(e for e in extra if e.startswith(WHEEL_BODIES[i])))
            )
            for i in (0, 1)
        )
        self._all_wheel_geoms = self._side_geoms[0] | self._side_geoms[1]
        self._joints = joints
        self._motors = motors
        self._qadr = int(m.jnt_qposadr[root])
        self._dadr = int(m.jnt_dofadr[root])
        self._wheel_qadr = tuple(int(m.jnt_qposadr[j]) for j in joints)
        self._wheel_dadr = tuple(int(m.jnt_dofadr[j]) for j in joints)
        self._dl, self._dr = self._wheel_dadr
        self._cl, self._cr = motors
        off = m.site_pos[site]
        self._site_offset = (float(off[0]), float(off[1]), float(off[2]))
        self._site_offset_zero = not any(self._site_offset)

    def _apply_overrides(self, timestep, friction, force_limit) -> None:
        m = self.model
        if timestep is not None:
            timestep = float(timestep)
            if not (math.isfinite(timestep) and 0.0 < timestep <= MAX_TIMESTEP):
                raise OverrideError(
                    "timestep", f"a number of seconds in (0, {MAX_TIMESTEP:g}]", f"{timestep}"
                )
            m.opt.timestep = timestep
        if friction is not None:
            friction = float(friction)
            if not (math.isfinite(friction) and 0.0 <= friction <= MAX_FRICTION):
                raise OverrideError(
                    "friction", f"a coefficient in [0, {MAX_FRICTION:g}]", f"{friction}"
                )
            for g in sorted(self._all_wheel_geoms):
                m.geom_friction[g, 0] = friction
        if force_limit is not None:
            force_limit = float(force_limit)
            if not force_limit > 0.0:
                raise OverrideError("force_limit", "> 0 N m", f"{force_limit}")
            for a in self._motors:
                if math.isinf(force_limit):
                    m.actuator_forcelimited[a] = 0
                else:
                    m.actuator_forcelimited[a] = 1
                    m.actuator_forcerange[a] = (-force_limit, force_limit)

    def _apply_mass_and_gain(self, mass, motor_gain) -> None:
        """The sweepable overrides of the robot's total mass (kg; the chassis' mass
        and inertia scaled, the wheels kept; then ``mj_setConst``) and the servos' kv, each at
        most `OVERRIDE_FACTOR` times the model's own."""
        m = self.model
        if mass is not None:
            mass = float(mass)
            c = self._chassis
            total = self.mass
            others = total - float(m.body_mass[c])
            top = OVERRIDE_FACTOR * total
            if not (math.isfinite(mass) and others < mass <= top):
                raise OverrideError(
                    "mass",
                    f"a total above the wheels' {others:g} kg and at most {OVERRIDE_FACTOR:g} "
                    f"times the model's {total:g} kg",
                    f"{mass} kg",
                )
            scale = (mass - others) / float(m.body_mass[c])
            m.body_mass[c] *= scale
            m.body_inertia[c] *= scale
            mujoco.mj_setConst(m, mujoco.MjData(m))  # derived quantities follow the mass
        if motor_gain is not None:
            kv = float(motor_gain)
            top = OVERRIDE_FACTOR * self.motor_gain
            if not (math.isfinite(kv) and 0.0 < kv <= top):
                raise OverrideError(
                    "motor_gain",
                    f"in (0, {top:g}] N m s/rad (at most {OVERRIDE_FACTOR:g} times the model's)",
                    f"{kv}",
                )
            for a in self._motors:
                m.actuator_gainprm[a, 0] = kv
                m.actuator_biasprm[a, 2] = -kv

    @property
    def mass(self) -> float:
        """The robot's total mass, kg (every body but the world)."""
        return float(self.model.body_mass[1:].sum())

    @property
    def motor_gain(self) -> float:
        """The wheel servos' kv, N m s/rad (the left motor's; the right's is equal)."""
        return float(self.model.actuator_gainprm[self._cl, 0])

    @property
    def drive(self) -> str:
        """``"differential"`` (two wheels and a caster) or ``"skid-steer"`` (more wheels)."""
        return "differential" if len(self.wheels) == 2 else "skid-steer"

    @property
    def follows(self) -> str:
        """The real robot whose public figures the model follows: its custom text
        ``mjchain:follows`` (``""`` if it has none)."""
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TEXT, FOLLOWS_TEXT)
        if i < 0:
            return ""
        m = self.model
        adr, size = int(m.text_adr[i]), int(m.text_size[i])
        return bytes(m.text_data[adr : adr + size]).split(b"\0", 1)[0].decode()

    def _read_geometry(self) -> RobotGeometry:
        m, path = self.model, self.model_path
        radii = [float(m.geom_size[g, 0]) for g in self._wheel_geoms]
        if not math.isclose(radii[0], radii[1], rel_tol=1e-9):
            raise RobotModelError(path, f"left/right wheel radii differ: {radii}")
        for g in sorted(self._all_wheel_geoms):
            if int(m.geom_type[g]) not in WHEEL_SHAPES:
                raise RobotModelError(path, MSG_WHEEL_SHAPE.format(name=m.geom(g).name))
            if not math.isclose(float(m.geom_size[g, 0]), radii[0], rel_tol=1e-9):
                raise RobotModelError(
                    path,
                    f"wheel geom {m.geom(g).name!r} has radius {float(m.geom_size[g, 0]):g} m, "
                    f"the driven wheels {radii[0]:g} m",
                )
        pl, pr = (m.body_pos[b] for b in self._wheel_bodies)
        track = float(np.linalg.norm(pl - pr))
        if not track > 0.0:
            raise RobotModelError(path, "wheel bodies coincide: track width is zero")
        limits = []
        torques = []
        for a in self._motors:
            lo, hi = (float(v) for v in m.actuator_ctrlrange[a])
            if not m.actuator_ctrllimited[a] or hi <= 0.0 or lo != -hi:
                raise RobotModelError(
                    path,
                    f"actuator {m.actuator(a).name!r} needs a symmetric "
                    "ctrlrange (the wheel-speed limit, rad/s)",
                )
            limits.append(hi)
            if m.actuator_forcelimited[a]:
                flo, fhi = (float(v) for v in m.actuator_forcerange[a])
                if fhi <= 0.0 or flo != -fhi:
                    raise RobotModelError(
                        path,
                        f"actuator {m.actuator(a).name!r} needs a "
                        "symmetric forcerange (torque limit, N m)",
                    )
                torques.append(fhi)
            else:
                torques.append(math.inf)
        if limits[0] != limits[1] or torques[0] != torques[1]:
            raise RobotModelError(path, "left/right motors have different limits")
        return RobotGeometry(
            wheel_radius=radii[0],
            track_width=track,
            wheel_speed_limit=limits[0],
            torque_limit=torques[0],
        )

    def _settle(self) -> None:
        """Let the robot come to rest once; remember its resting height and tilt.

        The rest is a function of the compiled model alone (from `mujoco.mj_resetData`, a fixed
        number of steps): it is computed once per process for each model (byte for byte, as
        ``mj_saveModel`` writes it, overrides included) and then reused (`_SETTLED`).
        """
        m, d = self.model, self.data
        key = np.empty(mujoco.mj_sizeModel(m), np.uint8)
        mujoco.mj_saveModel(m, None, key)
        key = key.tobytes()
        for i, (model, rest) in enumerate(_SETTLED):
            if model == key:
                _SETTLED.append(_SETTLED.pop(i))  # most recently used last
                self._rest_z, self._rest_tilt = rest
                return
        mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)
        left = max(1, round(_SETTLE_TIME / m.opt.timestep))
        while left > 0 and not any(self.warnings().values()):  # stop at the first warning
            n = min(left, _SETTLE_CHUNK)
            mujoco.mj_step(m, d, n)
            left -= n
        if not self.is_finite() or any(self.warnings().values()):
            raise RobotModelError(
                self.model_path,
                f"robot did not settle stably at rest (warnings: {self.warnings()})",
            )
        a = self._qadr
        speed = float(np.max(np.abs(d.qvel)))
        if speed > 1e-3:
            raise RobotModelError(
                self.model_path,
                f"robot did not come to rest within {_SETTLE_TIME} s (max |qvel| = {speed:.3g})",
            )
        w, x, y, z = self._qpos[a + 3 : a + 7].tolist()
        half = -0.5 * _yaw(w, x, y, z)
        self._rest_z = float(self._qpos[a + 2])
        # Tilt (roll/pitch) at rest with the yaw removed.
        self._rest_tilt = _quat_mul((math.cos(half), 0.0, 0.0, math.sin(half)), (w, x, y, z))
        _SETTLED.append((key, (self._rest_z, self._rest_tilt)))
        del _SETTLED[:-_SETTLED_MODELS]

    # ------------------------------------------------------------------ API
    @property
    def time(self) -> float:
        """Simulated time since the last :meth:`reset`, s."""
        return self.data.time

    @property
    def timestep(self) -> float:
        """Physics timestep, s."""
        return self.model.opt.timestep

    def reset(self, x: float, y: float, theta: float) -> None:
        """Place the robot at rest at a pose and clear all state (time, warnings, controls).

        Args:
            x, y: position of the axle midpoint, m.
            theta: heading, rad (counter-clockwise from the world x axis).

        The robot is put at its pre-computed resting height and tilt (wheels and caster on the
        floor, contacts already at equilibrium penetration), with zero velocities and zero
        wheel-speed commands, then ``mj_forward`` is called.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        half = 0.5 * theta
        quat = _quat_mul((math.cos(half), 0.0, 0.0, math.sin(half)), self._rest_tilt)
        a = self._qadr
        q = self._qpos
        q[a + 3 : a + 7] = quat
        q[a + 2] = self._rest_z
        q[a] = 0.0
        q[a + 1] = 0.0
        for qa in self._wheel_qadr:
            q[qa] = 0.0
        if not self._site_offset_zero:
            # put the SITE (axle midpoint) at (x, y): subtract the rotated site offset
            ox, oy = self._rotate_offset(quat)
            x -= ox
            y -= oy
        q[a] = x
        q[a + 1] = y
        mujoco.mj_forward(m, d)

    def _rotate_offset(self, quat):
        w, qx, qy, qz = quat
        sx, sy, sz = self._site_offset
        ox = (
            (1 - 2 * (qy * qy + qz * qz)) * sx
            + 2 * (qx * qy - w * qz) * sy
            + 2 * (qx * qz + w * qy) * sz
        )
        oy = (
            2 * (qx * qy + w * qz) * sx
            + (1 - 2 * (qx * qx + qz * qz)) * sy
            + 2 * (qy * qz - w * qx) * sz
        )
        return ox, oy

    def set_wheel_speeds(self, omega_l: float, omega_r: float) -> None:
        """Command the wheel velocity servos, rad/s (clamped by MuJoCo to the ctrlrange)."""
        c = self._ctrl
        c[self._cl] = omega_l
        c[self._cr] = omega_r

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps (``nstep * timestep`` s); ``nstep <= 0`` does nothing."""
        mujoco.mj_step(self.model, self.data, nstep)

    # ------------------------------------------------------------------ disturbances
    def displace(self, dx: float, dy: float, dtheta: float = 0.0) -> None:
        """Move the robot by ``(dx m, dy m)`` in the world frame and turn it by ``dtheta`` rad
        about the world z axis (a kidnap): its world-frame linear velocity turns with it, the
        wheels and the rest of the state are untouched; then ``mj_forward``."""
        self.displace_state(self._qpos, self._qvel, dx, dy, dtheta)
        mujoco.mj_forward(self.model, self.data)

    def displace_state(self, q: np.ndarray, qd: np.ndarray, dx: float, dy: float, dtheta: float):
        """`displace` on a state of this robot's model: ``q`` (nq,) and ``qd`` (nv,), changed in
        place (a run of a batch: its rows of ``qpos`` and ``qvel``); the caller runs the
        forward stages after."""
        a, dof = self._qadr, self._dadr
        q[a] += dx
        q[a + 1] += dy
        if dtheta:
            h = 0.5 * dtheta  # q ← q_z(dθ) ⊗ q
            rot = np.array([math.cos(h), 0.0, 0.0, math.sin(h)])
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, rot, q[a + 3 : a + 7].copy())
            q[a + 3 : a + 7] = quat
            c, s = math.cos(dtheta), math.sin(dtheta)
            vx, vy = float(qd[dof]), float(qd[dof + 1])
            qd[dof], qd[dof + 1] = c * vx - s * vy, s * vx + c * vy

    @property
    def chassis(self) -> int:
        """The chassis' body id (the row of ``xfrc_applied`` a push acts on)."""
        return self._chassis

    def push(self, fx: float, fy: float) -> None:
        """Apply the world-frame force ``(fx N, fy N)`` at the chassis' centre of mass from now
        on (MuJoCo's ``xfrc_applied``; ``(0, 0)`` removes it; `reset` clears it)."""
        self.data.xfrc_applied[self._chassis, 0:3] = (fx, fy, 0.0)

    @property
    def wheel_friction(self) -> tuple[float, float]:
        """The sliding friction coefficients of the (left, right) wheel-floor contacts."""
        f = self.model.geom_friction
        return tuple(float(f[g, 0]) for g in self._wheel_geoms)

    def set_wheel_friction(self, left: float, right: float) -> None:
        """Set the wheels' sliding friction coefficients (a slip; kept across `reset`)."""
        f = self.model.geom_friction
        for geoms, mu in zip(self._side_geoms, (left, right), strict=True):
            for g in sorted(geoms):
                f[g, 0] = mu

    def state(self) -> tuple[float, float, float, float, float, float, float, bool]:
        """Everything a control tick reads, from one copy of ``qpos`` and of ``qvel``:
        ``(x m, y m, yaw rad, roll rad, pitch rad, omega_l rad/s, omega_r rad/s, finite)``.

        The values of `pose`, `roll_pitch` and `wheel_speeds` (which read through it), and
        whether every entry of ``qpos`` and ``qvel`` is finite.
        """
        q, qd = self._qpos.tolist(), self._qvel.tolist()
        a = self._qadr
        x, y, _, w, qx, qy, qz = q[a : a + 7]
        yaw = _atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if not self._site_offset_zero:
            ox, oy = self._rotate_offset((w, qx, qy, qz))
            x += ox
            y += oy
        roll = _atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        s = 2.0 * (w * qy - qz * qx)
        pitch = _asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        total = sum(qd, sum(q, 0.0))  # finite only if every entry is
        return x, y, yaw, roll, pitch, qd[self._dl], qd[self._dr], total - total == 0.0

    def poses(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``(x m, y m, yaw rad)`` of `state` for a batch of states of this robot's model:
        ``qpos`` is runs × ``nq`` (the batched engines of `mjchain.batch`). Needs the base site
        at the chassis origin (the bundled model's); raises ValueError otherwise."""
        if not self._site_offset_zero:
            raise ValueError("batched poses need the base site at the chassis origin")
        a = self._qadr
        x, y = qpos[:, a], qpos[:, a + 1]
        w, qx, qy, qz = qpos[:, a + 3], qpos[:, a + 4], qpos[:, a + 5], qpos[:, a + 6]
        return x, y, np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def pose(self) -> tuple[float, float, float]:
        """Current pose ``(x, y, yaw)``: axle midpoint (site ``base``) in m, yaw in rad.

        Computed from the free-joint state after the last step (not from ``site_xpos``, which
        ``mj_step`` leaves one step stale). Yaw is wrapped to (-pi, pi]; unwrap it if needed.
        """
        return self.state()[:3]

    def wheel_speeds(self) -> tuple[float, float]:
        """Actual wheel joint velocities ``(omega_l, omega_r)``, rad/s."""
        return self.state()[5:7]

    def roll_pitch(self) -> tuple[float, float]:
        """Chassis roll and pitch, rad (intrinsic z-y-x / yaw-pitch-roll Euler angles).

        Roll is about the body x (forward) axis, positive = left side up; pitch is about the
        body y (left) axis, positive = nose down.
        """
        return self.state()[3:5]

    def support_contacts(self) -> tuple[int, int, int]:
        """Number of active contacts of (the left wheels, the right wheels, the caster) with
        anything (a skid-steer's side counts all its wheels; no caster: 0)."""
        d = self.data
        gl, gr = self._side_geoms
        gc = self._caster_geom
        nl = nr = nc = 0
        if d.ncon:
            g = d.contact.geom
            for g1, g2 in g[: d.ncon].tolist():
                for gi in (g1, g2):
                    if gi in gl:
                        nl += 1
                    elif gi in gr:
                        nr += 1
                    elif gi == gc and gc >= 0:
                        nc += 1
        return nl, nr, nc

    def wheels_on_floor(self) -> int:
        """How many of the robot's wheels (`wheels`) touch anything now: wheels whose
        collision geom is in at least one active contact."""
        d = self.data
        if not d.ncon:
            return 0
        wheels = self._all_wheel_geoms
        return len({g for pair in d.contact.geom[: d.ncon].tolist() for g in pair if g in wheels})

    def motor_torques(self) -> tuple[float, float]:
        """The torques the (left, right) wheel servos apply now, N m (within the torque limit)."""
        f = self.data.actuator_force
        return float(f[self._cl]), float(f[self._cr])

    def is_finite(self) -> bool:
        """True if ``qpos`` and ``qvel`` are all finite."""
        return bool(np.isfinite(self._qpos).all() and np.isfinite(self._qvel).all())

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters since the last reset, e.g. ``{"BADQACC": 0, ...}``.

        A non-zero ``BADQACC``/``BADQPOS``/``BADQVEL`` means the simulation diverged and MuJoCo
        auto-reset the state (so the state itself may look finite): treat the run as failed.
        """
        w = self._warning
        return {name: int(w[i].number) for name, i in _WARNING_NAMES}
