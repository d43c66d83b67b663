"""The intermediate ideal plants of the error budget: the servo layer's limits and a fitted actuator lag.

Stage ``servo_limits`` of :func:`nh_mujoco.comparison.compare` is the ideal kinematic plant driven by the servo
layer's *applied* command: :class:`ServoAdapter` wraps the law and the servo of the MuJoCo run
(``nh_mujoco.servo``, on the :class:`~nh_mujoco.servo.ServoPlant` measured from the compiled model),
so every limit the servo applies in kinematic terms (speed, acceleration, yaw rate and acceleration,
steering and tiller range and rate, the wheel-speed scaling that keeps the path curvature, the command
timeout) acts exactly as in the physics run, and nothing else does.

Stage ``actuator_lag`` adds a first-order lag per input, ``z' = (u_applied - z) / tau`` with the plant driven by
``z`` (:func:`lagged_model`: an augmented :class:`~nh_mujoco.kinematics.Model` whose extra states are
the lagged inputs, starting at rest, as the physics run does).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller
from nh_mujoco.kinematics import Model, SingularSet
from nh_mujoco.servo import Servo

# Limits that act on the ctrl vector only (after the kinematic command is formed): they do not change
# ``Servo.applied``, so they do not make stage servo_limits differ from the ideal reference; they act in
# stage mujoco.
ACTUATOR_ONLY_LIMITS = ("ctrlrange",)


class ServoAdapter(Controller):
    """Controller ``law`` followed by the servo layer's limiting, in kinematic terms.

    ``step(t, q)`` returns the servo's applied command (``Servo.applied``) for the law's command, the
    servo seeing the ideal state as its measurement and no wheel encoders (the wheel-speed integral
    trim is a physical loop, stage ``mujoco``).  In a period where no limit acted the law's command is
    returned unchanged: the servo rebuilds a steering rate as ``(end - start) / dt`` of its angle
    command, which equals the command only to rounding (~1e-16), and a limit that did not act must not
    change the run (so stage ``servo_limits`` with limits that never act IS the ideal reference, bit
    for bit).  A non-finite command is passed through, so the run stops as ``diverged`` as in the
    physics runner.

    ``model``: the plant the adapter's rows are states of (default: the law's model); for the lagged
    plant of :func:`lagged_model` the law and the servo see its first ``law.model.n`` columns.
    """

    def __init__(self, law: Controller, servo: Servo, model: Model | None = None):
        if servo.model.name != law.model.name:
            raise errors.BadParameterError(f"servo of {servo.model.name!r} cannot drive law {law.name!r} "
                                           f"on {law.model.name!r}")
        # the adapter takes the law's identity per instance (Controller declares these per class)
        self.vehicle = law.vehicle  # type: ignore[misc]
        super().__init__(gains=law.gains, model_params=law.model_params)
        self.name = law.name  # type: ignore[misc]
        self.title = law.title  # type: ignore[misc]
        self.law, self.servo = law, servo
        self.n = law.model.n
        if model is not None:
            self.model = model
        self.acted = np.zeros(0, dtype=bool)

    def singular_sets(self) -> tuple[SingularSet, ...]:
        return self.law.singular_sets()

    def run_info(self) -> dict[str, np.ndarray]:
        return self.law.run_info()

    def goal_state(self) -> np.ndarray:
        """The law's goal state (a goal pose's), with the lagged plant's extra states at rest (0)."""
        goal = np.zeros(self.model.n)
        goal[:self.n] = self.law.goal_state()
        return goal

    def reset(self, q0: np.ndarray, dt: float, t0: float = 0.0) -> None:
        q0 = np.atleast_2d(np.asarray(q0, dtype=float))
        super().reset(q0, dt, t0)
        self.law.reset(q0[:, :self.n], dt, t0)
        self.servo.reset(q0[:, :self.n], dt, t0)
        self.acted = np.zeros(len(q0), dtype=bool)

    def step(self, t: float, q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(q)[:, :self.n]
        u = self.law.step(t, q)
        self.servo.command(t, q, u)
        acted = np.zeros(len(q), dtype=bool)
        for name, flag in self.servo.flags.items():
            if name not in ACTUATOR_ONLY_LIMITS:
                acted |= flag
        self.acted = acted
        applied = self.servo.applied
        assert applied is not None      # set by command()
        return np.where(acted[:, None], applied, u)


@dataclasses.dataclass(frozen=True)
class LaggedModel(Model):
    """A vehicle model with first-order lagged inputs appended to its state.

    The state is ``(q, z)``: ``q`` the vehicle's state (its names first, so the vehicle's singular sets
    and readers work on the augmented rows unchanged), ``z`` the lagged inputs (``<input>_lag``) of the
    inputs with ``tau > 0``; inputs with ``tau == 0`` drive the plant directly.  The lag states are
    not part of the regulation target: :meth:`state_error` is zero in them, so verdicts and error
    norms are those of the vehicle's state.
    """

    base_n: int = 0
    taus: tuple[float, ...] = ()

    def state_error(self, q: np.ndarray, goal: np.ndarray | None = None) -> np.ndarray:
        e = super().state_error(q, goal)
        e[..., self.base_n:] = 0.0
        return e


def lagged_model(base: Model, tau: Mapping[str, float]) -> LaggedModel:
    """``base`` with each input ``name`` passed through ``z' = (u - z) / tau[name]`` (``tau`` [s] >= 0;
    0: no lag on that input).  Unknown or missing input names and negative or non-finite taus raise."""
    for name in tau:
        if name not in base.input_names:
            raise errors.unknown_name(f"input of {base.name}", name, base.input_names)
    taus = []
    for name in base.input_names:
        if name not in tau:
            raise errors.BadParameterError(f"lag tau of input {name!r} of {base.name} is missing")
        val = float(tau[name])
        if not (math.isfinite(val) and val >= 0):
            raise errors.BadParameterError(f"lag tau of input {name!r} must be a finite number >= 0 [s], got {val!r}")
        taus.append(val)
    cols = np.array([c for c, val in enumerate(taus) if val > 0], dtype=int)
    tau_arr = np.array([taus[c] for c in cols])
    n = base.n
    f = base.rhs

    def rhs(t: float, qa: np.ndarray, u: np.ndarray, p: Any) -> np.ndarray:
        z = qa[:, n:]
        u_eff = u.copy()
        u_eff[:, cols] = z
        dq = f(t, qa[:, :n], u_eff, p)
        return np.concatenate([dq, (u[:, cols] - z) / tau_arr], axis=1)

    names = tuple(f"{base.input_names[c]}_lag" for c in cols)
    return LaggedModel(name=f"{base.name}+lag", title=f"{base.title}, inputs through a first-order lag",
                       state_names=base.state_names + names, input_names=base.input_names,
                       params_cls=base.params_cls, rhs=rhs, singular_sets=base.singular_sets,
                       angle_states=base.angle_states, steering_states=base.steering_states,
                       vehicle=base.vehicle, equilibrium=None, base_n=n, taus=tuple(taus))


def lag_substeps(taus: Sequence[float], dt: float, substeps: int) -> int:
    """RK4 substeps per control period for a lagged plant: at least ``substeps`` and enough that the
    step is <= tau / 2 for the fastest lag (RK4 on ``z' = -z / tau`` then errs by < 3e-4 per step
    relative; it is unstable beyond h = 2.78 tau)."""
    positive = [t for t in taus if t > 0]
    if not positive:
        return substeps
    return max(substeps, int(math.ceil(2.0 * dt / min(positive) - 1e-9)))
