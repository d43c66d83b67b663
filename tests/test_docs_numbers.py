"""Measured numbers of the hand-written docs/*.md, recomputed (a short run or the committed results) and
compared with the doc's text at the precision it writes them (docs/documentation.md). MuJoCo runs of more
than a second or two are marked slow."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from doc_numbers import as_written, check_written, find_one, script

from nh_mujoco import cli

ROOT = Path(__file__).resolve().parents[1]


def doc(name: str) -> str:
    """docs/<name> without its HTML comments (the checked-by markers)."""
    return re.sub(r"\s*<!--.*?-->", "", (ROOT / "docs" / name).read_text())


find = find_one


def check(written: str, actual: float, what: str) -> None:
    check_written(written, actual, what, "the doc")


@pytest.mark.slow
def test_writing_a_controller_compare_paragraph(tmp_path, monkeypatch, capsys):
    """The tutorial's compare run: the share of control periods in which the acceleration limits act, and
    what the physics adds (its own console block is checked by test_writing_a_controller.py)."""
    text = doc("writing_a_controller.md")
    gap, acc_v, acc_w, physics = find(text, r"Most of the ([\d.]+) m between the ideal run and MuJoCo comes from the "
                                            r"servo limits: .*? act in ([\d.]+) % and ([\d.]+) % of the control "
                                            r"periods .*?the physics itself adds ([\d.]+) cm")
    import shutil
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["compare", "--vehicle", "unicycle", "--controller", "examples/laws/polar_posture.py:PolarPosture",
                     "--q0=-1,1,0.5", "--t-final", "15", "--set", "goal_tolerance=0.005", "--out", "out"]) == 0
    capsys.readouterr()
    comparison = json.loads((tmp_path / "out" / "comparison.json").read_text())
    sat = comparison["metrics"]["saturation_fraction"]
    check(acc_v, 100 * sat["acceleration"], "speed acceleration limit [% of periods]")
    check(acc_w, 100 * sat["yaw_acceleration"], "yaw acceleration limit [% of periods]")
    check(gap, comparison["metrics"]["physics_vs_ideal"]["max_position_deviation"], "ideal vs MuJoCo")
    (mujoco,) = [s for s in comparison["budget"] if s["key"] == "mujoco"]
    check(physics, 100 * mujoco["vs_previous"]["max_position_deviation"], "what MuJoCo adds [cm]")


def _timestep_runs(vehicle: str, law: str, ic: str, t_final: float, timesteps=(0.002, 0.001, 0.0005)):
    """scripts/timestep_convergence.py's case: the ideal run and one MuJoCo run per timestep."""
    tc = script("timestep_convergence")
    return tc.run_case(tc.Case(vehicle, law, ic, t_final, ""), timesteps)


def _rear_slip(run, t0: float, t1: float) -> float:
    """Largest slip speed [m/s] of the rear (driven) wheels over t0 <= t < t1 (as test_timestep_convergence)."""
    import numpy as np
    window = (run.t >= t0) & (run.t < t1)
    return float(max(np.max(run.extra[k][window]) for k in run.extra if k.startswith("slip_wheel_r")))


def _pairs(text: str) -> list[str]:
    return re.findall(r"[\d.]+(?:e-\d+)?", text)


@pytest.mark.slow
def test_timestep_findings_rolling_and_sliding():
    """docs/physics_performance.md §2 findings 1 and 2 (and docs/mujoco_modelling.md's creep figures): the
    car-with-trailer's rear-wheel creep over its first 1 s and the car's over 3 s at each timestep, the
    trajectory difference at 1 s, and the slide of 1.75-2.5 s."""
    import numpy as np
    perf = doc("physics_performance.md")
    modelling = doc("mujoco_modelling.md")
    creep = find(perf, r"first 1 s creep at ([\d.]+) / ([\d.]+) / ([\d.]+) mm/s at h = 0.002 / 0.001 / 0.0005")
    assert creep == find(modelling, r"\(measured ([\d.]+) / ([\d.]+) / ([\d.]+) mm/s at 2 / 1 / 0.5 ms\)")
    car = find(perf, r"The car's first 3 s: ([\d.]+) → ([\d.]+) → ([\d.]+) mm/s")
    at1 = find(perf, r"car_trailer at 1 s: ([\d.e-]+) → ([\d.e-]+) m")
    slide = find(perf, r"the maximum slip speed \*grows\* as the timestep shrinks: ([\d.]+) / ([\d.]+) / ([\d.]+) m/s")
    lo, hi = find(perf, r"rear wheels slide sideways at ([\d.]+)–([\d.]+) m/s")
    # the rolling vehicles' differences and the slide's dev changes, as the generated table above gives them
    table = {line.split("|")[1].strip().split(",")[0]: [c.strip() for c in line.strip().strip("|").split("|")]
             for line in perf.splitlines() if line.startswith("| ") and " s | " in line}
    for vehicle in ("unicycle", "firetruck"):
        said = find(perf, rf"\* {vehicle}: ([\d.e-]+) → ([\d.e-]+) m;")
        row = next(cells for name, cells in table.items() if name.startswith(vehicle + " "))
        for written, cell in zip(said, row[7:9], strict=True):
            check(written, float(cell), f"{vehicle} difference between timesteps")
    row = next(cells for name, cells in table.items() if name.startswith("car_trailer "))
    dev_lo, dev_hi = find(perf, r"dev still changes by only ([\d.]+)–([\d.]+) %")
    check(dev_lo, float(row[5].rstrip(" %")), "dev change")
    check(dev_hi, float(row[6].rstrip(" %")), "dev change")
    grows = find(perf, r"grows with it, ([\d.e-]+) → ([\d.e-]+) m at 2.5 s")
    for written, cell in zip(grows, row[7:9], strict=True):
        check(written, float(cell), "car_trailer difference at 2.5 s")
    r = _timestep_runs("car_trailer", "astolfi", "testbed IC 1", 2.5)
    for written, run in zip(creep, r.runs, strict=True):
        check(written, 1e3 * _rear_slip(run, 0.0, 1.0), "car_trailer creep [mm/s]")
    k = int(round(1.0 / 0.01))
    for written, (a, b) in zip(at1, ((0, 1), (1, 2)), strict=True):
        check(written, float(np.hypot(*(r.runs[b].q[k, :2] - r.runs[a].q[k, :2]))), "difference at 1 s [m]")
    for written, run in zip(slide, r.runs, strict=True):
        check(written, _rear_slip(run, 1.75, 2.5), "largest slide [m/s]")
    check(hi, max(_rear_slip(run, 1.75, 2.5) for run in r.runs), "largest slide [m/s]")
    assert min(_rear_slip(run, 1.75, 2.5) for run in r.runs) >= float(lo)
    r = _timestep_runs("car", "homogeneous_tv", "Figs 6.7", 3.0)
    for written, run in zip(car, r.runs, strict=True):
        check(written, 1e3 * _rear_slip(run, 0.0, 3.0), "car creep [mm/s]")


def test_mujoco_modelling_ackermann_angles():
    """docs/mujoco_modelling.md, Steering: the inner Ackermann angle the steering servo must reach at the
    bicycle angles it names, from the car's measured geometry (test_models checks the ctrlrange covers it)."""
    import math

    from nh_mujoco.physics import geometry, load_model
    said = re.findall(r"φ = ([\d.]+) needs ([\d.]+) rad", doc("mujoco_modelling.md"))
    assert len(said) == 2
    g = geometry(load_model("car"))
    for phi, inner in said:
        t = math.tan(float(phi))
        check(inner, math.atan(g["l"] / (g["l"] / t - g["front_track"] / 2)), f"inner angle at phi = {phi}")


def _diffbot():
    import mujoco

    from nh_mujoco.physics.robots import load_robot
    robot = load_robot(ROOT / "examples" / "robots" / "diffbot" / "diffbot.toml")
    model = mujoco.MjModel.from_xml_path(str(ROOT / "examples" / "robots" / "diffbot" / "diffbot.xml"))
    return robot, model


def test_robots_md_diffbot_sizes_and_default_gains():
    """docs/robots.md: diffbot's wheel radius, track and mass against the shipped unicycle's, and the default
    PI gains of its torque wheels (J, kp = 2 J / tau, ki = J / tau^2), also as the binding example's
    commented values give them."""
    import mujoco

    from nh_mujoco.physics import geometry, load_model
    from nh_mujoco.physics.robots import wheel_inertia
    from nh_mujoco.servo.torque import default_gains
    text = doc("robots.md")
    r, track, mass, ur, utrack, umass = find(text, r"\(wheel radius ([\d.]+) m, track ([\d.]+) m, ([\d.]+) kg: not the "
                                                   r"shipped unicycle's ([\d.]+) m, ([\d.]+) m, ([\d.]+) kg\)")
    robot, model = _diffbot()
    measured = dict(robot.measured)
    check(r, measured["wheel_radius"], "diffbot wheel radius")
    check(track, measured["track"], "diffbot track")
    check(mass, float(mujoco.mj_getTotalmass(model)), "diffbot mass")
    uni = load_model("unicycle")
    g = geometry(uni)
    check(ur, g["wheel_radius"], "unicycle wheel radius")
    check(utrack, g["track"], "unicycle track")
    check(umass, float(uni.body_subtreemass[uni.body("chassis").id]), "unicycle mass")
    j_said, kp_said, ki_said = find(text, r"diffbot: `J = ([\d.]+) kg m\^2`, `kp = ([\d.]+) N m s/rad`, "
                                          r"`ki = ([\d.]+) N m/rad`")
    (tau,) = find(text, r"`tau = ([\d.]+) s`")
    roles = dict(robot.roles)
    j = wheel_inertia(model, roles["left_wheel"], 2, measured["wheel_radius"])
    kp, ki = default_gains(j, float(tau))
    check(j_said, j, "J")
    check(kp_said, kp, "kp")
    check(ki_said, ki, "ki")
    kp_toml, ki_toml = find(text, r"# wheel_kp = ([\d.]+) .*?# wheel_ki = ([\d.]+)")
    check(kp_toml, kp, "kp in the binding example")
    check(ki_toml, ki, "ki in the binding example")


@pytest.mark.slow
def test_robots_md_what_diffbot_shows():
    """docs/robots.md, What diffbot shows: aicardi_stop from test_robots' three initial states, on the shipped
    unicycle and on diffbot (20 s): the final errors, the goal-reached times and how often the motors'
    torque limit is reached."""
    import numpy as np

    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal import SimOptions
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    text = doc("robots.md")
    own_lo, own_hi, uni = find(text, r"the same final error band \(([\d.]+)-([\d.]+) mm on diffbot, ([\d.]+) mm on "
                                     r"the unicycle\)")
    times = find(text, r"\(([\d.]+) / ([\d.]+) / ([\d.]+) s vs ([\d.]+) / ([\d.]+) / ([\d.]+) s\)")
    (within,) = find(text, r"goal-reached times within ([\d.]+) s of the unicycle's")
    torque, lo, hi, periods = find(text, r"with the motors' ([\d.]+) N m reached in (\d+)-(\d+) of (\d+) control "
                                         r"periods")
    q0 = np.array([[-1.0, 0.5, 0.3], [0.8, -0.6, 2.0], [-0.5, -1.0, -1.0]])
    robot, model = _diffbot()

    def converge(r=None):
        return simulate_physics(make_controller("aicardi_stop", "unicycle"), q0,
                                options=SimOptions(t_final=20, dt=0.01), physics=PhysicsOptions(robot=r))
    shipped, own = converge(), converge(robot)
    assert list(shipped.status) == list(own.status) == ["converged"] * 3
    own_err = [1e3 * m["final_error_norm"] for m in own.metrics]
    check(own_lo, min(own_err), "diffbot's smallest final error [mm]")
    check(own_hi, max(own_err), "diffbot's largest final error [mm]")
    for m in shipped.metrics:
        check(uni, 1e3 * m["final_error_norm"], "the unicycle's final error [mm]")
    for written, m in zip(times, [*own.metrics, *shipped.metrics], strict=True):
        check(written, m["goal_reached_time"], "goal-reached time")
    gaps = [abs(a["goal_reached_time"] - b["goal_reached_time"]) for a, b in zip(own.metrics, shipped.metrics,
                                                                                strict=True)]
    assert max(gaps) <= float(within)
    counts = [m["saturation_count"]["wheel_torque"] for m in own.metrics]
    assert int(lo) <= min(counts) and max(counts) <= int(hi), counts
    assert int(periods) == int(round(20 / 0.01))
    act = model.actuator(0)
    check(torque, float(act.gear[0] * act.ctrlrange[1]), "motor torque limit")


@pytest.mark.slow
def test_timestep_finding_car_residual():
    """docs/physics_performance.md §2 finding 3: the car's final error and the number of periods in which
    the acceleration limit acts, at four timesteps (30 s each; the smallest takes 8x the steps)."""
    perf = doc("physics_performance.md")
    errors = find(perf, r"It measures ([\d.]+) / ([\d.]+) / ([\d.]+) / ([\d.]+) at h = 0.002 / 0.001 / 0.0005 / "
                        r"0.00025")
    (about,) = find(perf, r"The acceleration limit acts ~(\d+) times along the run")
    counts = find(perf, r"along the run \((\d+) / (\d+) / (\d+) / (\d+)\)")
    import numpy as np
    r = _timestep_runs("car", "homogeneous_tv", "Figs 6.7", 30.0, (0.002, 0.001, 0.0005, 0.00025))
    assert all(s == "practical" for s in r.status)
    for written, e in zip(errors, r.final_error, strict=True):
        check(written, e, "final error")
    lo, hi = find(perf, r"no trend, and (\d+)–(\d+) % per halving")
    changes = [100 * abs(b - a) / a for a, b in zip(r.final_error, r.final_error[1:], strict=False)]
    check(lo, min(changes), "smallest change per halving [%]")
    check(hi, max(changes), "largest change per halving [%]")
    x_lo, x_hi, v_max = find(perf, r"in x near the goal \(\|x\| ≈ (\d+)–(\d+) cm, \|v\| < ([\d.]+) m/s\)")
    for run in r.runs:
        tail = run.t >= 0.8 * run.t[-1]
        x = np.abs(run.q[tail, 0]).max()
        assert float(x_lo) / 100 <= x <= float(x_hi) / 100 + 0.005, x
        assert np.abs(run.u[tail, 0]).max() < float(v_max)
    acts = [run.metrics["saturation_count"]["acceleration"] for run in r.runs]
    assert [int(c) for c in counts] == acts
    assert abs(sum(acts) / len(acts) - int(about)) <= 10


def test_chained_forms_how_the_maps_are_checked():
    """docs/chained_forms.md, "How the maps are checked": the geometries and samples are those of
    tests/test_chained.py, and the worst cases of its table hold (a "<=" figure as a bound on what the
    same samples give, the printed maps' medians and maxima as written)."""
    import numpy as np
    import test_chained as tc

    from nh_mujoco.kinematics import get_model
    from nh_mujoco.kinematics.chained import (
        car_inputs_to_chained_as_printed,
        get_chained,
        unicycle_inputs_to_chained_as_printed,
    )
    text = doc("chained_forms.md")
    geoms = find(text, r"\(car l = ([\d.]+); car_trailer \(l, d\) = \(([\d.]+), ([\d.]+)\), \(([\d.]+), ([\d.]+)\); "
                       r"firetruck \(l0, l1\) = \(([\d.]+), ([\d.]+)\), \(([\d.]+), ([\d.]+)\)\)")
    listed = [x for v in ("car", "car_trailer", "firetruck") for g in tc.GEOMETRY[v] for x in g.values()]
    assert [float(x) for x in geoms] == listed
    n, inside = find(text, r"at (\d+) seeded random states well inside the valid region \(every validity "
                           r"cosine > ([\d.]+),")
    assert (int(n), float(inside)) == (tc.N_SAMPLES, tc.INSIDE)
    a_abs, rate, a_bound, a_seen = find(text, r"abs. error <= ([\de.-]+) \(car_trailer, where the rates reach "
                                              r"([\de]+)\); the test bounds `abs err / max\(1, abs value\)` by "
                                              r"([\de.-]+), observed <= ([\de.-]+)")
    (fd_bound,) = find(text, r"6th-order central difference \| `test_complex_step_agrees_with_sixth_order_difference` "
                             r"\| < ([\de.-]+) scaled")
    b_abs, b_scaled = find(text, r"`test_state_maps_are_inverse` \| <= ([\de.-]+) abs; <= ([\de.-]+) scaled")
    (c_abs,) = find(text, r"`test_input_maps_are_inverse` \| <= ([\de.-]+) abs")
    worst = {"a": 0.0, "a_scaled": 0.0, "rate": 0.0, "b": 0.0, "b_scaled": 0.0, "c": 0.0, "rate_vehicle": ""}
    for vehicle, geom in tc.CASES:
        model, cf = get_model(vehicle), get_chained(vehicle)
        p = model.params(**geom)
        q, u = tc._sample(vehicle, seed=1)
        lhs = tc._chained_rate(cf, model, q, u, p)
        rhs = cf.rhs(cf.to_chained(q, p), cf.inputs_to_chained(q, u, p))
        worst["a"] = max(worst["a"], float(np.abs(lhs - rhs).max()))
        worst["a_scaled"] = max(worst["a_scaled"], float(tc._scaled_err(lhs, rhs).max()))
        if np.abs(lhs).max() > worst["rate"]:
            worst["rate"], worst["rate_vehicle"] = float(np.abs(lhs).max()), vehicle
        q, _ = tc._sample(vehicle, seed=3)
        worst["b"] = max(worst["b"], float(np.abs(cf.from_chained(cf.to_chained(q, p), p) - q).max()))
        x = np.random.default_rng(4).uniform(-3.0, 3.0, size=(20 * tc.N_SAMPLES, model.n))
        x = x[tc._valid(vehicle, cf.from_chained(x, p), tc.INSIDE)][:tc.N_SAMPLES]
        back = cf.to_chained(cf.from_chained(x, p), p)
        worst["b_scaled"] = max(worst["b_scaled"], float(tc._scaled_err(back, x).max()))
        q, u = tc._sample(vehicle, seed=5)
        u_back = cf.inputs_from_chained(q, cf.inputs_to_chained(q, u, p), p)
        worst["c"] = max(worst["c"], float(np.abs(u_back - u).max()))
    assert worst["a"] <= float(a_abs) and worst["a_scaled"] <= float(a_seen) <= float(a_bound)
    assert worst["rate_vehicle"] == "car_trailer" and as_written(rate, worst["rate"])
    assert worst["b"] <= float(b_abs) and worst["b_scaled"] <= float(b_scaled) and worst["c"] <= float(c_abs)
    for vehicle in tc.CHAINED:                          # the derivative tool: complex step against the 6th order
        model, cf = get_model(vehicle), get_chained(vehicle)
        p = model.params()
        q, u = tc._sample(vehicle, seed=2, n=200)
        fd = tc._chained_rate_fd6(cf, model, q, u, p, h=1e-3 / (1.0 + np.abs(model.f(q, u, p)).max()))
        assert tc._scaled_err(fd, tc._chained_rate(cf, model, q, u, p)).max() < float(fd_bound), vehicle
    printed = find(text, r"unicycle: median error ([\d.]+), max (\d+); car: median ([\d.]+), max (\d+)")
    for (median, top), (vehicle, f) in zip((printed[:2], printed[2:]),
                                           (("unicycle", unicycle_inputs_to_chained_as_printed),
                                            ("car", car_inputs_to_chained_as_printed)), strict=True):
        err = tc._printed_error(vehicle, f)
        check(median, float(np.median(err)), f"{vehicle}: median error of the printed map")
        check(top, float(err.max()), f"{vehicle}: largest error of the printed map")


@pytest.mark.slow
def test_mujoco_modelling_penetration():
    """docs/mujoco_modelling.md, "Non-physical contact stops a run": the deepest wheel over 10 s of each
    vehicle's benchmark law (scripts/bench_physics.py's cases) at each solref, read where the runner checks
    it (the contact sensors' distance columns that physics.kernels.after_period reads each period), and how
    soon the softest contacts stop the run."""
    import numpy as np

    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal import SimOptions
    from nh_mujoco.physics import runner
    from nh_mujoco.physics.runner import PENETRATION_LIMIT, PhysicsOptions, simulate_physics
    from nh_mujoco.thesis import ICS
    text = doc("mujoco_modelling.md")
    ranges = re.findall(r"([\d.]+)–([\d.]+) mm (?:into the floor )?at (?:the models'\s+`solref` )?\(([\d.]+), 1\)",
                        text)
    assert [r[2] for r in ranges] == ["0.005", "0.02", "0.1"], ranges
    (limit_mm,) = find(text, r"`PENETRATION_LIMIT` = (\d+) mm")
    soft, softer, within = find(text, r"at \(([\d.]+), 1\) and \(([\d.]+), 1\) \(accepted by the runner\s+alone\) a "
                                      r"wheel passes 10 mm within ([\d.]+) s")
    assert float(limit_mm) == 1e3 * PENETRATION_LIMIT
    cases = (("car", "homogeneous_tv", "Figs 6.7"), ("unicycle", "aicardi", "Fig. 5.4"),
             ("car_trailer", "sstsmc", "testbed IC 1"), ("firetruck", "astolfi", "Fig. 6.12"))
    depths: list[float] = []
    original = runner.after_period

    def recording(qpos, qvel, sensors, warn, warn0, previous, reader, checks, *rest):
        depths.append(float(np.max(-sensors[:, checks[3]])))    # checks[3]: the depth (distance) columns
        return original(qpos, qvel, sensors, warn, warn0, previous, reader, checks, *rest)

    def deepest(vehicle, law, ic, solref):
        q0 = next(c for c in ICS if c.vehicle == vehicle and c.label.startswith(ic)).physical()
        depths.clear()
        r = simulate_physics(make_controller(law, vehicle), q0, options=SimOptions(t_final=10, dt=0.01),
                             physics=PhysicsOptions(model_overrides={"solref": solref})).run(0)
        return 1e3 * max(depths), r
    runner.after_period = recording
    try:
        for lo, hi, timeconst in ranges:
            deep = [deepest(*case, (float(timeconst), 1.0))[0] for case in cases]
            check(lo, min(deep), f"shallowest deepest wheel at solref {timeconst}")
            check(hi, max(deep), f"deepest wheel at solref {timeconst}")
        for timeconst in (soft, softer):
            for case in cases:
                _, r = deepest(*case, (float(timeconst), 1.0))
                assert r.status == "diverged" and r.t[-1] <= float(within), (case, timeconst, r.t[-1])
    finally:
        runner.after_period = original


@pytest.mark.slow
def test_baselines_physics_floor_of_the_car():
    """docs/baselines.md, "The physics floor of the car's homogeneous_tv": scripts/baselines_floor.py's runs
    (MuJoCo and ideal, 60 s) and the quantities it prints, against the intro, the table and the paragraph
    after it; the exciting term's arithmetic from the law's default gains."""

    import numpy as np

    from nh_mujoco.controllers.baselines_chained import homogeneous_norm
    bf = script("baselines_floor")
    text = doc("baselines.md")
    r = bf.measure()
    w, ctrl = r["w"], r["ctrl"]

    def terms(q):
        c = ctrl.chained(q)
        return c, homogeneous_norm([c[:, 0], c[:, 1], c[:, 2], c[:, 3]], [1, 1, 2, 3])
    c, rho = terms(r["mj"].q[0])
    ci, rho_i = terms(r["ideal"].q[0])
    at = {s: int(round(s / 0.01)) for s in (10, 20, 30, 40, 50, 60)}
    lo, hi, ideal_end = find(text, r"the error stays at ([\d.]+)-([\d.]+) from\s+20 s to 60 s while the ideal run "
                                   r"decays to ([\de.-]+)\.")
    window = [rho[at[s]] for s in (20, 30, 40, 50, 60)]
    check(lo, min(window), "smallest error 20-60 s")
    check(hi, max(window), "largest error 20-60 s")
    check(ideal_end, rho_i[at[60]], "ideal error at 60 s")
    slope, offset = find(text, r"slope ([\d.]+), offset ([\de.-]+) m/s")
    check(slope, r["slope"], "speed slope")
    check(offset, r["offset"], "speed offset")
    mean, std, top = find(text, r"phi − phi_command: mean ([\de.-]+), std ([\de.-]+), max ([\de.-]+) rad")
    dph = r["dph"][w]
    check(mean, dph.mean(), "steering mean")
    check(std, dph.std(), "steering std")
    check(top, np.abs(dph).max(), "steering max")
    dth_rms, th_rms = find(text, r"theta' − v tan\(phi\)/l: rms ([\de.-]+) rad/s \(theta' rms ([\de.-]+)\)")
    check(dth_rms, np.sqrt(np.mean(r["dth"][w] ** 2)), "heading-rate residual rms")
    check(th_rms, np.sqrt(np.mean(np.gradient(r["th"], r["t"])[w] ** 2)), "heading rate rms")
    lat_rms, ratio, lat_max = find(text, r"lateral body velocity rms ([\de.-]+) m/s \(([\de.-]+) of the longitudinal "
                                         r"speed's rms\), max ([\de.-]+) m/s")
    lat, lon = r["lat"][w], r["lon"][w]
    check(lat_rms, np.sqrt(np.mean(lat ** 2)), "lateral rms")
    check(ratio, np.sqrt(np.mean(lat ** 2)) / np.sqrt(np.mean(lon ** 2)), "lateral / longitudinal")
    check(lat_max, np.abs(lat).max(), "lateral max")
    (rate,) = find(text, r"rho falls at ([\d.]+) /s")
    check(rate, np.log(rho_i[at[10]] / rho_i[at[60]]) / 50, "ideal decay rate 10-60 s")
    x40, y40, th40, ph40 = find(text, r"at 40 s x = ([\d.]+) m, \|y\| = ([\de.-]+) m, theta = ([\de.-]+), "
                                      r"phi = ([\de.-]+) \(over")
    k = at[40]
    check(x40, abs(c[k, 0]), "x at 40 s")
    check(y40, abs(c[k, 3]), "y at 40 s")
    check(th40, abs(c[k, 2]), "tan theta at 40 s")
    check(ph40, abs(c[k, 1]), "x2 (phi) at 40 s")
    xr, ymax, thmax, phmax = find(text, r"20-60 s: x in ±([\d.]+), \|y\| <= ([\de.-]+), \|theta\| <= ([\de.-]+), "
                                        r"\|phi\| <= ([\de.-]+)\)")
    check(xr, max(abs(r["x"][w].min()), r["x"][w].max()), "x range")
    check(ymax, np.abs(r["y"][w]).max(), "largest |y|")
    check(thmax, np.abs(r["th"][w]).max(), "largest |theta|")
    check(phmax, np.abs(r["ph"][w]).max(), "largest |phi|")
    y_lo, y_hi, t_lo, t_hi, ideal_y = find(text, r"counts as \|y\|\^\(1/3\) = ([\d.]+)-([\d.]+) and "
                                                 r"\|tan theta\|\^\(1/2\)\s+= ([\d.]+)-([\d.]+) over 20-60 s \(the "
                                                 r"ideal run's \|y\|\^\(1/3\) at 40 s: ([\de.-]+)\)")
    ys = [abs(c[at[s], 3]) ** (1 / 3) for s in (20, 30, 40, 50, 60)]
    ts = [abs(c[at[s], 2]) ** 0.5 for s in (20, 30, 40, 50, 60)]
    check(y_lo, min(ys), "|y|^(1/3) low")
    check(y_hi, max(ys), "|y|^(1/3) high")
    check(t_lo, min(ts), "|tan theta|^(1/2) low")
    check(t_hi, max(ts), "|tan theta|^(1/2) high")
    check(ideal_y, abs(ci[k, 3]) ** (1 / 3), "the ideal run's |y|^(1/3) at 40 s")
    g = ctrl.gains
    rho_t, asks, amp, formula = find(text, r"with rho~ ~ ([\d.]+) asks ([\d.]+) m/s, so x oscillates by ±([\d.]+) m "
                                           r"\(k_h rho~ / sqrt\(k1\^2 \+ omega\^2\) = ([\d.]+)\)")
    check(asks, g.k_h * float(rho_t), "k_h rho~")
    check(formula, g.k_h * float(rho_t) / np.sqrt(g.k1 ** 2 + g.omega ** 2), "forced amplitude")
    assert amp == xr


def test_chained_forms_firetruck_initial_conditions_and_notes():
    """docs/chained_forms.md: the two printed firetruck ICs of §6.4.3.3 in physical angles, their hitch angles
    and margins; the medians of the printed unicycle / car maps in their sections; the conditioning
    figures (x2 of the car_trailer ~1e5 at cosines of 0.2; the reverse input check's ~2e-8 absolute)."""
    import numpy as np
    import test_chained as tc

    from nh_mujoco.kinematics import get_model
    from nh_mujoco.kinematics.chained import (
        car_inputs_to_chained_as_printed,
        get_chained,
        unicycle_inputs_to_chained_as_printed,
    )
    from nh_mujoco.thesis.catalogue import ic_by_label
    text = doc("chained_forms.md")
    m = re.search(r"\(theta0, phi0, theta1, phi1\) = \(([^)]*)\) deg and \(([^)]*)\) deg,\s+hitch angles ([-\d.]+) and "
                  r"([-\d.]+) deg, margins ([\d.]+) and ([\d.]+)\.", text)
    assert m, "the firetruck ICs' sentence"
    model, cf = get_model("firetruck"), get_chained("firetruck")
    for k, label in enumerate(("Fig. 6.12, chained", "Fig. 6.14, chained")):
        q = ic_by_label("firetruck", label).physical()
        angles = [float(np.degrees(model.get(q[None], s)[0])) for s in ("theta0", "phi0", "theta1", "phi1")]
        for written, a in zip(m.group(1 + k).split(", "), angles, strict=True):
            check(written, a, f"{label}: angle [deg]")
        check(m.group(3 + k), angles[2] - angles[0], f"{label}: hitch angle [deg]")
        check(m.group(5 + k), float(cf.singular.margin(q[None], model.params())[0]), f"{label}: margin")
    (uni,) = find(text, r"shows its\s+error \(median ([\d.]+) over the samples\)")
    (car,) = find(text, r"shows it fails \(median\s+error ([\d.]+)\)")
    uni_err = tc._printed_error("unicycle", unicycle_inputs_to_chained_as_printed)
    check(uni, float(np.median(uni_err)), "unicycle median")
    check(car, float(np.median(tc._printed_error("car", car_inputs_to_chained_as_printed))), "car median")
    fire = find(text, r"verified by \(a\) with \(l0, l1\) = \(([\d.]+), ([\d.]+)\) and \(([\d.]+), ([\d.]+)\)\.")
    assert [float(x) for x in fire] == [x for g in tc.GEOMETRY["firetruck"] for x in g.values()]
    (car_l,) = find(text, r"The general-l form is verified for l = 1 and l = ([\d.]+)\.")
    assert float(car_l) == tc.GEOMETRY["car"][1]["l"]
    (big,) = find(text, r"x2 carries 1 / \(cos\^4 theta1 cos\^3 alpha\) ~ ([\de]+) at cosines of 0.2")
    (floor,) = find(text, r"rounding alone leaves ~([\de.-]+) absolute")
    model, cf = get_model("car_trailer"), get_chained("car_trailer")
    worst_v = 0.0
    for geom in tc.GEOMETRY["car_trailer"]:
        p = model.params(**geom)
        q, u = tc._sample("car_trailer", seed=5)
        v = np.random.default_rng(6).uniform(-2.0, 2.0, size=u.shape)
        worst_v = max(worst_v, float(np.abs(cf.inputs_to_chained(q, cf.inputs_from_chained(q, v, p), p) - v).max()))
    assert abs(np.log10(1 / 0.2 ** 7) - np.log10(float(big))) <= 0.5             # "~": the order of magnitude
    assert abs(np.log10(worst_v) - np.log10(float(floor))) <= 0.5, worst_v


def test_baselines_firetruck_ic_and_the_cars_residual():
    """docs/baselines.md: Fig. 6.14's chained IC needs the tiller beyond its ctrlrange (the physical phi1 of
    the catalogue's IC, against the compiled servo); the car's homogeneous_tv residual in MuJoCo at the
    defaults (the golden pin of the main job)."""
    import json

    from nh_mujoco.kinematics import get_model
    from nh_mujoco.physics import load_model
    from nh_mujoco.thesis.catalogue import ic_by_label
    text = doc("baselines.md")
    tiller, ctrl = find(text, r"Fig. 6.14: needs the tiller at ([-\d.]+) rad, beyond its servo's ctrlrange ([\d.]+)")
    q = ic_by_label("firetruck", "Fig. 6.14, chained").physical()
    phi1 = float(get_model("firetruck").get(q[None], "phi1")[0])
    check(tiller, phi1, "Fig. 6.14's tiller angle")
    limit = float(load_model("firetruck").actuator("tiller").ctrlrange[1])
    assert float(ctrl) == limit and abs(phi1) > limit
    (residual,) = find(text, r"the defaults \(car, ([\d.]+)\), its residual")
    pin = json.loads((ROOT / "tests" / "golden" / "car__homogeneous_tv__t30.json").read_text())["metrics"]
    check(residual, pin["final_error_norm.mujoco"], "the car's final error in MuJoCo")


@pytest.mark.slow
def test_baselines_vehicles_stand_still_during_the_hold():
    """docs/baselines.md: from 1 s after the hold began (the unicycle's inputs all zero from then on, the
    chained vehicles' speed zero) to 60 s, how far each vehicle moves and how much its headings / hitch
    angles change; the first 4 box ICs of scripts/baselines_check.py (seed 0), timestep 0.002."""

    import numpy as np

    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal.sim import SimOptions
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    bc = script("baselines_check")
    text = doc("baselines.md")
    (uni,) = find(text, r"the position moves by\s+([\de.-]+) m \(unicycle\)")
    ranges = dict((v, (a, b)) for a, b, v in re.findall(r"([\de.-]+) to ([\de.-]+) m\s+\((car|car_trailer|firetruck)\)",
                                                        text))
    (angle_bound, first) = find(text, r"the headings / hitch angles by at most ([\de.-]+) rad \(first (\d) box "
                                      r"ICs each")
    worst_angle = 0.0
    for vehicle, law in bc.BASELINES.items():
        q0 = bc.sample_box(vehicle, 20, 0)[:int(first)]
        res = simulate_physics(make_controller(law, vehicle), q0, options=SimOptions(t_final=60, dt=0.01),
                               physics=PhysicsOptions(timestep=0.002, threads=1))
        model = make_controller(law, vehicle).model
        angles = [model.index(n) for n in model.angle_states]
        moves = []
        for i in range(len(q0)):
            r = res.run(i)
            active = np.any(r.u != 0, axis=1) if vehicle == "unicycle" else r.u[:, 0] != 0
            k = int(np.nonzero(active)[0][-1]) + 1 + int(round(1.0 / 0.01))
            moves.append(float(np.hypot(*(r.q[k:, :2] - r.q[k, :2]).T).max()))
            worst_angle = max(worst_angle, float(np.abs(r.q[k:, angles] - r.q[k, angles]).max()))
        lo, hi = (uni, uni) if vehicle == "unicycle" else ranges[vehicle]
        check(lo, min(moves), f"{vehicle}: smallest move during the hold [m]")
        check(hi, max(moves), f"{vehicle}: largest move during the hold [m]")
    assert worst_angle <= float(angle_bound), worst_angle


def test_baselines_hold_rules_and_the_unicycles_box_ic():
    """docs/baselines.md: the hold's entry speed and release band from the chained baselines' default gains,
    and the unicycle's box IC #4 of seed 1 (scripts/baselines_check.py's sample)."""
    import math

    from nh_mujoco.controllers import make_controller
    text = doc("baselines.md")
    decel, tol, speed = find(text, r"`v\^2 / \(2 \* (\d) m/s\^2\) <= ([\de.-]+)` \(\|v\| <= ([\d.]+) m/s\)")
    (release,) = find(text, r"exceeds 2x its tolerance \(([\de.-]+),\s+still inside 0.01\)")
    for vehicle in ("car", "car_trailer", "firetruck"):
        g = make_controller("homogeneous_tv_stop", vehicle).gains
        assert (g.deceleration, g.goal_tolerance, g.release_factor) == (float(decel), float(tol), 2.0), vehicle
        check(speed, math.sqrt(2 * g.deceleration * g.goal_tolerance), "entry speed")
        check(release, g.release_factor * g.goal_tolerance, "release band")
    bc = script("baselines_check")
    (ic,) = re.findall(r"from box IC #4 of seed 1 \(([^)]*)\) at timestep 0.001", text)
    for written, value in zip(ic.replace("−", "-").split(", "), bc.sample_box("unicycle", 20, 1)[4], strict=True):
        check(written, float(value), "box IC #4 of seed 1")


def test_chained_forms_firetruck_hitch_flagged():
    """docs/chained_forms.md, the firetruck's valid region: a hitch angle (theta1 - theta0) of +-95 deg is
    flagged by the chained form's singular set, one of +-85 deg is not (every other angle 0.3 rad)."""
    import numpy as np

    from nh_mujoco.kinematics import get_model
    from nh_mujoco.kinematics.chained import get_chained
    (hitch,) = find(doc("chained_forms.md"), r"and a hitch angle of (\d+) deg is flagged")
    model, cf = get_model("firetruck"), get_chained("firetruck")
    p = model.params()
    for deg, flagged in ((float(hitch), True), (180.0 - float(hitch), False)):
        for sign in (1, -1):
            q = np.full(model.n, 0.3)
            q[model.index("theta1")] = 0.3 + sign * np.deg2rad(deg)
            assert bool(cf.singular.inside(q, p).all()) == flagged, (deg, sign)


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_chained_forms_astolfi_x1_at_60_s():
    """docs/chained_forms.md, the car_trailer's x1 = x + 2 d sin^2(theta1 / 2): Astolfi's ideal run from the
    testbed IC at dt = 0.01 converges and ends at 60 s with x1 of the written size, the largest chained
    coordinate."""
    import numpy as np

    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal.sim import SimOptions, simulate
    from nh_mujoco.kinematics import get_model
    from nh_mujoco.kinematics.chained import get_chained
    ic, dt, x1, horizon = find(doc("chained_forms.md"),
                               r"Astolfi's run from the testbed IC \(([^)]*)\) at dt = ([\d.]+) "
                               r"saw .*? x1 decays cleanly to ~([\de.-]+) at (\d+) s")
    q0 = np.array([[float(v) for v in ic.split(", ")]])
    r = simulate(make_controller("astolfi", "car_trailer"), q0, options=SimOptions(t_final=float(horizon),
                                                                                   dt=float(dt)))
    assert r.status[0] == "converged"
    x = get_chained("car_trailer").to_chained(r.q[0, -1:], get_model("car_trailer").params())[0]
    assert np.abs(x).max() == abs(x[0])
    check(x1, abs(float(x[0])), "x1 at 60 s")


def test_mujoco_modelling_cylinder_tyres_scrub():
    """docs/mujoco_modelling.md, Wheels: the car (models/car, through mujoco.MjSpec) with its four ellipsoid
    tyres swapped for cylinders of the same radius and half-width (axis along the wheel's spin axis y),
    driven in a steady turn as tests/test_models.py::test_car_steering_sign_and_curvature (Ackermann
    angles, electronic differential, heading rate over 1.5-3 s): the shortfall of the heading rate against
    v tan(phi) / l, smallest and largest over the written phi; the ellipsoid tyres give the Ackermann value."""
    import math

    import mujoco
    import numpy as np
    import test_models as tm

    from nh_mujoco.physics import load_model, load_spec
    text = doc("mujoco_modelling.md")
    speed, lo, hi, phi0, phi1, worst = find(text, r"a steady turn at ([\d.]+) m/s falls (\d+)–(\d+) % short of "
                                                  r"v tan φ / L at φ = ([\d.]+) … ([\d.]+) \(the most at ([\d.]+)\)")
    spec = load_spec("car")
    for name in ("wheel_rl", "wheel_rr", "wheel_fl", "wheel_fr"):
        g = spec.geom(name)
        assert g.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        g.type, g.size = mujoco.mjtGeom.mjGEOM_CYLINDER, [g.size[0], g.size[1], 0.0]
        g.quat = [math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]     # cylinder axis z -> y
    cylinder = spec.compile()
    v, l = float(speed), float(tm.geometry(load_model("car"))["l"])
    phis = np.round(np.arange(float(phi0), float(phi1) + 1e-9, 0.1), 10)

    def ratio(model, phi: float) -> float:
        data = mujoco.MjData(model)
        wheels, steer = tm.turning_ctrl(model, "car", v, phi)
        yaw = np.unwrap(tm.run(model, data, lambda t: wheels * tm.ramp(t) + steer, 3.0,
                               lambda d: tm.heading(d, "chassis")))
        k = int(1.5 / model.opt.timestep)
        return float((yaw[-1] - yaw[k - 1]) / ((len(yaw) - k) * model.opt.timestep) / (v * math.tan(phi) / l))
    short = {float(phi): 100 * (1 - ratio(cylinder, float(phi))) for phi in phis}
    check(lo, min(short.values()), "smallest shortfall [%]")
    check(hi, max(short.values()), "largest shortfall [%]")
    assert max(short, key=lambda k: short[k]) == float(worst)
    ellipsoid = load_model("car")
    assert all(abs(ratio(ellipsoid, float(phi)) - 1) < 1e-3 for phi in phis)


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_physics_performance_test_counts():
    """docs/physics_performance.md, the commands: tests/test_timestep_convergence.py's default and slow test
    counts (pytest's collection), scripts/bench_physics.py's settings (--full: N = 64, 10 s, 3 repeats;
    default 5 s) and scripts/timestep_convergence.py's timesteps."""
    import subprocess
    import sys
    text = doc("physics_performance.md")
    n, t_full, repeats, t_default = find(text, r"# all four vehicles, N = (\d+), (\d+) s, (\d+) repeats \(the numbers "
                                              r"below\)\n.*?# the same at (\d+) s \(the default\)")
    timesteps = find(text, r"# timesteps ([\d.]+), ([\d.]+), ([\d.]+)\n")
    default, slow = find(text, r"-q +# (\d+) tests \(the default suite\)\n.*?-m slow +# (\d+) more \(the slow ones\)")
    for marks, written in (("not slow", default), ("slow", slow)):
        out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                              "-m", marks, "tests/test_timestep_convergence.py"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout
        (collected,) = re.findall(r"(\d+)/\d+ tests collected", out)
        assert collected == written, (marks, collected)
    bench = (ROOT / "scripts" / "bench_physics.py").read_text()
    assert f"T_FINAL, T_FINAL_FULL = {float(t_default)}, {float(t_full)}" in bench
    assert f'"--n", type=int, nargs="+", default=[{n}]' in bench
    assert f'"--repeats", type=int, default={repeats})' in bench
    tc = (ROOT / "scripts" / "timestep_convergence.py").read_text()
    assert f"TIMESTEPS = ({', '.join(timesteps)})" in tc


def _generated_rows(text: str, command: str) -> list[list[str]]:
    """The table rows (cells) of the generated section of ``command``."""
    rx = rf"<!-- generated by: python {re.escape(command)} -->\n(.*?)<!-- end generated -->"
    (body,) = re.findall(rx, text, re.S)
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in body.splitlines()
            if line.strip().startswith("|") and not line.strip().startswith("|---")]


def test_physics_performance_converged_rows_changes():
    """docs/physics_performance.md, finding 4: the largest change of the final-window position error between
    successive timesteps, its row and its share of the 0.002 value, and the largest change of the settling
    time, from the generated table of the converged rows."""
    text = (ROOT / "docs" / "physics_performance.md").read_text()
    moved, where, share, settle = find(re.sub(r"\s*<!--.*?-->", "", text),
                                       r"which moves by up to ([\de.-]+) m between timesteps \(([\w ]+), (\d+) % of "
                                       r"its value at 0.002\); .*? moves by at most ([\d.]+) s \(the table above\)")
    rows = _generated_rows(text, "scripts/timestep_convergence.py --write-docs")[1:]
    worst = max(((max(abs(b - a) for a, b in zip(p, p[1:], strict=False)), r[0], p) for r in rows
                 for p in [[float(x) for x in r[1].split(" / ")]]), key=lambda w: w[0])
    check(moved, worst[0], "largest move of the position error")
    vehicle, ic = where.split(" ", 1)
    assert worst[1].startswith(vehicle + " ") and worst[1].endswith(ic), worst[1]
    check(share, 100 * worst[0] / worst[2][0], "share of the 0.002 value [%]")
    settling = max(max(abs(b - a) for a, b in zip(s, s[1:], strict=False))
                   for r in rows for s in [[float(x) for x in r[3].split(" / ")]])
    check(settle, settling, "largest move of the settling time")


def test_physics_performance_what_is_left():
    """docs/physics_performance.md, "What is left against the goals": the ratios, the raw and closed-loop
    times per period and the budgets from the generated table of bench_physics.py (1000 periods), the
    controller and the sum of the instrumented stages outside the physics from its breakdown."""
    text = (ROOT / "docs" / "physics_performance.md").read_text()
    plain = re.sub(r"\s*<!--.*?-->", "", text)
    rows = {(r[0], r[1], r[2]): r for r in _generated_rows(text, "scripts/bench_physics.py --full --write-docs")}
    single, batch = rows["car", "homogeneous_tv", "loop"], rows["car", "homogeneous_tv", "batch"]
    per_period = {name: 1e6 * float(r[c]) / 1000 for name, r, c in
                  (("single closed", single, 4), ("single raw", single, 5), ("batch closed", batch, 4),
                   ("batch raw", batch, 5))}
    ratio1, raw1, allowed, closed1 = find(plain, r"Single run, ≤ 6: met\*\* \(([\d.]+)\)\. The raw physics of a car "
                                                 r"period is (\d+) µs, so the goal allows\s+(\d+) µs per period; the "
                                                 r"closed loop takes (\d+) µs")
    assert ratio1 == single[6] and float(ratio1) <= 6
    check(raw1, per_period["single raw"], "raw µs per period")
    assert int(allowed) == 6 * int(raw1)
    check(closed1, per_period["single closed"], "closed-loop µs per period")
    ratio64, spread, cpu64, raw64, budget, raw64b, more, besides, share = find(
        plain, r"Batch of 64, ≤ 1.10 wall: not met\*\* \(([\d.]+), single repeats ([\d.]+–[\d.]+); the CPU ratio, "
               r"([\d.]+), meets\s+its ≤ 1.15\)\. The goal allows 0.1 × (\d+) = (\d+) µs per period beyond the raw "
               r"replay's (\d+) µs, and\s+the closed loop takes (\d+) µs more\. Of that excess, the work besides the "
               r"physics \(the closed loop\s+timed with the physics step a no-op\) is (\d+) µs per period, ([\d.]+) "
               r"of the raw replay")
    assert (ratio64, spread, cpu64) == (batch[6], batch[7], batch[8])
    assert float(ratio64) > 1.10 and float(cpu64) <= 1.15
    check(raw64, per_period["batch raw"], "raw µs per period (batch)")
    assert raw64b == raw64 and int(budget) == round(0.1 * int(raw64))
    assert int(more) == int(round(per_period["batch closed"])) - int(raw64)
    assert share == batch[10]
    # the share is written to 3 decimals: the µs it gives are known to half a unit of its last digit
    assert abs(int(besides) - float(share) * per_period["batch raw"]) <= 0.0005 * per_period["batch raw"] + 0.5
    ctl, outside = find(plain, r"the law is (\d+) µs of the (\d+) µs of\s+instrumented stages outside the\s+physics")
    breakdown = _generated_rows(text, "scripts/bench_physics.py --full --write-docs (breakdown)")[1:]
    assert ctl == [r[2] for r in breakdown if r[0].startswith("controller")][0]
    assert int(outside) == sum(int(r[2]) for r in breakdown if not r[0].startswith("physics"))
    others = find(plain, r"share of their raw replays, ([\d.]+) \(unicycle `aicardi`, whose physics is the cheapest\), "
                         r"([\d.]+)\s+\(car_trailer `sstsmc`\) and ([\d.]+) \(firetruck `astolfi`\)")
    assert list(others) == [rows[v, law, "batch"][10] for v, law in
                      (("unicycle", "aicardi"), ("car_trailer", "sstsmc"), ("firetruck", "astolfi"))]
    assert all(float(x) > float(share) for x in others)
    (other,) = find(plain, r"The car_trailer's `sstsmc`\s+single run \(([\d.]+)\) is the closest to its goal")
    assert other == rows["car_trailer", "sstsmc", "loop"][6]
    assert float(other) == max(float(r[6]) for r in rows.values() if r[2] == "loop")


def test_physics_performance_machine_load():
    """docs/physics_performance.md, the machine: the CPU other processes used during the benchmark, as its
    generated section says."""
    text = (ROOT / "docs" / "physics_performance.md").read_text()
    (load,) = find(text, r"from `/proc/stat`: ([\d.]+) of the 2 CPUs\)")
    (generated,) = find(text, r"`python scripts/bench_physics.py --full` \(others used ([\d.]+) CPUs meanwhile\):")
    assert load == generated


def test_physics_performance_car_trailer_singular():
    """docs/physics_performance.md, the choice of the car_trailer case: astolfi from testbed IC 1 in MuJoCo
    stops singular at the written times at h = 0.002 / 0.001 / 0.0005, where cos(theta1) crosses 0 with the
    steering at its range limit (cos(phi) and the hitch's cosine still well away from 0)."""
    import numpy as np

    from nh_mujoco.controllers import make_controller
    from nh_mujoco.ideal.sim import SimOptions
    from nh_mujoco.kinematics import get_model
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    from nh_mujoco.servo import ServoLimits
    from nh_mujoco.thesis.catalogue import ICS
    times = find(doc("physics_performance.md"),
                 r"At ([\d.]+) / ([\d.]+) / ([\d.]+) s \(h = ([\d.]+) / ([\d.]+) / ([\d.]+)\), with the steering "
                 r"saturated at its range limit, the trailer's heading reaches cos θ1 = 0")
    (q0,) = [ic.physical() for ic in ICS if ic.label.startswith("testbed IC 1")]
    m = get_model("car_trailer")
    limit = ServoLimits().steer_range
    for written, h in zip(times[:3], times[3:], strict=True):
        r = simulate_physics(make_controller("astolfi", "car_trailer"), np.array([q0]),
                             options=SimOptions(t_final=5, dt=0.01),
                             physics=PhysicsOptions(timestep=float(h), threads=1))
        assert r.status[0] == "singular" and "'chained'" in r.stop_reason[0]
        j = int(r.stop_index[0])
        check(written, float(r.t[j]), f"stop at h = {h}")
        q = r.q[0, j]
        theta, phi, theta1 = (q[m.index(n)] for n in ("theta", "phi", "theta1"))
        assert np.cos(r.q[0, j - 1, m.index("theta1")]) > 0 >= np.cos(theta1)
        assert np.cos(phi) > 0.5 and np.cos(theta - theta1) > 0.3
        assert abs(abs(phi) - limit) < 0.01, (phi, limit)
