"""Servo layer: kinematic inputs -> MuJoCo actuator controls, with limits counted per run.

Imports flow one way: kinematics <- controllers <- servo <- physics. This package imports nothing from
MuJoCo or ``nh_mujoco.physics``; ``nh_mujoco.physics.state.servo_plant(model)`` measures the
:class:`ServoPlant` it needs from a compiled model.
"""

from nh_mujoco.servo.geometry import (
                                      ServoPlant,
                                      ackermann_angles,
                                      bicycle_angle,
                                      diff_drive_wheel_speeds,
                                      differential_wheel_speeds,
)
from nh_mujoco.servo.limits import ServoLimits
from nh_mujoco.servo.servos import SERVOS, AckermannServo, DiffDriveServo, FiretruckServo, Servo, make_servo

__all__ = ["SERVOS", "AckermannServo", "DiffDriveServo", "FiretruckServo", "Servo", "ServoLimits", "ServoPlant",
           "ackermann_angles", "bicycle_angle", "diff_drive_wheel_speeds", "differential_wheel_speeds",
           "make_servo"]
