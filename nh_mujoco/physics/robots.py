"""The user's own robot: a TOML binding of an MJCF robot to one of the kinematic models (docs/robots.md).

    robot = load_robot("examples/robots/diffbot/diffbot.toml")   # parsed, composed, compiled, checked
    spec = robot_spec(robot)       # the robot on the testbed's floor, its roles renamed to the testbed's names

The binding names the kinematic model, the robot file (no floor; relative to the TOML file) and the
*roles*: which body is the chassis and which hinges are the driven wheels. :func:`robot_spec` parses
the robot file, renames the bound elements to the names the physics layer reads
(:data:`nh_mujoco.physics.models.LAYOUTS`: body and free joint ``chassis``, wheel joints, bodies,
collision geoms and actuators ``wheel_left`` / ``wheel_right``, the support ``caster``, the largest
other collision geom of the chassis ``chassis``; every reference to a renamed element follows), adds
the free joint if the chassis has none, the site ``ref`` at the driven wheels' axle midpoint, and
attaches the testbed's floor (``models/common/floor.xml``) with the testbed's physics options
(``models/common/options.xml``): the robot runs exactly where the shipped vehicles run.

Checked when the binding is loaded (:class:`~nh_mujoco.errors.BadParameterError`, one line naming the
role and the name): a missing file, body, joint or geom; a joint of the wrong type or whose axis is
not the chassis y axis; a wheel geom that is not a sphere or an ``r w r`` ellipsoid; a left wheel on
the right; actuators or joints the binding does not account for; a robot that does not rest on the
floor (wheels at different heights, the caster off the floor or into it, another collision geom on
the floor, the centre of mass outside the support triangle, no caster). Measured from the compiled
model: the track (between the wheel bodies) and the wheel radius (the wheel geoms); a ``[geometry]``
value that differs by more than :data:`GEOMETRY_TOLERANCE` warns (:class:`RobotGeometryWarning`), and
the measured values are the ones used.

Wheel actuators: velocity servos (``<velocity>``) are driven as the shipped vehicles' are; torque
actuators (``<motor>``) get the wheel-speed PI loops of :mod:`nh_mujoco.servo.torque`, their gains
from ``[servo]`` or derived from the wheel's effective inertia; the binding's servo settings travel in
the compiled model as the numeric :data:`TORQUE_NUMERIC`, so that every reader of the model
(``servo_plant``, the runner) sees them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.physics.models import MODELS_DIR, MjcfError, layout
from nh_mujoco.servo import Servo
from nh_mujoco.servo.torque import DEFAULT_TIME_CONSTANT, TorqueWheelPlant, TorqueWheels, default_gains

GEOMETRY_TOLERANCE = 0.02
"""Relative difference between a ``[geometry]`` value and the model's measured one that warns."""
REST_TOLERANCE = 1e-3
"""[m] How far the supports (wheels, caster) may be from the floor, and how close another collision
geom may come to it, at rest."""
TORQUE_NUMERIC = "nh_mujoco_torque_wheels"
"""Numeric of a composed robot model with torque wheels: (kp, ki, wheel_time_constant,
max_wheel_speed), kp / ki < 0 meaning derived from the inertia."""
DEFAULT_MAX_WHEEL_SPEED = 30.0
"""Default ``max_wheel_speed`` [rad/s] of torque-driven wheels (their speed commands' range)."""
SUPPORTED = ("unicycle",)
ROLES = {"unicycle": ("chassis", "left_wheel", "right_wheel", "caster")}
OPTIONAL_ROLES = ("caster",)
GEOMETRY_KEYS = ("wheel_radius", "track")
SERVO_KEYS = ("wheel_kp", "wheel_ki", "wheel_time_constant", "max_wheel_speed")
_TOP_KEYS = ("vehicle", "mjcf", "roles", "geometry", "servo")


class RobotGeometryWarning(UserWarning):
    """A binding's ``[geometry]`` value differs from the one measured in its model."""


@dataclasses.dataclass(frozen=True)
class Robot:
    """A loaded, checked binding (:func:`load_robot`). Paths are absolute strings.

    Attributes:
      binding: the TOML file; binding_sha256: its bytes' SHA-256.
      vehicle: the kinematic model it binds to.
      mjcf: the robot file; mjcf_sha256: its bytes' SHA-256.
      roles: (role, name in the robot file) pairs.
      geometry: (key, value) pairs of ``[geometry]``; servo: of ``[servo]``.
      model_sha256: SHA-256 of the composed, compiled model (MJB bytes): what a run-id holds.
      measured: (key, value) pairs measured from the compiled model (track, wheel_radius).
      actuation: ``velocity`` or ``torque`` (the wheel actuators' kind).
    """

    binding: str
    binding_sha256: str
    vehicle: str
    mjcf: str
    mjcf_sha256: str
    roles: tuple[tuple[str, str], ...]
    geometry: tuple[tuple[str, float], ...]
    servo: tuple[tuple[str, float], ...]
    model_sha256: str = ""
    measured: tuple[tuple[str, float], ...] = ()
    actuation: str = ""

    def role(self, name: str) -> str | None:
        return dict(self.roles).get(name)

    def pinned(self) -> str:
        """``/abs/robot.toml#model_sha256=<hex>``: how run configs and run.json name the binding."""
        return f"{self.binding}#model_sha256={self.model_sha256}"

    def record(self) -> dict[str, Any]:
        """What run.json records of the binding."""
        return {"binding": self.binding, "binding_sha256": self.binding_sha256, "vehicle": self.vehicle,
                "mjcf": Path(self.mjcf).name, "mjcf_sha256": self.mjcf_sha256, "roles": dict(self.roles),
                "geometry": dict(self.geometry), "servo": dict(self.servo), "measured": dict(self.measured),
                "actuation": self.actuation, "model_sha256": self.model_sha256}


def _fail(binding: Path | str, what: str) -> errors.BadParameterError:
    return errors.BadParameterError(f"robot binding {binding}: {what}")


def load_robot(path: str | Path, base_dir: str | Path | None = None) -> Robot:
    """Parse and check the binding ``path`` (a pinned ``path#model_sha256=...`` is refused if the
    model changed since), compose and compile its model, measure it (warning on disagreement)."""
    text = str(path)
    text, _, pinned = text.partition("#model_sha256=")
    file = Path(text).expanduser()
    if not file.is_absolute():
        file = Path(base_dir or Path.cwd()) / file
    file = file.resolve()
    if not file.is_file():
        raise _fail(file, "file not found")
    raw = file.read_bytes()
    try:
        table = tomllib.loads(raw.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise _fail(file, f"not valid TOML: {exc}") from None
    for key in table:
        if key not in _TOP_KEYS:
            raise _fail(file, str(errors.unknown_name("key", key, _TOP_KEYS)))
    vehicle = table.get("vehicle")
    if vehicle not in SUPPORTED:
        raise _fail(file, f"vehicle {vehicle!r}: bindings support {', '.join(SUPPORTED)} so far"
                    if vehicle in ("car", "car_trailer", "firetruck") else
                    f"vehicle must be one of {', '.join(SUPPORTED)}, got {vehicle!r}")
    if not isinstance(table.get("mjcf"), str):
        raise _fail(file, "mjcf must be the robot's MJCF file (a path relative to the binding)")
    mjcf = (file.parent / table["mjcf"]).resolve()
    if not mjcf.is_file():
        raise _fail(file, f"mjcf file {mjcf} not found")
    roles = table.get("roles")
    if not isinstance(roles, dict):
        raise _fail(file, "needs a [roles] table (chassis, left_wheel, right_wheel, optional caster)")
    allowed = ROLES[vehicle]
    for role, name in roles.items():
        if role not in allowed:
            raise _fail(file, str(errors.unknown_name(f"role of a {vehicle} binding", role, allowed)))
        if not isinstance(name, str) or not name:
            raise _fail(file, f"role {role} must name an element of {mjcf.name}, got {name!r}")
    for role in allowed:
        if role not in roles and role not in OPTIONAL_ROLES:
            raise _fail(file, f"role {role} is missing from [roles]")
    numbers: dict[str, tuple[tuple[str, float], ...]] = {}
    for part, keys in (("geometry", GEOMETRY_KEYS), ("servo", SERVO_KEYS)):
        given = table.get(part, {})
        if not isinstance(given, dict):
            raise _fail(file, f"[{part}] must be a table")
        for key, val in given.items():
            if key not in keys:
                raise _fail(file, str(errors.unknown_name(f"key of [{part}]", key, keys)))
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not (math.isfinite(val) and val > 0):
                raise _fail(file, f"[{part}] {key} must be a finite number > 0, got {val!r}")
        numbers[part] = tuple((k, float(given[k])) for k in keys if k in given)
    robot = Robot(str(file), hashlib.sha256(raw).hexdigest(), vehicle, str(mjcf),
                  hashlib.sha256(mjcf.read_bytes()).hexdigest(), tuple((r, roles[r]) for r in allowed if r in roles),
                  numbers["geometry"], numbers["servo"])
    spec, actuation = _compose(robot)
    model = _compile(spec, robot)
    _check_rest(model, robot)
    measured = _measure(model, robot)
    robot = dataclasses.replace(robot, model_sha256=model_hash(model), measured=measured, actuation=actuation)
    if pinned and pinned != robot.model_sha256:
        raise _fail(file, f"the robot changed since it was pinned (model sha256 {pinned[:12]}..., now "
                          f"{robot.model_sha256[:12]}...)")
    return robot


def robot_spec(robot: Robot, friction: float | None = None) -> mujoco.MjSpec:
    """The robot on the testbed's floor, its roles under the testbed's names (module docstring);
    ``friction``: the floor's mu (None: the floor file's)."""
    spec, _ = _compose(robot)
    if friction is not None:
        spec.geom("floor").friction[0] = friction
    return spec


def model_hash(model: mujoco.MjModel) -> str:
    """SHA-256 of the compiled model's MJB bytes."""
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()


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
    try:
        return mujoco.MjSpec.from_file(robot.mjcf)
    except ValueError as exc:
        raise MjcfError(f"MJCF file {robot.mjcf} of robot binding {robot.binding} could not be read: "
                        f"{str(exc).splitlines()[0]}") from None


def _compose(robot: Robot) -> tuple[mujoco.MjSpec, str]:
    """(the composed spec, the wheels' actuation kind); every check that needs only the spec."""
    spec = _parse(robot)
    alone = _compile(spec, robot, "alone")   # orientations resolved (euler, axisangle, ...) by the compiler
    name = Path(robot.mjcf).name
    lay = layout(robot.vehicle)
    fail = lambda what: _fail(robot.binding, what)  # noqa: E731

    chassis_name = robot.role("chassis") or ""
    chassis = spec.body(chassis_name)
    if chassis is None:
        raise fail(f"role chassis: no body {chassis_name!r} in {name}")
    if chassis.parent != spec.worldbody:
        raise fail(f"role chassis: body {chassis_name!r} must be a child of the worldbody (the robot's root)")
    body_joints = list(chassis.joints)
    if len(body_joints) > 1 or (body_joints and body_joints[0].type != mujoco.mjtJoint.mjJNT_FREE):
        raise fail(f"role chassis: body {chassis_name!r} may have a free joint only, has "
                   f"{', '.join(repr(j.name) for j in body_joints)}")

    wheels: dict[str, Any] = {}
    for role, target in zip(("left_wheel", "right_wheel"), lay.drive, strict=True):
        jname = robot.role(role) or ""
        joint = spec.joint(jname)
        if joint is None:
            raise fail(f"role {role}: no joint {jname!r} in {name}")
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            kind = str(joint.type).rsplit("_", 1)[-1].lower()
            raise fail(f"role {role}: joint {jname!r} is a {kind} joint, not a hinge")
        body = joint.parent
        if body.parent != chassis:
            raise fail(f"role {role}: joint {jname!r} must be in a child body of the chassis {chassis_name!r}")
        if len(list(body.joints)) != 1:
            raise fail(f"role {role}: body {body.name!r} of joint {jname!r} must have that one joint")
        compiled = alone.body(body.name)
        axis = _rotate(compiled.quat, np.asarray(alone.joint(jname).axis, dtype=float))
        axis /= np.linalg.norm(axis)
        if abs(abs(axis[1]) - 1.0) > 1e-6:
            raise fail(f"role {role}: joint {jname!r} must spin about the chassis y axis, its axis is "
                       f"{np.round(axis, 6).tolist()} in the chassis frame")
        geoms = [g for g in body.geoms if _collides(g)]
        if len(geoms) != 1:
            raise fail(f"role {role}: body {body.name!r} of joint {jname!r} must have one collision geom (the tyre), "
                       f"has {len(geoms)}")
        geom = geoms[0]
        if geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
            geom.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID        # the same shape, as the testbed's tyres
            geom.size = [geom.size[0]] * 3
        elif not (geom.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID and abs(geom.size[0] - geom.size[2]) < 1e-12):
            raise fail(f"role {role}: tyre geom {geom.name!r} must be a sphere or an ellipsoid 'r w r' "
                       f"(one smooth contact point, exact rolling radius: docs/robots.md)")
        collides = (alone.geom_contype != 0) | (alone.geom_conaffinity != 0)
        tyre = alone.geom(int(np.flatnonzero((alone.geom_bodyid == compiled.id) & collides)[0]))
        if not np.allclose(tyre.pos, 0.0) or not np.allclose(_rotate(tyre.quat, np.array([0.0, 1.0, 0.0])),
                                                             [0.0, 1.0, 0.0]):
            raise fail(f"role {role}: tyre geom {geom.name!r} must be centred on the wheel body, axes aligned")
        if axis[1] < 0:                       # positive = rolling forward, as the testbed's wheels
            joint.axis = 0.0 - np.asarray(joint.axis, dtype=float)   # 0 - x: no -0.0 (the same model bytes)
        acts = [a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT and a.target == jname]
        if len(acts) != 1:
            raise fail(f"role {role}: joint {jname!r} needs one actuator (velocity or motor), has {len(acts)}")
        wheels[role] = (joint, body, geom, acts[0], target)
    centre = {role: np.array(alone.body(w[1].name).pos, dtype=float) for role, w in wheels.items()}
    left_y, right_y = centre["left_wheel"][1], centre["right_wheel"][1]
    if not left_y > right_y:
        raise fail(f"role left_wheel: joint {robot.role('left_wheel')!r} is on the right of "
                   f"{robot.role('right_wheel')!r} (the chassis y axis points left)")
    for role, (*_, act, _) in wheels.items():
        if _actuation(act) == "":
            raise fail(f"role {role}: actuator {act.name or act.target!r} must be a velocity servo or a motor "
                       f"(torque); position actuators are not supported yet")
    kinds = {_actuation(a) for *_, a, _ in wheels.values()}
    if len(kinds) != 1:
        raise fail("roles left_wheel, right_wheel: both wheel actuators must be of one kind (velocity or motor)")
    actuation = kinds.pop()
    bound = {a.target for *_, a, _ in wheels.values()}
    for act in spec.actuators:
        if not (act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in bound):
            raise fail(f"actuator {act.name or act.target!r} drives no bound role (other actuators: not supported yet)")
    wheel_joints = {j.name for j, *_ in wheels.values()}
    for joint in spec.joints:
        if joint.name not in wheel_joints and joint.type != mujoco.mjtJoint.mjJNT_FREE:
            raise fail(f"joint {joint.name!r} is in no role (a {robot.vehicle} binding has chassis and wheel "
                       f"joints only)")
        if joint.type == mujoco.mjtJoint.mjJNT_FREE and joint.parent != chassis:
            raise fail(f"joint {joint.name!r}: a second free body (only the chassis may be free)")

    caster = None
    caster_name = robot.role("caster")
    if caster_name is not None:
        caster = spec.geom(caster_name)
        if caster is None:
            raise fail(f"role caster: no geom {caster_name!r} in {name}")
        if caster.parent != chassis or not _collides(caster):
            raise fail(f"role caster: geom {caster_name!r} must be a collision geom of the chassis {chassis_name!r}")
    hull = [g for g in chassis.geoms if _collides(g) and (caster_name is None or g.name != caster_name)]
    if not hull:
        raise fail(f"role chassis: body {chassis_name!r} has no collision geom (the hull the testbed watches)")

    # renames, references following
    for joint, body, geom, act, target in wheels.values():
        old_joint = joint.name
        _rename(spec, mujoco.mjtObj.mjOBJ_JOINT, old_joint, target)
        _rename(spec, mujoco.mjtObj.mjOBJ_BODY, body.name, target)
        _name_geom(spec, geom, target)
        if act.name:
            _rename(spec, mujoco.mjtObj.mjOBJ_ACTUATOR, act.name, target)
        else:
            act.name = target
    if caster is not None:
        _name_geom(spec, caster, "caster")
    _name_geom(spec, max(hull, key=_volume), "chassis")
    if body_joints:
        body_joints[0].name = "chassis"
    else:
        free = chassis.add_freejoint()
        free.name = "chassis"
    _rename(spec, mujoco.mjtObj.mjOBJ_BODY, chassis_name, "chassis")
    axle = 0.5 * (centre["left_wheel"] + centre["right_wheel"])
    chassis.add_site(name="ref", pos=axle.tolist(), size=[0.02, 0.0, 0.0])
    if actuation == "torque":
        servo = dict(robot.servo)
        spec.add_numeric(name=TORQUE_NUMERIC, data=[servo.get("wheel_kp", -1.0), servo.get("wheel_ki", -1.0),
                                                    servo.get("wheel_time_constant", DEFAULT_TIME_CONSTANT),
                                                    servo.get("max_wheel_speed", DEFAULT_MAX_WHEEL_SPEED)])
    elif robot.servo:
        raise fail(f"[servo] {robot.servo[0][0]} is a setting of torque-driven wheels; these have velocity servos")

    # the testbed's options and floor
    options = mujoco.MjSpec.from_file(str(MODELS_DIR / "common" / "options.xml"))
    for field in ("timestep", "integrator", "cone", "impratio"):
        setattr(spec.option, field, getattr(options.option, field))
    floor = mujoco.MjSpec.from_file(str(MODELS_DIR / "common" / "floor.xml"))
    spec.attach(floor, prefix="floor/", frame=spec.worldbody.add_frame())
    spec.geom("floor/floor").name = "floor"
    return spec, actuation


def _name_geom(spec: mujoco.MjSpec, geom: Any, new: str) -> None:
    if geom.name:
        _rename(spec, mujoco.mjtObj.mjOBJ_GEOM, geom.name, new)
    else:
        geom.name = new


def _actuation(act: Any) -> str:
    """``velocity`` (a velocity servo), ``torque`` (a motor) or '' (another kind)."""
    if act.dyntype != mujoco.mjtDyn.mjDYN_NONE or act.gaintype != mujoco.mjtGain.mjGAIN_FIXED:
        return ""
    if act.biastype == mujoco.mjtBias.mjBIAS_NONE:
        return "torque"
    bias = np.asarray(act.biasprm, dtype=float)
    if act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and bias[0] == 0 and bias[1] == 0 and bias[2] == -act.gainprm[0]:
        return "velocity"
    return ""


def _volume(geom: Any) -> float:
    return float(np.prod(np.maximum(np.asarray(geom.size, dtype=float), 1e-9)))


def _rotate(quat: Any, vec: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    q = np.asarray(quat, dtype=float)
    mujoco.mju_rotVecQuat(out, vec, q / np.linalg.norm(q))
    return out


def _compile(spec: mujoco.MjSpec, robot: Robot, where: str = "on the testbed's floor") -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise MjcfError(f"MJCF file {robot.mjcf} of robot binding {robot.binding} does not compile {where}: "
                        f"{str(exc).splitlines()[0]}") from None


# --- checking and measuring -----------------------------------------------------------------------


def _level(model: mujoco.MjModel) -> mujoco.MjData:
    """The model at qpos0 with the chassis at the origin, level (its frame = the world's)."""
    data = mujoco.MjData(model)
    free = model.joint("chassis")
    adr = int(free.qposadr[0])
    data.qpos[adr:adr + 7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def _lowest(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """World z of the lowest point of geom ``g``."""
    rz = data.geom_xmat[g].reshape(3, 3)[2]
    z = float(data.geom_xpos[g][2])
    size = model.geom_size[g]
    kind = int(model.geom_type[g])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return z - float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return z - float(np.sqrt(np.sum((rz * size) ** 2)))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return z - abs(float(rz[2])) * float(size[1]) - float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return z - abs(float(rz[2])) * float(size[1]) - float(size[0]) * math.sqrt(max(0.0, 1 - float(rz[2]) ** 2))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return z - float(np.sum(np.abs(rz) * size))
    aabb = model.geom_aabb[g]                       # meshes and the rest: their bounding box
    return z + float(rz @ aabb[:3]) - float(np.sum(np.abs(rz) * aabb[3:]))


def _check_rest(model: mujoco.MjModel, robot: Robot) -> None:
    """Refuse a robot that does not rest on the floor on its wheels (and caster), level (module docstring)."""
    data = _level(model)
    lay = layout(robot.vehicle)
    fail = lambda what: _fail(robot.binding, f"the robot does not rest on the floor: {what}")  # noqa: E731
    bottoms = {w: _lowest(model, data, model.geom(w).id) for w in lay.drive}
    roles = dict(zip(lay.drive, ("left_wheel", "right_wheel"), strict=True))
    ground = min(bottoms.values())
    for w, z in bottoms.items():
        if z - ground > REST_TOLERANCE:
            raise fail(f"role {roles[w]}: wheel {robot.role(roles[w])!r} is {1e3 * (z - ground):.3g} mm above the "
                       f"other wheel's contact point")
    floor = model.geom("floor").id
    supports = set(lay.drive) | {"caster"}
    for g in range(model.ngeom):
        name = model.geom(g).name
        if g == floor or name in supports or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        if _lowest(model, data, g) - ground < REST_TOLERANCE:
            raise fail(f"collision geom {name or g!r} reaches the floor when the wheels touch it "
                       f"({1e3 * (_lowest(model, data, g) - ground):.3g} mm above it; a support geom is role caster)")
    if robot.role("caster") is None:
        raise fail("two wheels and no role caster: it would tip over (name its support geom as caster)")
    c = model.geom("caster").id
    gap = _lowest(model, data, c) - ground
    if abs(gap) > REST_TOLERANCE:
        where = "above the floor" if gap > 0 else "into the floor"
        raise fail(f"role caster: geom {robot.role('caster')!r} is {1e3 * abs(gap):.3g} mm {where} when the "
                   f"wheels touch it")
    points = np.array([data.geom_xpos[model.geom(w).id][:2] for w in lay.drive] + [data.geom_xpos[c][:2]])
    com = data.subtree_com[model.body("chassis").id][:2]
    if not _inside(com, points):
        raise fail(f"its centre of mass {np.round(com, 4).tolist()} (chassis frame) is outside the triangle of "
                   f"the wheels' and the caster's contact points")


def _inside(p: np.ndarray, tri: np.ndarray) -> bool:
    signs = []
    for i in range(3):
        a, b = tri[i], tri[(i + 1) % 3]
        signs.append(float((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])))
    return all(s > 0 for s in signs) or all(s < 0 for s in signs)


def _measure(model: mujoco.MjModel, robot: Robot) -> tuple[tuple[str, float], ...]:
    """(track, wheel_radius) measured from the compiled model; warns where ``[geometry]`` disagrees."""
    lay = layout(robot.vehicle)
    data = _level(model)
    radii = [float(model.geom(w).size[0]) for w in lay.drive]
    if abs(radii[0] - radii[1]) > 1e-9:
        raise _fail(robot.binding, f"roles left_wheel/right_wheel: the tyres have different radii {radii}")
    measured = {"wheel_radius": radii[0],
                "track": float(np.linalg.norm(data.body(lay.drive[0]).xpos - data.body(lay.drive[1]).xpos))}
    for key, value in robot.geometry:
        if abs(value - measured[key]) > GEOMETRY_TOLERANCE * measured[key]:
            warnings.warn(f"robot binding {robot.binding}: [geometry] {key} = {value:g} m differs from the model's "
                          f"{measured[key]:.6g} m by {100 * abs(value / measured[key] - 1):.3g} % (more than "
                          f"{100 * GEOMETRY_TOLERANCE:g} %); the testbed uses the model's", RobotGeometryWarning,
                          stacklevel=3)
    return tuple((k, measured[k]) for k in ("track", "wheel_radius"))


# --- hooks of the servo plant and the runner --------------------------------------------------------


def torque_settings(model: mujoco.MjModel) -> np.ndarray | None:
    """(kp, ki, wheel_time_constant, max_wheel_speed) of a robot model with torque wheels, else None."""
    for i in range(model.nnumeric):
        if model.numeric(i).name == TORQUE_NUMERIC:
            return np.array(model.numeric(i).data, dtype=float)
    return None


def torque_wheel_speed_limit(model: mujoco.MjModel) -> float | None:
    """The wheel-speed range [rad/s] the servo layer commands torque wheels within (None: no torque wheels)."""
    settings = torque_settings(model)
    return None if settings is None else float(settings[3])


def wheel_inertia(model: mujoco.MjModel, joint: str, n_drive: int, wheel_radius: float) -> float:
    """Effective spin inertia of a driven wheel [kg m^2]: its joint-space inertia (spin inertia +
    armature) plus the vehicle mass share ``M / n_drive * r^2`` (as the velocity servos' lag)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = int(model.joint(joint).dofadr[0])
    return float(full[dof, dof] + mujoco.mj_getTotalmass(model) / n_drive * wheel_radius ** 2)


def torque_plant(model: mujoco.MjModel, drive: tuple[str, ...], wheel_radius: float) -> TorqueWheelPlant | None:
    """The :class:`~nh_mujoco.servo.torque.TorqueWheelPlant` of a robot model with torque wheels, else None."""
    settings = torque_settings(model)
    if settings is None:
        return None
    kp_set, ki_set, tau = float(settings[0]), float(settings[1]), float(settings[2])
    cols, inertia, gear, low, high, kp, ki = [], [], [], [], [], [], []
    for name in drive:
        i = int(model.actuator(name).id)
        g = float(model.actuator_gear[i, 0])
        lo, hi = -math.inf, math.inf
        if model.actuator_ctrllimited[i]:
            a, b = sorted(g * model.actuator_ctrlrange[i])
            lo, hi = max(lo, a), min(hi, b)
        if model.actuator_forcelimited[i]:
            lo, hi = max(lo, float(model.actuator_forcerange[i, 0])), min(hi, float(model.actuator_forcerange[i, 1]))
        j = wheel_inertia(model, name, len(drive), wheel_radius)
        dkp, dki = default_gains(j, tau)
        cols.append(i)
        inertia.append(j)
        gear.append(g)
        low.append(float(lo))
        high.append(float(hi))
        kp.append(kp_set if kp_set > 0 else dkp)
        ki.append(ki_set if ki_set > 0 else dki)
    return TorqueWheelPlant(tuple(cols), tuple(inertia), tuple(gear), tuple(low), tuple(high), tuple(kp), tuple(ki))


def wrap_servo(servo: Servo, model: mujoco.MjModel) -> Servo:
    """``servo`` with the PI loops of :mod:`nh_mujoco.servo.torque` on torque wheels; unchanged otherwise
    (a :class:`~nh_mujoco.servo.torque.TorqueWheels` has the interface of a Servo: typed as one)."""
    plant = torque_plant(model, servo.plant.drive, servo.plant.wheel_radius)
    return servo if plant is None else cast(Servo, TorqueWheels(servo, plant))
