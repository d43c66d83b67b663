"""Chapter 4 "adaptive backstepping": the thesis's algebra, its z-loops, and the law on the REAL plants.

Finding (see nh_mujoco/controllers/ch4.py): the inputs (4.8)/(4.35) contain neither v nor
theta_hat, so the adaptive backstepping states never reach the plant; the real closed
loop is an undamped chain and diverges, while the thesis's z-loops (4.29)/(4.63)
converge because they assume v = theta_hat (phi + 1) for all t.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nh_mujoco.controllers import ch4, make_controller
from nh_mujoco.ideal import simulate

ENDI_Q0 = np.array([[-1, -2, -3, 2, 1],          # Fig. 4.3
                    [-1, -2, 3, 2, -1],           # Figs. 4.4, 4.7-4.10
                    [.5, .25, .35, .85, .75],     # Fig. 4.5
                    [-.5, -.25, .35, .85, -.75],  # Fig. 4.6
                    [.5, .2, .3, .9, .8],         # Fig. 4.11
                    [.9, .7, .4, .8, .6]], float)  # Fig. 4.12
RIGID_Q0 = np.array([0.2, 0.3, -0.2])            # Fig. 4.2 (and Fig. 4.1, see below)


def _ctrl(plant, **kw):
    return make_controller("adaptive_backstepping", plant, **kw)


# --- the thesis's algebra (sympy) -----------------------------------------------------------------

def test_rigid_body_derivation_errata():
    sp = pytest.importorskip("sympy")
    x1, x2, x3, th, thh, v, vd, thd, J12 = sp.symbols("x1 x2 x3 theta thh v vd thd J12")
    f = {x1: x2, x2: x3 + th * x1, x3: J12 * x1 * x2}              # (4.9), phi = x1

    def d(e):
        return sum(sp.diff(e, k) * f[k] for k in f) + sp.diff(e, thh) * thd + sp.diff(e, v) * vd

    tt = th - thh
    z1 = x1 + x2
    z2 = x3 + 2 * z1 + v - thh
    on_relation = {v: thh * (x1 + 1)}
    assert sp.expand((d(z1) - (z2 - z1 - x1 + tt * x1)).subs(on_relation)) == 0        # (4.16)
    printed_417 = J12 * x1 * x2 + 2 * z2 - 2 * z1 - 2 * x1 - 2 * tt * x1 + vd - thd
    # (4.17) prints -2 theta_tilde phi; the derivative has +2 theta_tilde phi
    assert sp.expand((d(z2) - printed_417).subs(on_relation) - 4 * x1 * tt) == 0
    # the printed loop (4.29) does not give (4.23): a cross term 4 theta_tilde x1 z2 remains
    X1, Z1, Z2, TT = sp.symbols("X1 Z1 Z2 TT")
    rhs = ch4.rigid_z_loop_thesis
    vdot = sum(s * r for s, r in zip((X1, Z1, Z2, TT), _sym_rows(rhs, (X1, Z1, Z2, TT)), strict=False))
    assert sp.nsimplify(sp.expand(vdot - (-X1**2 - Z1**2 - Z2**2 - TT**2) - 4 * TT * X1 * Z2)) == 0


def _sym_rows(rhs, symbols):
    """The rows of a z-loop rhs, evaluated on sympy symbols (rhs uses only + - * on columns)."""
    import sympy as sp
    arr = np.array([list(symbols)], dtype=object)
    return [sp.expand(r) for r in rhs(arr)[0]]


def test_endi_derivation_is_consistent():
    sp = pytest.importorskip("sympy")
    X1, X2, X3, X4, X5, th, thh, v, vd, thd = sp.symbols("X1 X2 X3 X4 X5 theta thh v vd thd")
    f = {X1: X4, X4: X2, X2: X5, X5: X3 + th * X1, X3: X1 * X5 - X2 * X4}     # (4.35)

    def d(e):
        return sp.expand(sum(sp.diff(e, k) * f[k] for k in f) + sp.diff(e, thh) * thd + sp.diff(e, v) * vd)

    tt = th - thh
    Z1 = X4 + X1
    Z2 = X2 + 2 * Z1
    Z3 = X5 + 3 * Z2 - Z1 - 2 * X1
    Z4 = X3 + 4 * Z3 - 3 * Z2 - 4 * Z1 + 3 * X1 + v - thh
    rel = {v: thh * (X1 + 1)}
    beta = X1 * X5 - X2 * X4
    vd_459 = -beta - 5 * Z4 + 6 * Z3 + 5 * Z2 - 10 * Z1 - X1 + thd
    assert sp.simplify((d(Z4) - (beta + 4 * Z4 - 7 * Z3 - 5 * Z2 + 10 * Z1 + X1 + 4 * tt * X1 + vd - thd))
                       .subs(rel)) == 0                                                        # (4.56)
    assert sp.simplify((d(Z4) - (-Z4 - Z3 + 4 * tt * X1)).subs(vd, vd_459).subs(rel)) == 0   # (4.62)
    syms = sp.symbols("a b c e g TT")
    vdot = sum(s * r for s, r in zip(syms, _sym_rows(ch4.endi_z_loop_thesis, syms), strict=False))
    assert sp.nsimplify(sp.expand(vdot + sum(s**2 for s in syms))) == 0                      # (4.69)


def test_transform_identities():
    assert np.array_equal(ch4.RIGID_A @ ch4.RIGID_A_HAT, np.eye(3))
    assert np.array_equal(ch4.ENDI_A @ ch4.ENDI_A_HAT, np.eye(5))
    # (4.68) A_hat B = -B_hat holds for both; the rigid-body text claims A_hat B = B_hat.
    assert np.array_equal(ch4.RIGID_A_HAT @ ch4.RIGID_B, -ch4.RIGID_B_HAT)
    assert np.array_equal(ch4.ENDI_A_HAT @ ch4.ENDI_B, -ch4.ENDI_B_HAT)
    rng = np.random.default_rng(1)
    for A, B, Ah, Bh, n in ((ch4.RIGID_A, ch4.RIGID_B, ch4.RIGID_A_HAT, ch4.RIGID_B_HAT, 3),
                            (ch4.ENDI_A, ch4.ENDI_B, ch4.ENDI_A_HAT, ch4.ENDI_B_HAT, 5)):
        x = rng.normal(size=(20, n))
        th = rng.normal(size=20)
        assert np.allclose(ch4.from_z(Ah, Bh, ch4.to_z(A, B, x, th), th), x, atol=1e-12)
    # M of (4.24)/(4.64): symmetric part -I ("negative definite")
    for M in (ch4.RIGID_M, ch4.ENDI_M):
        assert np.array_equal(M + M.T, -2 * np.eye(len(M)))


def test_fig_4_1_and_fig_4_2_start_from_the_same_state():
    assert np.allclose(ch4.rigid_q_from_z(0.2, 0.5, 0.8), RIGID_Q0)


# --- the thesis's claim: its z-loops converge ----------------------------------------------------

def _z_loop(rhs, zeta0, t_final=20.0):
    sol = solve_ivp(lambda t, y: rhs(y[None])[0], (0.0, t_final), zeta0, rtol=1e-10, atol=1e-12,
                    dense_output=True)
    return sol


def test_thesis_z_loops_converge():
    sol = _z_loop(ch4.rigid_z_loop_thesis, np.array([0.2, 0.5, 0.8, 0.0]))   # theta_tilde(0) = 0
    assert np.max(np.abs(sol.y[:, -1])) < 1e-7
    for x0 in ENDI_Q0:
        z0 = ch4.to_z(ch4.ENDI_A, ch4.ENDI_B, x0[None], np.array([0.0]))[0]
        sol = _z_loop(ch4.endi_z_loop_thesis, np.r_[z0, 0.0])
        assert np.max(np.abs(sol.y[:, -1])) < 1e-6


@pytest.mark.parametrize("plant", ["rigid_body", "endi"])
def test_z_loop_mapped_back_is_not_a_plant_trajectory(plant):
    """x(t) = A_hat z(t) + B_hat theta_hat phi(x1) along the thesis loop violates only the unactuated row."""
    ctrl = _ctrl(plant)
    if plant == "rigid_body":
        rhs, Ah, Bh, zeta0 = ch4.rigid_z_loop_thesis, ch4.RIGID_A_HAT, ch4.RIGID_B_HAT, [0.2, 0.5, 0.8, 0.0]
    else:
        z0 = ch4.to_z(ch4.ENDI_A, ch4.ENDI_B, ENDI_Q0[1][None], np.array([0.0]))[0]
        rhs, Ah, Bh, zeta0 = ch4.endi_z_loop_thesis, ch4.ENDI_A_HAT, ch4.ENDI_B_HAT, np.r_[z0, 0.0]
    sol = _z_loop(rhs, np.asarray(zeta0, float), t_final=10.0)
    zeta = sol.sol(np.linspace(0.0, 10.0, 201)).T

    def x_of(zt):                          # theta = 0 (printed plant): theta_hat = -theta_tilde
        return ch4.from_z(Ah, Bh, zt[:, :-1], -zt[:, -1])

    h = 1e-6
    dz = rhs(zeta)
    xdot = (x_of(zeta + h * dz) - x_of(zeta - h * dz)) / (2 * h)
    x = x_of(zeta)
    u = ctrl.output(0.0, x, ctrl.initial_state(x))
    resid = xdot - ctrl.model.f(x, u, ctrl.model_params)
    i3 = ctrl.model.index("x3")
    others = [i for i in range(ctrl.model.n) if i != i3]
    assert np.max(np.abs(resid[:, others])) < 1e-6      # the actuated chain is consistent
    assert np.max(np.abs(resid[:, i3])) > 0.2           # x3' is not the plant's x3'


# --- the implementable law on the real plant -------------------------------------------------------

@pytest.mark.parametrize("plant", ["rigid_body", "endi"])
def test_input_does_not_depend_on_the_controller_states(plant):
    ctrl = _ctrl(plant)
    rng = np.random.default_rng(2)
    q = rng.normal(size=(30, ctrl.model.n))
    u1 = ctrl.output(0.0, q, rng.normal(size=(30, 2)))
    u2 = ctrl.output(0.0, q, rng.normal(size=(30, 2)))
    assert np.array_equal(u1, u2)


def test_real_rigid_loop_in_z_is_the_thesis_loop_plus_the_relation_error():
    """Along the real plant: z1' = (4.29b) - e, z2' = (4.29c, corrected signs) - 2 e, e = v - theta_hat (phi + 1)."""
    theta = 0.4
    ctrl = _ctrl("rigid_body", model_params={"theta": theta})
    rng = np.random.default_rng(3)
    q = rng.normal(size=(40, 3))
    xi = rng.normal(size=(40, 2))
    dq = ctrl.model.f(q, ctrl.output(0.0, q, xi), ctrl.model_params)
    dxi = ctrl.xi_rate(0.0, q, xi)
    h = 1e-6
    dz = (ctrl.z(q + h * dq, xi + h * dxi) - ctrl.z(q - h * dq, xi - h * dxi)) / (2 * h)
    x1, z1, z2 = ctrl.z(q, xi).T
    tt = theta - xi[:, 1]
    e = ctrl.relation_residual(q, xi)
    assert np.allclose(dz[:, 1], z2 - z1 - x1 + tt * x1 - e, atol=1e-7)
    assert np.allclose(dz[:, 2], -z2 - z1 + 2 * tt * x1 - 2 * e, atol=1e-7)
    de = (ctrl.relation_residual(q + h * dq, xi + h * dxi) - ctrl.relation_residual(q - h * dq, xi - h * dxi)) / (2 * h)
    assert np.allclose(de, ch4.rigid_relation_rate(ctrl, q, xi), atol=1e-7)
    assert np.max(np.abs(de)) > 1.0                      # e = 0 is not invariant


def test_rigid_body_real_loop_is_an_undamped_chain_sampled():
    ctrl = _ctrl("rigid_body")
    r = simulate(ctrl, RIGID_Q0).run(0)
    # x1'' = x3, x3' = J12 x1 x1' (J12 = -1/3): x3 - J12 x1^2 / 2 = -0.1933 is invariant,
    # x1'' <= -0.19 < 0 and x1 escapes.  The sampled loop only avoids the finite-time
    # blow-up of the continuous loop because the zero-order hold stops cancelling
    # J23 x2 x3 once |x| ~ 10 (dt-dependent: |x| ~ 1e3 at dt = 0.01, ~1e4 at dt = 0.001).
    J12 = ctrl.model_params.J12
    inv = r.q[:, 2] - J12 * r.q[:, 0] ** 2 / 2
    early = r.t <= 6.0
    assert np.max(np.abs(inv[early] - inv[0])) < 2e-3
    assert inv[0] == pytest.approx(-0.2 + 0.04 / 6)
    assert r.status == "not_converged"
    assert r.metrics["final_error_norm"] > 100.0          # measured 1.03e3
    assert ctrl.relation_residual(r.q[-1:], ctrl.xi)[0] != 0.0


def test_rigid_body_real_loop_continuous_escapes():
    ctrl = _ctrl("rigid_body")
    r = simulate(ctrl, RIGID_Q0, mode="continuous", t_final=9.5).run(0)
    inv = r.q[:, 2] - ctrl.model_params.J12 * r.q[:, 0] ** 2 / 2
    assert np.max(np.abs(inv - inv[0])) < 1e-6            # exact invariant of the real loop
    assert r.q[-1, 0] < -100.0 and r.q[-1, 2] < -1000.0   # escaping (blow-up at t = 9.83 s)


@pytest.mark.slow
def test_rigid_body_real_loop_continuous_blows_up():   # ~2 min: solve_ivp at the blow-up
    r = simulate(_ctrl("rigid_body"), RIGID_Q0, mode="continuous").run(0)
    assert r.status == "diverged" and 9.7 < r.t_stop < 9.9


def test_endi_real_loop_diverges_from_every_thesis_ic():
    # x1'''' = x3 and x3' = x1 x5 - x2 x4: four integrators without feedback.
    res = simulate(_ctrl("endi"), ENDI_Q0)
    assert list(res.status) == ["diverged"] * 6
    t_stop = np.array([res.run(i).t_stop for i in range(6)])
    assert np.all((t_stop > 5.0) & (t_stop < 9.5))        # measured 9.00 5.29 5.79 9.37 5.76 5.74


def test_batch_equals_single_runs_bit_for_bit():
    res = simulate(_ctrl("endi"), ENDI_Q0[:3], t_final=3.0)
    for i in range(3):
        one = simulate(_ctrl("endi"), ENDI_Q0[i], t_final=3.0)
        assert np.array_equal(res.q[i], one.q[0]) and np.array_equal(res.u[i], one.u[0])
