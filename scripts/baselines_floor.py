"""Why the car's homogeneous_tv stalls at 0.007-0.03 in MuJoCo while its ideal run decays (docs/baselines.md).

Runs homogeneous_tv on the car from the Figs 6.7 IC for 60 s (dt 0.01, timestep 0.002, package defaults)
in MuJoCo and on the ideal model, and prints, over 20-60 s: the speed servo's tracking (slope of the
measured dx/dt against the commanded v), the steering servo's (phi - phi_command), the heading rate
against the kinematic model (theta' - v tan(phi) / l), the lateral body velocity (contact creep), and
the terms of the homogeneous norm rho (|x1|, |x2|, |x3|^(1/2), |x4|^(1/3)) at 10-60 s in both runs.

    python scripts/baselines_floor.py
"""

from __future__ import annotations

import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.baselines_chained import homogeneous_norm
from nh_mujoco.ideal.sim import SimOptions, simulate
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.thesis.catalogue import ic_by_label


def measure() -> dict:
    """The runs and the quantities main() prints: {"mj", "ideal", "ctrl", "t", "w" (20-60 s), "x", "y", "th",
    "ph", "slope", "offset", "dph", "dth", "lat", "lon"} (docs/baselines.md's diagnosis;
    tests/test_docs_numbers.py checks the doc against them)."""
    q0 = ic_by_label("car", "Figs 6.7/6.16/6.17, chained").physical()
    opt = SimOptions(t_final=60.0, dt=0.01)
    ctrl = make_controller("homogeneous_tv", "car")
    mj = simulate_physics(ctrl, q0, options=opt, physics=PhysicsOptions(threads=1))
    ideal = simulate(make_controller("homogeneous_tv", "car"), q0, options=opt)
    m, t = ctrl.model, mj.t
    q, u = mj.q[0], mj.u[0]
    w = t >= 20.0
    x, y, th, ph = (m.get(q, n) for n in ("x", "y", "theta", "phi"))
    vx, vy = np.gradient(x, t), np.gradient(y, t)
    lat = -vx * np.sin(th) + vy * np.cos(th)
    lon = vx * np.cos(th) + vy * np.sin(th)
    slope, offset = np.polyfit(u[w, 0], vx[w], 1)
    dph = ph - mj.extra["phi_command"][0]
    dth = np.gradient(th, t) - u[:, 0] * np.tan(ph) / ctrl.model_params.l
    return {"mj": mj, "ideal": ideal, "ctrl": ctrl, "t": t, "w": w, "x": x, "y": y, "th": th, "ph": ph, "slope": slope,
            "offset": offset, "dph": dph, "dth": dth, "lat": lat, "lon": lon}


def main() -> None:
    r = measure()
    mj, ideal, ctrl, t, w = r["mj"], r["ideal"], r["ctrl"], r["t"], r["w"]
    x, y, th, ph, slope, offset = r["x"], r["y"], r["th"], r["ph"], r["slope"], r["offset"]
    dph, dth, lat, lon = r["dph"], r["dth"], r["lat"], r["lon"]
    m, q, dt = ctrl.model, mj.q[0], 0.01
    print(f"MuJoCo status {mj.status[0]}, final |q| {np.linalg.norm(m.state_error(q[-1])):.3g}; "
          f"ideal {ideal.status[0]}, {np.linalg.norm(m.state_error(ideal.q[0, -1])):.3g}")
    print("over 20-60 s:")
    print(f"  speed servo: dx/dt = {slope:.4f} v_cmd + {offset:.2g} m/s")
    print(f"  steering servo: phi - phi_command mean {dph[w].mean():.2g}, std {dph[w].std():.2g}, "
          f"max |.| {np.abs(dph[w]).max():.2g} rad")
    print(f"  theta' - v tan(phi)/l: rms {np.sqrt(np.mean(dth[w] ** 2)):.2g} rad/s "
          f"(theta' rms {np.sqrt(np.mean(np.gradient(th, t)[w] ** 2)):.2g})")
    print(f"  lateral body velocity (creep): rms {np.sqrt(np.mean(lat[w] ** 2)):.2g}, max {np.abs(lat[w]).max():.2g} "
          f"m/s; / longitudinal rms: {np.sqrt(np.mean(lat[w] ** 2)) / np.sqrt(np.mean(lon[w] ** 2)):.2g}")
    print(f"  x in [{x[w].min():.3g}, {x[w].max():.3g}], max |y| {np.abs(y[w]).max():.2g}, "
          f"max |theta| {np.abs(th[w]).max():.2g}, max |phi| {np.abs(ph[w]).max():.2g}")
    for name, qq in (("MuJoCo", q), ("ideal", ideal.q[0])):
        c = ctrl.chained(qq)
        rho = homogeneous_norm([c[:, 0], c[:, 1], c[:, 2], c[:, 3]], [1, 1, 2, 3])
        for ts in (10, 20, 30, 40, 50, 60):
            k = int(round(ts / dt))
            print(f"  {name:6s} t={ts:2d}: rho {rho[k]:.3g}  |x1| {abs(c[k, 0]):.3g}  |x2| {abs(c[k, 1]):.3g}  "
                  f"|x3|^1/2 {abs(c[k, 2]) ** 0.5:.3g}  |x4|^1/3 {abs(c[k, 3]) ** (1 / 3):.3g}")


if __name__ == "__main__":
    main()
