"""The numbers of models/README.md and models/<vehicle>/README.md against the compiled MJCF models.

Each test reads its passage of the README (the one its ``<!-- checked by: ... -->`` marker precedes, see
docs/documentation.md), recomputes the numbers from the compiled model or a short physics run, and
compares them at the precision the README writes them. A README that disagrees fails here: the doc is
then what gets fixed.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from test_models import drive_ctrl, heading, ramp, run, turning_ctrl

from nh_mujoco.physics import LAYOUTS, VEHICLES, geometry, load_model, load_spec

REPO = Path(__file__).resolve().parents[1]
G = 9.81
_NUM = re.compile(r"(?<![\w.])[-−]?\d+(?:\.\d+)?(?:e[-−]?\d+)?(?![\w])")


def readme(vehicle: str | None = None) -> str:
    """``models/README.md`` (vehicle None) or ``models/<vehicle>/README.md``."""
    path = REPO / "models" / "README.md" if vehicle is None else REPO / "models" / vehicle / "README.md"
    return path.read_text()


def numbers(text: str) -> list[str]:
    """The numeric literals of ``text`` as written (inline code left out)."""
    return _NUM.findall(re.sub(r"`[^`]*`", " ", text))


def value(written: str) -> float:
    return float(written.replace("−", "-"))


def as_written(written: str, actual: float, *, slack: float = 0.0) -> bool:
    """``actual`` rounds to ``written`` (half a unit of its last digit, plus ``slack`` relative)."""
    decimals = len(written.split(".")[1]) if "." in written else 0
    return abs(actual - value(written)) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9) + slack * abs(actual)


def check(written: str, actual: float, what: str, *, slack: float = 0.0) -> None:
    assert as_written(written, actual, slack=slack), f"{what}: the README says {written}, measured {actual:.6g}"


def find(text: str, pattern: str) -> tuple[str, ...]:
    """The groups of the one match of ``pattern`` in ``text`` (whitespace in the pattern matches any run of
    whitespace, so a sentence may wrap)."""
    rx = re.compile(r"\s+".join(pattern.split(" ")), re.S)
    found = rx.findall(text)
    assert len(found) == 1, f"expected one match of {pattern!r} in the README, found {len(found)}"
    return found[0] if isinstance(found[0], tuple) else (found[0],)


def section(text: str, heading: str) -> str:
    """The part of ``text`` from the heading that starts with ``heading`` to the next heading of its level."""
    level = heading.split(" ")[0]
    part = text.split("\n" + heading, 1)[1]
    return part.split("\n" + level + " ", 1)[0]


def row(text: str, first: str) -> list[str]:
    """The cells of the first table row whose first cell starts with ``first``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0].startswith(first):
            return cells
    raise AssertionError(f"no table row {first!r} in the README")


def settled(vehicle: str, t: float = 1.0) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = load_model(vehicle)
    data = mujoco.MjData(model)
    run(model, data, lambda _: np.zeros(model.nu), t)
    return model, data


def wheel_loads(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    """Normal force [N] of every contact with the floor, by the other geom's name."""
    floor = model.geom("floor").id
    out, force = {}, np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if floor in c.geom:
            mujoco.mj_contactForce(model, data, i, force)
            out[model.geom(int(c.geom[1] if c.geom[0] == floor else c.geom[0])).name] = float(force[0])
    return out


def box(model: mujoco.MjModel, geom: str) -> tuple[np.ndarray, np.ndarray]:
    """(full extent, centre in the body frame) of a box geom."""
    return 2 * model.geom(geom).size.copy(), model.geom(geom).pos.copy()


# ----------------------------------------------------------------------------------------------------
# models/README.md


def test_models_readme_names_the_installed_mujoco():
    """The READMEs say which MuJoCo checked their numbers: the installed one."""
    installed = mujoco.__version__
    for vehicle in (None, *VEHICLES):
        (version,) = find(readme(vehicle), r"checked under the installed MuJoCo \((\d+\.\d+\.\d+)\)")
        assert version == installed, (vehicle, version, installed)


def test_models_table_dofs():
    text = readme()
    for vehicle in VEHICLES:
        cells = row(text, f"`{vehicle}/`")
        nq, nv = numbers(cells[3])
        model = load_model(vehicle)
        assert (int(nq), int(nv)) == (model.nq, model.nv), vehicle
        counts = [int(n) for n in numbers(cells[4])]
        drive = len(LAYOUTS[vehicle].drive)
        assert counts == [drive] + ([model.nu - drive] if model.nu > drive else []), vehicle


def test_payload_defaults_of_the_compiled_chassis():
    text = readme()
    car_mass, uni_mass = find(text, r"the mass \(([\d.]+) kg for the car family, ([\d.]+) kg for the unicycle's")
    car_com = find(text, r"centre of mass \(\(([\d.]+), ([\d.]+), ([\d.]+)\) m at l = 1;")
    uni_com = find(text, r"unicycle \(([\d.]+), ([\d.]+), ([-−\d.]+)\) m\)")
    for vehicle, mass, com in (("car", car_mass, car_com), ("unicycle", uni_mass, uni_com)):
        body = load_model(vehicle).body("chassis")
        check(mass, float(body.mass[0]), f"{vehicle} chassis mass")
        for w, a in zip(com, body.ipos, strict=True):
            check(w, float(a), f"{vehicle} chassis CoM")


def test_priority_combination():
    """A priority-0 sphere with friction 0.9 / solref 0.005 / condim 6 on a priority-1 floor with
    0.3 / 0.02 / 3: the contact takes all three from the floor."""
    text = readme()
    sphere = find(text, r"priority-0 sphere with friction ([\d.]+) / solref ([\d.]+) / condim (\d)")
    floor = find(text, r"priority-1 floor with ([\d.]+) / ([\d.]+) / (\d) gives")
    contact = find(text, r"gives contacts with ([\d.]+) / ([\d.]+) / (\d)\)")
    xml = f"""<mujoco><worldbody>
      <geom name="floor" type="plane" size="5 5 0.1" priority="1" friction="{floor[0]} 0.005 0.0001"
            solref="{floor[1]} 1" condim="{floor[2]}"/>
      <body pos="0 0 0.1"><freejoint/><geom type="sphere" size="0.1" mass="1" friction="{sphere[0]} 0.005 0.0001"
            solref="{sphere[1]} 1" condim="{sphere[2]}"/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 1
    c = data.contact[0]
    assert (value(contact[0]), value(contact[1]), int(contact[2])) == (c.friction[0], c.solref[0], c.dim)


@pytest.mark.parametrize("solref", [0.005, 0.02])
def test_sliding_sphere_hops(solref):
    """A 10 kg sphere r 0.15 m set sliding (not rolling) on the floor rises off it by about the README's
    figures (a contact that starts to slip moves apart along the normal; ±35 %: a small effect that
    depends on how the slip starts)."""
    text = readme()
    mass, radius = find(text, r"Measured for a ([\d.]+) kg sphere r ([\d.]+) m set sliding")
    stiff = find(text, r"rise of ([\d.]+) mm at ([\d.]+) m/s slip, ([\d.]+) mm at ([\d.]+) m/s, "
                       r"([\d.]+) mm at ([\d.]+) m/s")
    soft = find(text, r"\(solref 0.02: ([\d.]+), ([\d.]+), ([\d.]+) mm\)")
    rises = stiff[0::2] if solref == 0.005 else soft
    speeds = stiff[1::2]
    for rise, speed in zip(rises, speeds, strict=True):
        xml = f"""<mujoco><option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
          <worldbody><geom name="floor" type="plane" size="50 50 0.1" priority="1" friction="1 0.005 0.0001"
                solref="{solref} 1" condim="3"/>
          <body pos="0 0 {radius}"><freejoint/><geom type="sphere" size="{radius}" mass="{mass}"/></body>
          </worldbody></mujoco>"""
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        run(model, data, lambda _: np.zeros(0), 0.5)          # settle into the contact
        z0 = data.qpos[2]
        data.qvel[0] = value(speed)                            # sliding: no spin
        z = run(model, data, lambda _: np.zeros(0), 0.05, lambda d: d.qpos[2])
        measured = (z.max() - z0) * 1e3
        assert measured == pytest.approx(value(rise), rel=0.35), (solref, speed, measured, rise)


def test_penetration_under_load():
    """At rest on the floor every wheel is a few hundredths of a millimetre into it."""
    lo, hi = find(readme(), r"penetration under load ~([\d.]+)–([\d.]+) mm")
    for vehicle in VEHICLES:
        model, data = settled(vehicle)
        wheels = {model.geom(n).id for n in LAYOUTS[vehicle].wheels}
        depth = [-data.contact[i].dist * 1e3 for i in range(data.ncon) if set(data.contact[i].geom) & wheels]
        assert value(lo) <= min(depth) and max(depth) <= value(hi), (vehicle, depth)


# ----------------------------------------------------------------------------------------------------
# models/<vehicle>/README.md


def test_car_curvature_sweep():
    """Ackermann angles and the electronic differential: yaw rate / (v tan(phi) / l) at every phi and l the
    README names (test_models checks phi = 0.3 to 1 %)."""
    ratio, lo, hi, l1, l2 = find(readme("car"), r"Measured yaw rate / \(v tan φ / l\) = ([\d.]+) at φ = "
                                                r"([\d.]+)…([\d.]+), l = ([\d.]+) and ([\d.]+),")
    for l in (value(l1), value(l2)):
        for phi in np.linspace(value(lo), value(hi), 4):
            model = load_model("car", l=l)
            data = mujoco.MjData(model)
            v = 0.5
            wheels, steer = turning_ctrl(model, "car", v, phi)
            yaw = run(model, data, lambda t, w=wheels, s=steer: w * ramp(t) + s, 3.0, lambda d: heading(d, "chassis"))
            k = int(1.5 / model.opt.timestep)
            rate = (np.unwrap(yaw)[-1] - np.unwrap(yaw)[k - 1]) / ((len(yaw) - k) * model.opt.timestep)
            check(ratio, rate / (v * math.tan(phi) / l), f"yaw-rate ratio at phi {phi:.2f}, l {l}")


def test_car_equal_rear_wheel_speeds_scrub():
    """Equal rear-wheel speeds with the Ackermann front angles at phi = 0.3: a yaw-rate deficit, nearly all
    of it lost ground speed, the path radius hardly larger."""
    text = readme("car")
    phi, v = (value(x) for x in find(text, r"\(measured at φ = ([\d.]+), v = ([\d.]+) m/s\)"))
    (deficit,) = find(text, r"the yaw rate is ([\d.]+) % below v tan φ / l")
    (radius,) = find(text, r"the path radius grows by only ([\d.]+) %")
    (loss,) = find(text, r"the rest is a ([\d.]+) % loss of ground speed")
    model = load_model("car")
    data = mujoco.MjData(model)
    _, steer = turning_ctrl(model, "car", v, phi)
    wheels = drive_ctrl(model, "car", v / geometry(model)["wheel_radius"])
    rec = run(model, data, lambda t: wheels * ramp(t) + steer, 6.0,
              lambda d: (heading(d, "chassis"), *d.site("ref").xpos[:2]))
    yaw, x, y = rec.T
    dt, k = model.opt.timestep, int(2.0 / model.opt.timestep)
    rate = (np.unwrap(yaw)[-1] - np.unwrap(yaw)[k - 1]) / ((len(yaw) - k) * dt)
    speed = float(np.hypot(np.gradient(x, dt), np.gradient(y, dt))[k:].mean())
    check(deficit, 100 * (1 - rate / (v * math.tan(phi))), "yaw-rate deficit [%]")
    check(loss, 100 * (1 - speed / v), "ground-speed loss [%]")
    check(radius, 100 * ((speed / rate) * math.tan(phi) - 1), "path-radius growth [%]")


def test_car_geometry_table():
    text = readme("car")
    model = load_model("car")
    g = geometry(model)
    assert as_written(numbers(row(text, "track")[1])[0], g["track"]) and as_written(numbers(row(text, "track")[1])[0],
                                                                                     g["front_track"])
    cells = row(text, "chassis box")
    size, centre = box(model, "chassis")
    ext = numbers(cells[1])
    for w, a in zip(ext[:3], size, strict=True):
        check(w, a, "chassis box extent")
    for w, a in zip(ext[3:], centre, strict=True):
        check(w, a, "chassis box centre")
    overhang, clearance = numbers(cells[2])[:2]
    rear, front = centre[0] - size[0] / 2, centre[0] + size[0] / 2
    check(overhang, -rear, "rear overhang")
    check(overhang, front - g["l"], "front overhang")
    check(clearance, g["wheel_radius"] + centre[2] - size[2] / 2, "ground clearance")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_masses_and_inertias_tables(vehicle):
    """Every mass, inertia and centre of mass of the README's table against the compiled bodies."""
    text = section(readme(vehicle), "## Masses and inertias")
    model = load_model(vehicle)
    total = float(model.body_subtreemass[model.body("chassis").id])
    rows = {"unicycle": {"chassis": "chassis", "wheel": "wheel_left"},
            "car": {"chassis": "chassis", "wheel": "wheel_rl", "knuckle": "steer_fl"},
            "car_trailer": {"trailer box": "trailer", "trailer wheel": "trailer_wheel_l"},
            "firetruck": {"trailer box": "trailer", "tiller": "tiller", "trailer wheel": "trailer_wheel_l"}}[vehicle]
    for first, name in rows.items():
        cells = row(text, first)
        body = model.body(name)
        mass, *com = numbers(cells[1])
        check(mass, float(body.mass[0]), f"{name} mass")
        if first == "chassis":
            for w, a in zip(com, body.ipos, strict=True):
                check(w, float(a), f"{name} CoM")
        inertia = numbers(cells[2])
        if len(inertia) == 1:
            inertia *= 3
        for w, a in zip(sorted(inertia, key=value), sorted(body.inertia), strict=True):
            check(w, float(a), f"{name} inertia")
    check(numbers(row(text, "total")[1])[0], total, "total mass")
    if vehicle in ("car_trailer", "firetruck"):
        trailer = model.body("trailer").id
        first = "car" if vehicle == "car_trailer" else "tractor"
        check(numbers(row(text, first)[1])[0], total - float(model.body_subtreemass[trailer]), f"{first} mass")
        cells = row(text, "trailer box")
        body = model.body("trailer")
        if vehicle == "car_trailer":
            behind, ahead = numbers(cells[1])[1:3]
            check(behind, -body.ipos[0], "trailer CoM behind the hitch")
        else:
            ahead = numbers(cells[1])[1]
        check(ahead, body.ipos[0] - model.site("trailer_axle").pos[0], "trailer CoM ahead of the axle")


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_static_loads(vehicle):
    """The wheel (and caster) loads at rest, from the contact forces after 1 s of settling."""
    text = readme(vehicle)
    model, data = settled(vehicle)
    loads = wheel_loads(model, data)
    (line,) = find(text, r"Static loads at μ = 1 \(measured\): ([^\n]*\n?[^\n]*)")
    said = numbers(line)
    if vehicle == "unicycle":
        wheel, caster = said[:2]
        for name in LAYOUTS[vehicle].drive:
            check(wheel, loads[name], name)
        check(caster, loads["caster"], "caster")
    elif vehicle == "car":
        rear, front = said[:2]
        for name in ("wheel_rl", "wheel_rr"):
            check(rear, loads[name], name)
        for name in ("wheel_fl", "wheel_fr"):
            check(front, loads[name], name)
    else:
        car = said[0]
        for name in ("wheel_rl", "wheel_rr", "wheel_fl", "wheel_fr"):
            check(car, loads[name], name)
        trailer = said[3] if vehicle == "car_trailer" else said[1]
        if vehicle == "car_trailer":
            rear, nose = said[1:3]
            car_alone = wheel_loads(*settled("car"))
            check(rear, car_alone["wheel_rl"], "the car's rear wheel alone")
            trailer_mass = float(model.body("trailer").mass[0])
            ipos = model.body("trailer").ipos[0]
            axle = model.site("trailer_axle").pos[0]
            check(nose, trailer_mass * G * (ipos - axle) / -axle, "nose load of the box")
            (fraction,) = find(text, r"the nose-load fraction stays ([\d.]+) %")
            check(fraction, 100 * (ipos - axle) / -axle, "nose-load fraction")
            (fraction2, weight) = find(text, r"the hitch carries ([\d.]+) % of the box weight \(([\d.]+) N\)")
            check(fraction2, 100 * (ipos - axle) / -axle, "nose-load fraction")
            check(weight, trailer_mass * G * (ipos - axle) / -axle, "nose load")
        for name in ("trailer_wheel_l", "trailer_wheel_r"):
            check(trailer, loads[name], name)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_wheel_servo_time_constants(vehicle):
    """J_eff / kv, J_eff = wheel inertia + armature + (m/2) r² with m the vehicle's total mass; for the
    car and the unicycle also the torque the contact passes on, mu N r."""
    text = readme(vehicle)
    model, data = settled(vehicle)
    name = LAYOUTS[vehicle].drive[0]
    joint = model.joint(name)
    r = geometry(model)["wheel_radius"]
    j_eff = (model.body(int(joint.bodyid[0])).inertia[1] + model.dof_armature[joint.dofadr[0]]
             + model.body_subtreemass[model.body("chassis").id] / 2 * r ** 2)
    kv = model.actuator(name).gainprm[0]
    (tau,) = find(text, r"J_eff / kv (?:of the wheel servos )?= ([\d.]+) ms")
    check(tau, 1e3 * j_eff / kv, "J_eff / kv [ms]")
    if vehicle in ("car", "unicycle"):
        (jw,) = find(text, r"J_eff = wheel \+ armature \+ \(m/2\) r² = ([\d.]+) kg m²")
        check(jw, j_eff, "J_eff")
        (arm,) = find(text, r"kv·dt/2 = ([\d.]+)")
        check(arm, kv * model.opt.timestep / 2, "kv dt / 2")
        (mu_nr,) = find(text, r"μ N r = ([\d.]+) N m at μ = 1")
        check(mu_nr, wheel_loads(model, data)[name] * r, "mu N r")


def test_steering_servo_inertia():
    """The reflected inertia about the kingpin from the compiled dampratio damping b = 2 sqrt(kp I), and
    the natural frequency sqrt(kp / I)."""
    text = readme("car")
    inertia, kp, omega = find(text, r"reflected inertia about the kingpin ([\d.]+) kg m² \(from the compiled "
                                    r"dampratio\), so kp (\d+) gives a natural frequency of ~(\d+) rad/s")
    act = load_model("car").actuator("steer_fl")
    assert act.gainprm[0] == value(kp)
    i = (act.biasprm[2] / 2) ** 2 / act.gainprm[0]
    check(inertia, i, "reflected inertia")
    assert math.sqrt(value(kp) / i) == pytest.approx(value(omega), rel=0.05)


def test_car_steering_range():
    """The inner Ackermann angle at the largest bicycle angle fits in ctrlrange, which fits in the range."""
    joint, ctrl, inner, phi = find(readme("car"), r"joint ±([\d.]+) rad > ctrlrange ±([\d.]+) rad ≥ ([\d.]+) rad, the "
                                                  r"inner Ackermann angle at bicycle angle φ = ([\d.]+) rad")
    model = load_model("car")
    g = geometry(model)
    t = math.tan(value(phi))
    check(inner, math.atan(g["l"] * t / (g["l"] - g["front_track"] / 2 * t)), "inner Ackermann angle")
    assert model.jnt_range[model.joint("steer_fl").id][1] == value(joint)
    assert model.actuator("steer_fl").ctrlrange[1] == value(ctrl)


def _raw_steps(vehicle: str, seed: int, **params) -> dict[str, float]:
    """test_models.test_random_controls_stable's commands: seeded, full range, each held 0.25 s, 5 s. The
    largest wheel lift [m], single-contact normal force / weight, chassis tilt [deg] and rise [m]."""
    model = load_model(vehicle, **params)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange.T
    ctrls = rng.uniform(lo, hi, size=(20, model.nu))
    wheels = [model.geom(n).bodyid for n in LAYOUTS[vehicle].wheels]
    chassis = model.body("chassis").id
    weight = model.body_subtreemass[chassis] * G
    out = {"lift": 0.0, "force": 0.0, "tilt": 0.0, "rise": 0.0}
    z0 = []
    force = np.zeros(6)

    def record(d):
        if not z0:
            z0.append(d.xpos[chassis, 2])
        for i in range(d.ncon):
            mujoco.mj_contactForce(model, d, i, force)
            out["force"] = max(out["force"], force[0] / weight)
        out["lift"] = max(out["lift"], max(d.xpos[b, 2] for b in wheels) - 0.15)
        out["tilt"] = max(out["tilt"], math.degrees(math.acos(min(1.0, d.xmat[chassis, 8]))))
        out["rise"] = max(out["rise"], d.xpos[chassis, 2] - z0[0])
    run(model, data, lambda t: ctrls[min(int(t / 0.25), 19)], 5.0, record)
    return out


def test_raw_step_commands_hop():
    """Full-range raw step commands, 3 seeds: the car's wheels hop by up to ~7 mm and land with
    single-contact normal-force spikes up to ~11x the car's weight (models/README.md and models/car/README.md)."""
    for vehicle in (None, "car"):
        hop, spike, seeds = find(readme(vehicle), r"hop by up to (\d+) mm (?:and land )?with single-contact "
                                                  r"normal-force spikes up to (\d+)× the car's weight"
                                 + (r" \(measured, (\d)" if vehicle else "()"))
        results = [_raw_steps("car", seed) for seed in range(int(seeds) if seeds else 3)]
        check(hop, 1e3 * max(r["lift"] for r in results), "largest wheel lift [mm]")
        check(spike, max(r["force"] for r in results), "largest normal force / weight")


def test_unicycle_motor_torque():
    """Why ±5 N m: the pitch moment of both motors against the caster's hold-down moment, and the tilt and
    rise under the random-command test with the car's ±12 N m and with ±5 N m."""
    text = readme("unicycle")
    model, data = settled("unicycle")
    loads = wheel_loads(model, data)
    limit = model.actuator("wheel_left").forcerange[1]
    both, below, hold = find(text, r"pitch the chassis with ([\d.]+) N m, (\d+) % below the ([\d.]+) N m")
    lever = model.geom("caster").pos[0]
    check(both, 2 * limit, "both motors' torque")
    check(hold, loads["caster"] * lever, "caster hold-down moment")
    check(below, 100 * (1 - 2 * limit / (loads["caster"] * lever)), "margin [%]")
    strong, tilt12, rise12, tilt5, rise5 = find(
        text, r"with the car's ±(\d+) N m the chassis tilted up to ([\d.]+)° and rose (\d+) mm \(caster lift-off\); "
              r"with ±5 N m at most ([\d.]+)° and ([\d.]+) mm")
    for force, tilt, rise in ((value(strong), tilt12, rise12), (None, tilt5, rise5)):
        results = [_raw_steps("unicycle", seed, **({"wheel_force": force} if force else {})) for seed in range(3)]
        check(tilt, max(r["tilt"] for r in results), f"tilt at {force or limit} N m [deg]")
        check(rise, 1e3 * max(r["rise"] for r in results), f"rise at {force or limit} N m [mm]")


def test_unicycle_geometry_table():
    text = readme("unicycle")
    model = load_model("unicycle")
    g = geometry(model)
    check(numbers(row(text, "track")[1])[0], g["track"], "track")
    cells = row(text, "chassis box")
    size, centre = box(model, "chassis")
    ext = numbers(cells[1])
    for w, a in zip(ext, [*size, *centre], strict=True):
        check(w, a, "chassis box")
    face, clearance = numbers(cells[2])
    half_width = model.geom("wheel_left").size[1]
    check(face, g["track"] / 2 - half_width, "inner tyre face")
    check(clearance, g["wheel_radius"] + centre[2] - size[2] / 2, "ground clearance")
    radius, *pos = numbers(row(text, "caster")[1])
    caster = model.geom("caster")
    check(radius, caster.size[0], "caster radius")
    for w, a in zip(pos, caster.pos, strict=True):
        check(w, a, "caster position")
    assert g["wheel_radius"] + caster.pos[2] - caster.size[0] == pytest.approx(0.0, abs=1e-12)  # touches the ground


@pytest.mark.parametrize("vehicle", ["car_trailer", "firetruck"])
def test_trailer_geometry_table(vehicle):
    text = readme(vehicle)
    model = load_model(vehicle)
    g = geometry(model)
    cells = row(text, "box")
    size, centre = box(model, "trailer")
    x, y, z, front, back = numbers(cells[1])
    for w, a in zip((x, y, z), size, strict=True):
        check(w, a, "trailer box extent")
    check(front, -(centre[0] + size[0] / 2), "box front behind the hitch")
    check(back, -(centre[0] - size[0] / 2), "box back behind the hitch")
    if vehicle == "car_trailer":
        check(numbers(row(text, "trailer track")[1])[0], g["trailer_track"], "trailer track")
        overhang = numbers(cells[2])[0]
        chassis_size, chassis_centre = box(model, "chassis")
        check(overhang, -(chassis_centre[0] - chassis_size[0] / 2), "the car's rear overhang")
        assert chassis_centre[0] - chassis_size[0] / 2 > centre[0] + size[0] / 2   # box clear of the overhang


def test_trailer_hitch_equilibrium():
    """Steady left turn of the car_trailer (test_models.test_trailer_hitch_sign: 5 mrad): the settled hitch
    angle and the kinematic equilibrium -asin(d tan(phi) / l), each as the README writes it."""
    phi, v, settles, kin = find(readme("car_trailer"),
                                r"In a steady left turn \(φ = ([\d.]+), v = ([\d.]+) m/s\) the hitch angle settles at "
                                r"(−[\d.]+) rad against the kinematic equilibrium −asin\(d tan φ / l\) = (−[\d.]+) rad")
    model = load_model("car_trailer")
    data = mujoco.MjData(model)
    g = geometry(model)
    wheels, steer = turning_ctrl(model, "car_trailer", value(v), value(phi))
    run(model, data, lambda t: wheels * ramp(t) + steer, 8.0)
    check(settles, float(data.joint("hitch").qpos[0]), "settled hitch angle")
    check(kin, -math.asin(g["d"] * math.tan(value(phi)) / g["l"]), "kinematic equilibrium")


def test_firetruck_tiller_hitch():
    """test_models.test_firetruck_tiller_sign's run: the hitch angle after 2 s, and (6.34) driven by the
    measured speed and tiller angle."""
    phi1, t_end, measured, kin, pct = find(
        readme("firetruck"), r"tiller at φ1 = ([\d.]+) the hitch angle after (\d) s is (−[\d.]+) rad against (−[\d.]+) "
                             r"rad from \(6.34\) driven by the measured speed and tiller angle \(([\d.]+) %\)")
    model = load_model("firetruck")
    data = mujoco.MjData(model)
    g = geometry(model)
    v = 0.5
    ctrl = drive_ctrl(model, "firetruck", v / g["wheel_radius"])
    tiller = drive_ctrl(model, "firetruck", 0.0, {"tiller": value(phi1)})
    rec = run(model, data, lambda t: ctrl * ramp(t) + tiller, float(t_end),
              lambda d: (d.site("ref").xpos[0], d.joint("hitch").qpos[0], d.joint("tiller").qpos[0]))
    x, psi, angle = rec.T
    dt = model.opt.timestep
    speed = np.gradient(x, dt)
    psi_kin = np.zeros_like(psi)
    for k in range(1, len(psi)):
        psi_kin[k] = psi_kin[k - 1] - dt * speed[k] * math.sin(psi_kin[k - 1] + angle[k]) / (
            g["l1"] * math.cos(angle[k]))
    check(measured, psi[-1], "hitch angle")
    check(kin, psi_kin[-1], "hitch angle from (6.34)")
    check(pct, 100 * abs(psi[-1] / psi_kin[-1] - 1), "difference [%]")


def test_yaw_hinge_alone_load():
    """Without the pitch hinge the firetruck's trailer wheels carry what the contact compliance gives them,
    not what statics says (with the hinge: test_models.test_trailer_axle_load_is_determinate)."""
    alone, statics = find(readme("car_trailer"), r"on the firetruck the trailer wheels then carried ([\d.]+) N "
                                                 r"instead of the ([\d.]+) N that statics gives")
    spec = load_spec("firetruck")
    spec.delete(spec.joint("hitch_pitch"))
    for vehicle_model, said in ((spec.compile(), alone), (load_model("firetruck"), statics)):
        data = mujoco.MjData(vehicle_model)
        run(vehicle_model, data, lambda _, m=vehicle_model: np.zeros(m.nu), 1.0)
        loads = wheel_loads(vehicle_model, data)
        check(said, loads["trailer_wheel_l"] + loads["trailer_wheel_r"], "trailer axle load")


def test_tiller_servo():
    """The tiller's reflected inertia (from the compiled dampratio damping), its natural frequency, and the
    time it takes to swing the axle from one end of ctrlrange to the other (to 95 %)."""
    inertia, omega, swing = find(readme("firetruck"), r"reflected inertia ([\d.]+) kg m² about the hinge .*?so kp 800 "
                                                      r"gives ~(\d+) rad/s .*? the axle across its range in about "
                                                      r"([\d.]+) s")
    model = load_model("firetruck")
    act = model.actuator("tiller")
    i = (act.biasprm[2] / 2) ** 2 / act.gainprm[0]
    check(inertia, i, "reflected inertia")
    assert math.sqrt(act.gainprm[0] / i) == pytest.approx(value(omega), rel=0.05)
    data = mujoco.MjData(model)
    lo, hi = act.ctrlrange
    run(model, data, lambda _: drive_ctrl(model, "firetruck", 0.0, {"tiller": lo}), 1.5)
    q = run(model, data, lambda _: drive_ctrl(model, "firetruck", 0.0, {"tiller": hi}), 1.0,
            lambda d: d.joint("tiller").qpos[0])
    check(swing, float(np.argmax(q > lo + 0.95 * (hi - lo)) + 1) * model.opt.timestep, "swing time")


def test_tiller_wheel_exclude():
    """Without the trailer-wheel / trailer excludes, the random-command test's wheels strike the trailer
    box (test_models.test_random_controls_stable, seeds 0 and 1)."""
    (kn,) = find(readme("firetruck"),
                 r"struck the trailer box with a (\d+) kN contact force in the random-command test")
    spec = load_spec("firetruck")
    for e in list(spec.excludes):
        if {e.bodyname1, e.bodyname2} in ({"trailer_wheel_l", "trailer"}, {"trailer_wheel_r", "trailer"}):
            spec.delete(e)
    model = spec.compile()
    floor = model.geom("floor").id
    largest = 0.0
    force = np.zeros(6)
    for seed in (0, 1):
        data = mujoco.MjData(model)
        lo, hi = model.actuator_ctrlrange.T
        ctrls = np.random.default_rng(seed).uniform(lo, hi, size=(20, model.nu))

        def record(d):
            nonlocal largest
            for i in range(d.ncon):
                if floor not in d.contact[i].geom:
                    mujoco.mj_contactForce(model, d, i, force)
                    largest = max(largest, force[0])
        run(model, data, lambda t, c=ctrls: c[min(int(t / 0.25), 19)], 5.0, record)
    check(kn, largest / 1e3, "largest self-contact force [kN]")


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "firetruck"])
def test_actuator_tables(vehicle):
    """Every row of the actuator table against the compiled actuator and its joint: ctrlrange, gain (kv or
    kp; dampratio 1 as the compiled damping 2 sqrt(kp I)), force limit, armature."""
    text = section(readme(vehicle), "## Actuators")
    model = load_model(vehicle)
    r = geometry(model)["wheel_radius"]
    names = {"unicycle": ["wheel_left"], "car": ["wheel_rl", "steer_fl"],
             "firetruck": ["wheel_rl", "steer_fl", "tiller"]}[vehicle]
    for name in names:
        cells = row(text, f"`{name}`")
        act, joint = model.actuator(name), model.joint(name)
        ctrl = numbers(cells[-4])
        check(ctrl[0], act.ctrlrange[1], f"{name} ctrlrange")
        if len(ctrl) > 1:                                               # "±20 rad/s (±3 m/s)"
            check(ctrl[1], act.ctrlrange[1] * r, "top speed [m/s]")
        assert -act.ctrlrange[0] == act.ctrlrange[1]
        gain, force, armature = (numbers(c) for c in cells[-3:])      # columns: ... gain | force limit | armature
        check(gain[0], act.gainprm[0], f"{name} kv / kp")
        if len(gain) > 1:                                               # "kp 40 N m/rad, dampratio 1"
            i = (act.biasprm[2] / 2 / value(gain[1])) ** 2 / act.gainprm[0]   # damping 2 dampratio sqrt(kp I)
            assert 0 < i < 1, (name, i)
        force, armature = force[0], armature[0]
        check(force, act.forcerange[1], f"{name} force limit")
        check(armature, model.dof_armature[joint.dofadr[0]], f"{name} armature")
