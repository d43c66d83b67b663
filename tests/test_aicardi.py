"""Aicardi et al. (1995) unicycle baseline: polar coordinates, Lyapunov identity, thesis ICs."""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.aicardi import polar_coordinates, polar_rhs
from nh_mujoco.ideal import simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import CHAINED

UNI = get_model("unicycle")
CH = CHAINED["unicycle"]
# ch. 5: (x1, x2, x3) = (theta, x, y) = (2, -1, 1); ch. 6 (chained): (1, 2, -4) and (2, -4, 3)
CHAINED_IC = np.array([[1.0, 2.0, -4.0], [2.0, -4.0, 3.0]])
THESIS_Q0 = np.vstack([[-1.0, 1.0, 2.0], CH.from_chained(CHAINED_IC, UNI.params())])


def test_chained_initial_conditions_convert_both_ways():
    assert np.allclose(CH.to_chained(THESIS_Q0[1:], UNI.params()), CHAINED_IC, atol=1e-12)
    assert np.allclose(THESIS_Q0[1], [-2.28527933, 3.84415119, 1.0])
    assert np.allclose(THESIS_Q0[2], [4.39247963, -2.3887492, 2.0])


@pytest.mark.parametrize("gains, message", [
    ({"gamma": 0}, "parameter 'gamma' of controller aicardi on unicycle must be > 0, got 0.0"),
    ({"k": -1}, "parameter 'k' of controller aicardi on unicycle must be > 0, got -1.0"),
    ({"h": -0.1}, "parameter 'h' of controller aicardi on unicycle must be > 0, got -0.1"),
])
def test_gains_validation_messages(gains, message):
    with pytest.raises(errors.BadParameterError) as exc:
        make_controller("aicardi", "unicycle", gains=gains)
    assert str(exc.value) == message


def _random_states(rng, n=200):
    q = rng.uniform(-3.0, 3.0, size=(n, 3))
    p = polar_coordinates(q)
    keep = (p[:, 0] > 0.2) & (np.abs(p[:, 1]) < 3.0) & (np.abs(p[:, 2]) < 3.0)   # away from the cuts
    return q[keep]


def test_polar_kinematics_match_the_unicycle():
    """FD of (e, alpha, theta_polar) along the physical model equals polar_rhs."""
    rng = np.random.default_rng(0)
    q = _random_states(rng)
    u = rng.normal(size=(len(q), 2))
    dq = UNI.f(q, u)
    h = 1e-6
    fd = (polar_coordinates(q + h * dq) - polar_coordinates(q - h * dq)) / (2 * h)
    assert np.allclose(fd, polar_rhs(polar_coordinates(q), u), atol=1e-6)


def test_lyapunov_derivative_identity():
    """V = (lam e^2 + alpha^2 + h theta_polar^2) / 2:  V' = -lam gamma cos^2(alpha) e^2 - k alpha^2."""
    ctrl = make_controller("aicardi", "unicycle", gains={"gamma": 1.3, "k": 2.1, "h": 0.7})
    g = ctrl.gains
    rng = np.random.default_rng(1)
    q = _random_states(rng)
    p = polar_coordinates(q)
    dp = polar_rhs(p, ctrl.output(0.0, q, None))
    e, a, tp = p.T
    for lam in (0.5, 2.0):
        vdot = lam * e * dp[:, 0] + a * dp[:, 1] + g.h * tp * dp[:, 2]
        assert np.allclose(vdot, -lam * g.gamma * np.cos(a) ** 2 * e ** 2 - g.k * a ** 2, atol=1e-12)


def test_no_nan_at_the_goal_or_at_alpha_zero():
    ctrl = make_controller("aicardi", "unicycle")
    q = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [-0.0, -0.0, -0.3], [-1.0, 0.0, 0.0], [-1e-300, 0.0, 0.0]])
    u = ctrl.output(0.0, q, None)
    assert np.all(np.isfinite(u))
    assert np.array_equal(u[0], [0.0, 0.0])
    # at e = 0, theta_polar := 0: v = 0 and the vehicle turns towards heading 0
    assert u[1, 0] == 0.0 and u[1, 1] == pytest.approx(-(3 * 0.5 + np.cos(0.5) * np.sin(0.5)))
    assert u[2, 1] > 0.0
    # alpha = 0 (on the negative x-axis, heading 0): sin(alpha)/alpha = 1
    assert np.allclose(u[3], [1.0, 0.0])


def test_converges_from_the_thesis_unicycle_ics():
    ctrl = make_controller("aicardi", "unicycle")
    res = simulate(ctrl, THESIS_Q0)
    assert list(res.status) == ["converged"] * 3
    settle = [res.run(i).metrics["settling_time"] for i in range(3)]
    assert np.allclose(settle, [6.91, 7.3, 9.83], atol=0.05)
    for i in range(3):
        assert res.run(i).metrics["final_error_norm"] < 1e-6
        # theta_polar stays inside (-pi, pi): the runs never cross the cut on the positive x-axis
        tp = polar_coordinates(res.run(i).q[:-1])[:, 2]
        assert np.max(np.abs(tp)) < 2.7
    peaks = res.run(2).metrics["peak_abs_input"]
    assert peaks["v"] == pytest.approx(4.615, abs=1e-3) and peaks["omega"] == pytest.approx(6.391, abs=1e-3)


def test_sampled_matches_continuous():
    ctrl = make_controller("aicardi", "unicycle")
    a = simulate(ctrl, THESIS_Q0, t_final=12.0, dt=0.001)
    b = simulate(ctrl, THESIS_Q0, t_final=12.0, dt=0.001, mode="continuous")
    assert np.max(np.abs(a.q - b.q)) < 1e-2


def test_batch_equals_single_runs_bit_for_bit():
    ctrl = make_controller("aicardi", "unicycle")
    batch = simulate(ctrl, THESIS_Q0, t_final=5.0)
    for i in range(len(THESIS_Q0)):
        one = simulate(ctrl, THESIS_Q0[i], t_final=5.0)
        assert np.array_equal(batch.q[i], one.q[0]) and np.array_equal(batch.u[i], one.u[0])


# --- goal tolerance (engineering remedy for the singularity at e = 0; off by default) -------------

TOL = {"goal_tolerance": 1e-3, "heading_tolerance": 1e-3}


@pytest.mark.parametrize("gains, message", [
    ({"goal_tolerance": -1e-3, "heading_tolerance": 1e-3},
     "parameter 'goal_tolerance' of controller aicardi on unicycle must be >= 0, got -0.001"),
    ({"goal_tolerance": 1e-3},
     "parameters 'goal_tolerance' and 'heading_tolerance' of controller aicardi on unicycle must be both 0 "
     "(the published law) or both > 0, got 0.001 and 0.0"),
    ({**TOL, "release_factor": 1.0},
     "parameter 'release_factor' of controller aicardi on unicycle must be > 1, got 1.0"),
])
def test_goal_tolerance_validation_messages(gains, message):
    with pytest.raises(errors.BadParameterError) as exc:
        make_controller("aicardi", "unicycle", gains=gains)
    assert str(exc.value) == message


def test_default_is_the_published_law_and_never_holds():
    """Tolerances 0: the formula itself, next to the goal too, and the hold state stays 0."""
    ctrl = make_controller("aicardi", "unicycle")
    assert ctrl.smooth and not ctrl.gains.stops_at_goal
    q = np.array([[1e-9, -2e-9, 1e-9], [0.0, 0.0, 0.0], [-1.0, 0.5, 0.3]])
    ctrl.reset(q, 0.01)
    e, a, tp = polar_coordinates(q).T
    published = np.stack([np.cos(a) * e, 3 * a + np.cos(a) * np.sinc(a / np.pi) * (a + 2 * tp)], axis=-1)
    assert np.array_equal(ctrl.step(0.0, q), published)
    assert np.array_equal(ctrl.xi, np.zeros((3, 1)))
    assert ctrl.run_info() == {}                                 # the published law's metrics, unchanged


def test_goal_tolerance_hysteresis():
    """Hold once e <= 1e-3 and |theta| <= 1e-3; stay held up to 2x; resume the law beyond."""
    ctrl = make_controller("aicardi", "unicycle", gains=TOL)
    assert not ctrl.smooth and type(ctrl).smooth          # the instance is discontinuous, the class law is not
    law = make_controller("aicardi", "unicycle")
    inside = [5e-4, 0.0, 5e-4]
    band = [1.5e-3, 0.0, 1.5e-3]        # outside the tolerance, inside the release band
    beyond = [2.5e-3, 0.0, 0.0]         # e beyond release_factor * goal_tolerance
    heading_off = [5e-4, 0.0, 2.5e-3]   # position inside, heading beyond the band
    ctrl.reset(np.array([band]), 0.01)
    law.reset(np.array([band]), 0.01)
    assert np.array_equal(ctrl.step(0.0, np.array([band])), law.step(0.0, np.array([band])))   # not yet held
    for k, (q, held) in enumerate([(inside, True), (band, True), (beyond, False), (band, False),
                                   (inside, True), (heading_off, False)]):
        u = ctrl.step(0.01 * (k + 1), np.array([q]))
        assert np.array_equal(u, np.zeros((1, 2))) == held, (k, q)
        assert ctrl.xi[0, 0] == float(held)
    assert ctrl.run_info()["goal_reached_time"][0] == pytest.approx(0.01)


def test_goal_tolerance_refuses_continuous_time():
    ctrl = make_controller("aicardi", "unicycle", gains=TOL)
    with pytest.raises(errors.BadParameterError, match="discontinuous"):
        simulate(ctrl, THESIS_Q0[0], t_final=1.0, mode="continuous")


def test_goal_tolerance_on_the_ideal_plant():
    """Ideal model, thesis ICs: the published trajectory up to the first sample inside the tolerance,
    then the vehicle stands still. Measured: held from 9.21 / 9.60 / 12.12 s; final error 1.02e-3,
    1.15e-3, 1.02e-3 (the published law: 1e-12; that is the price of the tolerance); settling as before."""
    res = simulate(make_controller("aicardi", "unicycle", gains=TOL), THESIS_Q0, t_final=30.0)
    ref = simulate(make_controller("aicardi", "unicycle"), THESIS_Q0, t_final=30.0)
    assert list(res.status) == ["converged"] * 3
    for i, t_hold in enumerate([9.21, 9.60, 12.12]):
        r = res.run(i)
        assert r.metrics["goal_reached_time"] == pytest.approx(t_hold, abs=1e-6)
        k = int(round(t_hold / 0.01))
        assert np.array_equal(r.q[:k + 1], ref.run(i).q[:k + 1])        # the published law until the hold
        assert np.all(r.q[k:] == r.q[k])                                 # then at rest
        e, th = np.hypot(*r.q[k, :2]), abs(r.q[k, 2])
        assert e <= 1e-3 and th <= 1e-3
        assert 5e-4 < r.metrics["final_error_norm"] < 1.5e-3
        assert r.metrics["settling_time"] == ref.run(i).metrics["settling_time"]


def test_goal_tolerance_recovers_from_a_push():
    """From e = 5 mm behind the goal (beyond the release band) the law runs again and holds at the
    tolerance: measured hold at 8.50 s. (A push ahead of the goal, (4, -3, 0) mm, makes it turn
    around first: heading up to 3.2 rad, held at 12.19 s.)"""
    r = simulate(make_controller("aicardi", "unicycle", gains=TOL), [-0.004, 0.003, 0.0], t_final=20.0).run(0)
    assert r.status == "converged" and r.metrics["goal_reached_time"] == pytest.approx(8.50, abs=1e-6)
    assert np.hypot(*r.q[-1, :2]) <= 1e-3 and abs(r.q[-1, 2]) <= 1e-3


def test_goal_tolerance_batch_equals_single_runs_bit_for_bit():
    ctrl = make_controller("aicardi", "unicycle", gains=TOL)
    batch = simulate(ctrl, THESIS_Q0, t_final=14.0)
    for i in range(len(THESIS_Q0)):
        one = simulate(ctrl, THESIS_Q0[i], t_final=14.0)
        assert np.array_equal(batch.q[i], one.q[0]) and np.array_equal(batch.u[i], one.u[0])
