"""docs/baselines.md: the numbers of the homogeneous_tv_stop design passages (the path trials of the
car_trailer, ideal and MuJoCo), the unbounded laws' speeds and the unicycle's law without the turn,
recomputed and compared with the doc's text at the precision it writes them (docs/documentation.md)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from doc_numbers import check_written, script

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal.sim import SimOptions, simulate
from nh_mujoco.thesis.catalogue import ICS

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "baselines.md"
PATHS = {"(lambda+2)^4": (8.0, 24.0, 32.0, 16.0), "(lambda+3)^4": (12.0, 54.0, 108.0, 81.0),
         "(lambda+4)^4": (16.0, 96.0, 256.0, 256.0)}


def text() -> str:
    """docs/baselines.md without its HTML comments, whitespace runs as one space."""
    return re.sub(r"\s+", " ", re.sub(r"<!--.*?-->", "", DOC.read_text()))


def find(pattern: str) -> tuple[str, ...]:
    found = re.findall(pattern, text())
    assert len(found) == 1, f"expected one match of {pattern!r}, found {len(found)}"
    return found[0] if isinstance(found[0], tuple) else (found[0],)


def check(written: str, actual: float, what: str) -> None:
    check_written(written, actual, what, "docs/baselines.md")


def baselines_check():
    return script("baselines_check")


def ics(vehicle: str) -> tuple[list[str], np.ndarray]:
    """The thesis / testbed ICs of the vehicle, then the 20 box ICs of scripts/baselines_check.py (seed 0)."""
    labels = [ic.label for ic in ICS if ic.vehicle == vehicle]
    q0 = [ic.physical() for ic in ICS if ic.vehicle == vehicle]
    if vehicle == "car_trailer":      # Fig. 5.8 is outside the chained chart: the testbed ICs only
        labels, q0 = zip(*[(lb, q) for lb, q in zip(labels, q0, strict=True) if lb.startswith("testbed")],
                         strict=True)
    return list(labels), np.array(list(q0) + list(baselines_check().sample_box(vehicle, 20, 0)))


def holds(res) -> np.ndarray:
    return np.array([m["goal_reached_time"] for m in res.metrics])


@pytest.mark.slow
def test_path_trials_ideal_and_mujoco():
    """The ideal runs (dt 0.01, 60 s) of the firetruck and of the car_trailer with each path tried, and the
    MuJoCo runs from testbed IC 1 (timestep 0.002) with (lambda+4)^4 and (lambda+3)^4."""
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    opt = SimOptions(t_final=60, dt=0.01)
    n_ok, n_all, lo, hi, when = find(r"the firetruck converges from (\d+) of (\d+) ICs \(hold at ([\d.]+)-([\d.]+) s; "
                                     r"Fig. 6.14's IC enters the tiller's singular set cos phi1 = 0 at ([\d.]+) s")
    labels, q0 = ics("firetruck")
    res = simulate(make_controller("homogeneous_tv_stop", "firetruck"), q0, options=opt)
    assert len(q0) == int(n_all) and list(res.status).count("converged") == int(n_ok)
    bad = labels.index("Fig. 6.14, chained")
    assert res.status[bad] == "singular" and "'tiller'" in res.stop_reason[bad]
    check(when, float(res.t[res.stop_index[bad]]), "Fig. 6.14: time of the singular set")
    t = holds(res)
    check(lo, np.nanmin(t), "firetruck: first hold")
    check(hi, np.nanmax(t), "firetruck: last hold")
    (n_ct, n_ct_all) = find(r"the car_trailer from (\d+) of (\d+) with each path tried")
    _, q0 = ics("car_trailer")
    assert len(q0) == int(n_ct_all)
    for name, path in PATHS.items():
        lo, hi = find(re.escape(name) + r" \((?:hold at )?([\d.]+)-([\d.]+) s\)")
        res = simulate(make_controller("homogeneous_tv_stop", "car_trailer", {"path": path}), q0, options=opt)
        assert list(res.status).count("converged") == int(n_ct), name
        t = holds(res)
        assert np.isfinite(t).sum() == int(n_ct), name
        check(lo, float(t.min()), f"{name}: first hold")
        check(hi, float(t.max()), f"{name}: last hold")
    fast, fast_t, slow_, slow_t = find(r"with \(lambda\+4\)\^4 the limit acts in (\d+) % of the periods and the hold "
                                       r"comes at ([\d.]+) s, with \(lambda\+3\)\^4 in (\d+) % and at ([\d.]+) s")
    (ic1,) = [ic.physical() for ic in ICS if ic.label.startswith("testbed IC 1")]
    for name, share, hold in (("(lambda+4)^4", fast, fast_t), ("(lambda+3)^4", slow_, slow_t)):
        r = simulate_physics(make_controller("homogeneous_tv_stop", "car_trailer", {"path": PATHS[name]}),
                             np.array([ic1]), options=opt, physics=PhysicsOptions(timestep=0.002, threads=1))
        check(share, 100 * r.metrics[0]["saturation_fraction"]["acceleration"], f"{name}: acceleration-limited [%]")
        check(hold, r.metrics[0]["goal_reached_time"], f"{name}: hold in MuJoCo")
    assert make_controller("homogeneous_tv_stop", "car_trailer").gains.path == PATHS["(lambda+3)^4"]


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_unbounded_car_speed():
    """The largest speed the unbounded car law (homogeneous_tv) asks from Fig. 6.9 in the ideal model (60 s,
    dt 0.01)."""
    (car,) = find(r"the unbounded car law asks ([\d.]+) m/s from Fig. 6.9 in the ideal model")
    (q,) = [ic.physical() for ic in ICS if ic.vehicle == "car" and ic.label == "Fig. 6.9, chained"]
    r = simulate(make_controller("homogeneous_tv", "car"), np.array([q]), options=SimOptions(t_final=60, dt=0.01))
    check(car, float(np.abs(r.u[0, :, 0]).max()), "car: largest |v|")


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_unbounded_aicardi_speed():
    """The largest speed Aicardi's published law asks from the unicycle's three thesis ICs in the ideal model
    (60 s, dt 0.01)."""
    opt = SimOptions(t_final=60, dt=0.01)
    (uni,) = find(r"the published law's speed \(up to ([\d.]+) m/s asked from the thesis ICs")
    _, q0 = ics("unicycle")
    r = simulate(make_controller("aicardi", "unicycle"), q0[:3], options=opt)
    check(uni, float(np.abs(r.u[:, :, 0]).max()), "unicycle: largest |v|")


def test_trailer_weight_arithmetic():
    """The power 1/4 on x5: a lateral error of 1e-8 m counts as 0.01 (arithmetic)."""
    small, counts = find(r"so a lateral error of ([\de.-]+) m counts as ([\d.]+) \(a bound of arithmetic")
    check(counts, float(small) ** 0.25, "|x5|^(1/4)")


@pytest.mark.slow
def test_aicardi_without_the_turn():
    """`aicardi` with its own goal tolerance (hold when e and theta are inside 1e-3), MuJoCo timestep 0.001,
    60 s, the 20 box ICs of seed 1: box IC #4's final window and the count converged; and the verdict table's
    box (seed 0), which the compiled kernels bring home whole."""
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    e_low, heading, position, n_ok, n_all = find(
        r"it\s+let e fall to ([\de.-]+) m with the heading not yet within 1e-3: .*?\(final-window heading error "
        r"([\d.]+), position ([\de.-]+)\): (\d+)/(\d+) of that box converged")
    bc = baselines_check()
    law = make_controller("aicardi", "unicycle", {"goal_tolerance": 1e-3, "heading_tolerance": 1e-3})

    def verdicts(seed: int):
        q0 = bc.sample_box("unicycle", 20, seed)
        res = simulate_physics(law, q0, options=SimOptions(t_final=60, dt=0.01),
                               physics=PhysicsOptions(timestep=0.001, threads=1))
        return res, [bc.judge("unicycle", res.t, res.q[i], str(res.status[i]), 60.0) for i in range(len(q0))]
    res, got = verdicts(1)
    assert len(got) == int(n_all) and sum(v[0] == "converged" for v in got) == int(n_ok)
    verdict, pos, ang, _ = got[4]
    assert verdict != "converged"
    check(heading, ang, "box IC #4: final-window heading error")
    check(position, pos, "box IC #4: final-window position error")
    check(e_low, float(np.hypot(res.q[4, -1, 0], res.q[4, -1, 1])), "box IC #4: final e")
    assert math.isfinite(pos)
    assert all(v[0] == "converged" for v in verdicts(0)[1])    # "lose none" of the table's box


def table_row(vehicle: str) -> list[str]:
    """The cells of the verdict table's row of ``vehicle`` (docs/baselines.md, the first table)."""
    for line in DOC.read_text().splitlines():
        cells = [c.strip() for c in re.sub(r"<!--.*?-->", "", line).strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == vehicle:
            return cells
    raise AssertionError(f"no row {vehicle}")


@pytest.mark.slow
@pytest.mark.parametrize("timestep", (0.002, 0.001))
@pytest.mark.parametrize("vehicle", ("unicycle", "car", "car_trailer", "firetruck"))
def test_verdict_table(vehicle, timestep):
    """The verdict table: scripts/baselines_check.py's run of the vehicle at one timestep (60 s, the thesis /
    testbed ICs and the 20 box ICs of seed 0): box ICs converged, realisable thesis ICs converged, and the
    thesis ICs refused are those the last column names."""
    bc = baselines_check()
    cells = table_row(vehicle)
    assert cells[1] == f"`{bc.BASELINES[vehicle]}`"
    box_written = cells[2] if timestep == 0.002 else cells[3]
    cases = bc.run_vehicle(vehicle, timestep, 60.0, 20, 0)
    box = [c for c in cases if c.label.startswith("box")]
    thesis = [c for c in cases if not c.label.startswith("box")]
    assert box_written == f"{sum(c.verdict == 'converged' for c in box)}/{len(box)}"
    live = [c for c in thesis if not c.refused]
    assert cells[4].split(" ")[0] == f"{sum(c.verdict == 'converged' for c in live)}/{len(live)}"
    refused = sorted(re.findall(r"^Figs?\. [\d.]+", c.label)[0] for c in thesis if c.refused)
    named = sorted(re.findall(r"(?:^|\), |; )(Figs?\. [\d.]+):", cells[5]))
    assert refused == named, (refused, cells[5])


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ("unicycle", "car", "car_trailer", "firetruck"))
def test_second_sample(vehicle):
    """docs/baselines.md, the second sample: the 20 box ICs of seed 1 at timestep 0.002 (60 s) all converge."""
    seed, ts, ok, total = find(r"The same with a second sample \(`--seed (\d)`, timestep ([\d.]+)\): (\d+)/(\d+) "
                               r"for every vehicle")
    cases = baselines_check().run_vehicle(vehicle, float(ts), 60.0, int(total), int(seed), thesis=False)
    assert len(cases) == int(total) and sum(c.verdict == "converged" for c in cases) == int(ok)
