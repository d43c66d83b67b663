"""AISMC of thesis chapter 5 on the real vehicle models (unicycle, car, car_trailer).

The tests assert what the law does on the *physical* model (nh_mujoco.ideal.simulate),
not on the nominal chain (5.6); the mechanisms are in the comments and in the
docstring of nh_mujoco/controllers/aismc.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.aismc import AismcController
from nh_mujoco.ideal import simulate

VEHICLES = ("unicycle", "car", "car_trailer")

# Section 5.5 / figures 5.4, 5.6, 5.8, in the thesis's own state orders.
THESIS_IC = {"unicycle": (2.0, -1.0, 1.0),            # (theta, x, y)
             "car": (-2.0, 1.0, -1.0, 3.0),           # (phi, x, y, theta)
             "car_trailer": (2.0, -1.0, 1.0, -2.0, 2.0)}  # (x, y, phi, theta, theta1)


def ctrl(vehicle: str, **gains) -> AismcController:
    return make_controller("aismc", vehicle, gains=gains)


def replay(c: AismcController, q: np.ndarray, t: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(s0, s)`` along a recorded single run: the law is deterministic, so re-stepping it on the
    recorded states reproduces its internal states exactly."""
    c.reset(q[:1], dt)
    s0s, ss = [], []
    for k in range(len(t)):
        s0, s = c.sliding_variables(q[k:k + 1], c.xi)
        s0s.append(s0[0])
        ss.append(s[0])
        c.step(t[k], q[k:k + 1])
    return np.array(s0s), np.array(ss)


def sum_cF(c: AismcController, q: np.ndarray) -> np.ndarray:
    """``sum_i c_i F_i``: what the compensator must beat (|.| < k) for a sliding mode to exist."""
    F = c.uncertainty(q)
    return sum(c.coeffs[j] * F[:, i] for i, j in enumerate(c.adapted))


# --- structure -----------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_declared_data_is_consistent(vehicle):
    c = ctrl(vehicle)
    n = len(c.chain)
    assert c.coeffs == tuple(float(math.comb(n - 1, j)) for j in range(n))   # 1,2,1 / 1,3,3,1 / 1,4,6,4,1
    assert sorted(c.chain) == sorted(c.model.state_names) == sorted(c.thesis_states)
    assert c.chain[:2] == ("x", "y")                  # every chain starts x' = y (the substitution)
    assert len(c.xi_names) == 1 + len(c.adapted) == 1 + len(c.basis) == 1 + len(c.gains.leakage())
    cfg = c.config()
    assert cfg["gains"]["adaptive"] == "leakage" and cfg["gains"]["k"] == 5.0
    assert ctrl(vehicle, adaptive="pure").config()["gains"]["adaptive"] == "pure"
    q = np.array(THESIS_IC[vehicle])
    assert np.array_equal(c.to_thesis(c.from_thesis(q)), q)


def test_section_5_5_gains_and_basis():
    assert ctrl("unicycle").gains.leakage() == (2.0,)
    assert ctrl("car").gains.leakage() == (3.0, 3.0)
    assert ctrl("car_trailer").gains.leakage() == (1.0, 4.0, 6.0)
    assert ctrl("unicycle").config()["basis"] == {"w3": "cos(2 pi t)"}
    assert ctrl("car").config()["basis"] == {"w3": "cos(2 pi t)", "w4": "sin(2 pi t)"}
    # ERRATA: the third trailer basis is phi5 = sin(4 pi t) (printed "phi4").
    assert ctrl("car_trailer").config()["basis"] == {"w2": "cos(2 pi t)", "w4": "sin(2 pi t)", "w5": "sin(4 pi t)"}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_F_terms_as_corrected_match_the_plant(vehicle):
    # The F formulas (5.25), (5.43) and the ERRATA's F2, F4, F5 for (5.60), written in the
    # thesis's coordinates, equal chain[j]' - chain[j+1] measured on the physical model under
    # the substitution: this checks the x1/x2 swap of (5.44)-(5.52) and the F's of (5.60).
    c = ctrl(vehicle)
    rng = np.random.default_rng(1)
    q = rng.uniform(-1.2, 1.2, size=(200, c.model.n))
    np.testing.assert_allclose(c.uncertainty(q), c.uncertainty_from_plant(q), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("vehicle,nominal_drift", [
    # (5.32)/(5.33) print x3 + 2 x2, (5.47)/(5.51) print x3 + 3 x4 + 3 x2 (thesis numbering).
    ("unicycle", lambda x: x[:, 2] + 2 * x[:, 1]),
    ("car", lambda x: x[:, 2] + 3 * x[:, 3] + 3 * x[:, 1]),
])
def test_printed_s0_derivative_is_wrong_and_corrected_one_holds(vehicle, nominal_drift):
    c = ctrl(vehicle)
    rng = np.random.default_rng(2)
    q = rng.uniform(-1.0, 1.0, size=(100, c.model.n))
    v = rng.uniform(-1.0, 1.0, size=100)
    dq = c.model.f(q, c.plant_input(q, v), c.model_params)
    idx = [c.model.index(nm) for nm in c.chain]
    s0_dot = sum(cj * dq[:, i] for cj, i in zip(c.coeffs, idx, strict=False))
    d = sum(c.coeffs[j] * q[:, idx[j + 1]] for j in range(len(idx) - 1))   # corrected: x3 + 2 x1 / x3 + 3 x4 + 3 x1
    np.testing.assert_allclose(s0_dot, d + sum_cF(c, q) + v, rtol=1e-12, atol=1e-12)
    printed = nominal_drift(c.to_thesis(q)) + sum_cF(c, q) + v
    assert np.max(np.abs(s0_dot - printed)) > 0.5


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_law_against_a_plain_transcription(vehicle):
    # v = v0 + vs (5.9)/(5.15), z' = -d - v0 = k sign(s0), w_hat' = c s phi (- k_i w_hat): the
    # vectorised law equals a row-by-row transcription of the formulas.
    rng = np.random.default_rng(4)
    t = 0.37
    for adaptive in ("leakage", "pure"):
        c = ctrl(vehicle, adaptive=adaptive)
        q = rng.uniform(-1.0, 1.0, size=(5, c.model.n))
        xi = rng.uniform(-1.0, 1.0, size=(5, len(c.xi_names)))
        v, rate = c.new_input(t, q, xi), c.xi_rate(t, q, xi)
        for r in range(5):
            X = [q[r, c.model.index(nm)] for nm in c.chain]
            a, k = c.coeffs, c.gains.k
            s0 = sum(aj * xj for aj, xj in zip(a, X, strict=False))
            s = s0 + xi[r, 0]
            v0 = -sum(a[j] * X[j + 1] for j in range(len(X) - 1)) - k * np.sign(s0)
            adapted = enumerate(zip(c.adapted, c.basis, strict=False))
            vs = -sum(a[j] * xi[r, 1 + i] * b(t) for i, (j, b) in adapted) - k * np.sign(s)
            assert v[r] == pytest.approx(v0 + vs, abs=1e-12)
            assert rate[r, 0] == pytest.approx(k * np.sign(s0), abs=1e-12)
            for i, (j, b) in enumerate(zip(c.adapted, c.basis, strict=False)):
                leak = c.gains.leakage()[i] * xi[r, 1 + i] if adaptive == "leakage" else 0.0
                assert rate[r, 1 + i] == pytest.approx(a[j] * s * b(t) - leak, abs=1e-12)


# --- the integral term ---------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_no_reaching_phase_and_first_step_is_order_dt(vehicle):
    # z(0) = -s0(0) gives s(0) = 0 exactly.  Over the first sample sign(s) = 0, so
    # s(dt) = dt * sum c_i F_i(q0) + O(dt^2): the integral term cancels the nominal part.
    c = ctrl(vehicle)
    q0 = c.from_thesis(np.array(THESIS_IC[vehicle]))
    for dt in (0.01, 0.001):
        res = simulate(c, q0, t_final=5 * dt, dt=dt)
        r = res.run(0)
        _, s = replay(ctrl(vehicle), r.q, r.t, dt)
        assert s[0] == 0.0
        predicted = dt * sum_cF(c, q0[None])[0]
        assert abs(s[1] - predicted) <= 0.2 * abs(predicted) + 50 * dt ** 2


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_s_stays_in_a_k_dt_band_while_the_sliding_mode_exists(vehicle):
    # Near the origin |sum c_i (F_i - w_hat_i phi_i)| < k, a sliding mode exists, and the
    # sampled relay keeps |s| within about (k + |sum c F|) dt: here <= 2 k dt over 5 s.
    dt = 0.01
    c = ctrl(vehicle)
    q0 = np.full(c.model.n, 0.05)
    r = simulate(c, q0, t_final=5.0, dt=dt).run(0)
    assert np.max(np.abs(sum_cF(c, r.q))) < c.gains.k
    _, s = replay(ctrl(vehicle), r.q, r.t, dt)
    assert np.max(np.abs(s)) <= 2 * c.gains.k * dt
    assert np.max(np.abs(s)) >= 0.2 * c.gains.k * dt        # it does chatter at the sampling rate


# --- adaptive-law readings -------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_adaptive_reading_is_selectable_and_changes_the_trajectory(vehicle):
    n = ctrl(vehicle).model.n
    q0 = np.full(n, 0.05)
    runs = {a: simulate(ctrl(vehicle, adaptive=a), q0, t_final=3.0, dt=0.01).run(0) for a in ("leakage", "pure")}
    assert np.max(np.abs(runs["leakage"].q - runs["pure"].q)) > 1e-4
    # Leakage gains matter only in the leakage reading.
    bump = {"k1": 10.0}
    pure_bumped = simulate(ctrl(vehicle, adaptive="pure", **bump), q0, t_final=3.0, dt=0.01).run(0)
    leak_bumped = simulate(ctrl(vehicle, **bump), q0, t_final=3.0, dt=0.01).run(0)
    assert np.array_equal(pure_bumped.q, runs["pure"].q)
    assert not np.array_equal(leak_bumped.q, runs["leakage"].q)


# --- vectorisation ---------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_batch_equals_single_runs_bit_for_bit(vehicle):
    c = ctrl(vehicle)
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-0.3, 0.3, size=(3, c.model.n))
    batch = simulate(c, q0, t_final=2.0, dt=0.01)
    for i in range(3):
        single = simulate(ctrl(vehicle), q0[i], t_final=2.0, dt=0.01)
        assert np.array_equal(batch.q[i], single.q[0])
        assert np.array_equal(batch.u[i], single.u[0])
        assert batch.status[i] == single.status[0]


# --- the thesis's initial conditions ---------------------------------------------------------------

@pytest.mark.parametrize("adaptive", ["leakage", "pure"])
@pytest.mark.parametrize("dt", [0.01, 0.001])
@pytest.mark.parametrize("vehicle,t_min,t_max", [
    # Thesis: converges, settling 4 s.  Measured: singular at t = 0.09-0.10 s.  theta(0) = 2 > pi/2
    # and reaching the origin means crossing cos(theta) = 0 where u2 = y / cos(theta) (5.24) is
    # infinite (y is still ~0.2-0.3 there).  No sliding mode at t = 0 either: 2|F| = 8.4 > k = 5.
    ("unicycle", 0.05, 0.12),
    # Thesis: converges, settling 6 s.  Measured: singular at t = 1.18-1.20 s.  Here 3|F3 + F4| =
    # 4.0 < k, the sliding mode holds and s0 reaches 0 at |s0(0)|/k = 1 s, but on s0 = 0 theta is
    # still ~2.07 > pi/2 (and the steering has been driven to phi ~ -4.2 rad); the reduced dynamics
    # then push theta through pi/2, where v = y / cos(theta) (5.41) is infinite.
    ("car", 1.1, 1.3),
    # Thesis: converges, settling 10 s.  Measured: singular at t = 0.10-0.11 s.  theta(0) = -2;
    # |4F2 + 6F4 + 4F5| = 13 > k at t = 0 (no sliding mode), theta crosses -pi/2 where
    # u1 = y / (cos(phi) cos(theta)) (5.59) is infinite.
    ("car_trailer", 0.05, 0.13),
])
def test_thesis_initial_condition_reaches_the_substitution_singularity(vehicle, t_min, t_max, dt, adaptive):
    c = ctrl(vehicle, adaptive=adaptive)
    q0 = c.from_thesis(np.array(THESIS_IC[vehicle]))
    r = simulate(c, q0, t_final=20.0, dt=dt).run(0)
    assert r.status == "singular"
    assert "aismc_cos_theta" in r.stop_reason
    assert t_min <= r.t_stop <= t_max
    th = c.model.index("theta")
    assert math.cos(r.q[0, th]) < 0 < math.cos(r.q[-1, th])     # |theta| went from > pi/2 to < pi/2
    assert r.metrics["final_error_norm"] > 1.0


def test_car_thesis_ic_slides_then_crosses():
    # The mechanism of the car row above, step by step (dt = 0.001, leakage).
    dt = 0.001
    c = ctrl("car")
    q0 = c.from_thesis(np.array(THESIS_IC["car"]))
    assert abs(sum_cF(c, q0[None])[0]) < c.gains.k
    r = simulate(c, q0, t_final=3.0, dt=dt).run(0)
    s0, s = replay(ctrl("car"), r.q, r.t, dt)
    k1 = int(round(1.02 / dt))
    assert np.max(np.abs(s[:k1])) < 0.05              # sliding: s ~ 0
    assert abs(s0[k1]) < 0.05                          # s0 reached 0 at ~ |s0(0)| / k = 1 s
    assert r.q[k1, c.model.index("theta")] > math.pi / 2 + 0.2
    assert r.status == "singular" and r.t_stop < 1.3


# --- what the law does near the origin ------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_y_zero_is_invariant_so_x_never_moves(vehicle):
    # The substitution sets the rear-axle speed to y / cos(theta), so y' = y tan(theta): y = 0
    # stays 0, x' = y = 0, and x keeps its initial value whatever the law does with the other
    # states.  s -> 0 (and even s0 -> 0) does not imply x -> 0.
    c = ctrl(vehicle)
    q0 = np.zeros(c.model.n)
    q0[c.model.index("x")] = 0.5
    r = simulate(c, q0, t_final=10.0, dt=0.01).run(0)
    assert r.status == "not_converged"
    assert np.all(r.q[:, c.model.index("x")] == 0.5)
    assert np.all(r.q[:, c.model.index("y")] == 0.0)
    assert r.metrics["final_error_norm"] >= 0.5


def test_unicycle_not_locally_attractive_and_unstable_for_negative_y():
    # On s0 = x + 2y + theta = 0 the closed loop is x' = y, y' = y tan(-x - 2y).
    # y0 > 0: y decays, x rises and stops where y reaches 0: x -> ~sqrt(2 y0) (linearised phase plane
    # dy/dx = -x - 2y), an equilibrium with theta = -x.  y0 < 0: theta = -x - 2y > 0 grows, |y|
    # grows, theta runs to pi/2 and the substitution becomes singular.  Same for both readings
    # and for dt = 0.01 / 0.001 (see the report): not even locally attractive, not stable.
    c = ctrl("unicycle")
    r = simulate(c, [[0.0, 0.01, 0.0], [0.0, -0.01, 0.0]], t_final=30.0, dt=0.01)
    up, down = r.run(0), r.run(1)
    assert up.status == "not_converged"
    assert 0.10 < up.q[-1, 0] < 0.16 and abs(up.q[-1, 1]) < 2e-3        # x* ~ sqrt(0.02) = 0.141
    assert down.status == "singular" and "aismc_cos_theta" in down.stop_reason
    assert 10.0 < down.t_stop < 20.0


@pytest.mark.parametrize("vehicle", ["car", "car_trailer"])
def test_car_and_trailer_stop_away_from_the_origin(vehicle):
    # From y0 = +-0.01 (everything else 0) both vehicles stop with y ~ 0 and |x| ~ 0.25-0.28:
    # an error 25x the initial one (measured: car 0.34 / 0.46, trailer 0.30 / 0.81).
    c = ctrl(vehicle)
    q0 = np.zeros((2, c.model.n))
    q0[:, c.model.index("y")] = (0.01, -0.01)
    res = simulate(c, q0, t_final=30.0, dt=0.01)
    for i in range(2):
        r = res.run(i)
        assert r.status == "not_converged"
        assert 0.2 < abs(r.q[-1, c.model.index("x")]) < 0.35
        assert abs(r.q[-1, c.model.index("y")]) < 0.01
        assert r.metrics["final_error_norm"] > 0.25


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_law_does_stabilise_the_nominal_chain(vehicle):
    # On the nominal chain (5.6) (F = 0: chain[j]' = chain[j+1], last' = v) the same law does converge
    # to a chatter band of size ~k dt: the thesis's figures look like this system, not the plant.
    dt, T = 0.01, 20.0
    c = ctrl(vehicle)
    q = c.from_thesis(np.array(THESIS_IC[vehicle]))[None].copy()
    c.reset(q, dt)
    idx = [c.model.index(nm) for nm in c.chain]
    for k in range(int(T / dt)):
        v = c.new_input(k * dt, q, c.xi)
        c.xi = c.update(k * dt, q, c.xi, None, dt)
        X = q[:, idx]
        q[:, idx[:-1]] = X[:, :-1] + dt * X[:, 1:]
        q[:, idx[-1]] = X[:, -1] + dt * v
    assert np.linalg.norm(q) < 10 * c.gains.k * dt


# --- errors --------------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", VEHICLES)
def test_bad_gains_raise_naming_the_value(vehicle):
    with pytest.raises(errors.BadParameterError,
                       match=r"'adaptive'.*aismc on " + vehicle + r".*'leakage', 'pure'.*'foo'"):
        ctrl(vehicle, adaptive="foo")
    for bad in (0.0, -1.0):
        with pytest.raises(errors.BadParameterError,
                           match=r"'k' of controller aismc on " + vehicle + r" must be > 0, got " + str(bad)):
            ctrl(vehicle, k=bad)
    with pytest.raises(errors.BadParameterError, match=r"'k1'.*> 0, got 0"):
        ctrl(vehicle, k1=0)
    with pytest.raises(errors.UnknownNameError, match="k9"):
        ctrl(vehicle, k9=1.0)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_substitution_singular_set_is_declared_and_checked(vehicle):
    c = ctrl(vehicle)
    names = {ss.name for ss in c.singular_sets()}
    assert "aismc_cos_theta" in names
    if vehicle == "car_trailer":
        assert "aismc_cos_phi" in names              # u1 = y / (cos(phi) cos(theta)) (5.59)
    assert all(not ss.domain for ss in c.singular_sets())
    q0 = np.full(c.model.n, 0.1)
    q0[c.model.index("theta")] = math.pi / 2
    with pytest.raises(errors.SingularStateError, match="aismc_cos_theta"):
        simulate(c, q0, t_final=1.0, dt=0.01)
