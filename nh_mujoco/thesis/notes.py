"""Why a thesis law and its claim part ways: the mechanisms found, by (plant, law[, IC label]).

Each entry of :data:`MECHANISMS` says *why*, briefly, and names the test that pins it;
docs/thesis_results.md and reports/thesis/README.md quote them next to the numbers.
:data:`PHYSICS_NOTES` says why a MuJoCo run differs from its ideal one (condensed from
docs/physics_results.md).  No number is typed: ICs, gains, limits and the control period are formatted
from where they are defined, and a measured number is left to the row it belongs to, or to the test
that pins it.
"""

from __future__ import annotations

from nh_mujoco.controllers.aismc import CarTrailerGains
from nh_mujoco.controllers.sstsmc import SSTSMC
from nh_mujoco.servo import ServoLimits
from nh_mujoco.thesis.catalogue import DT, ic_by_label

U54 = "Fig. 5.4, (theta, x, y)"
C56 = "Fig. 5.6, (psi, x, y, theta)"
T58 = "Fig. 5.8, (x, y, phi, theta, theta1)"


def printed_value(vehicle: str, label: str, name: str) -> float:
    """The value of state ``name`` in the IC ``label`` as the thesis prints it (its own state order)."""
    ic = ic_by_label(vehicle, label)
    return float(dict(zip(ic.order, ic.printed, strict=False))[name])


def physical_value(vehicle: str, label: str, index: int) -> float:
    """Entry ``index`` of the physical q0 of the IC ``label``."""
    return float(ic_by_label(vehicle, label).physical()[index])


def relay_amplitude(vehicle: str, limits: ServoLimits | None = None) -> float:
    """``k_return^2 / (2 a)``: amplitude of SSTSMC's step-4 relay behind the servo's acceleration limit ``a``."""
    lim = ServoLimits() if limits is None else limits
    return SSTSMC[vehicle].Gains().k_return ** 2 / (2.0 * lim.acceleration)


SSTSMC_NOTE = (
    "step 3 drives x1 at unit speed (the car drives far from the goal, the unicycle spins) until the chain "
    "is within switch_tol; step 4 sets the chain input to 0, freezing the chain residual, which "
    "v1 then integrates on the way back (car: y ~ x2 x1^2 / 2), and -k sign(x1) chatters x1 at "
    "k_return dt: practical, not asymptotic [tests/test_sstsmc.py]")
AISMC_NOTE = (
    "the substitution makes y' = y tan(theta): y never changes sign and {y = 0, s0 = 0} is a "
    "continuum of equilibria, so s -> 0 does not imply x -> 0 (the F terms also enter away from the "
    "input channel); the law is not even locally stabilising [tests/test_aismc.py]")


def ic_mechanisms() -> dict[tuple[str, ...], str]:
    """The notes specific to one thesis IC: the IC's values formatted from the catalogue."""
    return {
        ("unicycle", "aismc", U54): (
            f"reaching the goal from theta(0) = {printed_value('unicycle', U54, 'theta'):g} crosses cos(theta) = 0, "
            "where the substitution u2 = y / cos(theta) (5.24) is infinite [tests/test_aismc.py]"),
        ("car", "aismc", C56): (
            f"theta(0) = {printed_value('car', C56, 'theta'):g} and psi(0) = {printed_value('car', C56, 'phi'):g} "
            "lie outside the region of (5.41); s0 reaches 0 first, but theta then crosses pi/2, where "
            "u2 = y / cos(theta) is infinite [tests/test_aismc.py]"),
        ("car_trailer", "aismc", T58): (
            f"x4(0) = {physical_value('car_trailer', T58, 2):g} lies outside the region M of 5.4.3; no sliding "
            f"mode at t = 0 (|sum c_i F_i| > k = {CarTrailerGains().k:g}); the heading crosses cos = 0 in "
            "u1 = x2 / (cos x3 cos x4) [tests/test_aismc.py]"),
    }


def law_mechanisms() -> dict[tuple[str, ...], str]:
    """The notes of a (plant, law), whatever the IC."""
    return {
        ("example31", "smc"): (
            "sign(sigma) in a sampled loop: sigma chatters in a band ~(Gamma + D) dt, so the error stays of the "
            "order of the band (converges at a tenth of dt) [tests/test_ch3.py]"),
        ("example31", "ssta"): (
            "w' ~ |sigma|^(1/2) sign(sigma) vanishes with sigma, so w cannot follow -d(t): a residual remains "
            "(converges without the disturbance d) [tests/test_ch3.py]"),
        ("rigid_body", "adaptive_backstepping"): (
            "the inputs (4.8) contain neither v nor theta_hat, and x3' = J12 x1 x2 is unactuated: the real "
            "loop is the undamped chain x1'' = x3 with x3 - J12 x1^2/2 conserved; it grows without bound "
            "(in continuous time it blows up in finite time) [tests/test_ch4.py]"),
        ("endi", "adaptive_backstepping"): (
            "the inputs (4.35) contain neither v nor theta_hat: the real loop is x1'''' = x3 without "
            "feedback and diverges; the thesis's z-loop (4.63) converges, but its map back (4.68) violates "
            "the plant in the x3 row [tests/test_ch4.py]"),
        **{(v, "aismc"): AISMC_NOTE for v in ("unicycle", "car", "car_trailer")},
        **{(v, "sstsmc"): SSTSMC_NOTE for v in ("unicycle", "car", "firetruck", "car_trailer")},
        ("firetruck", "astolfi"): (
            "from Fig. 6.14's IC the chained trajectory leaves the chart: the hitch angle reaches 90 deg, "
            "where a4 = 0 and the input map (6.36) is singular (also at a tenth of dt) "
            "[tests/test_chained_baselines.py]"),
        ("car_trailer", "astolfi"): (
            "the pole-placement gains of the 4-chain are large; from testbed IC 2 one held steering command "
            f"overshoots 90 deg at dt = {DT:g} (converges at a tenth of dt) [tests/test_chained_baselines.py]"),
    }


MECHANISMS: dict[tuple[str, ...], str] = {**ic_mechanisms(), **law_mechanisms()}
"""Why a law and its claim part ways, by (plant, law[, IC label])."""


def physics_notes() -> dict[tuple[str, str], str]:
    """Why a MuJoCo run differs from its ideal one: the servo limits formatted from ``ServoLimits``; the
    measured numbers are in docs/physics_results.md (scripts/physics_table.py formats them from its rows)."""
    lim = ServoLimits()
    return {
        ("unicycle", "aismc"): "as in the ideal model: cos(theta) = 0 in u2 = y / cos(theta) (5.24)",
        ("car", "aismc"): "as in the ideal model: y' = y tan(theta), so s -> 0 does not give x -> 0",
        ("car_trailer", "aismc"): "as in the ideal model: the heading crosses cos = 0 in the speed substitution",
        ("unicycle", "sstsmc"): (
            f"step 3 asks more speed and acceleration than the servo's limits ({lim.speed:g} m/s, "
            f"{lim.acceleration:g} m/s^2) give: the chain never reaches switch_tol and the robot spirals out at "
            "the speed limit"),
        ("car", "sstsmc"): (
            f"step 4 relay v1 = -k sign(x1) behind the {lim.acceleration:g} m/s^2 acceleration limit: the "
            f"oscillator x1'' = -a sign(x1), amplitude k^2 / (2a) = {relay_amplitude('car', lim):g} m"),
        ("firetruck", "sstsmc"): (
            f"step 4 relay behind the {lim.acceleration:g} m/s^2 acceleration limit, as the car (amplitude "
            f"{relay_amplitude('firetruck', lim):g} m)"),
    }


PHYSICS_NOTES: dict[tuple[str, str], str] = physics_notes()
"""Why a MuJoCo figure run differs from its ideal one, by (vehicle, law)."""


def mechanism(vehicle: str, law: str, ic_label: str) -> str:
    """The note for one row: specific to the IC if there is one, else the law's general one."""
    return MECHANISMS.get((vehicle, law, ic_label)) or MECHANISMS.get((vehicle, law), "")
