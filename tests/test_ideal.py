"""The ideal simulator: integration accuracy, stop conditions, verdicts, batching, validation."""

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal import SimOptions, classify, simulate, verdict_error
from nh_mujoco.kinematics import get_model


class ConstantInput(Controller):
    """Open loop: a constant command (test helper, not registered)."""

    name, vehicle = "_constant", "unicycle"
    command = (1.0, 0.5)

    def output(self, t, q, xi):
        return np.broadcast_to(np.asarray(self.command, float), (len(q), self.model.m)).copy()


class SteerOff(ConstantInput):
    """Car steering at +1 rad/s: phi passes pi/2 at t ~ 1.57 s."""

    name, vehicle = "_steer_off", "car"
    command = (0.1, 1.0)


class Blowup(ConstantInput):
    name, vehicle = "_blowup", "unicycle"
    command = (1e9, 0.0)


class NaNInput(ConstantInput):
    name, vehicle = "_nan", "unicycle"
    command = (np.nan, 0.0)


class Proportional(Controller):
    """A smooth static law for the unicycle (converges from theta0 != 0 only to a line; fine for tests)."""

    name, vehicle, smooth = "_prop", "unicycle", True

    def output(self, t, q, xi):
        x, y, th = q.T
        return np.stack([-(x * np.cos(th) + y * np.sin(th)), -2.0 * th], axis=-1)


def test_constant_input_circle_matches_closed_form():
    res = simulate(ConstantInput(), [0.0, 0.0, 0.0], t_final=5.0, dt=0.01)
    r = res.run(0)
    v, w = ConstantInput.command
    t = r.t
    exact = np.stack([v / w * np.sin(w * t), v / w * (1 - np.cos(w * t)), w * t], axis=-1)
    assert np.max(np.abs(r.q - exact)) < 1e-10
    assert r.status == "not_converged"


def test_singular_set_stops_run_with_name_and_time():
    r = simulate(SteerOff(), [0.0, 0.0, 0.0, 0.0], t_final=5.0, dt=0.01).run(0)
    assert r.status == "singular"
    assert "'steering'" in r.stop_reason
    assert abs(r.t_stop - np.pi / 2) < 0.011
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.u))


def test_blowup_and_nan_input_are_diverged_not_nan_trajectories():
    r = simulate(Blowup(), [0.0, 0.0, 0.0], t_final=1.0, dt=0.01).run(0)
    assert r.status == "diverged" and "beyond" in r.stop_reason
    assert np.all(np.isfinite(r.q)) and r.t_stop == 0.0
    # the command that blew the state up is the one recorded (and in the metrics)
    assert r.u.tolist() == [[1e9, 0.0]] and r.metrics["peak_abs_input"]["v"] == 1e9
    r = simulate(NaNInput(), [0.0, 0.0, 0.0], t_final=1.0, dt=0.01).run(0)
    assert r.status == "diverged" and "non-finite input" in r.stop_reason
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.u))


def test_batch_equals_single_runs_bitwise_and_stops_independently():
    q0 = np.array([[1.0, 0.5, 0.3], [-1.0, 2.0, -2.0], [0.2, -0.1, 1.0]])
    batch = simulate(Proportional(), q0, t_final=3.0, dt=0.01)
    for i in range(len(q0)):
        single = simulate(Proportional(), q0[i], t_final=3.0, dt=0.01).run(0)
        b = batch.run(i)
        assert np.array_equal(b.q, single.q) and np.array_equal(b.u, single.u)
        assert b.status == single.status and b.metrics == single.metrics


class SteerAtRate(Controller):
    """Car steering at a per-run rate (column 0 of xi): runs reach phi = pi/2 at different times."""

    name, vehicle = "_steer_rate", "car"
    xi_names = ("rate",)
    rates = (0.0, 1.0, 2.0)

    def initial_state(self, q0):
        return np.asarray(self.rates, float)[: len(q0), None].copy()

    def output(self, t, q, xi):
        return np.stack([np.full(len(q), 0.1), xi[:, 0]], axis=-1)


def test_batch_runs_stop_at_their_own_rows_and_hold_the_last_command():
    # rate 2 reaches pi/2 at t = 0.785 (row 79), rate 1 at t = 1.571 (row 158 = the last row of 1.58 s)
    res = simulate(SteerAtRate(), np.zeros((3, 4)), t_final=1.58, dt=0.01)
    assert res.status.tolist() == ["not_converged", "singular", "singular"]
    assert res.stop_index.tolist() == [158, 158, 79]
    for i, rate in enumerate(SteerAtRate.rates):
        r = res.run(i)
        assert np.all(r.u == [0.1, rate])            # every row, the last one included, holds the command
        single = simulate(SteerAtRate(), np.zeros((1, 4)), t_final=1.58, dt=0.01) if i == 0 else None
        if single is not None:
            assert np.array_equal(single.run(0).q, r.q)
    assert np.all(res.q[2, 80:] == res.q[2, 79])      # a stopped run holds its last state


def test_t_final_must_be_a_multiple_of_dt_and_q0_within_blowup():
    with pytest.raises(errors.BadParameterError, match=r"t_final \(1.0\) must be an integer multiple of dt \(0.6\)"):
        simulate(ConstantInput(), [0, 0, 0], t_final=1.0, dt=0.6)
    with pytest.raises(errors.BadParameterError, match="t_final / dt must be at most"):
        simulate(ConstantInput(), [0, 0, 0], t_final=1e9, dt=0.001)
    with pytest.raises(errors.BadParameterError, match="exceeds the divergence bound"):
        simulate(ConstantInput(), [1, 1, 1e300], t_final=1.0, dt=0.1)


def test_continuous_batch_equals_single_runs():
    q0 = np.array([[1.0, 0.5, 0.3], [-1.0, 2.0, -2.0]])
    batch = simulate(Proportional(), q0, t_final=2.0, dt=0.01, mode="continuous")
    for i in range(2):
        single = simulate(Proportional(), q0[i], t_final=2.0, dt=0.01, mode="continuous").run(0)
        assert np.array_equal(batch.run(i).q, single.q)


def test_continuous_mode_agrees_with_fine_sampling():
    q0 = [1.0, 0.5, 0.3]
    fine = simulate(Proportional(), q0, t_final=3.0, dt=0.001).run(0)
    cont = simulate(Proportional(), q0, t_final=3.0, dt=0.001, mode="continuous").run(0)
    assert np.max(np.abs(fine.q - cont.q)) < 5e-3
    coarse = simulate(Proportional(), q0, t_final=3.0, dt=0.1).run(0)
    # zero-order hold error is first order in dt
    assert np.max(np.abs(coarse.q[::100] - cont.q[::100])) > np.max(np.abs(fine.q - cont.q))


def test_continuous_mode_refuses_discontinuous_law():
    with pytest.raises(errors.BadParameterError, match="needs a smooth law"):
        simulate(ConstantInput(), [0, 0, 0], t_final=1.0, dt=0.1, mode="continuous")


def test_classify_verdicts():
    opt = SimOptions(t_final=10.0, dt=0.1, tol=0.01, practical_radius=0.1)
    t = np.arange(101) * 0.1
    assert classify(np.exp(-t), t, opt)[0] == "converged"
    status, settle, _ = classify(np.exp(-t), t, opt)
    assert abs(settle - 4.7) < 1e-9  # first grid time with exp(-t) <= 0.01 for good
    assert classify(0.05 + np.exp(-t), t, opt)[0] == "practical"
    assert classify(0.5 + 0 * t, t, opt)[0] == "not_converged"
    # dips below tol only at the very end: not converged (must stay for the final window)
    e = np.where(t < 9.5, 1.0, 0.0)
    assert classify(e, t, opt)[0] == "not_converged"


def test_verdict_judges_position_and_angles_apart():
    """The verdict bounds the position error [m] and every angle error [rad] by tol, not their norm."""
    car = get_model("car")
    e = np.zeros((3, car.n))
    e[:, car.index("x")], e[:, car.index("y")] = 0.006, 0.006      # hypot 0.0085 m
    e[:, car.index("theta")], e[:, car.index("phi")] = 0.009, -0.0095
    verr, parts = verdict_error(car, e)
    assert set(parts) == {"position", "angle"}
    assert np.allclose(parts["position"], np.hypot(0.006, 0.006)) and np.allclose(parts["angle"], 0.0095)
    assert np.allclose(verr, 0.0095)
    assert np.linalg.norm(e[0]) > 0.01                                # the old single norm: not converged
    t = np.array([0.0, 5.0, 10.0])
    opt = SimOptions(t_final=10.0, dt=5.0)
    assert classify(verr, t, opt)[0] == "converged"
    e[:, car.index("phi")] = 0.011                                    # one angle beyond the bound
    assert classify(verdict_error(car, e)[0], t, opt)[0] == "practical"
    plant = get_model("endi")                                         # a plant: the norm, as before
    p = np.full((3, plant.n), 0.004)
    vp, pparts = verdict_error(plant, p)
    assert list(pparts) == ["state"] and np.allclose(vp, np.linalg.norm(p[0]))


def test_run_metrics_report_both_parts():
    res = simulate(make_controller("homogeneous_tv_stop", "car"), [[0.3, 0.2, 0.1, 0.0]], t_final=40.0)
    m = res.run(0).metrics
    assert res.run(0).status == "converged", res.run(0).stop_reason
    assert m["final_window_max_position_error"] <= 0.01 and m["final_window_max_angle_error"] <= 0.01
    assert m["final_window_max_error"] == max(m["final_window_max_position_error"],
                                              m["final_window_max_angle_error"])
    assert "position error [m] and every angle error [rad]" in res.run(0).stop_reason


@pytest.mark.parametrize("q0, exc, text", [
    ([1.0, 2.0], errors.BadShapeError, "must have 3 values (x, y, theta), got shape (2,)"),
    ([1.0, np.nan, 0.0], errors.NonFiniteError, "q0 must be finite"),
    ([1.0, np.inf, 0.0], errors.NonFiniteError, "q0 must be finite"),
])
def test_bad_q0_messages(q0, exc, text):
    with pytest.raises(exc) as info:
        simulate(ConstantInput(), q0, t_final=1.0, dt=0.1)
    assert text in str(info.value)


def test_q0_in_singular_set_is_refused():
    with pytest.raises(errors.SingularStateError, match="singular set 'steering'"):
        simulate(SteerOff(), [0.0, 0.0, 0.0, np.pi / 2], t_final=1.0, dt=0.1)


@pytest.mark.parametrize("kw, text", [
    (dict(dt=0.0), "dt must be > 0, got 0.0"),
    (dict(dt=-0.1), "dt must be > 0, got -0.1"),
    (dict(t_final=0.0), "t_final must be > 0, got 0.0"),
    (dict(t_final=1.0, dt=2.0), "dt must be <= t_final"),
    (dict(dt=float("nan")), "dt must be a finite number"),
    (dict(substeps=0), "substeps must be an integer >= 1"),
    (dict(mode="euler"), "mode must be 'sampled' or 'continuous', got 'euler'"),
])
def test_bad_options_messages(kw, text):
    kw = {"t_final": 1.0, "dt": 0.1, **kw}
    with pytest.raises(errors.NhMujocoError) as info:
        simulate(ConstantInput(), [0, 0, 0], **kw)
    assert text in str(info.value)


def test_unknown_option_names_allowed_ones():
    with pytest.raises(errors.UnknownNameError, match="unknown simulation option 'horizon'; allowed: .*t_final"):
        simulate(ConstantInput(), [0, 0, 0], horizon=3.0)
