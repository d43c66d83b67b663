"""Composing a bound robot on the testbed's floor: roles renamed, actuators checked, added or held, sites added."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from nh_mujoco.physics.models import MODELS_DIR, VEHICLE_TEXT, MjcfError, load_spec
from nh_mujoco.physics.robots.bundles import PROVIDED
from nh_mujoco.physics.robots.roles import (
    ACTUATION,
    DEFAULT_MAX_WHEEL_SPEED,
    PAIRS,
    REST_TOLERANCE,
    ROLE_TABLE,
    TORQUE_NUMERIC,
    Robot,
    Role,
    binding_error,
)
from nh_mujoco.servo.torque import DEFAULT_TIME_CONSTANT

# --- composing ---------------------------------------------------------------------------------------

def _collides(geom: Any) -> bool:
    return bool(geom.contype or geom.conaffinity)


def _rename(spec: mujoco.MjSpec, obj: mujoco.mjtObj, old: str, new: str) -> None:
    """Rename element ``old`` of type ``obj`` to ``new`` and every reference to it that MJCF makes
    by name (actuator targets, sensors, contact excludes and pairs, equalities)."""
    if old == new:
        return
    finder = {mujoco.mjtObj.mjOBJ_BODY: spec.body, mujoco.mjtObj.mjOBJ_JOINT: spec.joint,
              mujoco.mjtObj.mjOBJ_GEOM: spec.geom, mujoco.mjtObj.mjOBJ_ACTUATOR: spec.actuator}[obj]
    finder(old).name = new
    trn = {mujoco.mjtObj.mjOBJ_JOINT: mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtObj.mjOBJ_BODY: mujoco.mjtTrn.mjTRN_BODY}
    for act in spec.actuators:
        if obj in trn and act.trntype == trn[obj] and act.target == old:
            act.target = new
    for sensor in spec.sensors:
        if sensor.objtype == obj and sensor.objname == old:
            sensor.objname = new
        if sensor.reftype == obj and sensor.refname == old:
            sensor.refname = new
    if obj == mujoco.mjtObj.mjOBJ_BODY:
        for ex in spec.excludes:
            ex.bodyname1 = new if ex.bodyname1 == old else ex.bodyname1
            ex.bodyname2 = new if ex.bodyname2 == old else ex.bodyname2
    if obj == mujoco.mjtObj.mjOBJ_GEOM:
        for pair in spec.pairs:
            pair.geomname1 = new if pair.geomname1 == old else pair.geomname1
            pair.geomname2 = new if pair.geomname2 == old else pair.geomname2
    for eq in spec.equalities:
        if eq.objtype == obj:
            eq.name1 = new if eq.name1 == old else eq.name1
            eq.name2 = new if eq.name2 == old else eq.name2


def _parse(robot: Robot) -> mujoco.MjSpec:
    path = Path(robot.read_from or robot.mjcf)
    copy = PROVIDED.get(robot.model_sha256)
    if copy is not None and not path.is_file():      # loaded before its files went: the bundle's copy
        path = copy.path_of(Path(robot.mjcf))
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise MjcfError(f"MJCF file {robot.mjcf} of robot binding {robot.binding} could not be read: "
                        f"{str(exc).splitlines()[0]}") from None


@dataclasses.dataclass(frozen=True)
class _Composed:
    """What composing found: each actuated role's actuator kind, the roles whose hinge axis was
    reversed, the other actuators and how they are held, the roles the testbed added (:class:`Robot`)."""

    kinds: dict[str, str]
    flipped: tuple[str, ...]
    held: tuple[tuple[str, str], ...]
    added: tuple[str, ...]


def compose(robot: Robot) -> tuple[mujoco.MjSpec, _Composed]:
    """The composed spec and what composing found; every check that needs only the spec (module docstring)."""
    spec = _parse(robot)
    alone = compile_robot(spec, robot, "alone")   # orientations resolved (euler, axisangle, ...) by the compiler
    frame = _Frame(alone)
    fail = lambda what: binding_error(robot.binding, what)  # noqa: E731
    name = Path(robot.mjcf).name
    chassis, chassis_joints = _chassis(spec, robot, fail, name)
    frame.chassis = int(alone.body(chassis.name).id)
    bound: dict[str, Any] = {"chassis": chassis}   # role -> its joint (joint roles) or body
    flipped, added = [], []
    for role in ROLE_TABLE[robot.vehicle]:
        if role.kind in ("chassis", "caster"):
            continue
        if role.kind == "pitch" and robot.role(role.key) is None:
            bound[role.key] = _add_pitch(bound["hitch"], frame, fail)
            added.append(role.key)
            continue
        joint = _bound_joint(spec, robot, role, bound, frame, fail, name)
        if _orient(joint, role, frame, fail):
            flipped.append(role.key)
        bound[role.key] = joint
    _check_sides(robot, bound, frame, fail)
    _check_pivots(robot, bound, frame, fail)
    held = _hold_others(spec, alone, bound, fail)
    kinds = _actuators(spec, alone, robot, bound, fail)
    _check_unbound(spec, chassis, fail)
    caster, hull = _caster_and_hull(spec, robot, chassis, fail, name)
    sites = _sites(robot, bound, frame)
    for site in sites:
        if spec.site(site) is not None:
            raise fail(f"site {site!r} of {name} has the name of a site the testbed adds (rename it)")
    _rename_roles(spec, robot, bound)
    if caster is not None:
        _name_geom(spec, caster, "caster")
    _name_geom(spec, max(hull, key=_volume), "chassis")
    if chassis_joints:
        chassis_joints[0].name = "chassis"
    else:
        free = chassis.add_freejoint()
        free.name = "chassis"
    _rename(spec, mujoco.mjtObj.mjOBJ_BODY, chassis.name, "chassis")
    for site, (body, pos) in sites.items():
        body.add_site(name=site, pos=pos.tolist(), size=[0.02, 0.0, 0.0])
    _servo_settings(spec, robot, kinds, fail)
    _attach_floor(spec)
    spec.add_text(name=VEHICLE_TEXT, data=robot.vehicle)
    return spec, _Composed(kinds, tuple(flipped), held, tuple(added))


class _Frame:
    """Positions and axes of the robot compiled alone at ``qpos0``, in the chassis frame (or a body's)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, self.data)
        self.chassis = 0

    def local(self, point: np.ndarray, body: int | None = None) -> np.ndarray:
        b = self.chassis if body is None else body
        rot = self.data.xmat[b].reshape(3, 3)
        out: np.ndarray = rot.T @ (np.asarray(point, dtype=float) - self.data.xpos[b])
        return out

    def axis(self, joint: str) -> np.ndarray:
        rot = self.data.xmat[self.chassis].reshape(3, 3)
        axis: np.ndarray = rot.T @ self.data.joint(joint).xaxis
        return axis / np.linalg.norm(axis)

    def anchor(self, joint: str) -> np.ndarray:
        """The joint's anchor in the world frame."""
        return np.array(self.data.joint(joint).xanchor, dtype=float)

    def body_pos(self, body: str) -> np.ndarray:
        return np.array(self.data.body(body).xpos, dtype=float)


def _chassis(spec: mujoco.MjSpec, robot: Robot, fail: Any, name: str) -> tuple[Any, list[Any]]:
    chassis_name = robot.role("chassis") or ""
    chassis = spec.body(chassis_name)
    if chassis is None:
        raise fail(f"role chassis: no body {chassis_name!r} in {name}")
    if chassis.parent != spec.worldbody:
        raise fail(f"role chassis: body {chassis_name!r} must be a child of the worldbody (the robot's root)")
    joints = list(chassis.joints)
    if len(joints) > 1 or (joints and joints[0].type != mujoco.mjtJoint.mjJNT_FREE):
        raise fail(f"role chassis: body {chassis_name!r} may have a free joint only, has "
                   f"{', '.join(repr(j.name) for j in joints)}")
    return chassis, joints


def _body_of(bound: dict[str, Any], key: str) -> Any:
    """The body of a bound role: the chassis body, or the body of a bound joint."""
    element = bound[key]
    return element if key == "chassis" else element.parent


def _bound_joint(spec: mujoco.MjSpec, robot: Robot, role: Role, bound: dict[str, Any], frame: _Frame, fail: Any,
                 name: str) -> Any:
    """The hinge of ``role``, checked: it exists, is a hinge, hangs where the role says, alone in its body
    (the hitch's body: the hitch, then the hitch pitch), and a wheel has one tyre geom."""
    jname = robot.role(role.key) or ""
    joint = spec.joint(jname)
    if joint is None:
        raise fail(f"role {role.key}: no joint {jname!r} in {name}")
    if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
        kind = str(joint.type).rsplit("_", 1)[-1].lower()
        raise fail(f"role {role.key}: joint {jname!r} is a {kind} joint, not a hinge")
    body = joint.parent
    joints = [j.name for j in body.joints]
    if role.kind == "pitch":
        if body != _body_of(bound, role.parent) or joints != [robot.role("hitch"), jname]:
            raise fail(f"role hitch_pitch: joint {jname!r} must follow the hitch {robot.role('hitch')!r} in its "
                       f"body (the trailer), the two its only joints")
        return joint
    parent = _body_of(bound, role.parent)
    if body.parent != parent:
        raise fail(f"role {role.key}: joint {jname!r} must be in a child body of {parent.name!r} "
                   f"(role {role.parent})")
    if role.kind != "hitch" and len(joints) != 1:
        raise fail(f"role {role.key}: body {body.name!r} of joint {jname!r} must have that one joint")
    if role.kind in ("drive", "wheel"):
        _tyre(joint, role, frame, fail)
    return joint


def _tyre(joint: Any, role: Role, frame: _Frame, fail: Any) -> Any:
    body = joint.parent
    geoms = [g for g in body.geoms if _collides(g)]
    if len(geoms) != 1:
        raise fail(f"role {role.key}: body {body.name!r} of joint {joint.name!r} must have one collision geom "
                   f"(the tyre), has {len(geoms)}")
    geom = geoms[0]
    if geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
        geom.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID        # the same shape, as the testbed's tyres
        geom.size = [geom.size[0]] * 3
    elif not (geom.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID and abs(geom.size[0] - geom.size[2]) < 1e-12):
        raise fail(f"role {role.key}: tyre geom {geom.name!r} must be a sphere or an ellipsoid 'r w r' "
                   f"(one smooth contact point, exact rolling radius: docs/robots.md)")
    model = frame.model
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    tyre = model.geom(int(np.flatnonzero((model.geom_bodyid == model.body(body.name).id) & collides)[0]))
    if not np.allclose(tyre.pos, 0.0) or not np.allclose(_rotate(tyre.quat, np.array([0.0, 1.0, 0.0])),
                                                         [0.0, 1.0, 0.0]):
        raise fail(f"role {role.key}: tyre geom {geom.name!r} must be centred on the wheel body, axes aligned")
    return geom


def _add_pitch(hitch: Any, frame: _Frame, fail: Any) -> Any:
    """The trailer's pitch freedom the binding does not name: a passive hinge ``hitch_pitch`` about the
    chassis y axis through the hitch, after it (as the shipped trailers have: the trailer then rests on
    its wheels and the hitch in a statically determinate way)."""
    trailer = hitch.parent
    if len(list(trailer.joints)) != 1:
        raise fail(f"role hitch: joint {hitch.name!r} must be the only joint of the trailer body {trailer.name!r} "
                   f"(or name its pitch hinge as role hitch_pitch)")
    model, data = frame.model, frame.data
    tid = int(model.body(trailer.name).id)
    axis = data.xmat[tid].reshape(3, 3).T @ data.xmat[frame.chassis].reshape(3, 3) @ np.array([0.0, 1.0, 0.0])
    return trailer.add_joint(name="hitch_pitch", type=mujoco.mjtJoint.mjJNT_HINGE,
                             axis=np.round(axis, 12).tolist(), pos=list(model.joint(hitch.name).pos))


def _orient(joint: Any, role: Role, frame: _Frame, fail: Any) -> bool:
    """Check the axis of a bound hinge (wheels and pitch: the chassis y axis; steering, tiller and
    hitch: its z axis); reverse it where positive is not the testbed's sense (rolling forward, turned
    left). True if reversed."""
    axis = frame.axis(joint.name)
    along = 2 if role.kind in ("steer", "tiller", "hitch") else 1
    if abs(abs(axis[along]) - 1.0) > 1e-6:
        word = "turn about the chassis z axis (vertical)" if along == 2 else "spin about the chassis y axis"
        raise fail(f"role {role.key}: joint {joint.name!r} must {word}, its axis is "
                   f"{np.round(axis, 6).tolist()} in the chassis frame")
    if axis[along] > 0 or role.kind == "pitch":
        return False
    joint.axis = 0.0 - np.asarray(joint.axis, dtype=float)   # 0 - x: no -0.0 (the same model bytes)
    low, high = (float(v) for v in joint.range)
    if low or high:
        joint.range = [0.0 - high, 0.0 - low]
    return True


def _check_sides(robot: Robot, bound: dict[str, Any], frame: _Frame, fail: Any) -> None:
    """The left element of each pair at larger chassis y than the right one."""
    for left, right in PAIRS:
        if left not in bound:
            continue
        y = [frame.local(frame.body_pos(bound[k].parent.name))[1] for k in (left, right)]
        if not y[0] > y[1]:
            raise fail(f"role {left}: joint {robot.role(left)!r} is on the right of {robot.role(right)!r} "
                       f"(the chassis y axis points left)")


def _check_pivots(robot: Robot, bound: dict[str, Any], frame: _Frame, fail: Any) -> None:
    """Steering and tiller hinges at their bodies' origins, through their wheels' centres; the hitch at
    the rear-axle midpoint with the trailer axle straight behind it (the kinematic models' geometry)."""
    for role in ROLE_TABLE[robot.vehicle]:
        if role.kind not in ("steer", "tiller", "hitch"):
            continue
        joint = bound[role.key]
        anchor = frame.anchor(joint.name)
        if role.kind != "hitch" and np.linalg.norm(anchor - frame.body_pos(joint.parent.name)) > REST_TOLERANCE:
            raise fail(f"role {role.key}: joint {joint.name!r} must sit at the origin of its body "
                       f"{joint.parent.name!r}")
        for child in ROLE_TABLE[robot.vehicle]:
            if child.parent == role.key and child.kind == "wheel" and role.kind == "steer":
                off = frame.local(frame.body_pos(bound[child.key].parent.name)) - frame.local(anchor)
                if np.hypot(off[0], off[1]) > REST_TOLERANCE:
                    raise fail(f"role {role.key}: joint {joint.name!r} must pass through the centre of its wheel "
                               f"{bound[child.key].name!r} (zero scrub radius), it is {np.hypot(off[0], off[1]):.3g} "
                               f"m from it")
    if "hitch" not in bound:
        return
    ref = _midpoint(frame, bound, "rear_left_wheel", "rear_right_wheel")
    hitch = frame.local(frame.anchor(bound["hitch"].name))
    if np.hypot(*(hitch - ref)[:2]) > REST_TOLERANCE:
        raise fail(f"role hitch: joint {bound['hitch'].name!r} is {np.hypot(*(hitch - ref)[:2]):.3g} m from the "
                   f"rear-axle midpoint; the {robot.vehicle} model hitches the trailer there (off-axle hitches: "
                   f"not supported)")
    axle = _trailer_axle(frame, bound)
    if not (abs(axle[1] - hitch[1]) <= REST_TOLERANCE and axle[0] < hitch[0]):
        raise fail(f"role hitch: at hitch angle 0 the trailer axle must be straight behind the hitch (along the "
                   f"chassis -x axis), it is at {np.round(axle - hitch, 4).tolist()} from it")


def _midpoint(frame: _Frame, bound: dict[str, Any], left: str, right: str) -> np.ndarray:
    """Chassis-frame midpoint of the bodies of two bound joints."""
    a, b = (frame.local(frame.body_pos(bound[k].parent.name)) for k in (left, right))
    out: np.ndarray = 0.5 * (a + b)
    return out


def _trailer_axle(frame: _Frame, bound: dict[str, Any]) -> np.ndarray:
    """Chassis-frame trailer axle point: the tiller hinge, or the trailer wheels' midpoint."""
    if "tiller" in bound:
        return frame.local(frame.anchor(bound["tiller"].name))
    return _midpoint(frame, bound, "trailer_left_wheel", "trailer_right_wheel")


def _sites(robot: Robot, bound: dict[str, Any], frame: _Frame) -> dict[str, tuple[Any, np.ndarray]]:
    """The testbed's sites: name -> (body, position in that body's frame)."""
    rear = ("left_wheel", "right_wheel") if robot.vehicle == "unicycle" else ("rear_left_wheel", "rear_right_wheel")
    chassis = bound["chassis"]
    sites = {"ref": (chassis, _midpoint(frame, bound, *rear))}
    if "front_left_steer" in bound:
        sites["front_axle"] = (chassis, _midpoint(frame, bound, "front_left_steer", "front_right_steer"))
    if "hitch" in bound:
        trailer = bound["hitch"].parent
        tid = int(frame.model.body(trailer.name).id)
        world = lambda p: frame.data.xmat[frame.chassis].reshape(3, 3) @ p + frame.data.xpos[frame.chassis]  # noqa: E731
        sites["hitch"] = (trailer, frame.local(frame.anchor(bound["hitch"].name), tid))
        sites["trailer_axle"] = (trailer, frame.local(world(_trailer_axle(frame, bound)), tid))
    return sites


def _actuators(spec: mujoco.MjSpec, model: mujoco.MjModel, robot: Robot, bound: dict[str, Any],
               fail: Any) -> dict[str, str]:
    """Each actuated role's actuator kind (``velocity``, ``torque``, ``position``, or ``added ...``:
    the testbed added the shipped model's); refuses kinds a role cannot take and actuators on no role."""
    kinds: dict[str, str] = {}
    for role in ROLE_TABLE[robot.vehicle]:
        if role.key not in bound or role.key == "chassis":
            continue
        jname = bound[role.key].name
        acts = [a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.target == jname]
        allowed = ACTUATION.get(role.kind, ())
        if not allowed:
            if acts:
                raise fail(f"role {role.key}: joint {jname!r} is passive; actuator {acts[0].name or jname!r} on it "
                           f"is refused")
            continue
        if len(acts) > 1:
            words = "velocity or motor" if role.kind == "drive" else "position"
            raise fail(f"role {role.key}: joint {jname!r} needs one actuator ({words}), or none (the testbed adds "
                       f"the shipped {robot.vehicle}'s), has {len(acts)}")
        if not acts:
            _add_actuator(spec, model, robot.vehicle, role, jname)
            kinds[role.key] = "added " + ("position" if role.kind in ("steer", "tiller") else "velocity")
            continue
        kind = _actuation(acts[0])
        if kind not in allowed:
            what = ("a velocity servo or a motor (torque); position actuators on wheels are refused (a wheel turns "
                    "without bound)") if role.kind == "drive" else "a position servo"
            raise fail(f"role {role.key}: actuator {acts[0].name or jname!r} must be {what}")
        kinds[role.key] = kind
    drive = {k for r, k in kinds.items() if _kind_of(robot.vehicle, r) == "drive"}
    if len({k.replace("added ", "") for k in drive}) != 1:
        keys = ", ".join(r.key for r in ROLE_TABLE[robot.vehicle] if r.kind == "drive")
        raise fail(f"roles {keys}: both wheel actuators must be of one kind (velocity or motor)")
    return kinds


def _kind_of(vehicle: str, key: str) -> str:
    return next(r.kind for r in ROLE_TABLE[vehicle] if r.key == key)


def _add_actuator(spec: mujoco.MjSpec, model: mujoco.MjModel, vehicle: str, role: Role, joint: str) -> None:
    """The shipped model's actuator of ``role`` (its class values: gains, ranges), on ``joint``; a
    position servo's ctrlrange within the joint's range (``model``: the robot compiled alone)."""
    shipped = load_spec(vehicle).actuator(role.target)
    act = spec.add_actuator(name=role.target, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=joint)
    for field in ("dyntype", "gaintype", "biastype", "dynprm", "gainprm", "biasprm", "gear", "ctrlrange",
                  "forcerange", "ctrllimited", "forcelimited"):
        setattr(act, field, getattr(shipped, field))
    if role.kind in ("steer", "tiller") and model.jnt_limited[model.joint(joint).id]:
        low, high = spec.joint(joint).range            # as oriented (positive = turned left)
        act.ctrlrange = [max(float(act.ctrlrange[0]), float(low)), min(float(act.ctrlrange[1]), float(high))]


def _check_unbound(spec: mujoco.MjSpec, chassis: Any, fail: Any) -> None:
    """One free body: the chassis (other joints are the robot's own, passive or held: :func:`_hold_others`)."""
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_FREE and joint.parent != chassis:
            raise fail(f"joint {joint.name!r}: a second free body (only the chassis may be free)")


def _hold_others(spec: mujoco.MjSpec, model: mujoco.MjModel, bound: dict[str, Any],
                 fail: Any) -> tuple[tuple[str, str], ...]:
    """The robot's actuators on joints in no role, held at their rest command as the passive forces
    they then exert (exact while the force stays inside the actuator's limits): a motor at ctrl 0 exerts
    none (removed); a velocity servo at ctrl 0 is the joint damping kv; a position servo at its joint's
    rest position (qpos0) is a joint spring kp at that position with damping kv. Returns (actuator,
    how it is held) pairs; other kinds and transmissions are refused."""
    joints = {j.name for k, j in bound.items() if k != "chassis"}
    held, gone = [], []
    for i, act in enumerate(spec.actuators):
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in joints:
            continue
        label = act.name or f"#{i}"
        joint = spec.joint(act.target) if act.trntype == mujoco.mjtTrn.mjTRN_JOINT else None
        kind = _actuation(act)
        if joint is None or joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) or not kind:
            raise fail(f"actuator {label!r} drives no bound role and is not a motor, velocity or position servo on a "
                       f"hinge or slide joint (the other actuators the testbed holds at rest: docs/robots.md)")
        low, high = model.actuator_ctrlrange[i] if model.actuator_ctrllimited[i] else (-math.inf, math.inf)
        if kind != "position" and not low <= 0.0 <= high:
            raise fail(f"actuator {label!r} drives no bound role; its rest command 0 is outside its ctrlrange")
        kv = {"torque": 0.0, "velocity": float(model.actuator_gainprm[i, 0]),
              "position": -float(model.actuator_biasprm[i, 2])}[kind]
        how = "ctrl 0"
        if kind == "position":
            kp = float(model.actuator_gainprm[i, 0])
            rest = float(model.qpos0[model.jnt_qposadr[model.joint(joint.name).id]])
            k0 = float(joint.stiffness[0])
            joint.springref = (k0 * float(joint.springref) + kp * rest) / (k0 + kp)
            joint.stiffness[0] = k0 + kp
            how = f"position {rest:g}"
        joint.damping[0] = float(joint.damping[0]) + kv
        held.append((label, how))
        gone.append(act)
    for act in gone:
        spec.delete(act)
    return tuple(held)


def _caster_and_hull(spec: mujoco.MjSpec, robot: Robot, chassis: Any, fail: Any, name: str) -> tuple[Any, list[Any]]:
    caster = None
    caster_name = robot.role("caster")
    if caster_name is not None:
        caster = spec.geom(caster_name)
        if caster is None:
            raise fail(f"role caster: no geom {caster_name!r} in {name}")
        if caster.parent != chassis or not _collides(caster):
            raise fail(f"role caster: geom {caster_name!r} must be a collision geom of the chassis {chassis.name!r}")
    hull = [g for g in chassis.geoms if _collides(g) and (caster_name is None or g.name != caster_name)]
    if not hull:
        raise fail(f"role chassis: body {chassis.name!r} has no collision geom (the hull the testbed watches)")
    return caster, hull


def _rename_roles(spec: mujoco.MjSpec, robot: Robot, bound: dict[str, Any]) -> None:
    """Every bound joint, its body, tyre and actuator under the testbed's names (the hitch's body:
    ``trailer``, its largest collision geom the trailer hull ``trailer``)."""
    for role in ROLE_TABLE[robot.vehicle]:
        if role.kind in ("chassis", "caster"):
            continue
        joint = bound[role.key]
        old = joint.name
        body = joint.parent
        if role.kind in ("drive", "wheel"):
            _name_geom(spec, next(g for g in body.geoms if _collides(g)), role.target)
        if role.kind == "hitch":
            hull = [g for g in body.geoms if _collides(g)]
            if not hull:
                raise binding_error(robot.binding, f"role hitch: the trailer body {body.name!r} has no collision "
                                                   f"geom (the hull the testbed watches)")
            _name_geom(spec, max(hull, key=_volume), "trailer")
        acts = [a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.target == old]
        _rename(spec, mujoco.mjtObj.mjOBJ_JOINT, old, role.target)
        if role.kind != "pitch":
            _rename(spec, mujoco.mjtObj.mjOBJ_BODY, body.name, "trailer" if role.kind == "hitch" else role.target)
        for act in acts:
            if act.name:
                _rename(spec, mujoco.mjtObj.mjOBJ_ACTUATOR, act.name, role.target)
            else:
                act.name = role.target


def _servo_settings(spec: mujoco.MjSpec, robot: Robot, kinds: dict[str, str], fail: Any) -> None:
    """The numeric :data:`TORQUE_NUMERIC` of torque wheels; ``[servo]`` refused on velocity servos."""
    if "torque" in kinds.values():
        servo = dict(robot.servo)
        spec.add_numeric(name=TORQUE_NUMERIC, data=[servo.get("wheel_kp", -1.0), servo.get("wheel_ki", -1.0),
                                                    servo.get("wheel_time_constant", DEFAULT_TIME_CONSTANT),
                                                    servo.get("max_wheel_speed", DEFAULT_MAX_WHEEL_SPEED)])
    elif robot.servo:
        raise fail(f"[servo] {robot.servo[0][0]} is a setting of torque-driven wheels; these have velocity servos")


def _attach_floor(spec: mujoco.MjSpec) -> None:
    """The testbed's options and floor."""
    options = mujoco.MjSpec.from_file(str(MODELS_DIR / "common" / "options.xml"))
    for field in ("timestep", "integrator", "cone", "impratio"):
        setattr(spec.option, field, getattr(options.option, field))
    floor = mujoco.MjSpec.from_file(str(MODELS_DIR / "common" / "floor.xml"))
    spec.attach(floor, prefix="floor/", frame=spec.worldbody.add_frame())
    spec.geom("floor/floor").name = "floor"


def _name_geom(spec: mujoco.MjSpec, geom: Any, new: str) -> None:
    if geom.name:
        _rename(spec, mujoco.mjtObj.mjOBJ_GEOM, geom.name, new)
    else:
        geom.name = new


def _actuation(act: Any) -> str:
    """``velocity`` (a velocity servo), ``torque`` (a motor), ``position`` (a position servo) or ''
    (another kind)."""
    if act.dyntype != mujoco.mjtDyn.mjDYN_NONE or act.gaintype != mujoco.mjtGain.mjGAIN_FIXED:
        return ""
    if act.biastype == mujoco.mjtBias.mjBIAS_NONE:
        return "torque"
    bias = np.asarray(act.biasprm, dtype=float)
    if act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and bias[0] == 0 and bias[1] == 0 and bias[2] == -act.gainprm[0]:
        return "velocity"
    if act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and bias[0] == 0 and bias[1] == -act.gainprm[0]:
        return "position"      # kp (ctrl - q) - kv qdot (biasprm[2] = -kv, or the dampratio if > 0)
    return ""


def _volume(geom: Any) -> float:
    return float(np.prod(np.maximum(np.asarray(geom.size, dtype=float), 1e-9)))


def _rotate(quat: Any, vec: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    q = np.asarray(quat, dtype=float)
    mujoco.mju_rotVecQuat(out, vec, q / np.linalg.norm(q))
    return out


def compile_robot(spec: mujoco.MjSpec, robot: Robot, where: str = "on the testbed's floor") -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise MjcfError(f"MJCF file {robot.mjcf} of robot binding {robot.binding} does not compile {where}: "
                        f"{str(exc).splitlines()[0]}") from None


