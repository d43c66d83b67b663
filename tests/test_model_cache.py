"""The compiled-model cache of nh_mujoco.physics.runner.build_model: a cached model is the fresh
compile bit for bit and the caller's own copy; every build input is part of the key; bad input
raises on every call; the cache is bounded and robots are compiled every time."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import SimOptions
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics import runner
from nh_mujoco.physics.record import StateRecorder
from nh_mujoco.physics.robots import load_robot
from nh_mujoco.physics.runner import MODEL_CACHE_SIZE, PhysicsOptions, build_model, clear_model_cache, simulate_physics

BINDING = Path(__file__).resolve().parents[1] / "examples" / "robots" / "diffbot" / "diffbot.toml"


def saved(model: mujoco.MjModel) -> bytes:
    """Every field of ``model``, as MuJoCo saves it."""
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()


@pytest.fixture
def compiles(monkeypatch):
    """The number of models compiled since the test began (from an empty cache)."""
    clear_model_cache()
    count = [0]
    compile_once = runner._compile

    def counting(*args, **kwargs):
        count[0] += 1
        return compile_once(*args, **kwargs)

    monkeypatch.setattr(runner, "_compile", counting)
    yield count
    clear_model_cache()


def test_a_cached_model_is_the_fresh_compile_bit_for_bit(compiles):
    params = get_model("car").params()
    fresh = build_model("car", PhysicsOptions(), params)
    cached = build_model("car", PhysicsOptions(), params)
    assert compiles[0] == 1 and cached is not fresh
    assert saved(cached) == saved(fresh)
    clear_model_cache()
    assert saved(build_model("car", PhysicsOptions(), params)) == saved(fresh) and compiles[0] == 2


def test_a_returned_model_is_the_callers_to_mutate(compiles):
    first = build_model("car", PhysicsOptions())
    reference = saved(first)
    first.geom_friction[:] = 7.0
    first.opt.timestep = 0.5
    first.body_mass[1] += 1.0
    again = build_model("car", PhysicsOptions())
    assert compiles[0] == 1 and saved(again) == reference


@pytest.mark.parametrize("other", [
    PhysicsOptions(friction=0.5), PhysicsOptions(friction=-0.0), PhysicsOptions(timestep=0.001),
    PhysicsOptions(integrator="rk4"), PhysicsOptions(model_overrides={"wheel_kv": 20.0}),
    PhysicsOptions(model_overrides={"solref": (0.01, 1.0)}), PhysicsOptions(model_overrides={"solref": [0.01, 1.0]}),
    PhysicsOptions(true_lengths={"l": 1.1}),
], ids=repr)
def test_every_build_input_is_part_of_the_key(compiles, other):
    params = get_model("car").params()
    base = build_model("car", PhysicsOptions(), params)
    changed = build_model("car", other, params)
    assert compiles[0] == 2
    assert saved(changed) == saved(runner._compile("car", other, dataclasses.asdict(params)).model())
    assert saved(changed) != saved(base)
    longer = build_model("car", PhysicsOptions(), get_model("car").params(l=1.2))   # the controller's lengths
    assert compiles[0] == 4 and longer.nbody == base.nbody and saved(longer) != saved(base)
    assert saved(build_model("unicycle", PhysicsOptions())) != saved(base)


def test_bad_input_raises_on_every_call(compiles):
    params = get_model("car").params()
    for _ in range(2):
        with pytest.raises(errors.BadParameterError, match="half the contact time constant"):
            build_model("car", PhysicsOptions(timestep=0.005), params)      # checked after compiling
        with pytest.raises(errors.BadParameterError, match="is a length of the kinematic model"):
            build_model("car", PhysicsOptions(model_overrides={"l": 1.0}), params)
        with pytest.raises(errors.BadParameterError, match="true length l must be a finite number > 0"):
            build_model("car", PhysicsOptions(true_lengths={"l": -1.0}), params)
        with pytest.raises(errors.UnknownNameError):
            build_model("car", PhysicsOptions(model_overrides={"no_such": 1.0}), params)
    assert compiles[0] == 2   # only the timestep check compiled (twice: a failed build is not kept)
    build_model("car", PhysicsOptions(timestep=0.005, model_overrides={"solref": (0.01, 1.0)}), params)


def test_the_cache_is_bounded_least_recently_used_first(compiles):
    first = PhysicsOptions(friction=0.01)
    build_model("car", first)
    for i in range(1, MODEL_CACHE_SIZE):
        build_model("car", PhysicsOptions(friction=0.01 + i))
    build_model("car", first)   # the oldest, used again: kept
    assert compiles[0] == MODEL_CACHE_SIZE
    build_model("car", PhysicsOptions(friction=0.5))   # drops friction 1.01, the least recently used
    build_model("car", first)
    assert compiles[0] == MODEL_CACHE_SIZE + 1
    build_model("car", PhysicsOptions(friction=1.01))
    assert compiles[0] == MODEL_CACHE_SIZE + 2


def test_robots_and_values_without_a_key_are_compiled_every_time(compiles):
    robot = PhysicsOptions(robot=load_robot(BINDING))
    build_model("unicycle", robot)
    build_model("unicycle", robot)
    assert compiles[0] == 2
    odd = PhysicsOptions(model_overrides={"solref": np.array([0.01, 1.0])})   # an array: no key by value
    assert saved(build_model("car", odd)) == saved(build_model("car", odd)) and compiles[0] == 4


def test_a_run_on_a_cached_model_and_its_recorded_mjcf_are_the_fresh_ones(compiles):
    ctrl = lambda: make_controller("homogeneous_tv", "car")   # noqa: E731
    q0, opt = [[0.5, 0.3, 0.2, 0.1], [-0.4, 0.2, -0.3, 0.0]], SimOptions(t_final=0.3, dt=0.01)
    runs = []
    for _ in range(2):
        rec = StateRecorder()
        runs.append((simulate_physics(ctrl(), q0, options=opt, recorder=rec), rec))
    assert compiles[0] == 1
    (a, rec_a), (b, rec_b) = runs
    assert rec_a.model_xml == rec_b.model_xml and "<mujoco" in rec_a.model_xml
    assert np.array_equal(a.q, b.q) and np.array_equal(a.u, b.u) and np.array_equal(rec_a.qpos, rec_b.qpos)
    assert {k: v.tobytes() for k, v in a.extra.items()} == {k: v.tobytes() for k, v in b.extra.items()}
    assert repr(a.metrics) == repr(b.metrics)


def test_equal_values_of_other_types_or_bits_are_other_keys(compiles):
    """0.0 == -0.0 and 1 == True == 1.0 as dict keys; the cache tells them apart (a model may differ)."""
    for friction in (0.0, -0.0):
        build_model("car", PhysicsOptions(friction=friction))
    for kv in (20, 20.0, np.float64(20.0)):
        build_model("car", PhysicsOptions(model_overrides={"wheel_kv": kv}))
    assert compiles[0] == 5
    assert np.signbit(build_model("car", PhysicsOptions(friction=-0.0)).geom_friction[0, 0]) and compiles[0] == 5


def test_the_servo_plant_is_measured_once_per_compiled_model(compiles, monkeypatch):
    measured = []
    plant_of = runner.servo_plant
    monkeypatch.setattr(runner, "servo_plant", lambda model: measured.append(1) or plant_of(model))
    ctrl = lambda: make_controller("homogeneous_tv", "car")   # noqa: E731
    for _ in range(2):
        simulate_physics(ctrl(), [0.5, 0.3, 0.2, 0.1], options=SimOptions(t_final=0.05, dt=0.01))
    assert compiles[0] == 1 and len(measured) == 1
    assert runner._compiled_model("car", PhysicsOptions(), get_model("car").params()).plant() == plant_of(
        build_model("car", PhysicsOptions(), get_model("car").params()))
