"""The user's own robot: a TOML binding of an MJCF robot to one of the kinematic models (docs/robots.md).

    robot = load_robot("examples/robots/kart/kart.toml")   # parsed, composed, compiled, checked
    spec = robot_spec(robot)       # the robot on the testbed's floor, its roles renamed to the testbed's names

The binding names the kinematic model (``unicycle``, ``car``, ``car_trailer``, ``firetruck``), the robot
file (no floor; relative to the TOML file) and the *roles* (:data:`ROLE_TABLE`): the chassis body, the
driven and passive wheel hinges, the steering hinges, the hitch and its pitch hinge, the tiller, the
unicycle's caster. :func:`robot_spec` parses the robot file, renames the bound elements to the names
the physics layer reads (:data:`nh_mujoco.physics.models.LAYOUTS`: each joint, its body, tyre geom and
actuator; the hitch's body ``trailer``; the caster ``caster``; the largest other collision geom of
the chassis ``chassis`` and of the trailer ``trailer``; every reference to a renamed element
follows), adds the free joint if the chassis has none, the sites ``ref`` (the driven wheels' axle
midpoint), ``front_axle``, ``hitch`` and ``trailer_axle``, the custom text
:data:`~nh_mujoco.physics.models.VEHICLE_TEXT`, and attaches the testbed's floor
(``models/common/floor.xml``) with the testbed's physics options (``models/common/options.xml``): the
robot runs exactly where the shipped vehicles run.

Checked when the binding is loaded (:class:`~nh_mujoco.errors.BadParameterError`, one line naming the
role and the name): a missing file, body, joint or geom; a joint of the wrong type, in the wrong body,
or whose axis is not the chassis y axis (wheels, hitch pitch) or z axis (steering, tiller, hitch); a
wheel geom that is not a sphere or an ``r w r`` ellipsoid; a left element on the right; a kingpin off
its wheel's centre; a hitch off the rear-axle midpoint or a trailer axle not behind it; actuators a
role cannot take; a robot that does not rest on the floor (wheels at different heights, the caster off
the floor or into it, another collision geom on the floor, the centre of mass outside the support
polygon, no caster). Measured from the compiled model (:func:`~nh_mujoco.physics.models.geometry`):
wheel radius, tracks, wheelbase, trailer length, hitch offset; a ``[geometry]`` value that differs by
more than :data:`GEOMETRY_TOLERANCE` warns (:class:`RobotGeometryWarning`), and the measured values are
the ones used (:meth:`Robot.lengths`: the law's lengths).

Actuators: velocity servos (``<velocity>``) on driven wheels and position servos on steering hinges
and the tiller are driven as the shipped vehicles' are; torque actuators (``<motor>``) on driven
wheels get the wheel-speed PI loops of :mod:`nh_mujoco.servo.torque`, their gains from ``[servo]`` or
derived from the wheel's effective inertia (the binding's servo settings travel in the compiled model
as the numeric :data:`TORQUE_NUMERIC`, so that every reader of the model, ``servo_plant`` and the
runner, sees them); a bound joint without an actuator gets the shipped model's. The robot's other
actuators are held at their rest command as the passive forces they then exert (:func:`_hold_others`).
"""

from __future__ import annotations

import atexit
import dataclasses
import hashlib
import math
import os
import shutil
import tempfile
import tomllib
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any, cast
from xml.etree import ElementTree

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.physics.models import MODELS_DIR, VEHICLE_TEXT, MjcfError, geometry, layout, load_spec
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


@dataclasses.dataclass(frozen=True)
class Role:
    """One role of a binding (docs/robots.md has the tables).

    Attributes:
      key: its key in ``[roles]``.
      target: the testbed's name of the bound element (:data:`nh_mujoco.physics.models.LAYOUTS`).
      kind: ``chassis`` (a body), ``caster`` (a geom of the chassis), or the kind of hinge:
        ``drive`` (a driven wheel), ``wheel`` (a passive wheel), ``steer``, ``tiller``, ``hitch``
        (vertical, its body the trailer), ``pitch`` (the hitch's pitch freedom, after it in the trailer).
      parent: the role whose body is the parent of this joint's body (``pitch``: whose body it shares).
    """

    key: str
    target: str
    kind: str
    parent: str = "chassis"


_CHASSIS = Role("chassis", "chassis", "chassis", "")
_CAR_ROLES = (_CHASSIS, Role("rear_left_wheel", "wheel_rl", "drive"), Role("rear_right_wheel", "wheel_rr", "drive"),
              Role("front_left_steer", "steer_fl", "steer"), Role("front_right_steer", "steer_fr", "steer"),
              Role("front_left_wheel", "wheel_fl", "wheel", "front_left_steer"),
              Role("front_right_wheel", "wheel_fr", "wheel", "front_right_steer"))
_HITCH_ROLES = (Role("hitch", "hitch", "hitch"), Role("hitch_pitch", "hitch_pitch", "pitch", "hitch"))
ROLE_TABLE: dict[str, tuple[Role, ...]] = {
    "unicycle": (_CHASSIS, Role("left_wheel", "wheel_left", "drive"), Role("right_wheel", "wheel_right", "drive"),
                 Role("caster", "caster", "caster")),
    "car": _CAR_ROLES,
    "car_trailer": _CAR_ROLES + _HITCH_ROLES + (Role("trailer_left_wheel", "trailer_wheel_l", "wheel", "hitch"),
                                                Role("trailer_right_wheel", "trailer_wheel_r", "wheel", "hitch")),
    "firetruck": _CAR_ROLES + _HITCH_ROLES + (Role("tiller", "tiller", "tiller", "hitch"),
                                              Role("trailer_left_wheel", "trailer_wheel_l", "wheel", "tiller"),
                                              Role("trailer_right_wheel", "trailer_wheel_r", "wheel", "tiller")),
}
"""The roles of each vehicle's binding, in the order they are checked."""
SUPPORTED = tuple(ROLE_TABLE)
ROLES = {vehicle: tuple(r.key for r in table) for vehicle, table in ROLE_TABLE.items()}
OPTIONAL_ROLES = ("caster", "hitch_pitch")
_PAIRS = (("left_wheel", "right_wheel"), ("rear_left_wheel", "rear_right_wheel"),
          ("front_left_steer", "front_right_steer"), ("trailer_left_wheel", "trailer_right_wheel"))
_ACTUATION = {"drive": ("velocity", "torque"), "steer": ("position",), "tiller": ("position",)}
"""The actuator kinds each kind of role takes (none: passive)."""
_CAR_GEOMETRY = ("wheel_radius", "track", "wheelbase", "front_track")
GEOMETRY_KEYS_OF = {"unicycle": ("wheel_radius", "track"), "car": _CAR_GEOMETRY,
                    "car_trailer": _CAR_GEOMETRY + ("trailer_length", "trailer_track"),
                    "firetruck": _CAR_GEOMETRY + ("trailer_length", "trailer_track")}
"""The ``[geometry]`` keys of each vehicle's binding [m] (all measured; ``hitch_offset`` is measured too)."""
GEOMETRY_KEYS = tuple(dict.fromkeys(k for keys in GEOMETRY_KEYS_OF.values() for k in keys))
_KINEMATIC = {"l": "wheelbase", "l0": "wheelbase", "d": "trailer_length", "l1": "trailer_length"}
"""Kinematic model parameter -> the measured length it is."""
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
      measured: (key, value) pairs measured from the compiled model (:data:`GEOMETRY_KEYS_OF`, and
        ``hitch_offset`` with a trailer) [m].
      actuation: ``velocity`` or ``torque`` (the driven wheels' actuator kind).
      actuators: (role, kind) of every actuated role: ``velocity``, ``torque``, ``position``, or
        ``added velocity`` / ``added position`` (the robot had none there: the testbed added the
        shipped model's actuator).
      flipped: the roles whose hinge axis the testbed reversed (positive = rolling forward, turned left).
      held: (actuator, how it is held) of the robot's actuators on joints in no role: ``ctrl 0`` or
        ``position <qpos0>`` (docs/robots.md).
      added: the roles the binding leaves out that the testbed added (``hitch_pitch``: the trailer's
        pitch hinge).
      read_from: the MJCF file actually read, where it is a copy of sent content (:func:`provide_robot`;
        ``mjcf`` stays the original path); "" for ``mjcf`` itself.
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
    actuators: tuple[tuple[str, str], ...] = ()
    flipped: tuple[str, ...] = ()
    held: tuple[tuple[str, str], ...] = ()
    added: tuple[str, ...] = ()
    read_from: str = dataclasses.field(default="", compare=False)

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
                "actuation": self.actuation, "actuators": dict(self.actuators), "flipped": list(self.flipped),
                "held": dict(self.held), "added": list(self.added),
                "model_sha256": self.model_sha256}

    def lengths(self) -> dict[str, float]:
        """The kinematic model's lengths (``l``; ``l``, ``d``; ``l0``, ``l1``) as measured [m]."""
        measured = dict(self.measured)
        return {key: measured[name] for key, name in _KINEMATIC.items() if key in layout(self.vehicle).stretch}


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
    if pinned and pinned not in _PROVIDED and pinned in _BUNDLES and not file.is_file():
        provide_robot(_BUNDLES[pinned])       # its files gone since this process loaded it: their content
    copy = _PROVIDED.get(pinned) if pinned else None     # a worker's copy of the files a sweep sent
    read = copy.path_of(file) if copy is not None else file
    if not read.is_file():
        raise _fail(file, "file not found")
    raw = read.read_bytes()
    try:
        table = tomllib.loads(raw.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise _fail(file, f"not valid TOML: {exc}") from None
    for key in table:
        if key not in _TOP_KEYS:
            raise _fail(file, str(errors.unknown_name("key", key, _TOP_KEYS)))
    vehicle = table.get("vehicle")
    if vehicle not in SUPPORTED:
        raise _fail(file, f"vehicle must be one of {', '.join(SUPPORTED)}, got {vehicle!r}")
    if not isinstance(table.get("mjcf"), str):
        raise _fail(file, "mjcf must be the robot's MJCF file (a path relative to the binding)")
    mjcf = (file.parent / table["mjcf"]).resolve()
    mjcf_read = copy.path_of(mjcf) if copy is not None else mjcf
    if not mjcf_read.is_file():
        raise _fail(file, f"mjcf file {mjcf} not found")
    roles = table.get("roles")
    if not isinstance(roles, dict):
        raise _fail(file, f"needs a [roles] table ({', '.join(ROLES[vehicle])}; docs/robots.md)")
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
    for part, keys in (("geometry", GEOMETRY_KEYS_OF[vehicle]), ("servo", SERVO_KEYS)):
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
                  hashlib.sha256(mjcf_read.read_bytes()).hexdigest(),
                  tuple((r, roles[r]) for r in allowed if r in roles), numbers["geometry"], numbers["servo"],
                  read_from="" if copy is None else str(mjcf_read))
    spec, composed = _compose(robot)
    kinds = composed.kinds
    model = _compile(spec, robot)
    _check_rest(model, robot)
    measured = _measure(model, robot)
    drive = next(k for r, k in kinds.items() if r in _drive_roles(vehicle)).replace("added ", "")
    robot = dataclasses.replace(robot, model_sha256=model_hash(model), measured=measured, actuation=drive,
                                actuators=tuple(kinds.items()), flipped=composed.flipped, held=composed.held,
                                added=composed.added)
    if pinned and pinned != robot.model_sha256:
        raise _fail(file, f"the robot changed since it was pinned (model sha256 {pinned[:12]}..., now "
                          f"{robot.model_sha256[:12]}...)")
    if copy is None and robot.model_sha256 not in _BUNDLES:    # the files' content, for sweeps to send
        _BUNDLES[robot.model_sha256] = _bundle(robot)
    return robot


def robot_spec(robot: Robot, friction: float | None = None) -> mujoco.MjSpec:
    """The robot on the testbed's floor, its roles under the testbed's names (module docstring);
    ``friction``: the floor's mu (None: the floor file's)."""
    spec, *_ = _compose(robot)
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
    path = Path(robot.read_from or robot.mjcf)
    copy = _PROVIDED.get(robot.model_sha256)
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


def _compose(robot: Robot) -> tuple[mujoco.MjSpec, _Composed]:
    """The composed spec and what composing found; every check that needs only the spec (module docstring)."""
    spec = _parse(robot)
    alone = _compile(spec, robot, "alone")   # orientations resolved (euler, axisangle, ...) by the compiler
    frame = _Frame(alone)
    fail = lambda what: _fail(robot.binding, what)  # noqa: E731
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
    for left, right in _PAIRS:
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
        allowed = _ACTUATION.get(role.kind, ())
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
                raise _fail(robot.binding, f"role hitch: the trailer body {body.name!r} has no collision geom (the "
                                           f"hull the testbed watches)")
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


def _drive_roles(vehicle: str) -> tuple[str, ...]:
    return tuple(r.key for r in ROLE_TABLE[vehicle] if r.kind == "drive")


def _check_rest(model: mujoco.MjModel, robot: Robot) -> None:
    """Refuse a robot that does not rest on the floor on its wheels (and caster), level (module docstring)."""
    data = _level(model)
    lay = layout(robot.vehicle)
    fail = lambda what: _fail(robot.binding, f"the robot does not rest on the floor: {what}")  # noqa: E731
    roles = {r.target: r.key for r in ROLE_TABLE[robot.vehicle] if r.kind in ("drive", "wheel")}
    bottoms = {w: _lowest(model, data, model.geom(w).id) for w in lay.wheels}
    ground = min(bottoms.values())
    for w, z in bottoms.items():
        if z - ground > REST_TOLERANCE:
            raise fail(f"role {roles[w]}: wheel {robot.role(roles[w])!r} is {1e3 * (z - ground):.3g} mm above the "
                       f"lowest wheel's contact point")
    floor = model.geom("floor").id
    supports = set(lay.wheels) | {"caster"}
    for g in range(model.ngeom):
        name = model.geom(g).name
        if g == floor or name in supports or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        if _lowest(model, data, g) - ground < REST_TOLERANCE:
            raise fail(f"collision geom {name or g!r} reaches the floor when the wheels touch it "
                       f"({1e3 * (_lowest(model, data, g) - ground):.3g} mm above it; a support geom is role caster)")
    points = [data.geom_xpos[model.geom(w).id][:2] for w in lay.wheels]
    if robot.vehicle == "unicycle":
        points.append(_caster_point(model, data, robot, ground, fail))
    com = data.subtree_com[model.body("chassis").id][:2]
    if not _inside(com, np.array(points)):
        supports_text = "wheels' and the caster's" if robot.vehicle == "unicycle" else "wheels'"
        raise fail(f"its centre of mass {np.round(com, 4).tolist()} (chassis frame) is outside the polygon of "
                   f"the {supports_text} contact points")


def _caster_point(model: mujoco.MjModel, data: mujoco.MjData, robot: Robot, ground: float, fail: Any) -> np.ndarray:
    """The caster's contact point (x, y), checked to touch the floor when the wheels do."""
    if robot.role("caster") is None:
        raise fail("two wheels and no role caster: it would tip over (name its support geom as caster)")
    c = model.geom("caster").id
    gap = _lowest(model, data, c) - ground
    if abs(gap) > REST_TOLERANCE:
        where = "above the floor" if gap > 0 else "into the floor"
        raise fail(f"role caster: geom {robot.role('caster')!r} is {1e3 * abs(gap):.3g} mm {where} when the "
                   f"wheels touch it")
    point: np.ndarray = data.geom_xpos[c][:2]
    return point


def _inside(p: np.ndarray, points: np.ndarray) -> bool:
    """``p`` strictly inside the convex hull of ``points`` (M, 2)."""
    hull = _hull(points)
    signs = []
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        signs.append(float((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])))
    return len(hull) >= 3 and all(s > 0 for s in signs)


def _hull(points: np.ndarray) -> list[np.ndarray]:
    """Convex hull, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, np.round(points, 12)))

    def half(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return [np.array(q) for q in lower[:-1] + upper[:-1]]


def _measure(model: mujoco.MjModel, robot: Robot) -> tuple[tuple[str, float], ...]:
    """The lengths of :data:`GEOMETRY_KEYS_OF` (and ``hitch_offset``) measured from the composed model
    (:func:`nh_mujoco.physics.models.geometry`); warns where ``[geometry]`` disagrees."""
    try:
        geo = geometry(model)
    except MjcfError as exc:
        raise _fail(robot.binding, f"roles {', '.join(_drive_roles(robot.vehicle))}: {exc}") from None
    measured = {_KINEMATIC.get(k, k): v for k, v in geo.items()}
    for key, value in robot.geometry:
        if abs(value - measured[key]) > GEOMETRY_TOLERANCE * measured[key]:
            warnings.warn(f"robot binding {robot.binding}: [geometry] {key} = {value:g} m differs from the model's "
                          f"{measured[key]:.6g} m by {100 * abs(value / measured[key] - 1):.3g} % (more than "
                          f"{100 * GEOMETRY_TOLERANCE:g} %); the testbed uses the model's", RobotGeometryWarning,
                          stacklevel=3)
    keys = GEOMETRY_KEYS_OF[robot.vehicle] + (("hitch_offset",) if "hitch_offset" in measured else ())
    return tuple((k, measured[k]) for k in keys)


# --- shipping a binding by content (Dask workers) -------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RobotBundle:
    """A binding's files by content, for a process that may not see them (a Dask worker):
    ``model_sha256`` of the bound model, ``root`` the directory the files lie under, ``files`` their
    (path relative to ``root``, bytes): the TOML file, the MJCF and every file it includes or names
    (meshes, textures, height fields, skins)."""

    model_sha256: str
    root: str
    files: tuple[tuple[str, bytes], ...]


@dataclasses.dataclass(frozen=True)
class _Copy:
    """Where this process wrote a bundle's files: ``tmp`` holds what lay under ``root``."""

    root: Path
    tmp: Path

    def path_of(self, path: Path) -> Path:
        try:
            return self.tmp / path.relative_to(self.root)
        except ValueError:
            return path


_PROVIDED: dict[str, _Copy] = {}      # model sha256 -> this process's copy of the sent files
_BUNDLES: dict[str, RobotBundle] = {}  # model sha256 -> the files' content when this process loaded them


def robot_bundle(robot: Robot) -> RobotBundle:
    """The :class:`RobotBundle` of a loaded binding: its files' content as they were when this process
    first loaded it (so that a sweep can send a robot whose files have gone since)."""
    return _BUNDLES.get(robot.model_sha256) or _bundle(robot)


def _bundle(robot: Robot) -> RobotBundle:
    """The bundle of a binding loaded from its files where they lie."""
    mjcf = Path(robot.mjcf)
    files = list(dict.fromkeys([Path(robot.binding), mjcf, *_referenced(mjcf)]))
    root = Path(os.path.commonpath([str(p.parent) for p in files]))
    return RobotBundle(robot.model_sha256, str(root), tuple((str(p.relative_to(root)), p.read_bytes()) for p in files))


def robot_bundles(pinned: Iterable[str | None]) -> list[RobotBundle]:
    """The bundles of the pinned bindings among ``pinned`` (None: a shipped model), each once."""
    out = []
    for p in dict.fromkeys(p for p in pinned if p):
        sha = p.partition("#model_sha256=")[2]
        out.append(_BUNDLES[sha] if sha in _BUNDLES else robot_bundle(load_robot(p)))
    return out


def provide_robot(bundle: RobotBundle) -> None:
    """Make a bundle's files known to this process (written to a private temporary directory):
    :func:`load_robot` of a binding pinned to its model reads them there, wherever the originals are."""
    _BUNDLES.setdefault(bundle.model_sha256, bundle)      # a process that was sent it can send it on
    if bundle.model_sha256 in _PROVIDED:
        return
    tmp = Path(tempfile.mkdtemp(prefix="nh_mujoco_robot_"))
    atexit.register(shutil.rmtree, tmp, True)
    for rel, data in bundle.files:
        (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp / rel).write_bytes(data)
    _PROVIDED[bundle.model_sha256] = _Copy(Path(bundle.root), tmp)


def clear_provided() -> None:
    """Forget the bundles provided to this process and the content it captured (as a new process
    would; tests)."""
    _PROVIDED.clear()
    _BUNDLES.clear()


_ASSET_DIRS = {"mesh": "meshdir", "skin": "meshdir", "texture": "texturedir", "hfield": "assetdir"}
_FILE_ATTRS = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")


def _referenced(mjcf: Path) -> list[Path]:
    """The files an MJCF file includes (recursively) or names as assets, those that exist."""
    out: list[Path] = []
    dirs: dict[str, str] = {}
    todo = [mjcf]
    while todo:
        path = todo.pop()
        try:
            tree = ElementTree.parse(path)
        except (ElementTree.ParseError, OSError):
            continue
        for compiler in tree.iter("compiler"):
            dirs.update({k: v for k, v in compiler.attrib.items() if k in ("meshdir", "texturedir", "assetdir")})
        for inc in tree.iter("include"):
            for candidate in (path.parent / inc.get("file", ""), mjcf.parent / inc.get("file", "")):
                if candidate.is_file() and candidate.resolve() not in out:
                    out.append(candidate.resolve())
                    todo.append(candidate.resolve())
        for tag, key in _ASSET_DIRS.items():
            for element in tree.iter(tag):
                base = mjcf.parent / dirs.get(key, dirs.get("assetdir", ""))
                for attr in _FILE_ATTRS:
                    if element.get(attr) and (base / element.get(attr, "")).is_file():
                        out.append((base / element.get(attr, "")).resolve())
    return list(dict.fromkeys(out))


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
