"""What the servo plant and the runner read from a composed robot model: its torque wheels' settings and PI loops."""

from __future__ import annotations

import math
from typing import cast

import mujoco
import numpy as np

from nh_mujoco.physics.robots.roles import TORQUE_NUMERIC
from nh_mujoco.servo import Servo
from nh_mujoco.servo.torque import TorqueWheelPlant, TorqueWheels, default_gains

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
