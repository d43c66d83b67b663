"""A batch whose rows have their own gains (controllers.grouped): each row is, bit for bit, the same run
alone, in the ideal loop (sampled and continuous) and in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.grouped import grouped
from nh_mujoco.ideal import SimOptions
from nh_mujoco.ideal import simulate as simulate_ideal

CASES = [  # law, vehicle, the gain varied, its values, a batch of q0
    ("sstsmc", "car", "k_return", (0.5, 1.0, 2.0), [[0.3, 0.4, 0.2, 0.5], [0.5, -0.5, 0.1, 0.2], [1, 0, 0, 0.1],
                                                   [0.2, 0.1, 0.1, 0.3]]),
    ("astolfi", "car_trailer", "k", (0.5, 1.0), [[-1.0, 0.5, -0.3, 0.1, -0.2], [0.5, 0.2, 0.1, 0.0, 0.1],
                                                [1.0, -0.5, 0.2, 0.1, 0.0]]),
    ("aicardi", "unicycle", "gamma", (1.0, 3.0), [[1, 1, 0.5], [-1, 0.5, 2], [0.5, -1, -1]]),
]


def _grouped(law, vehicle, key, values, n):
    members = [make_controller(law, vehicle, gains={key: v}) for v in values]
    rows = [np.arange(n)[np.arange(n) % len(values) == g] for g in range(len(values))]
    return grouped(members, rows), rows


def _alone(law, vehicle, key, values, q0, rows, opt):
    out = [None] * len(q0)
    for g, r in enumerate(rows):
        for i in r:
            out[i] = simulate_ideal(make_controller(law, vehicle, gains={key: values[g]}), q0[i], options=opt).run(0)
    return out


@pytest.mark.parametrize("law, vehicle, key, values, q0", CASES, ids=[c[0] for c in CASES])
def test_grouped_rows_equal_their_runs_alone_in_the_ideal_loop(law, vehicle, key, values, q0):
    q0 = np.asarray(q0, dtype=float)
    opt = SimOptions(t_final=4.0, dt=0.01)
    ctrl, rows = _grouped(law, vehicle, key, values, len(q0))
    batch = simulate_ideal(ctrl, q0, options=opt)
    for i, alone in enumerate(_alone(law, vehicle, key, values, q0, rows, opt)):
        r = batch.run(i)
        assert np.array_equal(r.q, alone.q) and np.array_equal(r.u, alone.u)
        assert r.status == alone.status
        np.testing.assert_equal(r.metrics, alone.metrics)


def test_grouped_rows_in_mujoco_and_no_continuous_mode():
    from nh_mujoco.physics.runner import simulate_physics
    q0 = np.array([[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]])
    from nh_mujoco.kinematics.chained import CHAINED
    q0 = CHAINED["car"].from_chained(q0, make_controller("homogeneous_tv", "car").model_params)
    values = (0.5, 1.0)
    ctrl, rows = _grouped("homogeneous_tv", "car", "k1", values, 2)
    with pytest.raises(errors.BadParameterError, match="mode 'continuous' needs a smooth law"):
        simulate_ideal(ctrl, q0, options=SimOptions(t_final=2.0, dt=0.01, mode="continuous"))
    opt = SimOptions(t_final=1.0, dt=0.01)
    phys = simulate_physics(ctrl, q0, options=opt)
    for g, r in enumerate(rows):
        for i in r:
            alone = simulate_physics(make_controller("homogeneous_tv", "car", gains={"k1": values[g]}), q0[i],
                                     options=opt).run(0)
            assert np.array_equal(phys.run(i).q, alone.q) and np.array_equal(phys.run(i).u, alone.u)


def test_grouped_refuses_mixed_laws_models_and_row_sets():
    a = make_controller("sstsmc", "car")
    with pytest.raises(errors.BadParameterError, match="one law"):
        grouped([a, make_controller("astolfi", "car")], [[0], [1]])
    with pytest.raises(errors.BadParameterError, match="one law"):
        grouped([a, make_controller("sstsmc", "car", model_params={"l": 1.2})], [[0], [1]])
    with pytest.raises(errors.BadParameterError, match="each exactly once"):
        grouped([a, make_controller("sstsmc", "car", gains={"k1": 2.0})], [[0, 1], [1]])
    ctrl = grouped([a], [[0, 1]])
    with pytest.raises(errors.BadShapeError, match="covers 2 rows, got a batch of 3"):
        ctrl.reset(np.zeros((3, 4)), 0.01)


def _gain_set_law(describe_gain: bool):
    """homogeneous_tv on the car with a singular set x = k1 that depends on its gain (a user's law may
    have one): described with or without the gain's value."""
    from nh_mujoco.controllers.baselines_chained import HOMOGENEOUS_TV
    from nh_mujoco.kinematics import SingularSet

    base = HOMOGENEOUS_TV["car"]

    class GainSet(base):
        def singular_sets(self):
            k1 = self.gains.k1
            return (SingularSet("x_at_k1", lambda q, p: self.model.get(q, "x") - 0.5 * k1,
                                f"x = k1 / 2 = {0.5 * k1:g}" if describe_gain else "x = k1 / 2"),)
    return GainSet


def test_grouped_rows_whose_singular_sets_depend_on_the_gains_stop_as_alone():
    law = _gain_set_law(describe_gain=False)
    values = (0.5, 1.0, 1.6)
    q0 = np.array([[0.9, 0.0, 0.1, 0.0], [0.9, 0.0, 0.1, 0.0], [0.9, 0.0, 0.1, 0.0]])
    ctrl = grouped([law(gains=law.Gains(k1=v)) for v in values], [[0], [1], [2]])
    opt = SimOptions(t_final=3.0, dt=0.01)
    batch = simulate_ideal(ctrl, q0, options=opt)
    statuses = []
    for i, v in enumerate(values):
        alone = simulate_ideal(law(gains=law.Gains(k1=v)), q0[i], options=opt).run(0)
        r = batch.run(i)
        assert np.array_equal(r.q, alone.q) and r.status == alone.status and r.stop_reason == alone.stop_reason
        statuses.append(r.status)
    # x starts at 0.9: within 3 s it crosses k1/2 = 0.8, not 0.25 or 0.5 (each row its own set)
    assert statuses.count("singular") >= 1 and statuses.count("singular") < len(values), statuses


def test_grouped_refuses_singular_sets_described_by_the_gains():
    law = _gain_set_law(describe_gain=True)
    with pytest.raises(errors.BadParameterError, match="depend on its gains"):
        grouped([law(gains=law.Gains(k1=0.5)), law(gains=law.Gains(k1=1.0))], [[0], [1]])


def test_simulate_many_runs_gains_with_differently_described_sets_as_separate_batches():
    from nh_mujoco.controllers.base import REGISTRY
    from nh_mujoco.runs import RunConfig
    from nh_mujoco.runs.execute import simulate, simulate_many

    law = _gain_set_law(describe_gain=True)
    law.name = "test_gain_set"
    REGISTRY.setdefault("test_gain_set", {})["car"] = law
    try:
        configs = [RunConfig.build("car", "test_gain_set", q0=[0.9, 0.0, 0.1, 0.0], backend="kinematic",
                                   settings={"k1": v, "t_final": 2.0}) for v in (1.0, 1.6)]
        together = simulate_many(configs)
        for config, run in zip(configs, together, strict=True):
            alone = simulate(config)
            assert np.array_equal(run.result.q, alone.result.q)
            assert list(run.result.stop_reason) == list(alone.result.stop_reason)
        assert together[1].result.status[0] == "singular" and "0.8" in together[1].result.stop_reason[0]
    finally:
        REGISTRY.pop("test_gain_set")
