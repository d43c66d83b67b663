"""Geometry of the servo layer: Ackermann steering, the electronic differential, diff-drive inverse kinematics.

Pure numpy, vectorised elementwise over a leading batch axis, and free of MuJoCo: the numbers come in
through a :class:`ServoPlant`, which ``nh_mujoco.physics.state.servo_plant(model)`` measures from the
compiled model (``nh_mujoco.physics.geometry`` and the actuator parameters), so the servo layer never
uses a length the MJCF does not have.

Conventions (models/README.md): chassis x forward, y left; positive steering turns left; positive wheel
speed rolls forward; left before right.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics.base import Array


@dataclasses.dataclass(frozen=True)
class ServoPlant:
    """What the servo layer knows of the vehicle it drives.

    Attributes:
      vehicle: kinematic model name (``unicycle``, ``car``, ``car_trailer``, ``firetruck``).
      actuators: actuator names in ctrl order (``m.actuator(i).name``).
      ctrl_low, ctrl_high: each actuator's ctrlrange (MuJoCo clips silently outside it; the servo
        layer clips itself and counts it).
      lag: each actuator's servo time constant [s]: ``kv / kp`` of a position servo (its ramp-tracking
        lag per unit rate), ``J_eff / kv`` of a velocity servo (J_eff = wheel spin inertia + armature
        + the vehicle mass share ``M / n_drive * r^2``); used by the lag compensation.
      drive: driven-wheel actuators (left, right), velocity servos [rad/s].
      steer: front steering actuators (left, right), position servos [rad]; () for the unicycle.
      tiller: the firetruck's tiller actuator, position servo [rad]; () otherwise.
      wheel_radius: rolling radius of the driven wheels [m].
      track: distance between the driven wheels' centres [m].
      wheelbase: rear axle to front axle [m] (``l`` / ``l0``); 0 for the unicycle.
      front_track: distance between the steered wheels' kingpins [m]; 0 for the unicycle.
      wheel_integral_limit: bound of the wheel loop's integral term [rad/s]: the driven wheels'
        torque limit over kv, the largest speed error the proportional servo ever needs.
    """

    vehicle: str
    actuators: tuple[str, ...]
    ctrl_low: tuple[float, ...]
    ctrl_high: tuple[float, ...]
    lag: tuple[float, ...]
    drive: tuple[str, ...]
    steer: tuple[str, ...] = ()
    tiller: tuple[str, ...] = ()
    wheel_radius: float = 0.15
    track: float = 0.5
    wheelbase: float = 0.0
    front_track: float = 0.0
    wheel_integral_limit: float = 0.3

    def index(self, actuator: str) -> int:
        """Column of ``actuator`` in ctrl."""
        try:
            return self.actuators.index(actuator)
        except ValueError:
            raise errors.unknown_name(f"actuator of {self.vehicle}", actuator, self.actuators) from None

    @property
    def nu(self) -> int:
        return len(self.actuators)


def ackermann_angles(phi: Array, wheelbase: float | Array, front_track: float | Array) -> tuple[Array, Array]:
    """Front-wheel angles (left, right) of bicycle angle ``phi``:
    ``tan(phi_l,r) = l tan(phi) / (l -+ (ft/2) tan(phi))``.

    Written as ``atan2(l sin(phi), l cos(phi) -+ (ft/2) sin(phi))``: the same angles, with no division
    and continuous through ``phi = 0`` (both wheels then point along the chassis axis).
    """
    phi = np.asarray(phi, dtype=float)
    s, c, h = np.sin(phi), np.cos(phi), 0.5 * front_track
    return np.arctan2(wheelbase * s, wheelbase * c - h * s), np.arctan2(wheelbase * s, wheelbase * c + h * s)


def bicycle_angle(phi_l: Array, phi_r: Array, wheelbase: float | Array, front_track: float | Array) -> Array:
    """Bicycle-equivalent steering angle of measured front-wheel angles: the mean of the two inverse
    Ackermann values ``atan(l tan(phi_l) / (l + (ft/2) tan(phi_l)))`` and
    ``atan(l tan(phi_r) / (l - (ft/2) tan(phi_r)))``.

    Why the mean: when both servos track their Ackermann angles the two values agree exactly (so the
    mean is the bicycle angle the kinematic model means); when they do not (lag, load), each wheel's
    error enters with weight 1/2 instead of one wheel defining the angle, and with equal cornering
    stiffness the yaw moment of the two tyres is, to first order, that of the mean. The single-wheel
    form ``atan(l / (l / tan(phi_l) + ft/2))`` divides by ``tan(phi_l)`` and is undefined at 0; the
    ``atan2`` form used here is continuous everywhere in the joint range.
    """
    h = 0.5 * front_track
    from_l = np.arctan2(wheelbase * np.sin(phi_l), wheelbase * np.cos(phi_l) + h * np.sin(phi_l))
    from_r = np.arctan2(wheelbase * np.sin(phi_r), wheelbase * np.cos(phi_r) - h * np.sin(phi_r))
    return 0.5 * (from_l + from_r)


def differential_wheel_speeds(v: Array, phi: Array, wheelbase: float | Array, track: float | Array,
                              radius: float | Array) -> tuple[Array, Array]:
    """Electronic differential: rear-wheel speeds (left, right) [rad/s] for rear-axle speed ``v`` on the
    curvature ``kappa = tan(phi) / l`` of bicycle angle ``phi``: ``omega_l,r = v (1 -+ kappa track/2) / r``."""
    kappa = np.tan(phi) / wheelbase
    return v * (1.0 - 0.5 * kappa * track) / radius, v * (1.0 + 0.5 * kappa * track) / radius


def diff_drive_wheel_speeds(v: Array, omega: Array, track: float | Array,
                            radius: float | Array) -> tuple[Array, Array]:
    """Differential-drive inverse kinematics: ``omega_l,r = (v -+ omega track/2) / r`` [rad/s]."""
    return (v - 0.5 * omega * track) / radius, (v + 0.5 * omega * track) / radius
