"""dm_control environments (nh_mujoco.physics.env): registry, dm_env API, named accessors, determinism."""

from __future__ import annotations

import math

import dm_env
import numpy as np
import pytest
from dm_control.rl import control

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics import env
from nh_mujoco.physics.runner import PhysicsOptions

VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def rollout(environment, steps: int, rng_seed: int = 0):
    """Random actions inside the action spec; returns the observations and rewards."""
    rng = np.random.default_rng(rng_seed)
    spec = environment.action_spec()
    obs, rewards = [environment.reset().observation["state"]], []
    for _ in range(steps):
        ts = environment.step(rng.uniform(spec.minimum, spec.maximum))
        obs.append(ts.observation["state"])
        rewards.append(ts.reward)
    return np.array(obs), np.array(rewards)


def test_every_vehicle_has_one_registered_task():
    assert tuple(env.SUITE) == VEHICLES
    assert set(env.SUITE.tagged("stabilise")) == set(VEHICLES)
    assert set(env.SUITE.tagged("trailer")) == {"car_trailer", "firetruck"}
    with pytest.raises(ValueError, match="already exists"):
        env.SUITE.add("stabilise")(env.car)   # a second task named "car"
    with pytest.raises(errors.UnknownNameError, match="unknown environment 'boat'"):
        env.load("boat")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_dm_env_api(vehicle):
    environment = env.load(vehicle, task_kwargs={"random": 3, "time_limit": 0.2})
    kin = get_model(vehicle)
    spec = environment.action_spec()
    assert spec.shape == (kin.m,) and spec.name == ",".join(kin.input_names)
    assert np.all(spec.maximum > 0) and np.all(spec.minimum == -spec.maximum)
    assert environment.observation_spec()["state"].shape == (kin.n,)
    assert environment.control_timestep() == pytest.approx(0.01)
    ts = environment.reset()
    assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None
    steps = 0
    while not ts.last():
        ts = environment.step(spec.maximum * 0.5)
        steps += 1
        assert np.all(np.isfinite(ts.observation["state"])) and 0 < ts.reward <= 1
    assert steps == 20 and ts.discount == 1.0
    # the servo layer is in the loop: v ramps at the acceleration limit towards half the speed limit
    servo = environment.task.servo
    assert servo.applied[0, 0] == pytest.approx(min(0.5 * spec.maximum[0], servo.limits.acceleration * 0.2))
    assert servo.counts["acceleration"][0] == 20                       # held back in every period
    assert environment.step(spec.maximum).step_type == dm_env.StepType.FIRST   # auto-reset after LAST


def test_same_seed_same_trajectory_other_seed_other():
    a, ra = rollout(env.load("car_trailer", task_kwargs={"random": 42}), 40)
    b, rb = rollout(env.load("car_trailer", task_kwargs={"random": 42}), 40)
    c, _ = rollout(env.load("car_trailer", task_kwargs={"random": 43}), 40)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    assert not np.allclose(a[0], c[0])


def test_initial_state_and_named_accessors():
    q0 = [0.4, -0.3, 2.9, 0.2, 3.0, -0.25]
    environment = env.load("firetruck", task_kwargs={"q0": q0})
    ts = environment.reset()
    physics = environment.physics
    assert ts.observation["state"][:3] == pytest.approx(q0[:3], abs=1e-12)
    assert ts.observation["state"] == pytest.approx(q0, abs=2e-4)
    assert physics.position() == pytest.approx(q0[:2], abs=1e-12)
    assert physics.heading() == pytest.approx(2.9, abs=1e-12)
    assert physics.steering_angle() == pytest.approx(0.2, abs=2e-4)
    assert physics.trailer_heading() == pytest.approx(wrap(3.0), abs=2e-4)   # accessors read in [-pi, pi)
    assert physics.tiller_angle() == pytest.approx(-0.25, abs=2e-4)
    assert physics.wheel_speeds() == pytest.approx([0.0, 0.0], abs=1e-6)
    assert set(physics.wheel_slip()) == {"wheel_rl", "wheel_rr", "wheel_fl", "wheel_fr",
                                         "trailer_wheel_l", "trailer_wheel_r"}
    err = get_model("firetruck").state_error(np.array([q0]))
    with pytest.raises(errors.BadParameterError, match="cannot be realised in MuJoCo"):
        # trailer folded onto the tractor
        env.load("firetruck", task_kwargs={"q0": [0.0, 0.0, 2.9, 0.0, 0.1, 0.0]}).reset()
    assert environment.task.get_reward(physics) == pytest.approx(math.exp(-np.linalg.norm(err)), abs=1e-3)
    with pytest.raises(errors.UnknownNameError, match="has no state 'theta1'"):
        env.load("car", task_kwargs={"q0": [0, 0, 0, 0]}).physics.trailer_heading()
    with pytest.raises(errors.BadShapeError, match="must have 4 values"):
        env.load("car", task_kwargs={"q0": [0, 0, 0]})


def test_heading_observation_is_unwrapped_through_a_full_turn():
    environment = env.load("unicycle", task_kwargs={"q0": [0.0, 0.0, 3.0]})
    environment.reset()
    ts = None
    for _ in range(150):                                                # 4 rad/s for 1.5 s (after the ramp)
        ts = environment.step([0.0, 4.0])
    assert ts.observation["state"][2] > 3.0 + 4.0                     # past +pi without wrapping back
    assert abs(environment.physics.heading()) <= math.pi


def test_environment_refuses_what_it_cannot_honour():
    with pytest.raises(errors.BadParameterError, match="integer multiple of the physics timestep"):
        env.load("car", task_kwargs={"control_timestep": 0.015})
    with pytest.raises(errors.BadParameterError, match="latency and noise_std"):
        env.load("car", task_kwargs={"physics_options": PhysicsOptions(latency=2)})


def test_divergence_raises_physics_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    bad = PhysicsOptions(model_overrides={"steer_kp": 1e7, "steer_force": 1e9})
    with pytest.raises(control.PhysicsError, match="does not settle: MuJoCo warning mjWARN_BADQACC"):
        env.load("car", task_kwargs={"physics_options": bad, "random": 0}).reset()
