"""Geometry of the servo layer: Ackermann steering, the electronic differential, diff-drive inverse kinematics.

Vectorised elementwise over a leading batch axis (the maps with trigonometry compiled, one row at a
time: ``nh_mujoco.jit``), and free of MuJoCo: the numbers come in through a :class:`ServoPlant`,
which ``nh_mujoco.physics.state.servo_plant(model)`` measures from the compiled model
(``nh_mujoco.physics.geometry`` and the actuator parameters), so the servo layer never uses a length the
MJCF does not have.

Conventions (models/README.md): chassis x forward, y left; positive steering turns left; positive wheel
speed rolls forward; left before right.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from nh_mujoco import errors
from nh_mujoco.jit import kernel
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


def _rows(*args: ArrayLike) -> tuple[list[Array], tuple[int, ...]]:
    """The arguments broadcast against each other, each as a new contiguous 1-D float array, and the
    broadcast shape (the compiled row loops take 1-D arrays)."""
    parts = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
    return [np.array(a, dtype=float).reshape(-1) for a in parts], parts[0].shape


@kernel
def ackermann_pair(phi: float, wheelbase: float, front_track: float) -> tuple[float, float]:
    """Front-wheel angles (left, right) of one bicycle angle ``phi``: the scalar kernel of
    :func:`ackermann_angles`, also called by the servo's kernels."""
    s, c, h = math.sin(phi), math.cos(phi), 0.5 * front_track
    return math.atan2(wheelbase * s, wheelbase * c - h * s), math.atan2(wheelbase * s, wheelbase * c + h * s)


@kernel
def _ackermann_rows(phi: Array, wheelbase: Array, front_track: Array, left: Array, right: Array) -> None:
    for i in range(phi.shape[0]):
        left[i], right[i] = ackermann_pair(phi[i], wheelbase[i], front_track[i])


def ackermann_angles(phi: ArrayLike, wheelbase: float | Array, front_track: float | Array) -> tuple[Array, Array]:
    """Front-wheel angles (left, right) of bicycle angle ``phi``:
    ``tan(phi_l,r) = l tan(phi) / (l -+ (ft/2) tan(phi))``.

    Written as ``atan2(l sin(phi), l cos(phi) -+ (ft/2) sin(phi))``: the same angles, with no division
    and continuous through ``phi = 0`` (both wheels then point along the chassis axis). Elementwise
    over the broadcast of the three arguments, one compiled row at a time (:func:`ackermann_pair`).
    """
    (p, wb, ft), shape = _rows(phi, wheelbase, front_track)
    left, right = np.empty(shape), np.empty(shape)
    _ackermann_rows(p, wb, ft, left.reshape(-1), right.reshape(-1))
    return left, right


@kernel
def bicycle_of(phi_l: float, phi_r: float, wheelbase: float, front_track: float) -> float:
    """Bicycle-equivalent angle of one pair of front-wheel angles: the scalar kernel of
    :func:`bicycle_angle`, also called by the state reader's kernel."""
    h = 0.5 * front_track
    from_l = math.atan2(wheelbase * math.sin(phi_l), wheelbase * math.cos(phi_l) + h * math.sin(phi_l))
    from_r = math.atan2(wheelbase * math.sin(phi_r), wheelbase * math.cos(phi_r) - h * math.sin(phi_r))
    return 0.5 * (from_l + from_r)


@kernel
def _bicycle_rows(phi_l: Array, phi_r: Array, wheelbase: Array, front_track: Array, out: Array) -> None:
    for i in range(phi_l.shape[0]):
        out[i] = bicycle_of(phi_l[i], phi_r[i], wheelbase[i], front_track[i])


def bicycle_angle(phi_l: ArrayLike, phi_r: ArrayLike, wheelbase: float | Array,
                  front_track: float | Array) -> Array:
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
    (left, right, wb, ft), shape = _rows(phi_l, phi_r, wheelbase, front_track)
    out = np.empty(shape)
    _bicycle_rows(left, right, wb, ft, out.reshape(-1))
    return out


@kernel
def differential_factors(phi: float, wheelbase: float, track: float) -> tuple[float, float]:
    """``(1 -+ kappa track/2)`` with ``kappa = tan(phi) / l``, for one bicycle angle: the scalar
    kernel of :func:`differential_wheel_speeds` (``omega = v * factor / r``), also the servo's."""
    kappa = math.tan(phi) / wheelbase
    return 1.0 - 0.5 * kappa * track, 1.0 + 0.5 * kappa * track


@kernel
def _differential_rows(phi: Array, wheelbase: Array, track: Array, left: Array, right: Array) -> None:
    for i in range(phi.shape[0]):
        left[i], right[i] = differential_factors(phi[i], wheelbase[i], track[i])


def differential_wheel_speeds(v: ArrayLike, phi: ArrayLike, wheelbase: float | Array, track: float | Array,
                              radius: float | Array) -> tuple[Array, Array]:
    """Electronic differential: rear-wheel speeds (left, right) [rad/s] for rear-axle speed ``v`` on the
    curvature ``kappa = tan(phi) / l`` of bicycle angle ``phi``: ``omega_l,r = v (1 -+ kappa track/2) / r``."""
    (p, wb, tr), shape = _rows(phi, wheelbase, track)
    left, right = np.empty(shape), np.empty(shape)
    _differential_rows(p, wb, tr, left.reshape(-1), right.reshape(-1))
    return np.asarray(v) * left / radius, np.asarray(v) * right / radius


def diff_drive_wheel_speeds(v: Array, omega: Array, track: float | Array,
                            radius: float | Array) -> tuple[Array, Array]:
    """Differential-drive inverse kinematics: ``omega_l,r = (v -+ omega track/2) / r`` [rad/s]."""
    return (v - 0.5 * omega * track) / radius, (v + 0.5 * omega * track) / radius
