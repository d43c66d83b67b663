"""Chapter 3 laws: SMC / STA / SSTA on Example 3.1 and adaptive backstepping on (3.10).

Numbers are measured with the ideal simulator at the defaults (dt = 0.01, t_final = 20,
tol = 1e-2) from the thesis's initial conditions; comments give the mechanism.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import ch3, make_controller
from nh_mujoco.ideal import simulate

Q0_EX31 = [1.0, 2.0]                                    # (x1, x2)(0), Figs. 3.5-3.13


def _run(name, q0=Q0_EX31, gains=None, model_params=None, **kw):
    ctrl = make_controller(name, "example31" if name != "backstepping" else "backstep310",
                           gains=gains, model_params=model_params)
    return ctrl, simulate(ctrl, q0, **kw)


# --- gains ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, gains, message", [
    ("smc", {"c": 0}, "parameter 'c' of controller smc on example31 must be > 0, got 0.0"),
    ("smc", {"gamma": -1}, "parameter 'gamma' of controller smc on example31 must be > 0, got -1.0"),
    ("smc", {"D": -0.5}, "parameter 'D' of controller smc on example31 must be >= 0, got -0.5"),
    ("sta", {"lambda2": 0}, "parameter 'lambda2' of controller sta on example31 must be > 0, got 0.0"),
    ("ssta", {"rho": 1.5}, "parameter 'rho' of controller ssta on example31 must be >= 2, got 1.5"),
    ("ssta", {"lambda1": -2}, "parameter 'lambda1' of controller ssta on example31 must be > 0, got -2.0"),
])
def test_gains_validation_messages(name, gains, message):
    with pytest.raises(errors.BadParameterError) as exc:
        make_controller(name, "example31", gains=gains)
    assert str(exc.value) == message


def test_sta_has_no_rho_parameter():
    with pytest.raises(errors.UnknownNameError, match="rho"):
        make_controller("sta", "example31", gains={"rho": 3})


def test_gain_defaults_are_the_thesis_values():
    smc = make_controller("smc", "example31").gains
    assert (smc.c, smc.gamma, smc.D, smc.beta) == (1.0, 1.0, 1.0, 1.0)
    # Gamma is not printed: Gamma - D = gamma / sqrt(2) (3.52), so Gamma > D.
    assert smc.Gamma == pytest.approx(1.0 + 1.0 / math.sqrt(2.0))
    sta = make_controller("sta", "example31").gains
    assert (sta.lambda1, sta.lambda2, sta.c, sta.rho, sta.equivalent_control) == (5.0, 8.0, 1.0, 2.0, False)
    ssta = make_controller("ssta", "example31").gains
    assert (ssta.lambda1, ssta.lambda2, ssta.rho, ssta.c, ssta.equivalent_control) == (10.0, 15.0, 4.0, 1.0, False)


# --- Example 3.1 ---------------------------------------------------------------------------------

def test_smc_holds_sigma_in_a_sampling_boundary_layer():
    ctrl, res = _run("smc")
    r = res.run(0)
    # First-order SMC sampled at dt: sigma chatters in |sigma| <= (Gamma + D) dt; the state
    # stays within ~2.6e-2 of the origin, not within tol = 1e-2: "practical".
    assert r.status == "practical"
    assert 0.01 < r.metrics["final_window_max_error"] < 0.03
    sigma = ctrl.sigma(r.q)[r.t >= 16.0]
    assert np.max(np.abs(sigma)) <= (ctrl.gains.Gamma + 1.0) * 0.01
    # the input switches by 2 Gamma around the equivalent control: chattering
    du = np.abs(np.diff(r.u[r.t >= 16.0, 0]))
    assert np.max(du) > 2.0 * ctrl.gains.Gamma - 0.1


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_smc_boundary_layer_shrinks_with_the_sampling_period():
    # The "practical" verdict is a sampling effect: at dt = 1e-3 the layer is 10x thinner.
    _, res = _run("smc", dt=0.001)
    r = res.run(0)
    assert r.status == "converged"
    assert 6.5 < r.metrics["settling_time"] < 7.5           # measured 6.95 s
    assert r.metrics["final_window_max_error"] < 3e-3


def test_smc_with_gamma_below_D_loses_the_sliding_mode():
    # The other reading of the remark "sigma' oscillates between +-0.707": Gamma = 0.707 < D = 1.
    ctrl, res = _run("smc", gains={"D": 0.0})
    r = res.run(0)
    assert ctrl.gains.Gamma == pytest.approx(0.7071, abs=1e-4)
    sigma = ctrl.sigma(r.q)[r.t >= 16.0]
    assert np.max(np.abs(sigma)) > 0.1           # ~4x the boundary layer of the default
    assert r.status == "practical" and r.metrics["final_window_max_error"] > 0.05


@pytest.mark.parametrize("equivalent_control", [False, True])
def test_sta_converges_with_and_without_equivalent_control(equivalent_control):
    # Printed (3.53) (no equivalent control): w absorbs c x2 + beta sin x1 + d(t); its
    # derivative (|d'| <= pi plus state terms) is dominated by lambda2 = 8: converges.
    _, res = _run("sta", gains={"equivalent_control": equivalent_control})
    r = res.run(0)
    assert r.status == "converged"
    assert 4.5 < r.metrics["settling_time"] < 6.5          # measured 5.39 s both ways
    assert r.metrics["final_error_norm"] < 1e-3
    assert r.metrics["final_window_max_error"] < 2e-3


@pytest.mark.parametrize("equivalent_control", [False, True])
def test_ssta_is_only_practical_under_the_non_vanishing_disturbance(equivalent_control):
    ctrl, res = _run("ssta", gains={"equivalent_control": equivalent_control})
    r = res.run(0)
    # w' = -lambda2 |sigma|^(1/2) sign(sigma) vanishes with sigma, so w can follow
    # -d(t) (d' != 0) only while sigma stays away from 0: |sigma| ~ 2.7e-2 at the end.
    assert r.status == "practical"
    assert 0.01 < r.metrics["final_window_max_error"] < 0.05
    assert np.max(np.abs(ctrl.sigma(r.q)[r.t >= 16.0])) > 0.01


def test_ssta_converges_without_the_disturbance():
    # The mechanism check: with d = 0 the same law converges (final error ~3e-6).
    _, res = _run("ssta", model_params={"d_amp": 0.0})
    r = res.run(0)
    assert r.status == "converged"
    assert r.metrics["final_error_norm"] < 1e-4


def test_ssta_with_rho_2_is_the_sta_bit_for_bit():
    _, a = _run("sta", gains={"lambda1": 10.0, "lambda2": 15.0}, t_final=5.0)
    _, b = _run("ssta", gains={"rho": 2.0}, t_final=5.0)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.u, b.u)


def test_batch_equals_single_runs_bit_for_bit():
    q0 = np.array([[1.0, 2.0], [-0.5, 0.3], [2.0, -1.0]])
    _, batch = _run("sta", q0=q0, t_final=5.0)
    for i in range(len(q0)):
        _, single = _run("sta", q0=q0[i], t_final=5.0)
        assert np.array_equal(batch.q[i], single.q[0])
        assert np.array_equal(batch.u[i], single.u[0])


# --- adaptive backstepping (3.10)-(3.22) ---------------------------------------------------------

def test_thesis_initial_condition_conversion():
    # (x1, z1, z2) = (1, 2, 3) with theta_hat(0) = 0  ->  x = (1, 1, -1)
    q0 = ch3.backstep310_q_from_z(1.0, 2.0, 3.0)
    assert np.array_equal(q0, [1.0, 1.0, -1.0])
    zeta = ch3.backstep310_to_z(q0, np.array([0.0]), 1.0)[0]
    assert np.allclose(zeta, [1.0, 2.0, 3.0, 1.0])


@pytest.mark.parametrize("oracle, matrix", [(False, ch3.BACKSTEP_IMPLEMENTABLE_MATRIX),
                                            (True, ch3.BACKSTEP_THESIS_MATRIX)])
def test_closed_loop_in_z_coordinates_is_3_22(oracle, matrix):
    """z' along plant (3.10) + law equals (3.22a-c) (c corrected) and (3.22d) (with / without -theta_tilde)."""
    rng = np.random.default_rng(0)
    theta = 0.7
    ctrl = make_controller("backstepping", "backstep310", gains={"oracle": oracle},
                           model_params={"theta": theta})
    q = rng.normal(size=(50, 3))
    xi = rng.normal(size=(50, 1))
    u = ctrl.output(0.0, q, xi)
    dq = ctrl.model.f(q, u, ctrl.model_params)
    dth = ctrl.xi_rate(0.0, q, xi)[:, 0]
    # z is linear in (q, theta_hat): z1 = x1 + x2, z2 = x3 + 2 x1 + 2 x2 + theta_hat, theta_tilde = theta - theta_hat
    dzeta = np.stack([dq[:, 0], dq[:, 0] + dq[:, 1], dq[:, 2] + 2 * dq[:, 0] + 2 * dq[:, 1] + dth, -dth], axis=-1)
    zeta = ch3.backstep310_to_z(q, xi[:, 0], theta)
    assert np.allclose(dzeta, zeta @ matrix.T, atol=1e-12)
    # the printed (3.22c) z2' = z2 - z1 + 2 theta_tilde is off by -2 z2 (ERRATA)
    printed = zeta[:, 2] - zeta[:, 1] + 2 * zeta[:, 3]
    assert np.allclose(dzeta[:, 2] - printed, -2 * zeta[:, 2], atol=1e-12)


def test_implementable_closed_loop_is_hurwitz():
    # V2' = -x1^2 - z1^2 - z2^2 is only semi-definite; the linear loop is nevertheless Hurwitz.
    lam = np.linalg.eigvals(ch3.BACKSTEP_IMPLEMENTABLE_MATRIX)
    assert np.max(lam.real) == pytest.approx(-0.6225, abs=1e-3)
    assert np.max(np.linalg.eigvals(ch3.BACKSTEP_THESIS_MATRIX).real) == pytest.approx(-1.0, abs=1e-9)


@pytest.mark.parametrize("theta", [1.0, -2.0])
def test_backstepping_reaches_its_equilibrium_and_learns_theta(theta):
    ctrl, res = _run("backstepping", q0=ch3.backstep310_q_from_z(1.0, 2.0, 3.0),
                     model_params={"theta": theta})
    r = res.run(0)
    # The equilibrium is x = (0, 0, -theta) (x2' = x3 + theta), not the origin; the model
    # declares it (Model.equilibrium) and the verdict measures the distance to it.
    goal = np.array([0.0, 0.0, -theta])
    assert np.array_equal(ctrl.model.goal(ctrl.model_params), goal)
    err = np.linalg.norm(r.q - goal, axis=1)
    assert err[-1] < 1e-4
    settle = r.t[np.flatnonzero(err > 1e-2)[-1] + 1]
    assert 9.0 < settle < 11.5                              # measured 9.86 s (theta = 1)
    assert ctrl.xi[0, 0] == pytest.approx(theta, abs=1e-4)
    assert r.status == "converged" and abs(r.metrics["final_error"]["x3"]) < 1e-4
    assert r.metrics["settling_time"] == pytest.approx(settle)


def test_backstepping_with_theta_zero_converges_to_the_origin():
    _, res = _run("backstepping", q0=ch3.backstep310_q_from_z(1.0, 2.0, 3.0), model_params={"theta": 0.0})
    r = res.run(0)
    assert r.status == "converged"
    assert 9.0 < r.metrics["settling_time"] < 11.0          # measured 9.80 s
    assert r.metrics["peak_abs_input"]["u"] == pytest.approx(13.0)   # u(0) = -5 z2 + 2 x1 = -13


def test_backstepping_sampled_matches_continuous():
    q0 = ch3.backstep310_q_from_z(1.0, 2.0, 3.0)
    _, a = _run("backstepping", q0=q0, t_final=10.0, dt=0.001)
    _, b = _run("backstepping", q0=q0, t_final=10.0, dt=0.001, mode="continuous")
    assert np.max(np.abs(a.q - b.q)) < 1e-2
