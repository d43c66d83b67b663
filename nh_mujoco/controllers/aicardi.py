"""Literature baseline: Aicardi, Casalino, Bicchi, Balestrino (1995), unicycle steering to a pose.

M. Aicardi, G. Casalino, A. Bicchi, A. Balestrino, "Closed loop steering of
unicycle-like vehicles via Lyapunov techniques", IEEE Robotics & Automation
Magazine 2(1):27-35, 1995.

Polar coordinates of the unicycle ``(x, y, theta)`` with respect to the goal pose
(0, 0, 0): ``e`` is the length of the error vector from the vehicle to the goal,
``theta_polar`` its orientation in the goal frame and ``alpha = theta_polar - theta``
the angle between the vehicle's heading and that vector::

    e = sqrt(x^2 + y^2),  theta_polar = atan2(-y, -x),  alpha = wrap(theta_polar - theta)
    e' = -v cos(alpha),   alpha' = -omega + v sin(alpha) / e,   theta_polar' = v sin(alpha) / e

The law::

    v     = gamma cos(alpha) e
    omega = k alpha + gamma cos(alpha) (sin(alpha) / alpha) (alpha + h theta_polar)

With ``V = (lambda e^2 + alpha^2 + h theta_polar^2) / 2`` (any lambda > 0),
``V' = -lambda gamma cos(alpha)^2 e^2 - k alpha^2 <= 0``; with ``gamma, k, h > 0``
(e, alpha, theta_polar) -> 0 (Barbalat).  These positivity conditions are the paper's
only requirements and are what :meth:`AicardiGains.validate` checks.  Near the goal the
linearisation is ``e' = -gamma e`` and
``(alpha, theta_polar)' = [[-k, -gamma h], [gamma, 0]] (alpha, theta_polar)``, characteristic
polynomial ``s^2 + k s + gamma^2 h``.  The defaults ``gamma = 1, k = 3, h = 2`` put its roots at
-1 and -2 (well damped, no overshoot of the angles near the goal); the paper's own
simulation gains are not used here.

Guards (no NaN anywhere):
* ``sin(alpha) / alpha`` is ``np.sinc(alpha / pi)`` (equal to 1 at alpha = 0);
* at ``e = 0`` the polar angle is undefined: ``theta_polar := 0`` there (numpy's
  ``atan2(-0, -0)`` would give -pi), so ``v = 0`` and ``omega = k alpha + gamma cos(alpha)
  sin(alpha)`` with ``alpha = -theta``: the vehicle turns in place towards heading 0.
  The closed loop never reaches ``e = 0`` in finite time (``e' = -gamma cos^2(alpha) e``),
  so no singular set is declared.
* ``alpha`` is wrapped to [-pi, pi) and ``theta_polar`` jumps by 2 pi on the positive x-axis
  (``y = 0, x > 0``); the law is smooth away from those two cuts and from the goal.

Goal tolerance (an engineering remedy, not in the paper; off by default).  The polar
coordinates are singular at ``e = 0``: near the goal ``alpha = atan2(-y, -x) - theta`` is the
direction of an error vector of vanishing length, so a displacement ``d`` perpendicular to it
turns ``alpha`` by ``~ d / e``.  On the ideal plant ``e`` decays smoothly and nothing happens
(1e-12 m at 30 s).  On the MuJoCo unicycle (docs/physics_results.md, thesis Fig. 5.4 IC) the
lateral displacement per control period, ~1e-11 m while ``e`` > 5e-5 m, grows to 3.5e-7 m within
0.2 s once ``e`` ~ 4.5e-5 m (t = 11.4 s); ``alpha`` jumps by O(1) and ``omega = k alpha + ...``
spins the robot in place: heading error up to pi, position error still < 1 mm (status
``not_converged``, from all three thesis ICs).  Deployed point stabilisers stop at a goal
tolerance, e.g. ROS 2 Nav2's ``SimpleGoalChecker`` (``xy_goal_tolerance`` [m],
``yaw_goal_tolerance`` [rad], ``stateful`` with ``xy_goal_tolerance_buffer``: a hysteresis
band).  Here: with ``goal_tolerance > 0`` and ``heading_tolerance > 0`` the law holds
``v = omega = 0`` from the first sample with ``e <= goal_tolerance`` and
``|wrap(theta)| <= heading_tolerance``, and resumes the published law only when
``e > release_factor * goal_tolerance`` or ``|wrap(theta)| > release_factor *
heading_tolerance``.  Why hysteresis, not a plain threshold or a permanent latch: a plain
threshold toggles the law on and off at the boundary (noise or creep across it switches it
every period); a permanent latch never corrects a disturbance after arrival (a push, wheel
slip), so the goal would not be stable.  With the band the law, once stopped, restarts only
at ``e > release_factor * goal_tolerance`` (2e-3 m for the 1e-3 m of docs/physics_results.md,
~40x the ``e`` at which the polar angle broke down) and brings the vehicle back.  The hold state is
the internal state ``holding`` (0/1), decided in :meth:`Aicardi.update` and in ``output`` from
the current sample (no period of delay); with the tolerance on, ``run_info()["goal_reached_time"]``
is the first time it held (NaN if never).  With the tolerances at 0 (the default) the published law runs
unchanged (the hold is never entered, not even at the exact goal, where the law gives
``u = 0`` anyway).  A controller with the tolerance on is discontinuous: its instance has
``smooth = False`` (continuous-time simulation is refused).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller, register
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import Array, BoolArray, require_positive, wrap_angle

UNICYCLE = get_model("unicycle")


@dataclasses.dataclass(frozen=True)
class AicardiGains:
    """Gains of Aicardi et al. (1995): ``gamma`` (speed), ``k`` (heading), ``h`` (weight of theta_polar).

    All > 0 (the paper's Lyapunov condition).  Defaults 1, 3, 2 are our choice (the
    thesis does not use this law); near the goal the angle modes are then -1 and -2.

    Goal tolerance (not in the paper, nor in the thesis; see the module docstring):
    ``goal_tolerance`` [m] and ``heading_tolerance`` [rad], both 0 (default: the published
    law) or both > 0; ``release_factor`` (> 1, default 2): the hysteresis band, the law
    resumes when ``e`` or ``|theta|`` exceeds ``release_factor`` times its tolerance.
    Value used for the physics results: 1e-3 m and 1e-3 rad, a tenth of the simulator's
    ``converged`` tolerance 1e-2 (the convention of sstsmc's ``switch_tol``), and 15-30x the
    ``e`` at which the published law breaks down in MuJoCo (3e-5 to 7e-5 m).
    """

    gamma: float = 1.0
    k: float = 3.0
    h: float = 2.0
    goal_tolerance: float = 0.0
    heading_tolerance: float = 0.0
    release_factor: float = 2.0

    def validate(self) -> None:
        owner = "controller aicardi on unicycle"
        require_positive(owner, gamma=self.gamma, k=self.k, h=self.h)
        for name in ("goal_tolerance", "heading_tolerance"):
            if not getattr(self, name) >= 0:
                raise errors.BadParameterError(
                    f"parameter {name!r} of {owner} must be >= 0, got {getattr(self, name)!r}")
        if (self.goal_tolerance > 0) != (self.heading_tolerance > 0):
            raise errors.BadParameterError(
                f"parameters 'goal_tolerance' and 'heading_tolerance' of {owner} must be both 0 (the published "
                f"law) or both > 0, got {self.goal_tolerance!r} and {self.heading_tolerance!r}")
        if not self.release_factor > 1:
            raise errors.BadParameterError(
                f"parameter 'release_factor' of {owner} must be > 1, got {self.release_factor!r}")

    @property
    def stops_at_goal(self) -> bool:
        """True when the goal tolerance is on (both tolerances > 0)."""
        return self.goal_tolerance > 0


def polar_coordinates(q: Array) -> Array:
    """``(e, alpha, theta_polar)`` of unicycle states ``(x, y, theta)`` (N, 3); theta_polar = 0 at e = 0."""
    q = np.atleast_2d(q)
    x, y, th = (UNICYCLE.get(q, nm) for nm in ("x", "y", "theta"))
    e = np.hypot(x, y)
    tp = np.where(e > 0.0, np.arctan2(-y, -x), 0.0)
    return np.stack([e, wrap_angle(tp - th), tp], axis=-1)


def polar_rhs(p: Array, u: Array) -> Array:
    """Unicycle kinematics in polar coordinates (valid for e > 0): ``(e', alpha', theta_polar')``."""
    e, a, _ = np.atleast_2d(p).T
    v, w = np.atleast_2d(u).T
    s = v * np.sin(a) / e
    return np.stack([-v * np.cos(a), -w + s, s], axis=-1)


@register
class Aicardi(Controller):
    """Aicardi et al. (1995) point-to-pose steering of the unicycle (smooth away from the goal)."""

    name = "aicardi"
    vehicle = "unicycle"
    title = ("Lyapunov polar-coordinate steering, Aicardi, Casalino, Bicchi, Balestrino, "
             "IEEE Robot. Autom. Mag. 2(1), 1995")
    Gains = AicardiGains
    smooth = True
    xi_names = ("holding",)
    gains: AicardiGains

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        if self.gains.stops_at_goal:
            self.smooth = False          # the hold switches the input off: a discontinuous law
        self._t_goal = np.zeros(0)

    def initial_state(self, q0: Array) -> Array:
        """``holding = 0``: the hold is decided from the first sample on."""
        self._t_goal = np.full(len(q0), np.nan)
        return np.zeros((len(q0), 1))

    def holding(self, q: Array, xi: Array) -> BoolArray:
        """Mask (N,): the goal tolerance holds the vehicle (always False with the tolerances at 0)."""
        g = self.gains
        if not g.stops_at_goal:
            return np.zeros(len(q), dtype=bool)
        e = np.hypot(UNICYCLE.get(q, "x"), UNICYCLE.get(q, "y"))
        th = np.abs(wrap_angle(UNICYCLE.get(q, "theta")))
        inside = (e <= g.goal_tolerance) & (th <= g.heading_tolerance)
        released = (e > g.release_factor * g.goal_tolerance) | (th > g.release_factor * g.heading_tolerance)
        return np.where(xi[:, 0] > 0.5, ~released, inside)

    def output(self, t: float, q: Array, xi: Array) -> Array:
        g = self.gains
        e, a, tp = polar_coordinates(q).T
        ca = np.cos(a)
        v = g.gamma * ca * e
        w = g.k * a + g.gamma * ca * np.sinc(a / np.pi) * (a + g.h * tp)
        hold = self.holding(q, xi)
        return np.where(hold[:, None], 0.0, np.stack([v, w], axis=-1))

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        """The hold state at ``t + dt`` (hysteresis, see the module docstring); records the first hold time."""
        hold = self.holding(q, xi)
        self._t_goal = np.where(hold & np.isnan(self._t_goal), t, self._t_goal)
        return hold[:, None].astype(float)

    def run_info(self) -> dict[str, Array]:
        """``goal_reached_time`` (first hold, NaN if none) with the tolerance on; nothing for the published law."""
        return {"goal_reached_time": self._t_goal.copy()} if self.gains.stops_at_goal else {}
