"""The robot conventions (docs/robot.md): the MJCF element names mjchain relies on, and their
check on a compiled model (`convention_problems`). Only names: every number (radius, track,
limits) comes from the model and is read by `mjchain.robot.DiffDriveRobot`.
"""

from __future__ import annotations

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
