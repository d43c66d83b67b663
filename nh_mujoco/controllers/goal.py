"""Any goal pose: a law designed to park at the origin, run to a goal (x, y, heading) elsewhere.

    ctrl = in_goal_frame(make_controller("aicardi", "unicycle"), (2.0, -1.0, 0.5))
    ideal.simulate(ctrl, q0)          # q0 in the world frame; the run parks at (2, -1) facing 0.5 rad

The law sees every state in the goal's frame (``Model.to_goal_frame``: the position relative to the
goal in the goal's axes, each heading minus the goal heading, the steering angles unchanged) and its
inputs (speeds, rates in the body frame) go to the plant unchanged; its singular sets are checked on
the goal-frame state, as the law meets them; the verdict measures the error to the goal state
(:meth:`~nh_mujoco.controllers.base.Controller.goal_state`). A law run to goal (0, 0, 0) is not wrapped
(the run is the law's own, bit for bit).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nh_mujoco.controllers.base import Controller
from nh_mujoco.kinematics import SingularSet
from nh_mujoco.kinematics.base import Array


class _GoalFrame(Controller):
    """The methods of a law run to a goal pose (its class attributes are the law's: :func:`in_goal_frame`)."""

    inner: Controller
    pose: tuple[float, float, float]

    def _local(self, q: Array) -> Array:
        return self.model.to_goal_frame(q, self.pose)

    def initial_state(self, q0: Array) -> Array:
        return self.inner.initial_state(self._local(q0))

    def output(self, t: float, q: Array, xi: Array) -> Array:
        return self.inner.output(t, self._local(q), xi)

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return self.inner.xi_rate(t, self._local(q), xi)

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        return self.inner.update(t, self._local(q), xi, u, dt)

    def run_info(self) -> dict[str, Array]:
        return self.inner.run_info()

    def goal_state(self) -> Array:
        return self.model.goal_state(self.pose)

    def singular_sets(self) -> tuple[SingularSet, ...]:
        """The law's singular sets, on the state it sees (the goal frame)."""
        return tuple(SingularSet(s.name, self._margin(s), f"{s.description} (in the goal frame)",
                                 domain=s.domain, tol=s.tol) for s in self.inner.singular_sets())

    def _margin(self, s: SingularSet) -> Any:
        def margin(q: Array, params: Any) -> Array:
            return np.asarray(s.margin(self._local(q), params), dtype=float)
        return margin

    def config(self) -> dict[str, Any]:
        return {**self.inner.config(), "goal": list(self.pose)}


def in_goal_frame(ctrl: Controller, pose: Any) -> Controller:
    """``ctrl`` run to goal pose ``pose`` = (x, y, heading) [m, m, rad] (module docstring); ``ctrl``
    itself for the origin. BadParameterError for a model without a pose or a malformed pose."""
    goal = ctrl.model.check_goal_pose(pose)
    if goal == (0.0, 0.0, 0.0):
        return ctrl
    law = type(ctrl)
    cls: Any = type(f"GoalFrame{law.__name__}", (_GoalFrame,),
                    {"name": law.name, "vehicle": law.vehicle, "title": law.title, "Gains": law.Gains,
                     "xi_names": law.xi_names})
    out: _GoalFrame = cls(gains=ctrl.gains, model_params=ctrl.model_params)
    out.inner, out.pose = ctrl, goal
    out.smooth = ctrl.smooth
    return out
