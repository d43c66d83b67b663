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

from nh_mujoco.physics.robots.binding import load_robot, model_hash, robot_bundles, robot_spec
from nh_mujoco.physics.robots.bundles import RobotBundle, clear_provided, provide_robot, robot_bundle
from nh_mujoco.physics.robots.hooks import (
    torque_plant,
    torque_settings,
    torque_wheel_speed_limit,
    wheel_inertia,
    wrap_servo,
)
from nh_mujoco.physics.robots.roles import (
    DEFAULT_MAX_WHEEL_SPEED,
    GEOMETRY_KEYS,
    GEOMETRY_KEYS_OF,
    GEOMETRY_TOLERANCE,
    OPTIONAL_ROLES,
    REST_TOLERANCE,
    ROLE_TABLE,
    ROLES,
    SERVO_KEYS,
    SUPPORTED,
    TORQUE_NUMERIC,
    Robot,
    RobotGeometryWarning,
    Role,
)

__all__ = ["DEFAULT_MAX_WHEEL_SPEED", "GEOMETRY_KEYS", "GEOMETRY_KEYS_OF", "GEOMETRY_TOLERANCE", "OPTIONAL_ROLES",
           "REST_TOLERANCE", "ROLES", "ROLE_TABLE", "SERVO_KEYS", "SUPPORTED", "TORQUE_NUMERIC", "Robot",
           "RobotBundle", "RobotGeometryWarning", "Role", "clear_provided", "load_robot", "model_hash",
           "provide_robot", "robot_bundle", "robot_bundles", "robot_spec", "torque_plant", "torque_settings",
           "torque_wheel_speed_limit", "wheel_inertia", "wrap_servo"]
