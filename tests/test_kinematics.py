"""Vehicle models: vector fields, batch shapes, parameters, singular predicates."""

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.kinematics import MODELS, VEHICLES, get_model

RNG = np.random.default_rng(0)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_batch_shape_and_rowwise_identity(name):
    m = get_model(name)
    q = RNG.uniform(-1, 1, (7, m.n))
    u = RNG.uniform(-1, 1, (7, m.m))
    batch = m.f(q, u, t=0.3)
    assert batch.shape == (7, m.n)
    for i in range(7):
        assert np.array_equal(m.f(q[i], u[i], t=0.3), batch[i])


def test_car_curvature_and_trailer_heading():
    car = get_model("car")
    p = car.params(l=2.0)
    qd = car.f(np.array([0.0, 0.0, 0.3, 0.2]), np.array([1.5, 0.0]), p)
    assert np.allclose(qd, [1.5 * np.cos(0.3), 1.5 * np.sin(0.3), 1.5 * np.tan(0.2) / 2.0, 0.0])
    tr = get_model("car_trailer")
    qd = tr.f(np.array([0.0, 0.0, 0.5, 0.0, 0.1]), np.array([2.0, 0.0]), tr.params(d=0.5))
    assert np.isclose(qd[tr.index("theta1")], 2.0 * np.sin(0.4) / 0.5)


def test_firetruck_trailer_axle_moves_along_its_steered_wheels():
    """theta1' of (6.34) is the no-slip constraint of the tiller axle (l1 behind the hitch)."""
    ft = get_model("firetruck")
    p = ft.params(l1=1.7)
    for _ in range(50):
        q = RNG.uniform(-1, 1, 6)
        u = RNG.uniform(-1, 1, 3)
        qd = ft.f(q, u, p)
        th0, th1, ph1 = q[ft.index("theta0")], q[ft.index("theta1")], q[ft.index("phi1")]
        hitch_vel = u[0] * np.array([np.cos(th0), np.sin(th0)])
        axle_vel = hitch_vel + p.l1 * qd[ft.index("theta1")] * np.array([np.sin(th1), -np.cos(th1)])
        normal = np.array([-np.sin(th1 + ph1), np.cos(th1 + ph1)])
        assert abs(axle_vel @ normal) < 1e-12


def test_params_validation_messages():
    with pytest.raises(errors.BadParameterError, match="parameter 'l' of model car must be > 0, got -1.0"):
        get_model("car").params(l=-1)
    with pytest.raises(errors.UnknownNameError, match="unknown parameter of model car 'wheelbase'; allowed: l"):
        get_model("car").params(wheelbase=2)
    with pytest.raises(errors.NonFiniteError, match="must be finite"):
        get_model("car_trailer").params(d="nan")
    with pytest.raises(errors.UnknownNameError, match="unknown vehicle 'bicycle'; allowed: .*unicycle"):
        get_model("bicycle")


def test_steering_singular_set():
    for name in ("car", "car_trailer"):
        m = VEHICLES[name]
        ss = m.singular_sets["steering"]
        q = np.zeros((3, m.n))
        q[:, m.index("phi")] = [0.3, np.pi / 2, -np.pi / 2]
        assert ss.inside(q, m.params()).tolist() == [False, True, True]
        q2 = q.copy()
        q2[0, m.index("phi")] = 1.7   # stepped over pi/2 without landing on it
        assert ss.crossed(q[:1], q2[:1], m.params()).tolist() == [True]


def test_state_error_wraps_angles():
    m = get_model("unicycle")
    e = m.state_error(np.array([0.1, 0.0, 2 * np.pi + 0.2]))
    assert np.allclose(e, [0.1, 0.0, 0.2])


def test_wrap_angle_keeps_small_angles_exact():
    from nh_mujoco.kinematics import wrap_angle
    assert wrap_angle(3.5e-26) == 3.5e-26
    assert wrap_angle(-1e-300) == -1e-300
    assert np.allclose(wrap_angle(np.array([np.pi, 3 * np.pi + 0.1, -np.pi - 0.1])),
                       [-np.pi, -np.pi + 0.1, np.pi - 0.1])


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_abs_max_is_the_stacked_reduction(k):
    """abs_max (the angle part of error_parts) has the values of np.max(np.abs(np.stack)) bit for bit:
    NaN wherever a column is NaN, +0 for signed zeros, on 1-D to 3-D columns."""
    from nh_mujoco.kinematics.base import abs_max
    for shape in ((9,), (4, 7), (3, 5, 6)):
        cols = [RNG.standard_normal(shape) * 10.0 ** RNG.integers(-5, 5, shape) for _ in range(k)]
        for c in cols:
            c.flat[RNG.integers(c.size)] = np.nan
            c.flat[RNG.integers(c.size)] = -0.0
            c.flat[RNG.integers(c.size)] = -np.inf
        cols[0][RNG.random(shape) < 0.3] = -0.0
        expected = np.max(np.abs(np.stack(cols, axis=-1)), axis=-1)
        assert abs_max(cols).tobytes() == expected.tobytes()


def test_margin_of_is_the_promoted_float_margin():
    """SingularSet.margin_of: np.asarray(margin(np.atleast_2d(q)), dtype=float) for every kind of state and
    margin: a float64 ndarray of the margin's values, the law's margin called on a 2-D state."""
    from nh_mujoco.kinematics import SingularSet

    class Sub(np.ndarray):
        pass

    seen = []
    outputs = {"float": lambda q: np.cos(q[:, 0]), "int": lambda q: (q[:, 0] > 0).astype(int),
               "float32": lambda q: q[:, 0].astype(np.float32), "list": lambda q: q[:, 0].tolist(),
               "sub": lambda q: np.cos(q[:, 0]).view(Sub), "swapped": lambda q: q[:, 0].astype(">f8")}
    for kind, out in outputs.items():
        ss = SingularSet("s", lambda q, p, out=out: seen.append(q) or out(q), "test")
        for q in ([0.3, -0.2], np.array([0.3, -0.2]), np.array([[0.3, 1.0], [-0.2, 2.0]]),
                  np.array([[0.3, 1.0]]).view(Sub)):
            expected = np.asarray(out(np.atleast_2d(q)), dtype=float)
            got = ss.margin_of(q, None)
            assert type(got) is np.ndarray and got.dtype == np.float64 and got.tobytes() == expected.tobytes(), kind
            assert seen[-1].ndim == 2
