"""Why a thesis law and its claim part ways: the mechanisms found, by (plant, law[, IC label]).

Each entry of :data:`MECHANISMS` says *why*, briefly, and names the test that pins it;
docs/thesis_results.md and reports/thesis/README.md quote them next to the numbers.
:data:`PHYSICS_NOTES` says why a MuJoCo run differs from its ideal one (condensed from
docs/physics_results.md).
"""

from __future__ import annotations

MECHANISMS: dict[tuple[str, ...], str] = {
    ("example31", "smc"): (
        "sign(sigma) in a sampled loop: sigma chatters in a band ~(Gamma + D) dt, so the error stays "
        "~1e-2 (converges at dt = 1e-3) [tests/test_ch3.py]"),
    ("example31", "ssta"): (
        "w' ~ |sigma|^(1/2) sign(sigma) vanishes with sigma, so w cannot follow -d(t): residual ~1e-2 "
        "(converges with d = 0) [tests/test_ch3.py]"),
    ("rigid_body", "adaptive_backstepping"): (
        "the inputs (4.8) contain neither v nor theta_hat, and x3' = J12 x1 x2 is unactuated: the real "
        "loop is the undamped chain x1'' = x3 with x3 - J12 x1^2/2 conserved; it grows without bound "
        "(continuous time: blow-up at 9.8 s) [tests/test_ch4.py]"),
    ("endi", "adaptive_backstepping"): (
        "the inputs (4.35) contain neither v nor theta_hat: the real loop is x1'''' = x3 without "
        "feedback and diverges; the thesis's z-loop (4.63) converges, but its map back (4.68) violates "
        "the plant in the x3 row [tests/test_ch4.py]"),
    ("unicycle", "aismc", "Fig. 5.4, (theta, x, y)"): (
        "reaching the goal from theta(0) = 2 crosses cos(theta) = 0, where the substitution "
        "u2 = y / cos(theta) (5.24) is infinite [tests/test_aismc.py]"),
    ("car", "aismc", "Fig. 5.6, (psi, x, y, theta)"): (
        "theta(0) = 3 and psi(0) = -2 lie outside the region of (5.41); s0 reaches 0 at 1.0 s but theta "
        "then crosses pi/2, where u2 = y / cos(theta) is infinite [tests/test_aismc.py]"),
    ("car_trailer", "aismc", "Fig. 5.8, (x, y, phi, theta, theta1)"): (
        "x4(0) = -2 lies outside the region M of 5.4.3; no sliding mode at t = 0 (|sum c_i F_i| = 13 > "
        "k = 5); the heading crosses cos = 0 in u1 = x2 / (cos x3 cos x4) [tests/test_aismc.py]"),
    **{(v, "aismc"): (
        "the substitution makes y' = y tan(theta): y never changes sign and {y = 0, s0 = 0} is a "
        "continuum of equilibria, so s -> 0 does not imply x -> 0 (the F terms also enter away from the "
        "input channel); the law is not even locally stabilising [tests/test_aismc.py]") for v in
       ("unicycle", "car", "car_trailer")},
    **{(v, "sstsmc"): (
        "step 3 drives x1 at unit speed (the car drives ~9 m away, the unicycle spins) until the chain "
        "is within switch_tol; step 4 sets the chain input to 0, freezing the chain residual, which "
        "v1 then integrates on the way back (car: y ~ x2 x1^2 / 2), and -k sign(x1) chatters x1 at "
        "k_return dt: practical, not asymptotic [tests/test_sstsmc.py]") for v in
       ("unicycle", "car", "firetruck", "car_trailer")},
    ("firetruck", "astolfi"): (
        "from Fig. 6.14's IC the chained trajectory leaves the chart: the hitch angle reaches 90 deg, "
        "where a4 = 0 and the input map (6.36) is singular (same at dt = 1e-3) "
        "[tests/test_chained_baselines.py]"),
    ("car_trailer", "astolfi"): (
        "the pole-placement gains of the 4-chain are large (up to ~1.7e3); from testbed IC 2 one held "
        "steering command overshoots 90 deg at dt = 0.01 (converges at dt = 1e-3) "
        "[tests/test_chained_baselines.py]"),
}


PHYSICS_NOTES: dict[tuple[str, str], str] = {
    # condensed from docs/physics_results.md (same runs: defaults, 30 s, dt = 0.01 s)
    ("unicycle", "aismc"): "as in the ideal model: cos(theta) = 0 in u2 = y / cos(theta) (5.24)",
    ("car", "aismc"): "as in the ideal model: y' = y tan(theta), so s -> 0 does not give x -> 0",
    ("car_trailer", "aismc"): "as in the ideal model: the heading crosses cos = 0 in the speed substitution",
    ("unicycle", "sstsmc"): (
        "step 3 asks |v| up to 2.7-8 m/s with |dv/dt| up to 7-11 m/s^2 (ideal run); behind the speed (2 m/s) and "
        "acceleration (2 m/s^2) limits the chain never reaches switch_tol and the robot spirals out at 2 m/s"),
    ("car", "sstsmc"): (
        "step 4 relay v1 = -k sign(x1) behind the 2 m/s^2 acceleration limit: the oscillator x1'' = -a sign(x1), "
        "amplitude k^2 / (2a) = 0.25 m"),
    ("firetruck", "sstsmc"): "step 4 relay behind the 2 m/s^2 acceleration limit, as the car (amplitude 0.25 m)",
}


def mechanism(vehicle: str, law: str, ic_label: str) -> str:
    """The note for one row: specific to the IC if there is one, else the law's general one."""
    return MECHANISMS.get((vehicle, law, ic_label)) or MECHANISMS.get((vehicle, law), "")
