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
