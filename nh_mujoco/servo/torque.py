"""Wheel-speed PI loops for driven wheels with torque (motor) actuators.

The servo layer (:mod:`nh_mujoco.servo.servos`) turns a kinematic command into driven-wheel *speeds*,
which the shipped models' velocity servos track in MuJoCo. A robot whose wheels have torque actuators
(``<motor>``, ``force = gear * ctrl``) gets what ros2_control's effort interfaces give a real base: a
discrete PI loop per wheel at the control period ``dt`` on the encoder speed,

    torque = J (w_cmd[k] - w_cmd[k-1]) / dt + kp (w_cmd - w) + ki * integral(w_cmd - w),

the first term the acceleration feed-forward of the commanded ramp (J: the wheel's effective inertia),
with *conditional integration* as anti-windup: the integral does not grow while the torque is at its
limit in the direction the error pushes. The torque is clipped to the actuator's limits (ctrlrange
times gear, and forcerange) and counted as limit ``wheel_torque``.

Default gains from the wheel's effective inertia ``J`` (:func:`default_gains`): ``kp = 2 J / tau``,
``ki = J / tau^2``, the loop ``J s^2 + kp s + ki`` critically damped at ``1 / tau`` (``tau`` =
``wheel_time_constant``, default :data:`DEFAULT_TIME_CONSTANT`).

:class:`TorqueWheels` wraps a :class:`~nh_mujoco.servo.servos.Servo` (whose plant sees the wheels as
velocity servos of lag 0 and the wheel-speed limit as their ctrlrange) and converts its wheel columns
into torque; everything else it passes through.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics.base import Array, BoolArray
from nh_mujoco.servo.servos import Servo

DEFAULT_TIME_CONSTANT = 0.05
"""Default ``wheel_time_constant`` tau [s] of the PI loops: 5 control periods at the default dt = 0.01 s
(kp dt / J = 0.4: far inside the discrete loop's stability bound 2)."""


@dataclasses.dataclass(frozen=True)
class TorqueWheelPlant:
    """What the PI loops know of the driven wheels (one entry per driven wheel, left before right).

    Attributes:
      columns: the wheels' actuator columns in ctrl.
      inertia: effective spin inertia J of each wheel [kg m^2] (spin inertia + armature + the vehicle
        mass share ``M / n_drive * r^2``, as the velocity servos' lag).
      gear: the actuator's gear (torque = gear * ctrl).
      torque_low, torque_high: the wheel torque limits [N m].
      kp, ki: the gains [N m s/rad], [N m/rad].
    """

    columns: tuple[int, ...]
    inertia: tuple[float, ...]
    gear: tuple[float, ...]
    torque_low: tuple[float, ...]
    torque_high: tuple[float, ...]
    kp: tuple[float, ...]
    ki: tuple[float, ...]


def default_gains(inertia: float, time_constant: float = DEFAULT_TIME_CONSTANT) -> tuple[float, float]:
    """(kp, ki) of a wheel of effective inertia ``inertia`` [kg m^2]: ``2 J / tau``, ``J / tau^2``."""
    if not (np.isfinite(time_constant) and time_constant > 0):
        raise errors.BadParameterError(f"wheel_time_constant must be a finite number > 0 [s], got {time_constant!r}")
    return 2.0 * inertia / time_constant, inertia / time_constant ** 2


class TorqueWheels:
    """A :class:`Servo` whose driven wheels are torque actuators: its wheel-speed columns become PI
    torques (module docstring); the other columns, the applied command and the limits pass through,
    with the limit ``wheel_torque`` added."""

    def __init__(self, servo: Servo, wheels: TorqueWheelPlant):
        self.servo = servo
        self.wheels = wheels
        self._cols = list(wheels.columns)
        self._j = np.asarray(wheels.inertia, dtype=float)
        self._gear = np.asarray(wheels.gear, dtype=float)
        self._low = np.asarray(wheels.torque_low, dtype=float)
        self._high = np.asarray(wheels.torque_high, dtype=float)
        self._kp = np.asarray(wheels.kp, dtype=float)
        self._ki = np.asarray(wheels.ki, dtype=float)
        self._integral = np.zeros((0, len(self._cols)))
        self._target_prev = np.zeros((0, len(self._cols)))
        self._sat = np.zeros(0, dtype=bool)
        self._counts = np.zeros(0, dtype=int)

    def __getattr__(self, name: str) -> Any:   # everything not overridden is the wrapped servo's
        return getattr(self.servo, name)

    @property
    def all_limits(self) -> tuple[str, ...]:
        return self.servo.all_limits + ("wheel_torque",)

    @property
    def flags_array(self) -> BoolArray | None:
        inner = self.servo.flags_array
        return None if inner is None else np.vstack([inner, self._sat[None]])

    @property
    def flags(self) -> dict[str, BoolArray]:
        return {**self.servo.flags, "wheel_torque": self._sat}

    @property
    def counts(self) -> dict[str, Any]:
        return {**self.servo.counts, "wheel_torque": self._counts}

    def reset(self, q0: Array, dt: float, t0: float = 0.0) -> None:
        self.servo.reset(q0, dt, t0)
        n = len(np.atleast_2d(q0))
        self._integral = np.zeros((n, len(self._cols)))
        self._target_prev = np.zeros((n, len(self._cols)))
        self._sat = np.zeros(n, dtype=bool)
        self._counts = np.zeros(n, dtype=int)

    def hold(self, q: Array, clip: bool = True) -> Array:
        """The wrapped servo's hold with zero wheel torque (a robot at rest on level ground)."""
        ctrl = self.servo.hold(q, clip=clip)
        ctrl[:, self._cols] = 0.0
        return ctrl

    def command(self, t: float, q_measured: Array, u: Array, wheel_speeds: Array | None = None) -> Array:
        """ctrl (N, nu): the wrapped servo's, its wheel speeds turned into PI torques / gear."""
        if wheel_speeds is None:
            raise errors.BadParameterError("torque-driven wheels need the measured wheel speeds (wheel_speeds=)")
        ctrl = self.servo.command(t, q_measured, u, wheel_speeds=wheel_speeds)
        dt = self.servo.dt
        assert dt is not None, "the wrapped servo's command() checks that reset() set dt"
        target = ctrl[:, self._cols]
        speed = np.atleast_2d(np.asarray(wheel_speeds, dtype=float))
        err = np.where(np.isfinite(speed), target - speed, 0.0)
        ff = self._j * (target - self._target_prev) / dt
        grown = self._integral + err * dt
        raw = ff + self._kp * err + self._ki * grown
        torque = np.clip(raw, self._low, self._high)
        over = raw != torque
        # conditional integration: no growth while saturated in the direction the error pushes
        windup = over & (np.sign(raw - torque) == np.sign(err))
        self._integral = np.where(windup, self._integral, grown)
        self._target_prev = target
        self._sat = over.any(axis=1)
        self._counts = self._counts + self._sat
        ctrl[:, self._cols] = torque / self._gear
        return ctrl
