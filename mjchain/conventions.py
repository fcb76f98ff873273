"""The robot conventions (docs/robot.md): the MJCF element names mjchain relies on, and their
check on a compiled model (`convention_problems`), with its static physics part: what a model
that names everything right can still get wrong before it is ever stepped (a floor, gravity,
wheel axes, wheel grip, a dragging caster, tipping, torque). Only names and bounds: every
number (radius, track, limits) comes from the model and is read by
`mjchain.robot.DiffDriveRobot`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = [
    "BASE_SITE",
    "CASTER_GEOM",
    "CHASSIS_BODY",
    "FOLLOWS_TEXT",
    "ROOT_JOINT",
    "WHEEL_BODIES",
    "WHEEL_GEOMS",
    "WHEEL_JOINTS",
    "WHEEL_MOTORS",
    "convention_problems",
    "extra_wheels",
    "physics_problems",
    "wheel_geom_name",
]

# Element names the code relies on (names only -- every number comes from the model).
CHASSIS_BODY = "chassis"
ROOT_JOINT = "root"
BASE_SITE = "base"
CASTER_GEOM = "caster"
WHEEL_BODIES = ("left_wheel", "right_wheel")
WHEEL_JOINTS = ("left_wheel", "right_wheel")
WHEEL_GEOMS = ("left_wheel_geom", "right_wheel_geom")
WHEEL_MOTORS = ("left_wheel_motor", "right_wheel_motor")
WHEEL_SHAPES = (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
FOLLOWS_TEXT = "mjchain:follows"  # <custom><text name=... data="the real robot"/>


# The conventions' messages (`convention_problems`), reused by the tests.
MSG_MISSING = "required {what} {name!r} not found in the model"
MSG_ROOT = f"joint {ROOT_JOINT!r} must be a free joint of body {CHASSIS_BODY!r}"
MSG_SITE = f"site {BASE_SITE!r} must belong to body {CHASSIS_BODY!r}"
MSG_WHEEL_PARENT = "wheel body {name!r} must be a child of " + repr(CHASSIS_BODY)
MSG_WHEEL_HINGE = "joint {name!r} must be a hinge of its wheel body"
MSG_WHEEL_GEOM = "geom {name!r} must belong to its wheel body"
MSG_MOTOR_JOINT = "actuator {name!r} must drive joint {joint!r}"
MSG_MOTOR_KIND = "actuator {name!r} must be a <velocity> servo (kv > 0)"
MSG_WHEEL_SHAPE = (
    "wheel geom {name!r} must be a sphere or a cylinder (its size[0] is the wheel radius)"
)
MSG_COUPLING = (
    "wheel {name!r} needs an equality joint constraint coupling it to {driven!r} "
    "(<joint joint1={name!r} joint2={driven!r}/>)"
)


MSG_ACTUATORS = (
    "the model must have the two wheel motors as its only actuators "
    f"({WHEEL_MOTORS[0]!r}, {WHEEL_MOTORS[1]!r}), got {{n}}: also {{extra}}"
)

# The static physics part (`physics_problems`), reused by the tests.
MSG_NO_FLOOR = (
    "no floor: no geom of the world body collides with wheel geom {geom!r}, so the robot falls "
    'freely; add a floor plane (docs/robot.md: `<geom name="floor" type="plane" .../>` in '
    "<worldbody>, contype/conaffinity that pair it with the wheels)"
)
MSG_GRAVITY = (
    "gravity is {got}: expected straight down (0 0 -g, g > 0; MuJoCo's default 0 0 -9.81), "
    "the wheels grip through the weight they carry"
)
MSG_AXIS_REVERSED = (
    "{wheels} reversed: a hinge axis{gear} along -y of the chassis frame rolls the robot "
    'backwards on a positive wheel speed; expected +y (axis="0 1 0", x forward)'
)
MSG_AXIS = (
    "{wheels} a hinge axis{gear} of ({got}) in the chassis frame; expected +y "
    '(axis="0 1 0": x forward, y to the left)'
)
MSG_NO_GRIP = (
    "{geoms} no grip on the floor {floor!r}: the contact's {why}; expected a sliding "
    "friction > 0 with condim 3 or more"
)
MSG_CASTER_DRAGS = (
    "caster {geom!r} drags: its contact with {floor!r} has friction {mu:g} (equal priorities "
    'take the larger geom\'s); expected a frictionless caster, priority="1" condim="1"'
)
MSG_TIPS = (
    "the robot tips over: its centre of mass, {h:.3g} m above the floor and {d:.3g} m inside "
    "its support's nearest edge, tips at g d / h = {a_tip:.3g} m/s², below the {a_motor:.3g} "
    "m/s² its motors give; expected a lower centre of mass or a wider support"
)
MSG_COM_OUTSIDE = (
    "the robot tips over at rest: its centre of mass is outside its support (wheels and caster)"
)
MSG_NO_TORQUE = (
    "the motors give {tau:.3g} N·m (forcerange, or kv × ctrlrange), {a_motor:.3g} m/s²: the "
    "top speed {top:.3g} m/s takes {need:.3g} m/s² to reach in {ramp:g} s; expected a larger "
    "forcerange (or kv)"
)
# The bounds of the static physics part: a wheel axis within AXIS_COS of +y (8°), the top speed
# reached within TOP_SPEED_RAMP s at the motors' full torque.
AXIS_COS = 0.99
TOP_SPEED_RAMP = 2.0


def wheel_geom_name(wheel: str) -> str:
    """The collision geom of wheel body ``wheel``: ``<wheel>_geom``."""
    return f"{wheel}_geom"


def extra_wheels(model: mujoco.MjModel) -> tuple[str, ...]:
    """The names of a skid-steer's undriven wheels, in model order: the direct children of body
    ``chassis`` that are named ``left_wheel_<suffix>`` or ``right_wheel_<suffix>`` (e.g.
    ``left_wheel_rear``) and have a hinge joint. A body of such a name elsewhere (a hub or a
    fender inside a wheel body, say ``left_wheel_hub``) or without a hinge is not a wheel."""
    chassis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, CHASSIS_BODY)
    if chassis < 0:
        return ()
    prefixes = tuple(f"{w}_" for w in WHEEL_BODIES)
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    return tuple(
        model.body(i).name
        for i in range(model.nbody)
        if model.body(i).name.startswith(prefixes)
        and model.body_parentid[i] == chassis
        and any(
            int(model.jnt_type[j]) == hinge
            for j in range(model.body_jntadr[i], model.body_jntadr[i] + model.body_jntnum[i])
        )
    )


def convention_problems(model: mujoco.MjModel) -> list[str]:
    """What a compiled model lacks of the robot conventions (docs/robot.md), one message each
    (the `MSG_*` templates); empty if it conforms. Numbers (radii, limits) are checked when a
    `DiffDriveRobot` reads its geometry."""
    m, obj = model, mujoco.mjtObj
    out: list[str] = []

    def find(objtype, name: str, what: str) -> int:
        i = mujoco.mj_name2id(m, objtype, name)
        if i < 0:
            out.append(MSG_MISSING.format(what=what, name=name))
        return i

    chassis = find(obj.mjOBJ_BODY, CHASSIS_BODY, "body")
    root = find(obj.mjOBJ_JOINT, ROOT_JOINT, "joint")
    if root >= 0 and (
        m.jnt_type[root] != mujoco.mjtJoint.mjJNT_FREE or m.jnt_bodyid[root] != chassis
    ):
        out.append(MSG_ROOT)
    site = find(obj.mjOBJ_SITE, BASE_SITE, "site")
    if site >= 0 and m.site_bodyid[site] != chassis:
        out.append(MSG_SITE)
    extra = extra_wheels(m)
    if not extra:  # two wheels need a caster to stand; a skid-steer's wheels carry it
        find(obj.mjOBJ_GEOM, CASTER_GEOM, "geom")
    driven = {}
    for body_name, jname, gname, aname in zip(
        WHEEL_BODIES, WHEEL_JOINTS, WHEEL_GEOMS, WHEEL_MOTORS, strict=True
    ):
        body = find(obj.mjOBJ_BODY, body_name, "body")
        jnt = find(obj.mjOBJ_JOINT, jname, "joint")
        geom = find(obj.mjOBJ_GEOM, gname, "geom")
        act = find(obj.mjOBJ_ACTUATOR, aname, "actuator")
        driven[body_name] = jnt
        if body >= 0 and chassis >= 0 and m.body_parentid[body] != chassis:
            out.append(MSG_WHEEL_PARENT.format(name=body_name))
        if jnt >= 0 and (
            m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_HINGE or m.jnt_bodyid[jnt] != body
        ):
            out.append(MSG_WHEEL_HINGE.format(name=jname))
        if geom >= 0 and m.geom_bodyid[geom] != body:
            out.append(MSG_WHEEL_GEOM.format(name=gname))
        if act < 0:
            continue
        if m.actuator_trntype[act] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_trnid[act, 0] != jnt:
            out.append(MSG_MOTOR_JOINT.format(name=aname, joint=jname))
        kv = m.actuator_gainprm[act, 0]
        if not (
            m.actuator_biastype[act] == mujoco.mjtBias.mjBIAS_AFFINE
            and kv > 0
            and m.actuator_biasprm[act, 2] == -kv
        ):
            out.append(MSG_MOTOR_KIND.format(name=aname))
    if not out and m.nu != len(WHEEL_MOTORS):
        others = [m.actuator(a).name or f"#{a}" for a in range(m.nu)]
        others = [n for n in others if n not in WHEEL_MOTORS]
        out.append(MSG_ACTUATORS.format(n=m.nu, extra=", ".join(repr(n) for n in others)))
    for name in extra:
        body = m.body(name).id
        side = next(w for w in WHEEL_BODIES if name.startswith(f"{w}_"))
        jnt = find(obj.mjOBJ_JOINT, name, "joint")
        if jnt >= 0 and (
            m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_HINGE or m.jnt_bodyid[jnt] != body
        ):
            out.append(MSG_WHEEL_HINGE.format(name=name))
        geom = find(obj.mjOBJ_GEOM, wheel_geom_name(name), "geom")
        if geom >= 0 and m.geom_bodyid[geom] != body:
            out.append(MSG_WHEEL_GEOM.format(name=wheel_geom_name(name)))
        if jnt >= 0 and driven[side] >= 0 and not _coupled(m, jnt, driven[side]):
            out.append(MSG_COUPLING.format(name=name, driven=side))
    return out


def _coupled(m: mujoco.MjModel, a: int, b: int) -> bool:
    """Whether an active equality constraint holds joint ``a`` equal to joint ``b``."""
    for e in range(m.neq):
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not m.eq_active0[e]:
            continue
        pair = {int(m.eq_obj1id[e]), int(m.eq_obj2id[e])}
        if pair == {a, b} and np.array_equal(m.eq_data[e, :5], (0.0, 1.0, 0.0, 0.0, 0.0)):
            return True
    return False


def _contact(m: mujoco.MjModel, g1: int, g2: int) -> tuple[int, float]:
    """The (condim, sliding friction) MuJoCo gives a contact of geoms ``g1`` and ``g2``: an
    explicit ``<pair>``'s, else the higher-priority geom's, else the larger of the two."""
    for p in range(m.npair):
        if {int(m.pair_geom1[p]), int(m.pair_geom2[p])} == {g1, g2}:
            return int(m.pair_dim[p]), float(m.pair_friction[p, 0])
    p1, p2 = int(m.geom_priority[g1]), int(m.geom_priority[g2])
    if p1 != p2:
        g = g1 if p1 > p2 else g2
        return int(m.geom_condim[g]), float(m.geom_friction[g, 0])
    condim = max(int(m.geom_condim[g1]), int(m.geom_condim[g2]))
    return condim, max(float(m.geom_friction[g1, 0]), float(m.geom_friction[g2, 0]))


def _floors(m: mujoco.MjModel, geom: int) -> list[int]:
    """The geoms of the world body that collide with ``geom`` (its contype/conaffinity)."""
    return [
        g
        for g in range(m.ngeom)
        if m.geom_bodyid[g] == 0
        and (
            m.geom_contype[g] & m.geom_conaffinity[geom]
            or m.geom_conaffinity[g] & m.geom_contype[geom]
        )
    ]


def _cross(u, v) -> float:
    """The z component of the cross product of 2-D vectors ``u`` and ``v``."""
    return float(u[0] * v[1] - u[1] * v[0])


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D ``points`` (n × 2), counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, points))

    def half(seq):
        out: list = []
        for p in seq:
            while (
                len(out) >= 2
                and _cross(np.subtract(out[-1], out[-2]), np.subtract(p, out[-2])) <= 0
            ):
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(reversed(pts)))


def _inside_margin(hull: np.ndarray, p: np.ndarray) -> float:
    """The distance from ``p`` to the nearest edge of the counter-clockwise polygon ``hull``,
    m (negative: ``p`` is outside)."""
    margin = math.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        margin = min(margin, _cross(edge, p - a) / float(np.linalg.norm(edge)))
    return margin


def _which(what: str, names: list[str], one: str = "is", more: str = "are") -> str:
    """``wheel 'a' is`` or ``wheels 'a', 'b' are`` (``what`` of ``names`` and its verb)."""
    listed = ", ".join(repr(n) for n in names)
    return f"{what} {listed} {one}" if len(names) == 1 else f"{what}s {listed} {more}"


def physics_problems(model: mujoco.MjModel, top_limit: float | None = None) -> list[str]:
    """The static physics part of the conventions on a model that names every element right
    (`convention_problems` empty), one message each (the `MSG_*` templates); empty if it passes.
    Nothing is stepped: the model at its spawn pose (``qpos0``) is read.

    * a floor (a world geom colliding with the wheels) and gravity straight down;
    * every wheel's hinge axis, times its motor's gear sign, along +y of the chassis frame
      (within `AXIS_COS`): a positive wheel speed rolls the robot forward;
    * each wheel grips its floor (sliding friction > 0, condim ≥ 3, with MuJoCo's rule for two
      geoms) and a caster does not (friction 0 or condim 1);
    * the motors' torque ``tau`` (the smaller of forcerange and kv × ctrlrange) reaches the top
      speed within `TOP_SPEED_RAMP` s (the acceleration ``2 tau / (r m)``), and cannot tip the
      robot: the centre of mass inside its support polygon (the wheels' and caster's lowest
      points), with ``g d / h`` at least that acceleration (``d`` the distance to the nearest
      edge, ``h`` the height above the floor).

    ``top_limit`` (rad/s): the wheel speed whose top speed the torque must reach, when lower
    than the model's own limit (a model whose speed limit an override raised is judged by the
    limit of its file: a limit raised so that it never binds asks for no faster robot).
    """
    m, obj = model, mujoco.mjtObj
    out: list[str] = []
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    chassis = mujoco.mj_name2id(m, obj.mjOBJ_BODY, CHASSIS_BODY)
    wheels = (*WHEEL_BODIES, *extra_wheels(m))
    geoms = [mujoco.mj_name2id(m, obj.mjOBJ_GEOM, wheel_geom_name(w)) for w in wheels]
    floors = _floors(m, geoms[0])
    if not floors:
        out.append(MSG_NO_FLOOR.format(geom=m.geom(geoms[0]).name))
    gravity = np.asarray(m.opt.gravity, float)
    if not (gravity[2] < 0.0 and gravity[0] == gravity[1] == 0.0):
        out.append(MSG_GRAVITY.format(got=" ".join(f"{v:g}" for v in gravity)))
    frame = d.xmat[chassis].reshape(3, 3)
    motors = dict(zip(WHEEL_JOINTS, WHEEL_MOTORS, strict=True))
    axes: dict[tuple, list[str]] = {}  # (template, gear, got) → the wheels it holds for
    for name in wheels:
        jnt = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, name)
        axis = frame.T @ d.xaxis[jnt]
        gear = ""
        if name in motors:
            sign = math.copysign(1.0, m.actuator_gear[m.actuator(motors[name]).id, 0])
            axis = axis * sign
            gear = " (times its motor's negative gear)" if sign < 0 else ""
        if axis[1] <= -AXIS_COS:
            axes.setdefault((MSG_AXIS_REVERSED, gear, ""), []).append(name)
        elif axis[1] < AXIS_COS:
            got = ", ".join(f"{v:.3g}" for v in axis + 0.0)
            axes.setdefault((MSG_AXIS, gear, got), []).append(name)
    for (template, gear, got), names in axes.items():
        verbs = ("is", "are") if template is MSG_AXIS_REVERSED else ("has", "have")
        out.append(template.format(wheels=_which("wheel", names, *verbs), gear=gear, got=got))
    grip: dict[str, list[str]] = {}  # why → the wheel geoms without grip
    for g in geoms if floors else ():
        condim, mu = _contact(m, g, floors[0])
        if condim < 3 or mu <= 0.0:
            why = f"condim is {condim}" if condim < 3 else f"sliding friction is {mu:g}"
            grip.setdefault(why, []).append(m.geom(g).name)
    for why, names in grip.items():
        geoms_text = _which("wheel geom", names, "has", "have")
        out.append(MSG_NO_GRIP.format(geoms=geoms_text, floor=m.geom(floors[0]).name, why=why))
    caster = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, CASTER_GEOM)
    if caster >= 0 and floors:
        condim, mu = _contact(m, caster, floors[0])
        if condim >= 3 and mu > 0.0:
            out.append(
                MSG_CASTER_DRAGS.format(geom=CASTER_GEOM, floor=m.geom(floors[0]).name, mu=mu)
            )
    if out:
        return out
    out.extend(_drive_problems(m, d, chassis, geoms, caster, -float(gravity[2]), top_limit))
    return out


def _drive_problems(
    m, d, chassis: int, geoms: list[int], caster: int, g: float, top_limit: float | None = None
) -> list[str]:
    """The torque and tipping part of `physics_problems` (a floor and gravity given)."""
    a = m.actuator(WHEEL_MOTORS[0]).id
    r = float(m.geom_size[geoms[0], 0])
    limit = float(m.actuator_ctrlrange[a, 1]) if m.actuator_ctrllimited[a] else math.inf
    if not (math.isfinite(limit) and limit > 0.0 and r > 0.0):
        return []  # the wheel-speed limit's own message comes when the geometry is read
    tau = abs(float(m.actuator_gainprm[a, 0]) * float(m.actuator_gear[a, 0])) * limit
    if m.actuator_forcelimited[a]:
        tau = min(tau, abs(float(m.actuator_forcerange[a, 1])))
    mass = float(m.body_subtreemass[chassis])
    a_motor = len(WHEEL_MOTORS) * tau / (r * mass)
    top = min(limit, top_limit if top_limit is not None else math.inf) * r
    if a_motor * TOP_SPEED_RAMP < top:
        return [
            MSG_NO_TORQUE.format(
                tau=tau, a_motor=a_motor, ramp=TOP_SPEED_RAMP, top=top, need=top / TOP_SPEED_RAMP
            )
        ]
    support = [s for s in (*geoms, caster) if s >= 0]
    sphere = int(mujoco.mjtGeom.mjGEOM_SPHERE)

    def reach(s: int) -> float:  # how far below its centre a support geom touches, m
        wheel = s in geoms  # a sphere or a cylinder on its side: its radius
        return float(m.geom_size[s, 0] if wheel or m.geom_type[s] == sphere else m.geom_rbound[s])

    low = np.array([d.geom_xpos[s] - (0.0, 0.0, reach(s)) for s in support])
    com = d.subtree_com[chassis]
    hull = _hull(low[:, :2])
    if len(hull) < 3:
        return []  # a support on one line: the settling finds it (it does not come to rest)
    margin = _inside_margin(hull, com[:2])
    if margin <= 0.0:
        return [MSG_COM_OUTSIDE]
    h = float(com[2] - low[:, 2].min())
    a_tip = g * margin / h if h > 0.0 else math.inf
    if a_tip < a_motor:
        return [MSG_TIPS.format(h=h, d=margin, a_tip=a_tip, a_motor=a_motor)]
    return []
