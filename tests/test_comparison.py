"""Ideal vs physics comparison (nh_mujoco.comparison): each budget stage is the run it says it is, the
fitted lag reproduces the servo's step response, the outputs, and bad input.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import math

import matplotlib.image
import numpy as np
import pytest

import nh_mujoco
from nh_mujoco import errors
from nh_mujoco.comparison import STAGE_KEYS, ServoAdapter, compare, deviation, fit_lag, lagged_model, plots
from nh_mujoco.comparison.lag import fit_tau, lagged_means
from nh_mujoco.comparison.stages import lag_substeps
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics.runner import PhysicsOptions, build_model
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.servo import ServoLimits, make_servo
from nh_mujoco.thesis import ICS

IC = {(ic.vehicle, ic.label): ic.physical() for ic in ICS}
CASES = {"unicycle": ("aicardi", IC["unicycle", "Fig. 6.2, chained"]),
         "car": ("astolfi", IC["car", "Figs 6.7/6.16/6.17, chained"]),
         "firetruck": ("astolfi", IC["firetruck", "Fig. 6.12, chained"])}


def plant_of(vehicle: str, *, wide: bool = False):
    law = make_controller(CASES[vehicle][0], vehicle)
    plant = servo_plant(build_model(vehicle, PhysicsOptions(), law.model_params))
    if wide:   # actuator ranges that never clip (the wheel-speed scaling acts at the ctrlrange)
        plant = dataclasses.replace(plant, ctrl_low=tuple(-1e9 for _ in plant.ctrl_low),
                                    ctrl_high=tuple(1e9 for _ in plant.ctrl_high))
    return plant


HUGE = ServoLimits(speed=1e9, acceleration=1e9, yaw_rate=1e9, yaw_acceleration=1e9, steer_range=1.5,
                   steer_rate=1e9, tiller_range=1.5, tiller_rate=1e9, command_timeout=1e9)


def servo_run(vehicle: str, limits: ServoLimits, *, wide=False, t_final=5.0, model=None, q0=None, substeps=4):
    law_name, q0_default = CASES[vehicle]
    adapter = ServoAdapter(make_controller(law_name, vehicle), make_servo(plant_of(vehicle, wide=wide), limits),
                           model=model)
    q0 = q0_default if q0 is None else q0
    return adapter, simulate_ideal(adapter, q0, t_final=t_final, dt=0.01, substeps=substeps)


# --- stage servo_limits: the servo layer's limits in kinematic terms ----------------------------------

@pytest.mark.parametrize("vehicle", sorted(CASES))
def test_servo_limits_that_never_act_give_the_ideal_reference_bit_for_bit(vehicle):
    law_name, q0 = CASES[vehicle]
    ref = simulate_ideal(make_controller(law_name, vehicle), q0, t_final=5.0, dt=0.01)
    adapter, res = servo_run(vehicle, HUGE, wide=True)
    assert all(int(c[0]) == 0 for c in adapter.servo.counts.values()), adapter.servo.counts
    assert np.array_equal(res.q, ref.q) and np.array_equal(res.u, ref.u)


@pytest.mark.parametrize("vehicle", sorted(CASES))
def test_default_servo_limits_act_and_bound_the_applied_command(vehicle):
    """The opposite case (the test above can fail): the default limits act on these runs, and the
    command driving the ideal plant obeys them."""
    law_name, q0 = CASES[vehicle]
    lim = ServoLimits()
    ref = simulate_ideal(make_controller(law_name, vehicle), q0, t_final=5.0, dt=0.01)
    adapter, res = servo_run(vehicle, lim)
    r, m = res.run(0), get_model(vehicle)
    assert sum(int(c[0]) for c in adapter.servo.counts.values()) > 0
    assert not np.array_equal(res.q, ref.q)
    v = r.u[:-1, m.input_index("v")]
    assert np.max(np.abs(v)) <= lim.speed * (1 + 1e-12)
    assert np.max(np.abs(np.diff(np.concatenate([[0.0], v])))) <= lim.acceleration * 0.01 * (1 + 1e-9)
    for state, rng in zip(m.steering_states, ("steer_range", "tiller_range"), strict=False):
        assert np.max(np.abs(m.get(r.q, state))) <= getattr(lim, rng) + 1e-9
        assert np.max(np.abs(r.u[:-1, m.input_index(f"{state}_rate")])) <= \
            getattr(lim, rng.replace("range", "rate")) * (1 + 1e-9)
    if vehicle == "unicycle":
        assert np.max(np.abs(r.u[:-1, m.input_index("omega")])) <= lim.yaw_rate * (1 + 1e-12)


# --- stage actuator_lag: the lagged plant ------------------------------------------------------------

def test_actuator_lag_of_zero_is_servo_limits_bit_for_bit():
    m = get_model("car")
    _, ref = servo_run("car", ServoLimits())
    lm = lagged_model(m, {"v": 0.0, "phi_rate": 0.0})
    assert lm.n == m.n
    _, res = servo_run("car", ServoLimits(), model=lm)
    assert np.array_equal(res.q, ref.q) and np.array_equal(res.u, ref.u)


def test_actuator_lag_approaches_servo_limits_as_tau_goes_to_zero():
    """Deviation from servo_limits is O(tau): it shrinks fourfold with each fourfold smaller tau."""
    m = get_model("car")
    _, ref = servo_run("car", ServoLimits(), t_final=3.0)
    q0 = CASES["car"][1]
    devs = []
    for tau in (4e-3, 1e-3, 2.5e-4):
        lm = lagged_model(m, {"v": tau, "phi_rate": tau})
        sub = lag_substeps(lm.taus, 0.01, 4)
        _, res = servo_run("car", ServoLimits(), t_final=3.0, model=lm, q0=np.concatenate([q0, [0.0, 0.0]]),
                           substeps=sub)
        assert res.status[0] == ref.status[0]
        devs.append(float(np.max(np.abs(m.state_error(res.q[0, :, :m.n], ref.q[0])))))
    assert devs[0] > devs[1] > devs[2]
    # measured: 0.0121, 0.00303, 0.000757 (ratios 4.00, 4.00)
    assert 3.6 < devs[0] / devs[1] < 4.4 and 3.6 < devs[1] / devs[2] < 4.4, devs
    assert devs[2] < 1e-3


def test_lag_states_are_the_first_order_lag_of_the_applied_command():
    """z(k+1) = a z(k) + (1 - a) u(k), a = exp(-dt / tau), for the zero-order-hold applied command
    (RK4 at h <= tau / 2: relative error ~1e-4 per step)."""
    m = get_model("car")
    tau = {"v": 0.03, "phi_rate": 0.01}
    lm = lagged_model(m, tau)
    _, res = servo_run("car", ServoLimits(), t_final=3.0, model=lm, q0=np.concatenate([CASES["car"][1], [0, 0]]),
                       substeps=lag_substeps(lm.taus, 0.01, 4))
    r = res.run(0)
    for c, name in enumerate(m.input_names):
        z = r.q[:, lm.index(f"{name}_lag")]
        a = math.exp(-0.01 / tau[name])
        exact = np.zeros_like(z)
        for k in range(len(z) - 1):
            exact[k + 1] = a * exact[k] + (1 - a) * r.u[k, c]
        assert np.max(np.abs(z - exact)) <= 1e-3 * np.max(np.abs(exact))
    # the vehicle is driven by z, not by u: the steering angle differs from the integral of the applied
    # rate by tau * z (z' = (u - z) / tau integrates to int z = int u - tau z)
    phi = m.get(r.q, "phi")
    gap = phi - phi[0] - 0.01 * np.concatenate([[0.0], np.cumsum(r.u[:-1, m.input_index("phi_rate")])])
    z_phi = r.q[:, lm.index("phi_rate_lag")]
    assert np.max(np.abs(gap)) > 1e-3
    assert np.allclose(gap, -tau["phi_rate"] * z_phi, atol=1e-3 * np.max(np.abs(gap)))


def test_lagged_model_rejects_bad_taus():
    m = get_model("car")
    with pytest.raises(errors.UnknownNameError, match="omega"):
        lagged_model(m, {"v": 0.0, "phi_rate": 0.0, "omega": 0.1})
    with pytest.raises(errors.BadParameterError, match="phi_rate"):
        lagged_model(m, {"v": 0.0})
    with pytest.raises(errors.BadParameterError, match=">= 0"):
        lagged_model(m, {"v": -0.01, "phi_rate": 0.0})


# --- the fitted lag ---------------------------------------------------------------------------------

def test_fit_tau_recovers_a_known_lag():
    dt = 0.01
    u = np.concatenate([np.zeros(10), np.full(60, 0.5), np.full(60, -0.5), np.zeros(40)])
    for tau in (0.0, 0.0037, 0.023):
        got, rms, _ = fit_tau(u, lagged_means(u, tau, dt), dt)
        assert abs(got - tau) <= 1e-6 and rms <= 1e-6


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "firetruck"])
def test_fitted_lag_reproduces_the_servo_step_response(vehicle):
    """RMS error of the fitted lag <= 5 % of the step amplitude per input, and no worse than no lag.
    Measured: the wheels have no lag (the servo's acceleration lead cancels it: tau = 0, RMS 0.2 % of
    the step); the steering servos respond with an overshoot (velocity feed-forward), which a
    first-order lag cannot reproduce: tau ~5-7 ms halves the no-lag error, to 3-4 % of the step."""
    fit = fit_lag(vehicle)
    assert fit is fit_lag(vehicle)   # cached
    assert fit.status not in ("diverged", "singular")
    for name, f in fit.inputs.items():
        assert f.amplitude > 0.4
        assert f.rms <= 0.05 * f.amplitude, (name, f.rms)
        assert f.rms <= f.rms_no_lag
        assert 0.0 <= f.tau < 0.02, (name, f.tau)
    assert fit.inputs["v"].rms <= 0.005 * fit.inputs["v"].amplitude
    for name in get_model(vehicle).input_names:
        if name.endswith("_rate"):
            assert fit.inputs[name].tau > 1e-3
            assert fit.inputs[name].rms <= 0.6 * fit.inputs[name].rms_no_lag


# --- compare(): the budget and its outputs ----------------------------------------------------------

@pytest.fixture(scope="module")
def cmp_smooth():
    return compare("unicycle", "aicardi", q0=CASES["unicycle"][1], t_final=4.0, dt=0.01)


@pytest.fixture(scope="module")
def cmp_discontinuous():
    return compare("car", "astolfi", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=3.0, dt=0.01)


def test_budget_stages_are_ordered_and_each_is_its_run(cmp_smooth, cmp_discontinuous):
    for c in (cmp_smooth, cmp_discontinuous):
        cfg = c.config
        assert [row["key"] for row in c.budget] == list(STAGE_KEYS) == list(c.stages)
        m, heading = c.model, c.metrics["heading_state"]
        for i, key in enumerate(STAGE_KEYS[1:], start=1):
            row = c.budget[i]
            assert row["vs_previous"] == deviation(c.stages[key], c.stages[STAGE_KEYS[i - 1]], heading, m)
            assert row["vs_ideal_fine"] == deviation(c.stages[key], c.stages["ideal_fine"], heading, m)
        assert c.metrics["physics_vs_ideal"] == deviation(c.stages["mujoco"], c.stages["ideal"], heading, m)
        kw = dict(q0=cfg["q0"], t_final=cfg["t_final"], dt=cfg["dt"])
        ideal = nh_mujoco.simulate(cfg["vehicle"], cfg["controller"], **kw).run(0)
        physics = nh_mujoco.simulate(cfg["vehicle"], cfg["controller"], backend="mujoco", **kw).run(0)
        assert np.array_equal(c.stages["ideal"].q, ideal.q)
        assert np.array_equal(c.stages["mujoco"].q, physics.q)     # MuJoCo is deterministic
        assert c.stages["mujoco"].config["backend"] == "mujoco" and c.stages["ideal"].config["backend"] == "kinematic"
        for s in c.stages.values():
            assert np.allclose(s.t, np.arange(len(s.t)) * cfg["dt"], atol=1e-12)
    a_smooth, a_disc = cmp_smooth.stages["ideal_fine"], cmp_discontinuous.stages["ideal_fine"]
    assert a_smooth.config["options"]["mode"] == "continuous" and "continuous" in a_smooth.label
    assert a_disc.config["options"]["mode"] == "sampled" and a_disc.config["options"]["dt"] == pytest.approx(0.001)
    assert "dt/10" in a_disc.label and "discontinuous" in a_disc.description
    # the unicycle's fitted lags are 0 (the wheels' acceleration lead), so actuator_lag IS servo_limits
    assert cmp_smooth.metrics["lag_tau"] == {"v": 0.0, "omega": 0.0}
    assert cmp_smooth.budget[3]["vs_previous"]["max_state_deviation"] == 0.0
    # the car's steering lag is not 0: actuator_lag differs from servo_limits
    assert cmp_discontinuous.metrics["lag_tau"]["phi_rate"] > 0
    assert cmp_discontinuous.budget[3]["vs_previous"]["max_position_deviation"] > 0


def test_stage_names_and_the_letters_of_format_1(cmp_smooth):
    from nh_mujoco.comparison import STAGES
    from nh_mujoco.comparison.fileformat import LEGACY_STAGE_KEYS
    assert STAGE_KEYS == ("ideal_fine", "ideal", "servo_limits", "actuator_lag", "mujoco")
    assert list(LEGACY_STAGE_KEYS) == list("abcde") and tuple(LEGACY_STAGE_KEYS.values()) == STAGE_KEYS
    assert [b.key for b in STAGES] == list(STAGE_KEYS) and all(b.label and b.description for b in STAGES)
    assert all(not s.label.startswith("(") for s in cmp_smooth.stages.values())
    # the per-stage metrics are keyed by the names only (format 1's letters are mapped when a file is read)
    status = cmp_smooth.metrics["status"]
    assert list(status) == list(STAGE_KEYS) and list(json.loads(json.dumps(status))) == list(STAGE_KEYS)
    with pytest.raises(KeyError):
        status["b"]


def test_given_lag_tau_replaces_the_fit():
    c = compare("unicycle", "aicardi", q0=CASES["unicycle"][1], t_final=2.0, dt=0.01,
                lag_tau={"v": 0.05, "omega": 0.05})
    assert c.stages["actuator_lag"].config["lag_tau_source"] == "given"
    assert c.metrics["lag_tau"] == {"v": 0.05, "omega": 0.05}
    assert c.budget[3]["vs_previous"]["max_position_deviation"] > 1e-3


def test_save_writes_comparison_json_and_pngs(cmp_discontinuous, tmp_path):
    out = cmp_discontinuous.save(tmp_path / "cmp")
    assert sorted(p.name for p in out.iterdir()) == sorted(["comparison.json", "overlay.png", "states.png",
                                                            "lag_fit.png", "trajectory_ideal.csv",
                                                            "trajectory_physics.csv", "report.md"])
    rec = json.loads((out / "comparison.json").read_text())
    assert set(rec) >= {"config", "versions", "stages", "budget", "metrics", "lag_fit", "files"}
    cfg = rec["config"]
    assert cfg["vehicle"] == "car" and cfg["controller"] == "astolfi" and cfg["q0_chained"] == [0.3, 0.4, 0.2, 0.5]
    assert cfg["runs"]["ideal"]["config"]["backend"] == "kinematic"
    phys = cfg["runs"]["physics"]["config"]
    assert phys["backend"] == "mujoco" and phys["physics"]["servo"]["speed"] == 2.0
    assert rec["versions"]["mujoco"] == importlib.metadata.version("mujoco")
    assert [row["key"] for row in rec["budget"]] == list(STAGE_KEYS)
    assert rec["budget"][0]["vs_previous"] is None
    assert rec["budget"][4]["vs_previous"]["max_position_deviation"] == pytest.approx(
        cmp_discontinuous.budget[4]["vs_previous"]["max_position_deviation"], rel=1e-15)
    assert rec["format"] == 2 and rec["config"]["ideal_fine"] == "sampled at dt/10"
    assert rec["metrics"]["status"]["ideal"] == cmp_discontinuous.stages["ideal"].result.status
    for entry in ("status", "final_error_norm", "settling_time", "t_stop"):
        assert list(rec["metrics"][entry]) == list(STAGE_KEYS)
    assert "vs_a" not in rec["budget"][1] and rec["budget"][1]["vs_ideal_fine"] is not None
    assert set(rec["metrics"]["saturation_fraction"]) >= {"speed", "steer_rate", "steer_range"}
    assert set(rec["metrics"]["slip"]["max"]) == {"wheel_rl", "wheel_rr", "wheel_fl", "wheel_fr"}
    assert set(rec["lag_fit"]["inputs"]) == {"v", "phi_rate"}
    for name in ("overlay.png", "states.png", "lag_fit.png"):
        raw = (out / name).read_bytes()
        assert raw[:8] == b"\x89PNG\r\n\x1a\n"
        img = matplotlib.image.imread(out / name)
        assert img.shape[0] >= 300 and img.shape[1] >= 900 and img.std() > 0.05
    with pytest.raises(errors.OutputError, match="not empty"):
        cmp_discontinuous.save(out)


def test_save_is_atomic(cmp_smooth, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("plot failed")
    monkeypatch.setattr(plots, "plot_states", boom)
    with pytest.raises(RuntimeError, match="plot failed"):
        cmp_smooth.save(tmp_path / "cmp")
    assert list(tmp_path.iterdir()) == []


def test_budget_table_lists_every_stage(cmp_smooth):
    table = cmp_smooth.budget_table()
    assert len(table.splitlines()) == 2 + len(STAGE_KEYS)
    assert "| MuJoCo physics |" in table and "| ideal sampled at dt (reference) |" in table
    assert "vs ideal_fine" in table and "(a)" not in table and "(e)" not in table


# --- bad input ----------------------------------------------------------------------------------------

Q0 = [0.3, -0.2, 0.5]


@pytest.mark.parametrize("kwargs, exc, text", [
    (dict(vehicle="bicycle"), errors.UnknownNameError, "bicycle"),
    (dict(vehicle="example31", controller="smc", q0=[1.0, 2.0]), errors.BadParameterError, "MuJoCo model"),
    (dict(controller="pid"), errors.UnknownNameError, "pid"),
    (dict(overrides={"gian": 1.0}), errors.UnknownNameError, "gian"),
    (dict(friction=-0.1), errors.BadParameterError, "friction"),
    (dict(substep=3), errors.UnknownNameError, "substep"),
    (dict(mode="continuous"), errors.UnknownNameError, "mode"),
    (dict(dt=0.005), errors.BadParameterError, "integer multiple"),
    (dict(dt=-0.01), errors.BadParameterError, "dt"),
    (dict(q0=[Q0, Q0]), errors.BadShapeError, "one initial state"),
    (dict(q0=[0.3, 0.2]), errors.BadShapeError, "3 values"),
    (dict(q0=[0.3, float("nan"), 0.0]), errors.NonFiniteError, "finite"),
    (dict(overrides={"speed": -1.0}), errors.BadParameterError, "speed"),
    (dict(lag_tau={"v": 0.01}), errors.BadParameterError, "omega"),
])
def test_bad_input_raises_typed_errors(kwargs, exc, text):
    args = dict(vehicle="unicycle", controller="aicardi", q0=Q0, t_final=1.0, dt=0.01)
    args.update(kwargs)
    with pytest.raises(exc, match=text):
        compare(args.pop("vehicle"), args.pop("controller"), **args)
