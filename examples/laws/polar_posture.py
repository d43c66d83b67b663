"""A posture law for the unicycle, written outside nh_mujoco (docs/writing_a_controller.md).

The polar-coordinate law of R. Siegwart, I. R. Nourbakhsh & D. Scaramuzza, *Introduction to
Autonomous Mobile Robots* (2nd ed., MIT Press 2011), section 3.6.2.4 (after Astolfi 1999): with the
goal at the origin and

    rho   = sqrt(x^2 + y^2)                      distance to the goal
    alpha = wrap(atan2(-y, -x) - theta)          heading error towards the goal
    beta  = wrap(-theta - alpha)                 bearing of the robot seen from the goal

the feedback

    v     = k_rho * rho
    omega = k_alpha * alpha + k_beta * beta

makes the closed loop locally exponentially stable when k_rho > 0, k_beta < 0 and k_alpha > k_rho,
and keeps alpha in (-pi/2, pi/2] (driving forwards) from every start with alpha in that interval.
The book's gains are k_rho = 3, k_alpha = 8, k_beta = -1.5; the defaults here are a third of them
(slower, closer to the MuJoCo servo limits of 2 m/s and 4 rad/s). The law is undefined at rho = 0
(alpha jumps there); ``goal_tolerance`` > 0: within that distance [m] of the goal the robot turns in
place to the goal's heading, omega = -k_alpha wrap(theta), and stops once the heading is within that
many radians too (0, the default, is the book's law).

Run it (from the repository root):

    nh-mujoco run --vehicle unicycle --controller examples/laws/polar_posture.py:PolarPosture --q0=-1,1,0.5
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nh_mujoco import Controller, errors


@dataclasses.dataclass(frozen=True)
class PolarGains:
    """Gains of the polar posture law (the book's section 3.6.2.4, divided by 10)."""

    k_rho: float = 1.0
    k_alpha: float = 8.0 / 3.0
    k_beta: float = -0.5
    goal_tolerance: float = 0.0

    def validate(self) -> None:
        if not (self.k_rho > 0 and self.k_beta < 0 and self.k_alpha > self.k_rho):
            raise errors.BadParameterError(
                f"polar posture gains need k_rho > 0, k_beta < 0 and k_alpha > k_rho; got k_rho = {self.k_rho}, "
                f"k_alpha = {self.k_alpha}, k_beta = {self.k_beta}")
        if not self.goal_tolerance >= 0:
            raise errors.BadParameterError(f"goal_tolerance must be >= 0 [m, rad], got {self.goal_tolerance}")


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class PolarPosture(Controller):
    """v = k_rho rho, omega = k_alpha alpha + k_beta beta (Siegwart et al. 2011, 3.6.2.4)."""

    vehicle = "unicycle"
    title = "polar posture law (Siegwart, Nourbakhsh & Scaramuzza 2011, sec. 3.6.2.4)"
    Gains = PolarGains

    def output(self, t: float, q: np.ndarray, xi: np.ndarray) -> np.ndarray:
        g = self.gains
        x, y, theta = self.model.get(q, "x"), self.model.get(q, "y"), self.model.get(q, "theta")
        rho = np.hypot(x, y)
        alpha = wrap(np.arctan2(-y, -x) - theta)
        beta = wrap(-theta - alpha)
        # within goal_tolerance of the goal's position the robot turns in place to the goal's heading
        # (where alpha is undefined), and stops once the heading is within goal_tolerance too
        near = rho <= g.goal_tolerance
        heading = wrap(theta)
        turn = np.where(np.abs(heading) <= g.goal_tolerance, 0.0, -g.k_alpha * heading)
        u = np.empty((len(q), 2))
        u[:, self.model.input_index("v")] = np.where(near, 0.0, g.k_rho * rho)
        u[:, self.model.input_index("omega")] = np.where(near, turn, g.k_alpha * alpha + g.k_beta * beta)
        return u
