"""The roles of a robot binding and the loaded binding (docs/robots.md): tables, constants, :class:`Robot`."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from nh_mujoco import errors
from nh_mujoco.physics.models import layout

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
PAIRS = (("left_wheel", "right_wheel"), ("rear_left_wheel", "rear_right_wheel"),
          ("front_left_steer", "front_right_steer"), ("trailer_left_wheel", "trailer_right_wheel"))
ACTUATION = {"drive": ("velocity", "torque"), "steer": ("position",), "tiller": ("position",)}
"""The actuator kinds each kind of role takes (none: passive)."""
_CAR_GEOMETRY = ("wheel_radius", "track", "wheelbase", "front_track")
GEOMETRY_KEYS_OF = {"unicycle": ("wheel_radius", "track"), "car": _CAR_GEOMETRY,
                    "car_trailer": _CAR_GEOMETRY + ("trailer_length", "trailer_track"),
                    "firetruck": _CAR_GEOMETRY + ("trailer_length", "trailer_track")}
"""The ``[geometry]`` keys of each vehicle's binding [m] (all measured; ``hitch_offset`` is measured too)."""
GEOMETRY_KEYS = tuple(dict.fromkeys(k for keys in GEOMETRY_KEYS_OF.values() for k in keys))
KINEMATIC_LENGTHS = {"l": "wheelbase", "l0": "wheelbase", "d": "trailer_length", "l1": "trailer_length"}
"""Kinematic model parameter -> the measured length it is."""
SERVO_KEYS = ("wheel_kp", "wheel_ki", "wheel_time_constant", "max_wheel_speed")
TOP_KEYS = ("vehicle", "mjcf", "roles", "geometry", "servo")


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
        return {key: measured[name] for key, name in KINEMATIC_LENGTHS.items() if key in layout(self.vehicle).stretch}


def binding_error(binding: Path | str, what: str) -> errors.BadParameterError:
    return errors.BadParameterError(f"robot binding {binding}: {what}")
