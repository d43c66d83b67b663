"""Chained-form baselines on the real vehicle models (``nh_mujoco.ideal.simulate``, dt = 0.01 unless
stated): Astolfi's (1996) sigma-process law, and ``homogeneous_tv``, a rho-homogeneous time-periodic
law designed in this project (no published formula for the 4-state chain was retrievable; it is not
registered under an author's name).

The numbers were measured; each assertion says what mechanism produces it.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import REGISTRY
from nh_mujoco.controllers.baselines_chained import homogeneous_norm, sigma_process_gains
from nh_mujoco.ideal import simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import CHAINED
from nh_mujoco.thesis import ICS as THESIS_ICS

DT = 0.01

# The thesis's chained ICs (§6.4); the car with trailer has none in the chained domain: two of ours.
Q0 = {v: np.array([ic.physical() for ic in THESIS_ICS if ic.vehicle == v and ic.form == "chained"])
      for v in ("unicycle", "car", "firetruck")}
Q0["car_trailer"] = np.array([[0.5, 0.3, 0.2, 0.0, 0.1], [-1.0, 0.5, -0.3, 0.1, -0.2]])


@functools.lru_cache(maxsize=None)
def run(law: str, vehicle: str, t_final: float = 20.0, dt: float = DT, mode: str = "sampled", **gains):
    """Cached run of ``law`` from the two ICs ``Q0[vehicle]``."""
    return simulate(make_controller(law, vehicle, gains=gains), Q0[vehicle], t_final=t_final, dt=dt, mode=mode)


# --- Astolfi -----------------------------------------------------------------------------------------

# (vehicle, IC): (status, settling time [s] or stop time, open-loop phase?)
ASTOLFI = {
    ("unicycle", 0): ("converged", 6.28, True),
    ("unicycle", 1): ("converged", 6.68, True),
    ("car", 0): ("converged", 5.85, True),
    ("car", 1): ("converged", 6.28, True),
    ("firetruck", 0): ("converged", 4.36, False),
    ("firetruck", 1): ("singular", 0.16, True),
    ("car_trailer", 0): ("converged", 5.99, True),
    ("car_trailer", 1): ("singular", 0.01, False),
}


@pytest.mark.parametrize("vehicle,i", sorted(ASTOLFI))
def test_astolfi_statuses(vehicle, i):
    status, t, kicked = ASTOLFI[(vehicle, i)]
    r = run("astolfi", vehicle).run(i)
    assert r.status == status, r.stop_reason
    assert np.isnan(r.metrics["open_loop_end_time"]) != kicked
    if status == "converged":
        assert r.metrics["settling_time"] == pytest.approx(t, abs=0.02)
        assert r.metrics["final_error_norm"] < 1e-7
    else:
        assert r.t_stop == pytest.approx(t, abs=0.005)


def test_astolfi_converges_exponentially_at_the_rate_of_x1():
    # v1 = -k x1 held over dt: x1 -> (1 - k dt) x1 per sample, rate -ln(1 - k dt)/dt =
    # 1.005 /s; the sigma-process chain (poles -2, -3, -4) is faster, so |q| decays
    # at x1's rate.
    res = run("astolfi", "car")
    for i in range(2):
        e = np.linalg.norm(res.run(i).q, axis=1)
        assert np.log(e[1000] / e[2000]) / 10.0 == pytest.approx(-np.log(1 - DT) / DT, rel=1e-3)


def test_astolfi_firetruck_ic2_leaves_the_chart():
    # The chained trajectory is fine (bounded), but it crosses the edge of the chart:
    # chain a turns the tractor (x3 = tan theta0 falls, x2 = -5) while chain b turns the
    # trailer the other way (x6 = theta1 rises, x5 = 3); the hitch angle theta1 - theta0
    # reaches 90 deg, where phi1 -> -90 deg ('tiller').  Same without the open-loop
    # phase and at dt = 1e-3: not a sampling effect.
    for gains, dt in (({}, DT), ({"xi_max": 1e6}, 1e-3)):
        r = run("astolfi", "firetruck", t_final=1.0, dt=dt, **gains).run(1)
        assert r.status == "singular" and "'tiller'" in r.stop_reason
        hitch = r.q[-1, 4] - r.q[-1, 2]
        assert abs(np.degrees(hitch) - 90.0) < 2.0


@pytest.mark.slow
def test_astolfi_car_without_open_loop_phase_is_singular_at_dt_001_but_converges_at_dt_0001():
    # From x1 = 0.3 with x4 = 0.5 (xi_3 = 5.6) and x1 = 1 with x3 = 3 the feedback starts
    # with phi_rate = 521 and 2127 rad/s; held for dt = 0.01 this steps phi through
    # 90 deg.  With dt = 1e-3 it converges (transient theta ~ 73 deg, phi ~ 87 deg: x1 = x
    # decays monotonically, so y must be corrected within |x(0)| of travel).
    coarse = run("astolfi", "car", t_final=1.0, xi_max=1e6)
    assert [coarse.run(i).status for i in range(2)] == ["singular", "singular"]
    assert coarse.run(0).metrics["peak_abs_input"]["phi_rate"] > 500
    fine = run("astolfi", "car", t_final=10.0, dt=1e-3, xi_max=1e6)
    for i, t_settle in enumerate((5.735, 5.716)):
        r = fine.run(i)
        assert r.status == "converged"
        assert r.metrics["settling_time"] == pytest.approx(t_settle, abs=0.01)
        assert r.metrics["peak_abs_steering"]["phi"] > 1.5


@pytest.mark.slow
def test_astolfi_car_trailer_ic2_needs_a_finer_sampling():
    # |K| grows fast with the chain length (poles -2..-5: K = (20, -180, 840, -1680)), so
    # the first phi_rate already steps phi past 90 deg; at dt = 1e-3 the run converges.
    r = run("astolfi", "car_trailer", t_final=10.0, dt=1e-3).run(1)
    assert r.status == "converged"
    assert r.metrics["settling_time"] == pytest.approx(6.126, abs=0.01)


def test_astolfi_open_loop_phase_from_x1_zero():
    # x1(0) = 0: the sigma-process is undefined; the open-loop phase v1 = +1, v2 = 0 for
    # 1 s moves x1 to ~1 first, then the feedback converges.
    q0 = np.array([[0.0, 0.3, 0.1, 0.0], [0.0, -0.5, 0.0, 0.2]])
    res = simulate(make_controller("astolfi", "car"), q0, t_final=20.0, dt=DT)
    for i, t_settle in enumerate((5.59, 5.59)):
        r = res.run(i)
        assert r.status == "converged"
        assert r.metrics["open_loop_end_time"] == 1.0
        assert r.metrics["settling_time"] == pytest.approx(t_settle, abs=0.02)
        k = int(round(1.0 / DT))
        assert r.q[k, 0] == pytest.approx(1.0, abs=0.02)        # x moved at unit chained speed
    ctrl = make_controller("astolfi", "car")
    ctrl.reset(q0, DT)
    v = ctrl.chained_inputs(0.0, ctrl.chained(q0), ctrl.xi)
    np.testing.assert_array_equal(v, [[1.0, 0.0], [1.0, 0.0]])


def test_sigma_process_pole_placement():
    for length, poles in ((2, (-2.0, -3.0)), (3, (-2.0, -3.0, -4.0)), (4, (-2.0, -3.0, -4.0, -5.0))):
        k = 1.5
        A = np.diag([j * k for j in range(length)]) + np.diag([-k] * (length - 1), -1)
        B = np.eye(length)[:, :1]
        K = sigma_process_gains(length, k, poles)
        eig = np.sort(np.linalg.eigvals(A - B @ K[None, :]).real)
        np.testing.assert_allclose(eig, np.sort(poles), atol=1e-8)


@pytest.mark.parametrize("gains,message", [
    ({"k": 0}, "parameter 'k' of controller astolfi on car must be > 0, got 0.0"),
    ({"poles": (-2, -3)}, "parameter 'poles' of controller astolfi on car must have 3 values"),
    ({"poles": (-2, -3, 1)}, "parameter 'poles' of controller astolfi on car must be negative"),
    ({"poles": (-2, -2, -3)}, "must be pairwise distinct and distinct from -k = -1.0"),
    ({"poles": (-1, -2, -3)}, "must be pairwise distinct and distinct from -k = -1.0"),
    ({"x1_min": -1}, "parameter 'x1_min' of controller astolfi on car must be >= 0, got -1.0"),
    ({"kick_time": 0}, "parameter 'kick_time' of controller astolfi on car must be > 0, got 0.0"),
])
def test_astolfi_gains_validation(gains, message):
    with pytest.raises(errors.BadParameterError) as exc:
        make_controller("astolfi", "car", gains=gains)
    assert message in str(exc.value)


@pytest.mark.parametrize("vehicle", ["unicycle", "car", pytest.param("car_trailer", marks=pytest.mark.slow),
                                     pytest.param("firetruck", marks=pytest.mark.slow)])
def test_astolfi_inputs_stay_finite_to_60_s(vehicle):
    # The law divides by x1^j down to |x1| ~ x1(0) e^{-60} ~ 1e-26 (no floor).  For the car
    # with trailer this needs x1 = x + 2 d sin^2(theta1 / 2): the former x - d cos(theta1) + d
    # carried an absolute rounding error ~1e-16, became exactly 0 and stalled the chain there
    # (final error 5e-17; with a plain division the inputs were non-finite).  The runs that
    # converge end at max |x| = |x1| ~ 1e-26 (measured on x: the metrics' final_error_norm
    # wraps angles as (a + pi) % 2 pi - pi, which rounds headings below ~1e-16 to 0); the
    # ones that stop singular stop at the same time as in the 20 s runs above.
    res = run("astolfi", vehicle, t_final=60.0)
    form, p = CHAINED[vehicle], get_model(vehicle).params()
    for i in range(2):
        r = res.run(i)
        assert np.all(np.isfinite(r.u)) and np.all(np.isfinite(r.q))
        if ASTOLFI[(vehicle, i)][0] == "converged":
            assert r.status == "converged" and r.t_stop == 60.0
            x_end = form.to_chained(r.q[-1:], p)[0]
            assert 1e-27 < np.abs(x_end).max() == abs(x_end[0]) < 1e-24
        else:
            assert r.status == "singular" and r.t_stop == pytest.approx(ASTOLFI[(vehicle, i)][1], abs=0.005)


@pytest.mark.slow
def test_astolfi_car_trailer_at_dt_0001_to_60_s():
    res = run("astolfi", "car_trailer", t_final=60.0, dt=1e-3)
    for i in range(2):
        r = res.run(i)
        assert r.status == "converged" and np.all(np.isfinite(r.u))
        x_end = CHAINED["car_trailer"].to_chained(r.q[-1:], get_model("car_trailer").params())[0]
        assert 1e-27 < np.abs(x_end).max() == abs(x_end[0]) < 1e-25


# --- homogeneous_tv (designed here; not a published law) --------------------------------------------

def test_no_law_is_registered_under_an_authors_name_without_being_their_law():
    # The two earlier time-varying car laws were "of the form" of Samson (1995) / M'Closkey &
    # Murray (1997), not their printed formulas; they must not carry those names.
    assert "samson" not in REGISTRY and "mccloskey_murray" not in REGISTRY
    assert set(REGISTRY["homogeneous_tv"]) == {"car"}


def test_homogeneous_tv_thesis_car_ics_converge_rho_exponentially():
    # Closed loop homogeneous of degree 0: every rho level set sees the same dynamics, so rho
    # settles on one decay rate, 0.2436 /s, from both ICs (measured 20-60 s; the thesis car ICs
    # (0.3, 0.4, 0.2, 0.5) and (1, -2, 3, -4) are chained coordinates).
    res = run("homogeneous_tv", "car", t_final=60.0)
    form, p = CHAINED["car"], get_model("car").params()
    for i, t_settle in enumerate((22.22, 25.04)):
        r = res.run(i)
        assert r.status == "converged", r.stop_reason
        assert r.metrics["settling_time"] == pytest.approx(t_settle, abs=0.05)
        assert r.metrics["final_error_norm"] < 2e-6
        x = form.to_chained(r.q, p)
        rho = homogeneous_norm(list(x.T), [1, 1, 2, 3])
        assert np.log(rho[2000] / rho[6000]) / 40.0 == pytest.approx(0.2436, rel=0.01)


@pytest.mark.slow
def test_homogeneous_tv_continuous_mode_agrees():
    cont = run("homogeneous_tv", "car", t_final=40.0, mode="continuous")
    samp = run("homogeneous_tv", "car", t_final=40.0)
    for i in range(2):
        assert cont.run(i).status == samp.run(i).status == "converged"
        assert cont.run(i).metrics["settling_time"] == pytest.approx(samp.run(i).metrics["settling_time"], abs=0.1)
        np.testing.assert_allclose(cont.run(i).q[::500], samp.run(i).q[::500], atol=5e-3)


def test_homogeneous_tv_feedback_is_homogeneous_of_degree_one():
    ctrl = make_controller("homogeneous_tv", "car")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(20, 4))
    lam = 0.37
    xd = x * np.array([lam, lam, lam ** 2, lam ** 3])
    for t in (0.0, 0.7, 2.1):
        np.testing.assert_allclose(ctrl.chained_inputs(t, xd, None), lam * ctrl.chained_inputs(t, x, None),
                                   rtol=1e-12, atol=1e-15)
    assert np.all(ctrl.chained_inputs(0.3, np.zeros((1, 4)), None) == 0.0)     # continuous at 0


@pytest.mark.slow
def test_homogeneous_tv_closed_loop_is_homogeneous_of_degree_zero():
    # Degree-0 closed loop: the solution from the dilated IC delta_l(x0) is delta_l(x(t)).  In
    # continuous time on the real car (the chained map is a diffeomorphism) this holds to the
    # integrator's accuracy (measured <= 1e-9 relative over 20 s); the sampled loop holds the
    # physical inputs, not v, over each period, which breaks it at the 1e-2 level.
    form, p = CHAINED["car"], get_model("car").params()
    x0 = np.array([[0.3, 0.4, 0.2, 0.5], [1.0, -2.0, 3.0, -4.0]])
    dil = np.array([0.5, 0.5, 0.25, 0.125])
    q0 = form.from_chained(np.vstack([x0, x0 * dil]), p)
    res = simulate(make_controller("homogeneous_tv", "car"), q0, t_final=20.0, dt=DT, mode="continuous")
    for i in range(2):
        xa, xb = form.to_chained(res.q[i], p) * dil, form.to_chained(res.q[i + 2], p)
        assert np.max(np.abs(xb - xa) / np.abs(xa).max(axis=0)) < 1e-7


def test_homogeneous_tv_gains_validation():
    with pytest.raises(errors.BadParameterError, match="'path' of controller homogeneous_tv on car must define a "
                                                      "Hurwitz polynomial"):
        make_controller("homogeneous_tv", "car", gains={"path": (1, 1, 2)})      # k2 k3 = 1 < k4 = 2
    with pytest.raises(errors.BadParameterError, match="'omega' of controller homogeneous_tv on car must be > 0"):
        make_controller("homogeneous_tv", "car", gains={"omega": 0})
    with pytest.raises(errors.BadParameterError, match="'path' of controller homogeneous_tv on car must have 3"):
        make_controller("homogeneous_tv", "car", gains={"path": (6, 12)})


# --- shared -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("law,vehicle", [("astolfi", "car"), ("astolfi", "firetruck"), ("astolfi", "car_trailer"),
                                         ("homogeneous_tv", "car")])
def test_batch_equals_single_bit_for_bit(law, vehicle):
    q0 = Q0[vehicle]
    batch = simulate(make_controller(law, vehicle), q0, t_final=8.0, dt=DT)
    for i in range(len(q0)):
        single = simulate(make_controller(law, vehicle), q0[i], t_final=8.0, dt=DT)
        j = int(single.stop_index[0]) + 1
        assert np.array_equal(batch.q[i, :j], single.q[0, :j])
        assert np.array_equal(batch.u[i, :j], single.u[0, :j])
        assert batch.status[i] == single.status[0]


@pytest.mark.parametrize("law,vehicle", [("astolfi", "car_trailer"), ("sstsmc", "car_trailer"),
                                         ("homogeneous_tv", "car")])
def test_chained_laws_act_on_the_chained_state_without_goal_shift(law, vehicle):
    # Every chained form maps the goal to x = 0 (tests/test_chained.py), so the laws use
    # to_chained(q) as it is; the car with trailer's goal is x = 0 too (it was x1 = -d).
    ctrl = make_controller(law, vehicle)
    form, p = CHAINED[vehicle], ctrl.model_params
    q = np.vstack([np.zeros(ctrl.model.n), Q0[vehicle]])
    assert np.array_equal(ctrl.chained(q), form.to_chained(q, p))
    assert np.all(ctrl.chained(np.zeros((1, ctrl.model.n))) == 0.0)
