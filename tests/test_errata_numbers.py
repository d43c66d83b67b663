"""The numbers of docs/ERRATA.md's correct readings, recomputed (gains, short kinematic runs) and compared
with the doc's text at the precision it writes them (docs/documentation.md)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco.controllers import make_controller

ROOT = Path(__file__).resolve().parents[1]


def errata_row(item: str) -> str:
    """The row of docs/ERRATA.md's table whose first cell is ``item``."""
    for line in (ROOT / "docs" / "ERRATA.md").read_text().splitlines():
        if line.startswith(f"| {item} |"):
            return line
    raise AssertionError(f"no ERRATA item {item}")


def as_written(written: str, actual: float) -> bool:
    decimals = len(written.split(".")[1]) if "." in written else 0
    return abs(actual - float(written)) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9)


def check(written: str, actual: float, what: str) -> None:
    assert as_written(written, actual), f"{what}: ERRATA says {written}, computed {actual:.6g}"


def test_item_3_3_the_switching_gain():
    """Γ = D + γ/√2 from (3.52) with the printed γ = 1 and D = 1; γ/√2 alone is the "±0.707" the thesis's
    remark fits."""
    row = errata_row("3.3")
    (gamma_full,) = re.findall(r"Γ = D \+ γ/√2 = ([\d.]+)", row)
    below = re.findall(r"Γ = ([\d.]+) \(which the \"σ̇ at ±([\d.]+)\" remark fits\)", row)
    g = make_controller("smc", "example31").gains
    check(gamma_full, g.Gamma, "Gamma")
    assert len(below) == 1
    for written in below[0]:
        check(written, g.gamma / math.sqrt(2), "gamma / sqrt(2)")


def test_items_6_1_and_6_2_printed_input_maps_fail():
    """The printed (6.24) and (6.31): median error of the chained rate over tests/test_chained.py's samples
    (its helper; docs/chained_forms.md gives the same medians)."""
    import test_chained as tc

    from nh_mujoco.kinematics.chained import car_inputs_to_chained_as_printed, unicycle_inputs_to_chained_as_printed
    for item, vehicle, printed in (("6.1", "unicycle", unicycle_inputs_to_chained_as_printed),
                                   ("6.2", "car", car_inputs_to_chained_as_printed)):
        (median,) = re.findall(r"FD error median ([\d.]+)", errata_row(item))
        check(median, float(np.median(tc._printed_error(vehicle, printed))), f"item {item}")


@pytest.mark.slow
def test_items_6_10_and_6_12_the_car_sstsmc_runs():
    """The car's SSTSMC from Fig. 6.7's state (30 s, dt = 0.01): the phase switch near 8.9 s with x still
    ~9 m away (6.10), and the final error for rho = 2 / 4 / 8 (6.12)."""
    q0 = [0.3, 0.4, 0.2, 0.5]
    (switch,) = re.findall(r"what settles near ([\d.]+) s is the chain", errata_row("6.10"))
    (away,) = re.findall(r"still ~(\d+) m away in x", errata_row("6.10"))
    r = nh_mujoco.simulate("car", "sstsmc", q0_chained=q0, t_final=30, dt=0.01)
    t = r.metrics["phase_switch_time"]
    check(switch, t, "phase switch time")
    check(away, float(r.run(0).q[int(round(t / 0.01)), 0]), "x at the switch")
    rhos = re.findall(r"ρ = (\d+) / (\d+) / (\d+) give car errors ([\d.]+) / ([\d.]+) / ([\d.]+)", errata_row("6.12"))
    assert len(rhos) == 1
    for rho, written in zip(rhos[0][:3], rhos[0][3:], strict=True):
        r = nh_mujoco.simulate("car", "sstsmc", q0_chained=q0, t_final=30, dt=0.01, overrides={"rho": float(rho)})
        check(written, r.metrics["final_error_norm"], f"final error at rho = {rho}")


@pytest.mark.parametrize("vehicle", ("unicycle", "car", "car_trailer"))
def test_item_5_11_the_nominal_chain_settles(vehicle):
    """Item 5.11: aismc on the nominal chain (5.6) (F = 0, as tests/test_aismc.py's
    test_law_does_stabilise_the_nominal_chain) from the thesis IC, Euler at dt = 1e-3, 20 s: the time from
    which ‖q‖ <= 0.01 for good (the sample after the last one above 0.01)."""
    import test_aismc as ta
    (times,) = re.findall(r"‖q‖ ≤ 0.01 from ([\d.]+) / ([\d.]+) / ([\d.]+) s on, at dt = 1e-3", errata_row("5.11"))
    written = dict(zip(("unicycle", "car", "car_trailer"), times, strict=True))[vehicle]
    dt, n = 1e-3, 20000
    c = ta.ctrl(vehicle)
    q = c.from_thesis(np.array(ta.THESIS_IC[vehicle]))[None].copy()
    c.reset(q, dt)
    idx = [c.model.index(nm) for nm in c.chain]
    norm = np.zeros(n + 1)
    norm[0] = np.linalg.norm(q)
    for k in range(n):
        v = c.new_input(k * dt, q, c.xi)
        c.xi = c.update(k * dt, q, c.xi, None, dt)
        X = q[:, idx]
        q[:, idx[:-1]] = X[:, :-1] + dt * X[:, 1:]
        q[:, idx[-1]] = X[:, -1] + dt * v
        norm[k + 1] = np.linalg.norm(q)
    last_above = int(np.nonzero(norm > 0.01)[0][-1])
    assert last_above < n - 1000, "not settled a second before the end"
    check(written, (last_above + 1) * dt, f"{vehicle}: settling on the nominal chain")
