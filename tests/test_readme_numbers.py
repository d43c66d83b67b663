"""The measured numbers of README.md, each recomputed (a short run, or the committed results: the golden
pins, docs/physics_results.md) and compared with the README's text at the precision it writes them.
The MuJoCo runs are marked slow (tests/test_readme.py checks their statuses; here their numbers)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from doc_numbers import check_written, find_one

import nh_mujoco
from nh_mujoco import RunConfig

ROOT = Path(__file__).resolve().parents[1]


def readme() -> str:
    """README.md without its HTML comments (the checked-by markers)."""
    return re.sub(r"\s*<!--.*?-->", "", (ROOT / "README.md").read_text())


def find(pattern: str, text: str | None = None) -> tuple[str, ...]:
    """The groups of the one match of ``pattern`` in the README (a space matches any whitespace run)."""
    return find_one(readme() if text is None else text, pattern)


def check(written: str, actual: float, what: str) -> None:
    check_written(written, actual, what, "README.md")


def test_the_main_job_numbers_from_its_golden_pin():
    """The main job (car, homogeneous_tv, Fig. 6.7's state, 30 s): 0.38 m from the ideal path at most, most of
    it from servo_limits (tests/golden/car__homogeneous_tv__t30.json, checked against runs by test_golden)."""
    import json
    pin = json.loads((ROOT / "tests" / "golden" / "car__homogeneous_tv__t30.json").read_text())["metrics"]
    (first,) = find(r"ends `practical` \(within 0.1 of the goal over the final window, ([\d.]+) m from the ideal path "
                    r"at most\)")
    (gap,) = find(r"For the main job \(30 s\) most of the ([\d.]+) m gap comes from `servo_limits`")
    assert pin["status.mujoco"] == "practical" and pin["final_error_norm.mujoco"] < 0.1
    for written in (first, gap):
        check(written, pin["physics_vs_ideal.max_position_deviation"], "largest deviation from the ideal path")
    stages = ("ideal", "servo_limits", "actuator_lag", "mujoco")
    added = {s: pin[f"budget.{s}.vs_previous.max_position_deviation"] for s in stages}
    assert max(added, key=added.get) == "servo_limits"
    assert added["servo_limits"] > 0.5 * pin["physics_vs_ideal.max_position_deviation"]


def test_the_baselines_paragraph_against_docs_physics_results():
    """Settling times and final-window position errors of the four baselines (Figs 5.4, 6.7, 6.12, testbed IC 1)
    as docs/physics_results.md's first table gives them at the models' timestep (its first value)."""
    settle = find(r"from t = ([\d.]+) / ([\d.]+) / ([\d.]+) / ([\d.]+) s on \(final-window position error")
    error = find(r"final-window position error ([\d.e-]+) / ([\d.e-]+) / ([\d.e-]+) / ([\d.e-]+) m; first section")
    table = (ROOT / "docs" / "physics_results.md").read_text()
    rows = {}
    for line in table.split("## What converges in MuJoCo at the defaults", 1)[1].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| ") and len(cells) == 8 and cells[0] not in ("vehicle", "---"):
            rows[(cells[0], cells[2])] = (float(cells[4].split(" / ")[0]), float(cells[6].split(" / ")[0]))
    cases = [("unicycle", "Fig. 5.4, (theta, x, y)"), ("car", "Figs 6.7/6.16/6.17, chained"),
             ("car_trailer", "testbed IC 1 (not in thesis)"), ("firetruck", "Fig. 6.12, chained")]
    for case, s, e in zip(cases, settle, error, strict=True):
        err, t = rows[case]
        check(s, t, f"settling time of {case}")
        check(e, err, f"final-window position error of {case}")


@pytest.mark.slow
def test_the_running_examples():
    """## Running: aicardi converged from t = 6.9 s; the firetruck's SSTSMC within 0.051 (practical); AISMC
    singular at t = 0.09 s. ### Python API: sstsmc on the car, practical 0.0431 8.85."""
    (t_conv,) = find(r"The first converges \(position error ≤ 0.01 m and heading error ≤ 0.01 rad from t = ([\d.]+) s")
    (ball,) = find(r"the firetruck settles within ([\d.]+) \(m and rad\) of the goal \(`practical`\)")
    (t_sing,) = find(r"stopping at t = ([\d.]+) s in its own singular set")
    final, switch = find(r"# practical ([\d.]+) ([\d.]+)")
    r = nh_mujoco.simulate("unicycle", "aicardi", q0=[-1, 1, 2], t_final=30, dt=0.01)
    assert r.status == "converged"
    check(t_conv, r.metrics["settling_time"], "aicardi's settling time")
    r = nh_mujoco.simulate("firetruck", "sstsmc", q0_chained=[0.8, 0.5, 0.7, 0.3, 0.6, 0.4], overrides={"k_return": 2})
    assert r.status == "practical"
    check(ball, r.metrics["final_window_max_error"], "the firetruck's final-window error")
    r = nh_mujoco.simulate("unicycle", "aismc", q0=[-1, 1, 2], t_final=30)
    assert r.status == "singular"
    check(t_sing, r.metrics["t_stop"], "AISMC's stop")
    r = nh_mujoco.simulate("car", "sstsmc", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=30, dt=0.01,
                           overrides={"k_return": 1.0})
    assert r.status == "practical"
    check(final, r.metrics["final_error_norm"], "final error")
    check(switch, r.metrics["phase_switch_time"], "phase switch time")


def test_the_diffbot_as_measured():
    """The example robot's wheels and track as the testbed measures them from its MJCF, and its mass."""
    import mujoco

    from nh_mujoco.physics.robots import load_robot
    wheel, track, mass = find(r"`examples/robots/diffbot/` \(torque motors, ([\d.]+) m wheels, ([\d.]+) m track, "
                              r"(\d+) kg\)")
    robot = load_robot(ROOT / "examples" / "robots" / "diffbot" / "diffbot.toml")
    measured = dict(robot.measured)
    check(wheel, measured["wheel_radius"], "wheel radius")
    check(track, measured["track"], "track")
    model = mujoco.MjModel.from_xml_path(str(ROOT / "examples" / "robots" / "diffbot" / "diffbot.xml"))
    check(mass, float(mujoco.mj_getTotalmass(model)), "mass")


@pytest.mark.slow
def test_the_physics_examples():
    """### Physics runs: the car with latency and heading noise wanders within ~0.15 m (not_converged), without
    them within 0.045 over the final window (practical). ### Replaying: the 5 s runs end |q − q*| ≈ 0.95 (the
    run and its replay) and 0.24 (at speed 1)."""
    (wander,) = find(r"the car wanders within ~([\d.]+) m of the goal")
    (clean,) = find(r"without them it ends `practical` \(within ([\d.]+) over the final window\)")
    short, slower = find(r"all three end `not_converged` \(\|q − q\*\| ≈ ([\d.]+), ([\d.]+) for the slower one\)")
    base = RunConfig.build("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                           settings={"friction": 0.6, "steer_rate": 2.5})
    r = nh_mujoco.simulate(base)
    assert r.status == "practical"
    check(clean, r.metrics["final_window_max_error"], "final-window error without noise")
    r = nh_mujoco.simulate(base.replace(latency=1, **{"noise.theta": 0.002}))
    assert r.status == "not_converged"
    check(wander, r.metrics["final_window_max_error"], "final-window error with latency and noise")
    replay = RunConfig.build("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                             settings={"latency": 2, "noise.theta": 0.002}, t_final=5)
    for cfg, written in ((replay, short), (replay.replace(speed=1.0), slower)):
        r = nh_mujoco.simulate(cfg)
        assert r.status == "not_converged"
        check(written, r.metrics["final_error_norm"], "final error after 5 s")


@pytest.mark.slow
def test_the_astolfi_video_example():
    """### Videos: in MuJoCo the steering reaches its range, Astolfi's steering-rate command grows to 7e10 rad/s
    and the car stops 0.8 m from the goal."""
    rate, stop = find(r"the law's steering-rate command grows to ([\de]+) rad/s and the car stops ([\d.]+) m from")
    r = nh_mujoco.simulate("car", "astolfi", q0_chained=[1, -2, 3, -4], backend="mujoco", t_final=15)
    assert r.status == "not_converged"
    run = r.run(0) if hasattr(r, "run") else r
    phi_rate = np.abs(run.u[:, list(run.model.input_names).index("phi_rate")]).max()
    check(rate, float(phi_rate), "largest commanded steering rate")
    check(stop, float(np.hypot(*run.q[-1, :2])), "final distance from the goal")


def test_the_studies_paragraph_against_the_committed_reports():
    """### Dynamic-robustness studies: the paragraph states no measured number of its own; the per-study
    lines below it are the generated section of scripts/studies_findings.py, checked against the committed
    reports by tests/test_studies_findings.py."""
    text = readme()
    start = text.index("A study is a TOML file (format:")
    paragraph = text[start:text.index("success count and main boundary:", start)]
    assert "95 % Wilson interval" in paragraph
    numbers = re.findall(r"(?<![\w.`])\d+(?:\.\d+)?(?![\w.])", paragraph.replace("95 %", "").replace("50 % point", ""))
    assert numbers == [], numbers
