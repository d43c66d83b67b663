"""Issue 3: on every vehicle, one law reaches ``converged`` or ``practical`` in MuJoCo from a thesis IC.

MuJoCo at the default servo limits, t_final 30 s, dt 0.01 (docs/physics_results.md, made by
scripts/physics_table.py, has every law x IC).  Per vehicle the case below, its status, final error and
its largest position deviation from the ideal run at equal times, ``max_k |p_mujoco(t_k) - p_ideal(t_k)|``.

What is in the package and what is not:

* unicycle: Aicardi with ``goal_tolerance = heading_tolerance = 1e-3`` (a gain of the package, off by
  default); the published law (tolerance 0) spins at the goal: pinned below as a finding;
* car: ``homogeneous_tv`` at its defaults;
* car_trailer, firetruck: NO law of the package reaches practical at the defaults (pinned below).
  They reach it with SSTSMC's step-4 relay given a boundary layer (the package's gain
  ``boundary_layer``, off by default; width from ``scripts/physics_table.py::sstsmc_boundary_layer``).
  The car_trailer's thesis IC (Fig. 5.8)
  lies outside every chained-form domain: its case uses testbed IC 2 of nh_mujoco/thesis/catalogue.py.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import SimOptions, simulate
from nh_mujoco.kinematics.base import wrap_angle
from nh_mujoco.physics.runner import simulate_physics
from nh_mujoco.thesis import ICS

ROOT = Path(__file__).resolve().parents[1]
OPT = SimOptions(t_final=30.0, dt=0.01)
TOL = {"goal_tolerance": 1e-3, "heading_tolerance": 1e-3}


def _script():
    spec = importlib.util.spec_from_file_location("physics_table", ROOT / "scripts" / "physics_table.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


TABLE = _script()


def ic(vehicle: str, label_start: str) -> np.ndarray:
    return next(c for c in ICS if c.vehicle == vehicle and c.label.startswith(label_start)).physical()


def closed_loop(make, q0):
    """Ideal and MuJoCo runs of fresh controllers from ``make()``; and the max position deviation."""
    ideal = simulate(make(), q0, options=OPT).run(0)
    phys = simulate_physics(make(), q0, options=OPT).run(0)
    j = min(len(ideal.t), len(phys.t))
    return ideal, phys, float(np.max(np.hypot(*(ideal.q[:j, :2] - phys.q[:j, :2]).T)))


# --- unicycle -----------------------------------------------------------------------------------------

def test_unicycle_aicardi_with_goal_tolerance_converges_in_mujoco():
    """Fig. 5.4 IC. Measured: converged, settling 6.86 s, held from 9.06 s, final error 1.10e-3
    (x -4.7e-4 m, theta -9.9e-4 rad; ideal with the same tolerance 1.02e-3, the published ideal law
    8.6e-13), max deviation from the ideal run 0.535 m (path gap 0.26 m: the ideal run asks omega up to
    7.9 rad/s, the limit is 4), drift while held 1.7e-6 m, 3.1e-6 rad. (Figs 6.2 / 6.4: converged,
    1.37e-3 / 1.02e-3, deviation 2.2 / 2.3 m: those ideal runs ask v up to 3.7 / 4.6 m/s, limit 2.)"""
    ideal, phys, dev = closed_loop(lambda: make_controller("aicardi", "unicycle", gains=TOL),
                                   ic("unicycle", "Fig. 5.4"))
    assert ideal.status == "converged" and phys.status == "converged"
    assert phys.metrics["final_error_norm"] == pytest.approx(1.10e-3, rel=0.1)
    assert phys.metrics["goal_reached_time"] == pytest.approx(9.06, abs=0.1)
    assert 0.45 < dev < 0.6
    held = phys.t >= phys.metrics["goal_reached_time"]
    assert np.all(phys.u[held] == 0.0)
    assert np.max(np.ptp(phys.q[held], axis=0)) < 1e-5              # creep while held, far inside the band


def test_unicycle_published_aicardi_reaches_the_position_and_spins():
    """Finding: the published law (tolerance 0), Fig. 5.4 IC. Ideal: converged, 8.6e-13. MuJoCo: at
    e = 4.5e-5 m (t = 11.4 s) the lateral displacement per period grows from 1e-11 m to 3.5e-7 m,
    alpha = atan2(-y, -x) - theta (singular at e = 0) jumps by O(1) and omega = k alpha spins the robot.
    Measured over the final 6 s: e <= 6.9e-4 m, |heading error| up to 3.1396 rad (~pi); status
    not_converged, final error 0.577."""
    ideal, phys, dev = closed_loop(lambda: make_controller("aicardi", "unicycle"), ic("unicycle", "Fig. 5.4"))
    assert ideal.status == "converged" and phys.status == "not_converged"
    window = phys.t >= 24.0 - 1e-9
    e = np.hypot(phys.q[window, 0], phys.q[window, 1])
    heading = np.abs(wrap_angle(phys.q[window, 2]))
    assert e.max() < 1e-3
    assert heading.max() > 3.0
    assert dev < 0.6


# --- car ----------------------------------------------------------------------------------------------

def test_car_homogeneous_tv_is_practical_in_mujoco():
    """Figs 6.7/6.16/6.17 IC, defaults. Measured: practical, final error 0.0246 (final-window max 0.0349;
    ideal converged, 1.7e-3), max deviation 0.385 m. (Fig. 6.9: practical 0.0399, deviation 4.9 m.)"""
    ideal, phys, dev = closed_loop(lambda: make_controller("homogeneous_tv", "car"), ic("car", "Figs 6.7"))
    assert ideal.status == "converged" and phys.status == "practical"
    assert phys.metrics["final_error_norm"] == pytest.approx(0.0246, rel=0.2)
    assert dev < 0.45


# --- car_trailer and firetruck: SSTSMC, step 4 without and with the boundary layer --------------------

@pytest.mark.parametrize("vehicle, label, final, dev_max", [
    # measured: ideal practical 0.0725; MuJoCo not_converged 0.224 (final-window max 0.256), x1 swings
    # by ~k^2 / (2a) = 0.25 m; 40 % of periods at the acceleration limit
    pytest.param("car_trailer", "testbed IC 2", 0.224, 1.3, marks=pytest.mark.slow),
    # measured: ideal practical 0.0511; MuJoCo not_converged 0.204 (final-window max 0.255)
    pytest.param("firetruck", "Fig. 6.12", 0.204, 0.6, marks=pytest.mark.slow),   # default suite: the car's
])
def test_default_sstsmc_relay_is_a_limit_cycle_in_mujoco(vehicle, label, final, dev_max):
    """Finding: at the defaults no law of the package is practical on these vehicles; SSTSMC comes
    closest, and its step-4 relay behind the acceleration limit a = 2 m/s^2 is the oscillator
    x1'' = -a sign(x1) of amplitude k_return^2 / (2a) = 0.25 m."""
    ideal, phys, dev = closed_loop(lambda: make_controller("sstsmc", vehicle), ic(vehicle, label))
    assert ideal.status == "practical" and phys.status == "not_converged"
    assert phys.metrics["final_error_norm"] == pytest.approx(final, rel=0.2)
    tail = phys.q[phys.t >= 24.0, 0]
    assert 0.5 * np.ptp(tail) == pytest.approx(1.0 ** 2 / (2 * 2.0), rel=0.25)
    assert phys.metrics["saturation_fraction"]["acceleration"] > 0.3
    assert dev < dev_max


@pytest.mark.parametrize("vehicle, label, final, dev_max", [
    # measured: practical 0.0429 (ideal with the layer: practical 0.0725), deviation 1.22 m,
    # acceleration limit 5 % of periods. (Testbed IC 1: practical 0.0724.)
    pytest.param("car_trailer", "testbed IC 2", 0.0429, 1.3, marks=pytest.mark.slow),
    # measured: practical 0.0445 (ideal: practical 0.0511), deviation 0.543 m. (Fig. 6.14's q0 needs the
    # tiller at -1.283 rad, beyond its servo's ctrlrange 1.25: it cannot be realised in MuJoCo.)
    pytest.param("firetruck", "Fig. 6.12", 0.0445, 0.6, marks=pytest.mark.slow),   # default suite: the car's
])
def test_sstsmc_with_a_boundary_layer_is_practical_in_mujoco(vehicle, label, final, dev_max):
    """The remedy (gain boundary_layer, off by default; see the module docstring): step 4
    v1 = -k_return clip(x1 / w, -1, 1), w = k_return^2 / a = 0.5 m. The limit cycle is gone; what
    remains is the chain residual frozen at the step-3 -> 4 switch, as in the ideal model."""
    ideal, phys, dev = closed_loop(lambda: TABLE.sstsmc_boundary_layer(vehicle), ic(vehicle, label))
    assert ideal.status == "practical" and phys.status == "practical"
    assert phys.metrics["final_error_norm"] == pytest.approx(final, rel=0.2)
    assert phys.metrics["saturation_fraction"]["acceleration"] < 0.1
    assert dev < dev_max


def test_boundary_layer_width_is_k_squared_over_a():
    """w = k_return^2 / (limit on x1''): 0.5 m (x1 = x, acceleration 2 m/s^2), 0.125 rad on the
    unicycle (x1 = theta, yaw acceleration 8 rad/s^2)."""
    from nh_mujoco.servo import ServoLimits
    assert TABLE.x1_acceleration_limit("car", ServoLimits()) == 2.0
    assert TABLE.x1_acceleration_limit("unicycle", ServoLimits()) == 8.0


# --- the table ------------------------------------------------------------------------------------------

def test_physics_table_has_a_row_per_case_and_the_coverage():
    text = (ROOT / "docs" / "physics_results.md").read_text()
    assert "Horizon 30 s, control period dt = 0.01 s" in text
    rows = {tuple(c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))[:3])
            for line in text.splitlines() if line.startswith("| ")}
    for case in TABLE.default_cases() + TABLE.baseline_cases() + TABLE.extra_cases():
        law = case.law if case.kind == "default" else f"{case.law} [{case.kind}: {case.setting}]"
        if case.t_final is not None:
            law = f"{law} [{case.t_final:g} s]"
        assert (case.vehicle, law, case.ic.label) in rows, (case.vehicle, law, case.ic.label)
    for vehicle in TABLE.VEHICLES:
        line = next(ln for ln in text.splitlines() if ln.startswith(f"- **{vehicle}**"))
        assert re.search(r"(?<!not_)\bconverged\b|\bpractical\b", line), line


def test_physics_table_opens_with_what_converges_at_the_defaults():
    """Issue 11: the first section lists each vehicle's baseline, converged from every realisable thesis IC
    at both timesteps, with both errors and the settling time (generated from the runs)."""
    from nh_mujoco.thesis.converging import BASELINE_LAW, baseline_ics
    text = (ROOT / "docs" / "physics_results.md").read_text()
    sections = [ln for ln in text.splitlines() if ln.startswith("## ")]
    assert sections[0] == "## What converges in MuJoCo at the defaults"
    first = text.split("## What converges in MuJoCo at the defaults", 1)[1].split("\n## ", 1)[0]
    for vehicle, law in BASELINE_LAW.items():
        for ic in baseline_ics(vehicle):
            line = next(ln for ln in first.splitlines() if ln.startswith(f"| {vehicle} | `{law}` | {ic.label} |"))
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
            assert cells[3] == "**converged** / **converged**", line
            assert cells[-1] == "yes", line
        n = len(baseline_ics(vehicle))
        line = next(ln for ln in first.splitlines() if ln.startswith(f"* {vehicle}, `{law}`:"))
        assert f"realisable thesis ICs converged {n}/{n} at 0.002, {n}/{n} at 0.001" in line, line
        box = re.search(r"sampled box ICs \(seed \d+\) converged (\d+)/(\d+) at 0.002.*?, (\d+)/(\d+) at 0.001", line)
        assert box, line                                      # generated with the box (not --no-box)
        ok2, n2, ok1, n1 = map(int, box.groups())
        assert n2 >= 20 and n1 >= 20 and ok2 >= 0.9 * n2 and ok1 >= 0.9 * n1, line
