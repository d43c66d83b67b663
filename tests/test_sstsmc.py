"""SSTSMC (thesis ch. 6, §6.3) on the real vehicle models, from the thesis's chained initial conditions.

Every number here was measured with ``nh_mujoco.ideal.simulate`` (dt = 0.01, RK4
substeps, zero-order hold) and is asserted with a margin; each assertion says why
the closed loop does what it does.  Thesis claim for every IC: "converges to zero
almost surely"; §6.4.4: car settling ~8 s.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import CHAINED
from nh_mujoco.thesis import ICS as THESIS_ICS

DT = 0.01

# §6.4.1.3, §6.4.2.3, §6.4.3.3 print chained coordinates (nh_mujoco.thesis.catalogue converts them).
CHAINED_ICS = {v: [ic.printed for ic in THESIS_ICS if ic.vehicle == v and ic.form == "chained"]
               for v in ("unicycle", "car", "firetruck")}
# The car with trailer has no chapter-6 IC (its thesis IC, Fig. 5.8, is outside the chained domain).
CAR_TRAILER_Q0 = np.array([[0.5, 0.3, 0.2, 0.0, 0.1], [-1.0, 0.5, -0.3, 0.1, -0.2]])


def physical(vehicle: str) -> np.ndarray:
    return np.array([ic.physical() for ic in THESIS_ICS if ic.vehicle == vehicle and ic.form == "chained"])


@functools.lru_cache(maxsize=None)
def _run(vehicle, t_final, q0_rows, gains):
    q0 = physical(vehicle) if q0_rows is None else np.array(q0_rows)
    return simulate(make_controller("sstsmc", vehicle, gains=dict(gains)), q0, t_final=t_final, dt=DT)


def run(vehicle: str, t_final: float = 40.0, q0=None, **gains):
    """Cached sstsmc run from the thesis ICs of ``vehicle`` (or ``q0``)."""
    return _run(vehicle, t_final, None if q0 is None else tuple(map(tuple, q0)), tuple(sorted(gains.items())))


def chained_traj(vehicle: str, q: np.ndarray) -> np.ndarray:
    return CHAINED[vehicle].to_chained(q, get_model(vehicle).params())


# --- the thesis ICs -----------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle", sorted(CHAINED_ICS))
def test_thesis_ics_are_inside_the_valid_region(vehicle):
    form, p = CHAINED[vehicle], get_model(vehicle).params()
    q0 = physical(vehicle)
    assert np.all(form.singular.margin(q0, p) > 0.25)          # smallest: car IC 2, cos(theta) = 0.316
    np.testing.assert_allclose(form.to_chained(q0, p), CHAINED_ICS[vehicle], atol=1e-12)


def test_car_trailer_thesis_ic_is_outside_the_chained_domain():
    # Fig. 5.8's (theta, theta1) = (-2, 2): cos(theta1) < 0 and cos(theta - theta1) < 0.
    (ic,) = [ic for ic in THESIS_ICS if ic.vehicle == "car_trailer" and ic.label.startswith("Fig")]
    with pytest.raises(errors.SingularStateError, match="chained"):
        simulate(make_controller("sstsmc", "car_trailer"), ic.physical(), t_final=1.0, dt=DT)


# (vehicle, IC index): (status at 40 s, final |q|, phase-switch time [s])
MEASURED = {
    ("unicycle", 0): ("converged", 0.0098, 8.19),   # the residual ends inside the bound by 1e-14 (below)
    ("unicycle", 1): ("practical", 0.0108, 8.06),
    ("car", 0): ("practical", 0.0431, 8.85),
    ("car", 1): ("practical", 0.0587, 9.51),
    ("firetruck", 0): ("practical", 0.0511, 9.19),
    ("firetruck", 1): ("practical", 0.0584, 9.42),
}


@pytest.mark.parametrize("vehicle,i", sorted(MEASURED))
def test_status_from_thesis_ics(vehicle, i):
    """Not 'converged' as claimed: 'practical' (position error 0.01-0.06 m > tol = 0.01), except the
    unicycle from Fig. 5.4, whose frozen residual, 0.0098 m, ends inside the bound: its final-window
    maximum is 0.01 - 1e-14 (the position error crosses 0.01 at 17.38 s). Converged to the tolerance,
    not asymptotically: the residual does not decay.

    Mechanism: step 4 sets every chain input to 0, so the chain heads are frozen at
    their values at the switch (< switch_tol = 1e-3) and x_{i+1}' = x_i v1 carries
    them, scaled by powers of |x1(switch)| ~ 9-10 (x1 grew like t in step 3), into
    the final state; see test_step4_residual_is_the_frozen_chain.
    """
    status, err, t_sw = MEASURED[(vehicle, i)]
    r = run(vehicle).run(i)
    assert r.status == status, r.stop_reason
    assert r.metrics["final_error_norm"] == pytest.approx(err, rel=0.05)
    assert r.metrics["final_error_norm"] > 1e-2 * 0.95
    assert r.metrics["phase_switch_time"] == pytest.approx(t_sw, abs=0.02)


@pytest.mark.parametrize("vehicle", ["unicycle", "car"])
def test_not_even_practical_within_20_s(vehicle):
    # The switch comes at 8-9.5 s with |x1| ~ 9-10.5, and step 4 returns at |v1| =
    # k_return = 1: x1 is still far from 0 in the final window [16, 20] s.
    res = run(vehicle, t_final=20.0)
    for i in range(2):
        r = res.run(i)
        assert r.status == "not_converged"
        assert r.metrics["final_window_max_error"] > 1.0


def test_step3_drives_x1_at_unit_speed():
    # Step 3 (6.13): v1 = 1.  Unicycle: x1 = theta = theta0 + t exactly (omega = v1 is
    # held exactly); car: x1 = x, the car drives away at |v| cos(theta) ~ 1.
    r = run("unicycle").run(0)
    x = chained_traj("unicycle", r.q)
    k = int(round(r.metrics["phase_switch_time"] / DT))
    assert x[k, 0] == pytest.approx(CHAINED_ICS["unicycle"][0][0] + r.t[k], abs=1e-9)
    rc = run("car").run(0)
    xc = chained_traj("car", rc.q)
    kc = int(round(rc.metrics["phase_switch_time"] / DT))
    assert xc[kc, 0] == pytest.approx(0.3 + rc.t[kc], abs=0.02)


def test_phase_switch_condition():
    # The latch: first sample with max |x2..xn| < switch_tol; never before.
    r = run("car").run(0)
    x = chained_traj("car", r.q)
    k = int(round(r.metrics["phase_switch_time"] / DT))
    size = np.max(np.abs(x[:, 1:]), axis=1)
    assert size[k] < 1e-3
    assert np.all(size[:k] >= 1e-3)


def test_step4_residual_is_the_frozen_chain():
    # In step 4 v2 = 0: x2 stays at its switch value, and along x1 the chain integrates
    # exactly: x3 = x3s + x2s D, x4 = x4s + x3s D + x2s D^2 / 2, D = x1 - x1s.  That is
    # the whole final error in y = x4 (0.042 from x2s = 7.9e-4 and D = -9.15).
    r = run("car").run(0)
    x = chained_traj("car", r.q)
    k = int(round(r.metrics["phase_switch_time"] / DT))
    xs, xf = x[k], x[-1]
    d = xf[0] - xs[0]
    assert abs(d) > 9.0
    assert xf[1] == pytest.approx(xs[1], rel=1e-3)
    assert xf[2] == pytest.approx(xs[2] + xs[1] * d, rel=0.02)
    assert xf[3] == pytest.approx(xs[3] + xs[2] * d + xs[1] * d * d / 2, rel=0.02)
    assert abs(xf[3]) > 0.04


@pytest.mark.slow
def test_step4_sign_chatters_x1_at_k_return_dt():
    # Sampled sign(x1): x1 ends in a two-cycle whose jump is k_return * dt (0.01 for
    # the defaults, the size of tol): the verdict cannot be better than 'practical'
    # at tol = 1e-2 unless the cycle happens to straddle 0 evenly.
    for vehicle, kr in (("car", 1.0), ("car", 5.0)):
        r = run(vehicle, k_return=kr).run(0)
        x1 = chained_traj(vehicle, r.q)[-200:, 0]
        jumps = np.abs(np.diff(x1))
        assert np.allclose(jumps, kr * DT, rtol=0.02)
        assert np.max(np.abs(x1)) <= kr * DT * 1.02
        # period two, up to a drift of ~1e-8 per cycle (theta != 0 makes the forward
        # and backward steps of the held speed differ slightly)
        np.testing.assert_allclose(x1[2:], x1[:-2], atol=1e-6)


# final error vs switch_tol and k_return, car IC 1 (0.3, 0.4, 0.2, 0.5), 60 s:
#   switch_tol \ k_return     0.5            1              2             5
#   1e-2              nc 0.226       nc 0.226      nc 0.226      nc 0.227
#   1e-3              pr 0.0434      pr 0.0431     pr 0.0442     pr 0.0431 (window 0.066)
#   1e-4              cv 0.0085      pr 0.0069     pr 0.0121     pr 0.0407
@pytest.mark.parametrize("switch_tol,k_return,status,err", [
    (1e-2, 1.0, "not_converged", 0.226),
    (1e-3, 1.0, "practical", 0.0431),
    (1e-4, 0.5, "converged", 0.00846),
    (1e-4, 5.0, "practical", 0.0407),
])
def test_switch_tol_and_k_return(switch_tol, k_return, status, err):
    # Smaller switch_tol: smaller frozen residual (~switch_tol * |x1s|^2 / 2), but a
    # later switch (6.2 / 8.9 / 11.4 s).  Larger k_return: faster return, larger
    # two-cycle (k_return * dt): with 1e-4, k_return 0.5 is converged, 5 is not.
    r = run("car", t_final=60.0, switch_tol=switch_tol, k_return=k_return).run(0)
    assert r.status == status, r.stop_reason
    assert r.metrics["final_error_norm"] == pytest.approx(err, rel=0.05)


@pytest.mark.slow
def test_car_trailer():
    # Same algorithm on the 5-state chain: the frozen residual now grows like
    # switch_tol |x1s|^3 / 6 (|x1s| ~ 10): IC 1 ends at 0.128 > practical_radius.
    res = run("car_trailer", q0=CAR_TRAILER_Q0)
    statuses = [res.run(i).status for i in range(2)]
    errs = [res.run(i).metrics["final_error_norm"] for i in range(2)]
    assert statuses == ["not_converged", "practical"]
    np.testing.assert_allclose(errs, [0.128, 0.0725], rtol=0.05)
    fine = run("car_trailer", q0=CAR_TRAILER_Q0, switch_tol=1e-5)
    np.testing.assert_allclose([fine.run(i).metrics["final_error_norm"] for i in range(2)],
                               [0.00713, 0.00344], rtol=0.05)


def test_firetruck_two_surfaces_both_reach_zero_before_the_switch():
    # ERRATA (6.38): s_a on (x2, x3, x4) with v2, s_b on (x5, x6) with v3.  At the switch
    # both chains are below switch_tol, so both surfaces have done their job.
    r = run("firetruck").run(1)
    x = chained_traj("firetruck", r.q)
    k = int(round(r.metrics["phase_switch_time"] / DT))
    assert np.all(np.abs(x[k, 1:]) < 1e-3)
    assert np.max(np.abs(x[:k // 2, 4:])) > 1.0          # chain b did move (x5(0) = 3, x6(0) = 2)


# --- interface -----------------------------------------------------------------------------------

def test_phase_exposed_and_switch_time_nan_without_switch():
    ctrl = make_controller("sstsmc", "car")
    q0 = physical("car")
    res = simulate(ctrl, q0, t_final=2.0, dt=DT)
    assert np.all(np.isnan([res.run(i).metrics["phase_switch_time"] for i in range(2)]))
    assert ctrl.phase().tolist() == [3, 3]
    ctrl.reset(q0[:1], DT)
    q = q0[:1]
    model, p = get_model("car"), get_model("car").params()
    phases = []
    for k in range(1200):
        u = ctrl.step(k * DT, q)
        q = q + DT * model.f(q, u, p)
        phases.append(int(ctrl.phase()[0]))
    assert phases[0] == 3 and phases[-1] == 4
    assert phases == sorted(phases)                      # latched: never back to 3


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "firetruck"])
def test_batch_equals_single_bit_for_bit(vehicle):
    q0 = physical(vehicle)
    batch = simulate(make_controller("sstsmc", vehicle), q0, t_final=12.0, dt=DT)
    for i in range(len(q0)):
        single = simulate(make_controller("sstsmc", vehicle), q0[i], t_final=12.0, dt=DT)
        assert np.array_equal(batch.q[i], single.q[0])
        assert np.array_equal(batch.u[i], single.u[0])
        assert batch.run(i).metrics["phase_switch_time"] == single.run(0).metrics["phase_switch_time"]


@pytest.mark.parametrize("gains,message", [
    ({"rho": 1.5}, "parameter 'rho' of controller sstsmc on car must be >= 2, got 1.5"),
    ({"k1": 0}, "parameter 'k1' of controller sstsmc on car must be > 0, got 0.0"),
    ({"k2": -1}, "parameter 'k2' of controller sstsmc on car must be > 0, got -1.0"),
    ({"switch_tol": 0}, "parameter 'switch_tol' of controller sstsmc on car must be > 0, got 0.0"),
    ({"k_return": -2}, "parameter 'k_return' of controller sstsmc on car must be > 0, got -2.0"),
    ({"surface": (1, 1)}, "parameter 'surface' of controller sstsmc on car must have 3 values"),
    ({"surface": (1, -2, 1)}, "parameter 'surface' of controller sstsmc on car must have positive"),
])
def test_gains_validation(gains, message):
    with pytest.raises(errors.BadParameterError) as exc:
        make_controller("sstsmc", "car", gains=gains)
    assert message in str(exc.value)


def test_gains_validation_hurwitz_and_firetruck_second_surface():
    with pytest.raises(errors.BadParameterError, match="'surface' of controller sstsmc on car_trailer must define "
                                                      "a Hurwitz polynomial"):
        make_controller("sstsmc", "car_trailer", gains={"surface": (1, 1, 1, 5)})   # 1 * 1 < 5
    with pytest.raises(errors.BadParameterError, match="'surface_b' of controller sstsmc on firetruck must have 2"):
        make_controller("sstsmc", "firetruck", gains={"surface_b": (1, 2, 1)})


def test_thesis_defaults():
    g = make_controller("sstsmc", "unicycle").gains
    assert (g.k1, g.k2, g.surface) == (1.0, 5.0, (1.0, 1.0))
    for vehicle in ("car", "firetruck"):
        g = make_controller("sstsmc", vehicle).gains
        assert (g.k1, g.k2, g.rho) == (4.0, 10.0, 4.0)
    assert make_controller("sstsmc", "car").gains.surface == (1.0, 2.0, 1.0)
    assert make_controller("sstsmc", "firetruck").gains.per_chain("surface") == ((1.0, 2.0, 1.0), (1.0, 1.0))
    assert make_controller("sstsmc", "car_trailer").gains.surface == (1.0, 3.0, 3.0, 1.0)


def test_boundary_layer_zero_is_the_printed_relay_and_positive_is_linear_inside():
    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal import simulate
    q0 = CHAINED["car"].from_chained(np.array([[0.3, 0.4, 0.2, 0.5]]), get_model("car").params())
    base = simulate(make_controller("sstsmc", "car"), q0, t_final=20.0, dt=0.01).run(0)
    zero = simulate(make_controller("sstsmc", "car", gains={"boundary_layer": 0.0}), q0, t_final=20.0, dt=0.01).run(0)
    assert np.array_equal(base.q, zero.q)
    layer = simulate(make_controller("sstsmc", "car", gains={"boundary_layer": 0.5}), q0, t_final=20.0, dt=0.01).run(0)
    x1 = CHAINED["car"].to_chained(layer.q, get_model("car").params())[:, 0]
    v1 = np.cos(layer.q[:, 2]) * layer.u[:, 0]
    inside = (np.abs(x1) < 0.5) & (layer.t > layer.metrics["phase_switch_time"] + 0.01)
    inside[-1] = False   # the last row repeats the last command applied
    assert inside.any()
    assert np.allclose(v1[inside], -x1[inside] / 0.5, atol=1e-9)
    with pytest.raises(errors.BadParameterError,
                       match="'boundary_layer' of controller sstsmc on car must be >= 0, got -1.0"):
        make_controller("sstsmc", "car", gains={"boundary_layer": -1})
