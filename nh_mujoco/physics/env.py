"""dm_control environments: stabilise each vehicle at the origin through the servo layer.

    from nh_mujoco.physics import env
    environment = env.load("car", task_kwargs={"random": 0})
    ts = environment.reset()
    ts = environment.step([0.5, 0.0])      # kinematic inputs (v, phi_rate), not actuator controls

Physics / Task / Environment kept apart as in dm_control's suite (docs/style.md, item 4):

* :class:`VehiclePhysics` (a ``dm_control.mujoco.Physics``) has named accessors for the kinematic
  state (``position``, ``heading``, ``steering_angle``, ``trailer_heading``, ``tiller_angle``,
  ``kinematic_state``) and the wheels (``wheel_speeds``, ``wheel_slip``), all through
  ``nh_mujoco.physics.state`` (by name, never by index);
* :class:`Stabilise` (a ``dm_control.suite.base.Task``): observation ``state`` = the measured
  kinematic state (headings unwrapped), action = the kinematic inputs, which go through the servo
  layer (its limits and counters: ``task.servo``); reward ``exp(-|q - q*|)`` (angles wrapped), in
  (0, 1]; an episode ends early (discount 0) if the chassis tips over;
* ``control.Environment`` with ``control_timestep`` = the servo's period (an integer multiple of the
  physics timestep, else the runner's BadParameterError) and ``legacy_step=False`` (plain
  ``mj_step(nstep=k)``, as ``nh_mujoco.physics.runner``).

The four tasks (one per vehicle) are registered in :data:`SUITE`, a ``TaggedTasks`` container (a
second task of the same name raises ``ValueError``). The initial state is ``q0`` if given, else drawn
from the task's ``random``; it is placed and settled as in the runner (``runner.settle``).
"""

from __future__ import annotations

import collections
import math
import os
from typing import Any, Callable, Mapping

import numpy as np

# dm_control picks its GL backend at import; headless machines have no display for GLFW (its default)
os.environ.setdefault("MUJOCO_GL", "egl")

from dm_control import mujoco as dm_mujoco  # noqa: E402
from dm_control.mujoco import wrapper  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_control.suite import base  # noqa: E402
from dm_control.utils import containers  # noqa: E402
from dm_env import specs  # type: ignore[import-untyped]

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics.runner import TIP_LIMIT_DEG, LoopEngine, PhysicsOptions, build_model, settle, steps_per_period
from nh_mujoco.physics.state import VehicleState, WheelContacts, servo_plant
from nh_mujoco.servo import Servo, make_servo

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 20.0
DEFAULT_CONTROL_TIMESTEP = 0.01
# half-widths of the random initial state, by state name (positions [m], angles [rad])
_SPREAD = {"x": 1.0, "y": 1.0, "theta": 0.5, "theta0": 0.5, "phi": 0.3, "phi0": 0.3, "theta1": 0.3, "phi1": 0.3}


class VehiclePhysics(dm_mujoco.Physics):
    """A vehicle's physics with named accessors for its kinematic state (``nh_mujoco.physics.state``)."""

    def _reload_from_data(self, data: Any) -> None:
        super()._reload_from_data(data)
        self.vehicle_state = VehicleState(self.model.ptr)
        self.contacts = WheelContacts(self.model.ptr)

    def _qpos(self) -> np.ndarray:
        return np.array(self.data.qpos)[None]

    def kinematic_state(self, previous: np.ndarray | None = None) -> np.ndarray:
        """Measured kinematic state (n,), in the kinematic model's order; headings continuous against
        ``previous`` (n,) if given, else in [-pi, pi)."""
        prev = None if previous is None else np.asarray(previous, dtype=float)[None]
        q: np.ndarray = self.vehicle_state.read(self._qpos(), previous=prev)[0]
        return q

    def position(self) -> np.ndarray:
        """(x, y) of site ``ref`` [m]."""
        x, y, _ = self.vehicle_state.pose(self._qpos())
        return np.array([x[0], y[0]])

    def heading(self) -> float:
        """Heading of the chassis (tractor) in [-pi, pi) [rad]."""
        return float(self.vehicle_state.pose(self._qpos())[2][0])

    def _state(self, name: str) -> float:
        kin = self.vehicle_state.kin
        if name not in kin.state_names:
            raise errors.UnknownNameError(f"the {kin.name} has no state {name!r}; it has {', '.join(kin.state_names)}")
        return float(kin.get(self.kinematic_state(), name))

    def steering_angle(self) -> float:
        """Bicycle-equivalent front steering angle [rad] (car family)."""
        kin = self.vehicle_state.kin
        if not kin.steering_states:
            raise errors.UnknownNameError(f"the {kin.name} has no steering")
        return self._state(kin.steering_states[0])

    def trailer_heading(self) -> float:
        """Trailer heading theta1 = heading + hitch angle [rad] (car_trailer, firetruck)."""
        return self._state("theta1")

    def tiller_angle(self) -> float:
        """Tiller angle phi1 [rad] (firetruck)."""
        return self._state("phi1")

    def wheel_speeds(self) -> np.ndarray:
        """Driven-wheel spin rates (left, right) [rad/s]."""
        speeds: np.ndarray = self.vehicle_state.wheel_speeds(np.array(self.data.qvel)[None])[0]
        return speeds

    def wheel_slip(self) -> dict[str, float]:
        """Slip speed of every wheel's contact point [m/s] (last physics step), by wheel name."""
        slip, _ = self.contacts.read(np.array(self.data.sensordata)[None])
        return {w: float(s) for w, s in zip(self.contacts.wheels, slip[0], strict=False)}

    def uprightness(self) -> float:
        return float(self.vehicle_state.uprightness(self._qpos())[0])


class Stabilise(base.Task):
    """Drive the vehicle to the origin (x = y = 0, headings and steering 0) from ``q0``.

    Args:
      vehicle: the kinematic model name.
      control_timestep: the servo's period [s] (the environment's control timestep).
      q0: initial kinematic state (n,); None = drawn uniformly from +-1 m in x, y, +-0.5 rad in the
        heading, +-0.3 rad in the steering angles and the hitch angle, from ``random``.
      physics_options: the servo limits and settle time (``PhysicsOptions.servo``, ``settle_time``).
      random: seed or ``numpy.random.RandomState`` (dm_control convention).
    """

    def __init__(self, vehicle: str, control_timestep: float, q0: Any = None,
                 physics_options: PhysicsOptions | None = None, random: Any = None):
        super().__init__(random=random)
        self.kin = get_model(vehicle)
        self.options = PhysicsOptions() if physics_options is None else physics_options
        self.control_timestep = float(control_timestep)
        self._q0 = None if q0 is None else self._check_q0(q0)
        self.servo: Servo | None = None     # made by initialize_episode
        self._q: np.ndarray | None = None   # the measured state after the last step

    def _check_q0(self, q0: Any) -> np.ndarray:
        q = np.asarray(q0, dtype=float)
        if q.shape != (self.kin.n,):
            raise errors.BadShapeError(f"q0 for {self.kin.name} must have {self.kin.n} values "
                                       f"({', '.join(self.kin.state_names)}), got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise errors.NonFiniteError(f"q0 must be finite, got {q.tolist()}")
        return q

    def sample_q0(self) -> np.ndarray:
        """A random initial state from the task's ``random`` (see the class docstring)."""
        half = np.array([_SPREAD[name] for name in self.kin.state_names])
        q: np.ndarray = self.random.uniform(-half, half)
        if "theta1" in self.kin.state_names:  # the hitch angle is what is spread, not the trailer heading
            q[self.kin.index("theta1")] += q[self.kin.index(self.kin.state_names[2])]
        return q

    def initialize_episode(self, physics: VehiclePhysics) -> None:
        q0 = self.sample_q0() if self._q0 is None else self._q0
        model = physics.model.ptr
        self.servo = servo = make_servo(servo_plant(model), self.options.servo)
        servo.reset(q0[None], self.control_timestep)
        engine = LoopEngine(model, 1, [physics.data.ptr])
        steps = int(round(self.options.settle_time / model.opt.timestep))
        q, failed = settle(engine, physics.vehicle_state, servo, q0[None], steps)
        if failed:
            raise control.PhysicsError(f"the initial state {q0.tolist()} does not settle: {failed[0]}")
        self._q = q[0]
        super().initialize_episode(physics)

    def action_spec(self, physics: VehiclePhysics) -> specs.BoundedArray:
        """The kinematic inputs, bounded by the servo limits (the servo counts what exceeds them)."""
        lim = self.options.servo
        bound = {"v": lim.speed, "omega": lim.yaw_rate, "phi_rate": lim.steer_rate, "phi0_rate": lim.steer_rate,
                 "phi1_rate": lim.tiller_rate}
        hi = np.array([bound[name] for name in self.kin.input_names])
        return specs.BoundedArray(shape=(self.kin.m,), dtype=float, minimum=-hi, maximum=hi,
                                  name=",".join(self.kin.input_names))

    def before_step(self, action: Any, physics: VehiclePhysics) -> None:
        action = np.asarray(getattr(action, "continuous_actions", action), dtype=float)
        assert self.servo is not None and self._q is not None, "initialize_episode comes first"
        ctrl = self.servo.command(physics.data.time, self._q[None], action[None],
                                  wheel_speeds=physics.wheel_speeds()[None])
        physics.set_control(ctrl[0])

    def after_step(self, physics: VehiclePhysics) -> None:
        self._q = physics.kinematic_state(previous=self._q)
        super().after_step(physics)

    def observation_spec(self, physics: VehiclePhysics) -> collections.OrderedDict[str, Any]:
        return collections.OrderedDict(state=specs.Array((self.kin.n,), float, name=",".join(self.kin.state_names)))

    def get_observation(self, physics: VehiclePhysics) -> collections.OrderedDict[str, Any]:
        q = physics.kinematic_state() if self._q is None else self._q
        return collections.OrderedDict(state=q.copy())

    def get_reward(self, physics: VehiclePhysics) -> float:
        q = physics.kinematic_state() if self._q is None else self._q
        err = self.kin.state_error(q[None], self.kin.goal())[0]
        return float(np.exp(-np.linalg.norm(err)))

    def get_termination(self, physics: VehiclePhysics) -> float | None:
        if physics.uprightness() < math.cos(math.radians(TIP_LIMIT_DEG)):
            return 0.0
        return None


def _environment(vehicle: str, time_limit: float, control_timestep: float, q0: Any,
                 physics_options: PhysicsOptions | None, random: Any,
                 environment_kwargs: Mapping[str, Any] | None) -> control.Environment:
    opts = PhysicsOptions() if physics_options is None else physics_options
    opts.validate(get_model(vehicle).state_names)
    if opts.latency or any(opts.noise_std.values()):
        raise errors.BadParameterError("the dm_control environments observe the true state: latency and noise_std "
                                       "belong to nh_mujoco.physics.runner (add them in the agent)")
    steps_per_period(control_timestep, opts.timestep)
    physics = VehiclePhysics.from_model(wrapper.MjModel(build_model(vehicle, opts)))
    task = Stabilise(vehicle, control_timestep, q0=q0, physics_options=opts, random=random)
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=control_timestep,
                               legacy_step=False, **(environment_kwargs or {}))


def _task_factory(vehicle: str) -> Callable[..., control.Environment]:
    def factory(time_limit: float = DEFAULT_TIME_LIMIT, control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
                q0: Any = None, physics_options: PhysicsOptions | None = None, random: Any = None,
                environment_kwargs: Mapping[str, Any] | None = None) -> control.Environment:
        return _environment(vehicle, time_limit, control_timestep, q0, physics_options, random, environment_kwargs)
    factory.__name__ = factory.__qualname__ = vehicle
    factory.__doc__ = f"Stabilise the {vehicle} at the origin (see :class:`Stabilise`)."
    return factory


unicycle = SUITE.add("stabilise", "diff_drive")(_task_factory("unicycle"))
car = SUITE.add("stabilise", "ackermann")(_task_factory("car"))
car_trailer = SUITE.add("stabilise", "ackermann", "trailer")(_task_factory("car_trailer"))
firetruck = SUITE.add("stabilise", "ackermann", "trailer")(_task_factory("firetruck"))


def load(vehicle: str, task_kwargs: Mapping[str, Any] | None = None,
         environment_kwargs: Mapping[str, Any] | None = None) -> control.Environment:
    """The stabilisation environment of ``vehicle``; ``task_kwargs``: ``time_limit``, ``control_timestep``,
    ``q0``, ``physics_options``, ``random``; ``environment_kwargs`` go to ``control.Environment``."""
    if vehicle not in SUITE:
        raise errors.unknown_name("environment", vehicle, SUITE)
    return SUITE[vehicle](environment_kwargs=environment_kwargs, **(task_kwargs or {}))
