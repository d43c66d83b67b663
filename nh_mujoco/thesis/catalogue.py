"""What the thesis's runs and figures are: initial conditions, laws, claims, gains, ERRATA, figure catalogue.

The truth table (``scripts/thesis_table.py``, docs/thesis_results.md) runs every law of :data:`LAWS` from
every initial condition of :data:`ICS` (:func:`cases`) and compares it with :data:`CLAIMS`.  ICs are kept
in the form the thesis prints them (its own state order, or chained coordinates) and converted here, once
(:meth:`ThesisIC.physical`).

``FIGURES`` maps every figure number of 3.2, 3.5-3.13, 4.1-4.12, 5.4-5.9 and 6.2-6.19 to what the
thesis plots there: the run (plant or vehicle, law, initial condition of :data:`ICS`, gains), the
quantities on its axes, the horizon, and the claim the thesis makes about it.  Figures that are not
closed-loop runs (the schematics 6.6 and 6.11) are catalogued too, as such.

What is run: the law as implemented in :mod:`nh_mujoco.controllers` (the thesis's equations with
docs/ERRATA.md applied; the items each law corrects are in :data:`ERRATA_APPLIED`), from the
thesis's initial condition, with the thesis's gains (the package defaults are the thesis's printed
values, :attr:`Figure.thesis_gains` lists the printed ones and tests/test_reproduce_thesis.py checks
them), in the ideal kinematic model (``backend="kinematic"``, dt = 0.01 s) and, for the four
vehicles, in MuJoCo (``backend="mujoco"``, physics and servo limits at their defaults).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Iterator

import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import get_chained

# --- initial conditions, laws and claims of the truth table ----------------------------------------

@dataclasses.dataclass(frozen=True)
class ThesisIC:
    """One printed initial condition.

    ``form``: "physical" (our state order), "thesis" (the chapter's own order, see
    ``order``), or "chained" (chained coordinates of ``nh_mujoco.kinematics.chained``).
    """

    vehicle: str
    label: str          # where it is printed, e.g. "Fig. 5.4"
    printed: tuple[float, ...]
    form: str
    order: tuple[str, ...] = ()   # for form == "thesis": our state name of each printed entry

    def physical(self, model_params: Any = None) -> np.ndarray:
        """The IC in our state order (``model_params``: the model's parameters for a chained IC; default
        the model's own)."""
        m = get_model(self.vehicle)
        if self.form == "physical":
            return np.asarray(self.printed, dtype=float)
        if self.form == "thesis":
            q = np.empty(m.n)
            for name, val in zip(self.order, self.printed, strict=False):
                q[m.index(name)] = val
            return q
        p = m.params() if model_params is None else model_params
        q_chained: np.ndarray = get_chained(self.vehicle).from_chained(np.asarray([self.printed], float), p)[0]
        return q_chained


ICS: tuple[ThesisIC, ...] = (
    ThesisIC("example31", "Figs 3.5-3.13", (1.0, 2.0), "physical"),
    # (x1, z1, z2) = (1, 2, 3) with theta_hat(0) = 0: x2 = z1 - x1, x3 = z2 - 2 z1  (3.22)
    ThesisIC("backstep310", "Fig. 3.2, (x1, z1, z2) = (1, 2, 3)", (1.0, 1.0, -1.0), "physical"),
    # (x1, z1, z2) = (0.2, 0.5, 0.8) with theta_hat(0) = 0 is x = (0.2, 0.3, -0.2) (4.27): Figs 4.1 and 4.2
    ThesisIC("rigid_body", "Figs 4.1/4.2", (0.2, 0.3, -0.2), "physical"),
    ThesisIC("endi", "Fig. 4.3", (-1, -2, -3, 2, 1), "physical"),
    ThesisIC("endi", "Figs 4.4/4.7", (-1, -2, 3, 2, -1), "physical"),
    ThesisIC("endi", "Fig. 4.5", (.5, .25, .35, .85, .75), "physical"),
    ThesisIC("endi", "Fig. 4.6", (-.5, -.25, .35, .85, -.75), "physical"),
    ThesisIC("endi", "Fig. 4.11", (.5, .2, .3, .9, .8), "physical"),
    ThesisIC("endi", "Fig. 4.12", (0.9, 0.7, 0.4, 0.8, 0.6), "physical"),
    ThesisIC("unicycle", "Fig. 5.4, (theta, x, y)", (2.0, -1.0, 1.0), "thesis", ("theta", "x", "y")),
    ThesisIC("unicycle", "Fig. 6.2, chained", (1.0, 2.0, -4.0), "chained"),
    ThesisIC("unicycle", "Fig. 6.4, chained", (2.0, -4.0, 3.0), "chained"),
    ThesisIC("car", "Fig. 5.6, (psi, x, y, theta)", (-2.0, 1.0, -1.0, 3.0), "thesis", ("phi", "x", "y", "theta")),
    ThesisIC("car", "Figs 6.7/6.16/6.17, chained", (0.3, 0.4, 0.2, 0.5), "chained"),
    ThesisIC("car", "Fig. 6.9, chained", (1.0, -2.0, 3.0, -4.0), "chained"),
    ThesisIC("car_trailer", "Fig. 5.8, (x, y, phi, theta, theta1)", (2.0, -1.0, 1.0, -2.0, 2.0), "thesis",
             ("x", "y", "phi", "theta", "theta1")),
    # The thesis's only car_trailer IC lies outside the chained-form domain (|theta| < pi/2), so the
    # chained-form laws are also run from two testbed ICs (not in the thesis).
    ThesisIC("car_trailer", "testbed IC 1 (not in thesis)", (0.5, 0.3, 0.2, 0.0, 0.1), "physical"),
    ThesisIC("car_trailer", "testbed IC 2 (not in thesis)", (-1.0, 0.5, -0.3, 0.1, -0.2), "physical"),
    ThesisIC("firetruck", "Fig. 6.12, chained", (0.8, 0.5, 0.7, 0.3, 0.6, 0.4), "chained"),
    ThesisIC("firetruck", "Fig. 6.14, chained", (1.0, -5.0, 2.0, -3.0, 3.0, 2.0), "chained"),
)

# Which laws run on which plant: the thesis's own, then the literature baselines.
LAWS: dict[str, tuple[str, ...]] = {
    "example31": ("smc", "sta", "ssta"),
    "backstep310": ("backstepping",),
    "rigid_body": ("adaptive_backstepping",),
    "endi": ("adaptive_backstepping",),
    "unicycle": ("aismc", "sstsmc", "aicardi", "astolfi"),
    "car": ("aismc", "sstsmc", "astolfi", "homogeneous_tv"),
    "car_trailer": ("aismc", "sstsmc", "astolfi"),
    "firetruck": ("sstsmc", "astolfi"),
}

BASELINES = ("aicardi", "astolfi", "homogeneous_tv")

# What the thesis claims for its own law from its own IC: (law, IC label) -> claim.
CLAIMS: dict[tuple[str, str], str] = {
    ("smc", "Figs 3.5-3.13"): "converges, with chattering",
    ("sta", "Figs 3.5-3.13"): "converges, smooth control",
    ("ssta", "Figs 3.5-3.13"): "converges, smoother control",
    ("backstepping", "Fig. 3.2, (x1, z1, z2) = (1, 2, 3)"): "converges (Fig. 3.2)",
    ("adaptive_backstepping", "Figs 4.1/4.2"): "x -> 0",
    **{("adaptive_backstepping", lab): "converges" for lab in
       ("Fig. 4.3", "Figs 4.4/4.7", "Fig. 4.5", "Fig. 4.6", "Fig. 4.11", "Fig. 4.12")},
    ("aismc", "Fig. 5.4, (theta, x, y)"): "converges, settling 4 s",
    ("aismc", "Fig. 5.6, (psi, x, y, theta)"): "converges, settling 6 s",
    ("aismc", "Fig. 5.8, (x, y, phi, theta, theta1)"): "converges, settling 10 s",
    ("sstsmc", "Fig. 6.2, chained"): "converges to zero",
    ("sstsmc", "Fig. 6.4, chained"): "converges to zero",
    ("sstsmc", "Figs 6.7/6.16/6.17, chained"): "converges, settling 8 s (6.4.4)",
    ("sstsmc", "Fig. 6.9, chained"): "converges to zero",
    ("sstsmc", "Fig. 6.12, chained"): "converges to zero",
    ("sstsmc", "Fig. 6.14, chained"): "converges to zero",
}


def cases() -> Iterator[tuple[str, ThesisIC]]:
    """(law, ThesisIC) pairs of the truth table, in table order."""
    for vehicle, laws in LAWS.items():
        for law in laws:
            for ic in ICS:
                if ic.vehicle == vehicle:
                    yield law, ic


HORIZON: dict[str, float] = {"example31": 10.0, "backstep310": 20.0, "rigid_body": 30.0, "endi": 30.0}
"""Horizon of the plant runs [s]; vehicles use the table's default (30 s, :data:`VEHICLE_HORIZON`)."""


# --- horizons and backends of the figure runs ------------------------------------------------------

DT = 0.01
"""Control period of every run [s] (as docs/thesis_results.md)."""
VEHICLE_HORIZON = 30.0
"""Horizon of the vehicle runs [s] (as docs/thesis_results.md); the plants use :data:`HORIZON`."""
VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")
"""Vehicles with a MuJoCo model: their figures overlay the MuJoCo run."""

# --- ERRATA the implementations apply (docs/ERRATA.md item numbers) -----------------------------------

_AISMC_COMMON = (("5.1", "adaptive law in w_hat: w_hat' = c s phi - k_i w_hat (leakage reading)"),
                 ("5.2", "sign in (5.16)"), ("5.7", "w_hat' = -w_tilde' (not -w_tilde)"))
_SSTSMC_COMMON = (("6.5", "chain x(n-1)' = x(n-2) (6.3)"),
                  ("6.6", "switch_tol = 1e-3 and k_return = 1 (not given)"),
                  ("6.12", "rho = 4 (not given)"))

ERRATA_APPLIED: dict[tuple[str, str], tuple[tuple[str, str], ...]] = {
    ("example31", "smc"): (("3.3", "Gamma = D + gamma/sqrt(2) = 1.707 (Gamma not given)"),),
    ("example31", "sta"): (("3.4", "u as printed, without the equivalent control"),),
    ("example31", "ssta"): (("3.4", "u as printed, without the equivalent control"),),
    ("backstep310", "backstepping"): (
        ("3.1", "implementable theta_hat' = z1 + 2 z2; (3.22c) with -z2"),
        ("3.2", "target x = (0, 0, -theta), theta = 1")),
    ("rigid_body", "adaptive_backstepping"): (
        ("M4", "J31 in (4.7b)"), ("4.3", "+2 theta_tilde phi in (4.17)"), ("4.4", "-J12 x1 x2 in (4.19)"),
        ("4.6", "adaptive law without the unknown theta_tilde"), ("4.10", "J = (1, 2, 3), theta = 0")),
    ("endi", "adaptive_backstepping"): (
        ("4.6", "adaptive law (4.60)/(4.71) without the unknown theta_tilde"), ("4.7", "theta_tilde^2 / 2 in V4"),
        ("4.10", "theta = 0, phi(x1) = x1")),
    ("unicycle", "aismc"): (_AISMC_COMMON[0], _AISMC_COMMON[1], ("5.3", "x3 + 2 x1 in (5.32)/(5.33)"),
                            _AISMC_COMMON[2]),
    ("car", "aismc"): (("M1", "car model as (5.37)/(6.29)"), _AISMC_COMMON[0], _AISMC_COMMON[1],
                       ("5.4", "x1/x2 order of (5.41), 3 x1"), _AISMC_COMMON[2]),
    ("car_trailer", "aismc"): (("M2", "(x1, x2) rear axle, u1 front-wheel speed"), _AISMC_COMMON[0],
                               _AISMC_COMMON[1], ("5.5", "F2, F4, F5 of (5.60) defined"),
                               ("5.6", "third basis phi5 = sin 4 pi t"), _AISMC_COMMON[2]),
    ("unicycle", "sstsmc"): (("6.1", "v2 = u2 - x3 u1 in (6.24)"),) + _SSTSMC_COMMON,
    ("car", "sstsmc"): (("M1", "car model as (6.29)"), ("6.2", "v1 = cos(theta) v, x4 = y in (6.31)")) + _SSTSMC_COMMON,
    ("firetruck", "sstsmc"): (("6.7", "two surfaces: s_a on (x2, x3, x4) by v2, s_b on (x5, x6) by v3"),
                              ("6.11", "the six printed values as chained coordinates")) + _SSTSMC_COMMON,
}


# --- the catalogue ---------------------------------------------------------------------------------

QUANTITIES = ("states", "chained", "sigma", "u", "aismc_v", "chained_inputs", "z_backstep", "z_rigid")
"""What a figure can plot against time (all on one axes, as the thesis does):
``states`` the physical states (in the thesis's order for AISMC), ``chained`` chained coordinates,
``sigma`` the sliding variable of Example 3.1, ``u`` the plant input (control effort), ``aismc_v``
AISMC's chain input v, ``chained_inputs`` v1..vm, ``z_backstep`` / ``z_rigid`` the backstepping
coordinates with the parameter error."""
INPUT_QUANTITIES = {"u", "aismc_v", "chained_inputs"}
JUDGED = ("run", "effort", "sigma", "none")
"""How a claim is judged: ``run`` by the run's verdict (|q - q*|, as docs/thesis_results.md), ``effort``
by the same verdict applied to the plotted control effort |v(t)| (claimed to converge to zero),
``sigma`` to |sigma(t)|, ``none``: a qualitative claim or none (not applicable; a measured number is
given instead)."""


@dataclasses.dataclass(frozen=True)
class Figure:
    """One thesis figure.

    ``number``: "5.4"; ``caption``: the thesis caption, short; ``closed_loop``: False for schematics
    (``what`` says what they are).  For closed-loop figures: ``vehicle`` (plant or vehicle), ``law``
    (registry name), ``ic`` (label in :data:`ICS`), ``gains`` (overrides of the
    package defaults; empty when the thesis's values are the defaults), ``thesis_gains`` (the values
    the thesis prints for this figure, checked against the run's gains), ``quantities`` (see
    :data:`QUANTITIES`), ``horizon`` [s], ``claim`` (what the thesis claims, with its section),
    ``judged`` (see :data:`JUDGED`), ``claimed_settling`` [s] (None if no settling time is claimed),
    ``note`` (figure-specific remark), ``see_errata`` (ERRATA items about the figure itself that are
    findings rather than corrections of the law).
    """

    number: str
    caption: str
    closed_loop: bool = True
    what: str = ""
    vehicle: str = ""
    law: str = ""
    ic: str = ""
    gains: tuple[tuple[str, Any], ...] = ()
    thesis_gains: tuple[tuple[str, Any], ...] = ()
    quantities: tuple[str, ...] = ()
    horizon: float = VEHICLE_HORIZON
    claim: str = ""
    judged: str = "run"
    claimed_settling: float | None = None
    note: str = ""
    see_errata: tuple[str, ...] = ()

    @property
    def png(self) -> str:
        """File name of the figure, e.g. ``fig_5_4.png`` ("" for a figure that is not a closed-loop run)."""
        return f"fig_{self.number.replace('.', '_')}.png" if self.closed_loop else ""

    @property
    def thesis_ic(self) -> ThesisIC:
        return ic_by_label(self.vehicle, self.ic)

    @property
    def has_physics(self) -> bool:
        return self.closed_loop and self.vehicle in VEHICLES

    def case_key(self, t_final: float | None = None) -> tuple[Any, ...]:
        """Figures with equal keys show the same run."""
        horizon = self.horizon if t_final is None else t_final
        return (self.vehicle, self.law, self.ic, tuple(sorted(self.gains)), horizon)


def ic_by_label(vehicle: str, label: str) -> ThesisIC:
    """The IC of :data:`ICS` printed for ``vehicle`` at ``label``."""
    for ic in ICS:
        if ic.vehicle == vehicle and ic.label == label:
            return ic
    raise errors.UnknownNameError(f"no initial condition {label!r} for {vehicle} in thesis.catalogue.ICS")


Gains = tuple[tuple[str, Any], ...]
"""Gains as the catalogue holds them: (name, value) pairs."""


def _ch3(law: str, first: int, name: str, gains: Gains, claims: tuple[str, str, str]) -> list[Figure]:
    ic = "Figs 3.5-3.13"
    h = HORIZON["example31"]
    run_claim = CLAIMS[(law, ic)]
    return [
        Figure(f"3.{first}", f"{name}: closed loop response of system states, (x1, x2) = (1, 2)", vehicle="example31",
               law=law, ic=ic, thesis_gains=gains, quantities=("states",), horizon=h,
               claim=f"{run_claim} ({claims[0]})", judged="run"),
        Figure(f"3.{first + 1}", f"{name}: the sliding surface", vehicle="example31", law=law, ic=ic,
               thesis_gains=gains, quantities=("sigma",), horizon=h, claim=claims[1], judged="sigma"),
        Figure(f"3.{first + 2}", f"{name}: the control effort", vehicle="example31", law=law, ic=ic,
               thesis_gains=gains, quantities=("u",), horizon=h, claim=claims[2], judged="none"),
    ]


def _endi(number: str, ic: str, printed: str, *, k: str = "", judged: str = "run") -> Figure:
    cap = f"ENDI closed loop response{f' with gain k = {k}' if k else ''}, x = {printed}"
    note = ""
    claim = "states stabilised to the origin (§4.5.3)"
    if k:
        note = (f"the gain k = {k} appears in none of the chapter's equations (ERRATA 4.9): it cannot be applied; "
                f"the run shown is the law without it")
        claim = f"the effect of k = {k} on the transient response; converges (§4.5.3)"
    if number == "4.7":
        claim = "converges; reference run of the gain-k study (§4.5.3)"
    if number == "4.12":
        claim = "converges, faster and less oscillatory than the controllers of [115] (Figs 4.13/4.14, §4.5.3)"
    return Figure(number, cap, vehicle="endi", law="adaptive_backstepping", ic=ic, quantities=("states",),
                  horizon=HORIZON["endi"], claim=claim, judged=judged, note=note,
                  see_errata=("4.1", "4.2") + (("4.9",) if k else ()))


_SMC_G = (("gamma", 1.0), ("c", 1.0), ("beta", 1.0))
_STA_G = (("lambda1", 5.0), ("lambda2", 8.0), ("c", 1.0), ("beta", 1.0))
_SSTA_G = (("lambda1", 10.0), ("lambda2", 15.0), ("rho", 4.0), ("c", 1.0), ("beta", 1.0))
_UNI_AISMC_G = (("k", 5.0), ("k1", 2.0))
_CAR_AISMC_G = (("k", 5.0), ("k1", 3.0), ("k2", 3.0))
_CT_AISMC_G = (("k", 5.0), ("k1", 1.0), ("k2", 4.0), ("k3", 6.0))
_UNI_SST_G = (("k1", 1.0), ("k2", 5.0))
_CAR_SST_G = (("k1", 4.0), ("k2", 10.0))

_CH6_CLAIM = "the closed loop converges to zero almost surely ({})"
_NO_INPUT_CLAIM = "no claim on the inputs ({}); the statement of the section is about the states (Fig. {})"


def _ch6_pair(first: int, vehicle: str, ic: str, cap: str, gains: Gains, section: str) -> list[Figure]:
    return [
        Figure(f"6.{first}", f"{cap}", vehicle=vehicle, law="sstsmc", ic=ic, thesis_gains=gains,
               quantities=("chained",), claim=_CH6_CLAIM.format(section), judged="run",
               see_errata=("6.8", "6.9")),
        Figure(f"6.{first + 1}", "Control input: v1, v2", vehicle=vehicle, law="sstsmc", ic=ic, thesis_gains=gains,
               quantities=("chained_inputs",), claim=_NO_INPUT_CLAIM.format(section, f"6.{first}"), judged="none",
               note=("the firetruck has a third chained input v3 (second chain, ERRATA 6.7): plotted too; §6.4.3.3 "
                     "refers to Figs 6.8/6.10 (the car's) for its inputs" if vehicle == "firetruck" else "")),
    ]


FIGURES: tuple[Figure, ...] = (
    Figure("3.2", "Closed loop response of system (3.22): (x1, z1, z2) = (1, 2, 3)", vehicle="backstep310",
           law="backstepping", ic="Fig. 3.2, (x1, z1, z2) = (1, 2, 3)", quantities=("z_backstep",),
           horizon=HORIZON["backstep310"], claim="the closed loop (3.22) converges: V2' = -x1^2 - z1^2 - z2^2 - "
           "theta_tilde^2 (3.21), Fig. 3.2", judged="run"),
    *_ch3("smc", 5, "SMC", _SMC_G, (
        "§3.5 A: 'suffers from the practical issue of chattering'",
        "SMC drives sigma to zero, sigma' oscillating between +0.707 and -0.707 (after Fig. 3.11)",
        "the control effort chatters (§3.5 A)")),
    *_ch3("sta", 8, "STA", _STA_G, (
        "§3.5 B: all the properties of SMC",
        "STA drives sigma and sigma' to zero (after Fig. 3.11)",
        "the control is smooth, high-frequency chattering minimised (§3.5 B)")),
    *_ch3("ssta", 11, "SSTA", _SSTA_G, (
        "§3.5 C: further smoothed",
        "SSTA drives sigma and sigma' to zero (after Fig. 3.11)",
        "the control effort is smoother than the STA's (Example summary 2)")),
    Figure("4.1", "Rigid body closed loop response, [x1, z1, z2] = [0.2, 0.5, 0.8]", vehicle="rigid_body",
           law="adaptive_backstepping", ic="Figs 4.1/4.2", quantities=("z_rigid",), horizon=HORIZON["rigid_body"],
           claim="x1, z1, z2 -> 0 and theta_tilde -> 0 ((4.24), §4.4.3: 'objective achieved')", judged="run",
           note="the printed IC is in z-coordinates; (4.27) with theta_hat(0) = 0 gives x = (0.2, 0.3, -0.2), "
                "the IC of Fig. 4.2 (ERRATA 4.8): one run, z in this figure, x in Fig. 4.2",
           see_errata=("4.1", "4.2", "4.8")),
    Figure("4.2", "Rigid body closed loop response, [x1, x2, x3] = [0.2, 0.3, -0.2]", vehicle="rigid_body",
           law="adaptive_backstepping", ic="Figs 4.1/4.2", quantities=("states",), horizon=HORIZON["rigid_body"],
           claim="x -> 0 (§4.4.3, (4.28))", judged="run", see_errata=("4.1", "4.2", "4.8")),
    _endi("4.3", "Fig. 4.3", "[-1, -2, -3, 2, 1]"),
    _endi("4.4", "Figs 4.4/4.7", "[-1, -2, 3, 2, -1]"),
    _endi("4.5", "Fig. 4.5", "[.5, .25, .35, .85, .75]"),
    _endi("4.6", "Fig. 4.6", "[-.5, -.25, .35, .85, -.75]"),
    _endi("4.7", "Figs 4.4/4.7", "[-1, -2, 3, 2, -1]"),
    _endi("4.8", "Figs 4.4/4.7", "[-1, -2, 3, 2, -1]", k="-1", judged="none"),
    _endi("4.9", "Figs 4.4/4.7", "[-1, -2, 3, 2, -1]", k="2", judged="none"),
    _endi("4.10", "Figs 4.4/4.7", "[-1, -2, 3, 2, -1]", k="-2", judged="none"),
    # judged as docs/thesis_results.md judges its IC (the law's input does not depend on its internal
    # states, ERRATA 4.1, so no gain of the adaptive part can change the run)
    _endi("4.11", "Fig. 4.11", "[.5, .2, .3, .9, .8]", k="-theta_hat", judged="run"),
    _endi("4.12", "Fig. 4.12", "[0.9, 0.7, 0.4, 0.8, 0.6]"),
    Figure("5.4", "Closed loop response of the unicycle model, (x1, x2, x3) = (2, -1, 1)", vehicle="unicycle",
           law="aismc", ic="Fig. 5.4, (theta, x, y)", thesis_gains=_UNI_AISMC_G, quantities=("states",),
           claim="the states converge to zero, settling time 4 s (§5.5)", claimed_settling=4.0,
           see_errata=("5.9", "5.10", "5.11")),
    Figure("5.5", "Control input v (unicycle)", vehicle="unicycle", law="aismc", ic="Fig. 5.4, (theta, x, y)",
           thesis_gains=_UNI_AISMC_G, quantities=("aismc_v",),
           claim="the control effort converges to zero, settling time 0.8 s (§5.5)", judged="effort",
           claimed_settling=0.8, see_errata=("5.9",)),
    Figure("5.6", "Closed loop response of the front wheel car model, (x1, ..., x4) = (-2, 1, -1, 3)",
           vehicle="car", law="aismc", ic="Fig. 5.6, (psi, x, y, theta)", thesis_gains=_CAR_AISMC_G,
           quantities=("states",), claim="the states converge to zero, settling time 6 s (§5.5)",
           claimed_settling=6.0, see_errata=("5.9", "5.10", "5.11")),
    Figure("5.7", "Control input v (front wheel car)", vehicle="car", law="aismc", ic="Fig. 5.6, (psi, x, y, theta)",
           thesis_gains=_CAR_AISMC_G, quantities=("aismc_v",),
           claim="the control effort converges to zero, settling time 1 s (§5.5)", judged="effort",
           claimed_settling=1.0, see_errata=("5.9",)),
    Figure("5.8", "Closed loop response of the car with trailer model, (x1, ..., x5) = (2, -1, 1, -2, 2)",
           vehicle="car_trailer", law="aismc", ic="Fig. 5.8, (x, y, phi, theta, theta1)", thesis_gains=_CT_AISMC_G,
           quantities=("states",), claim="the states converge to zero, settling time 10 s (§5.5)",
           claimed_settling=10.0, see_errata=("5.9", "5.10", "5.11")),
    Figure("5.9", "Control input v (car with trailer)", vehicle="car_trailer", law="aismc",
           ic="Fig. 5.8, (x, y, phi, theta, theta1)", thesis_gains=_CT_AISMC_G, quantities=("aismc_v",),
           claim="the control effort converges to zero, settling time 0.4 s (§5.5)", judged="effort",
           claimed_settling=0.4, see_errata=("5.9",)),
    *_ch6_pair(2, "unicycle", "Fig. 6.2, chained",
               "Closed loop response of the two wheel car model, (x1, x2, x3) = (1, 2, -4)", _UNI_SST_G, "§6.4.1.3"),
    *_ch6_pair(4, "unicycle", "Fig. 6.4, chained",
               "Closed loop response of the two wheel car model, (x1, x2, x3) = (2, -4, 3)", _UNI_SST_G, "§6.4.1.3"),
    Figure("6.6", "The schematics of front wheel car model", closed_loop=False,
           what="schematic of the front-wheel car (geometry: rear-axle centre, steering angle, heading, wheelbase)"),
    *_ch6_pair(7, "car", "Figs 6.7/6.16/6.17, chained",
               "Closed loop response of the front wheel car model, (x1, x2, x3, x4) = (0.3, 0.4, 0.2, 0.5)",
               _CAR_SST_G, "§6.4.2.3"),
    *_ch6_pair(9, "car", "Fig. 6.9, chained",
               "Closed loop response of the front wheel car model, (x1, x2, x3, x4) = (1, -2, 3, -4)",
               _CAR_SST_G, "§6.4.2.3"),
    Figure("6.11", "The schematics of firetruck model", closed_loop=False,
           what="schematic of the firetruck (cab, tiller-steered trailer: angles and lengths l0, l1)"),
    *_ch6_pair(12, "firetruck", "Fig. 6.12, chained",
               "Closed loop response of the firetruck model, (x1, ..., x6) = (0.8, 0.5, 0.7, 0.3, 0.6, 0.4)",
               _CAR_SST_G, "§6.4.3.3"),
    *_ch6_pair(14, "firetruck", "Fig. 6.14, chained",
               "Closed loop response of the firetruck model, (x1, ..., x6) = (1, -5, 2, -3, 3, 2)",
               _CAR_SST_G, "§6.4.3.3"),
    Figure("6.16", "Closed loop response of the front wheel car model, (x1, x2, x3, x4) = (0.3, 0.4, 0.2, 0.5): "
           "AISMC (§6.4.4)", vehicle="car", law="aismc", ic="Figs 6.7/6.16/6.17, chained", thesis_gains=_CAR_AISMC_G,
           quantities=("chained",), claim="AISMC: all states converge asymptotically, settling time 7 s (§6.4.4)",
           claimed_settling=7.0,
           note="§6.4.4 prints the same (x1, ..., x4) for both laws; read as chained coordinates, as §6.4.2, and "
                "plotted as chained coordinates so that Figs 6.16 and 6.17 compare",
           see_errata=("5.10",)),
    Figure("6.17", "Closed loop response of the front wheel car model, (x1, x2, x3, x4) = (0.3, 0.4, 0.2, 0.5): "
           "SSTSMC (§6.4.4)", vehicle="car", law="sstsmc", ic="Figs 6.7/6.16/6.17, chained", thesis_gains=_CAR_SST_G,
           quantities=("chained",), claim="SSTSMC: converges, settling time 8 s; one state diverges for a short "
           "period (§6.4.4)", claimed_settling=8.0,
           note="the same run as Fig. 6.7; what happens near 8.9 s is the step 3 -> 4 switch of the chain, while "
                "x1 is ~9 m away (ERRATA 6.10)",
           see_errata=("6.8", "6.9", "6.10")),
    Figure("6.18", "Control input: v1, v2 (AISMC, §6.4.4)", vehicle="car", law="aismc",
           ic="Figs 6.7/6.16/6.17, chained", thesis_gains=_CAR_AISMC_G, quantities=("chained_inputs",),
           claim="the AISMC control effort chatters a little initially, compared with Fig. 6.19 (§6.4.4)",
           judged="none"),
    Figure("6.19", "Control input: v1, v2 (SSTSMC, §6.4.4)", vehicle="car", law="sstsmc",
           ic="Figs 6.7/6.16/6.17, chained", thesis_gains=_CAR_SST_G, quantities=("chained_inputs",),
           claim="the SSTSMC control effort chatters less than AISMC's (Fig. 6.18, §6.4.4)", judged="none",
           note="the same run as Figs 6.7/6.8"),
)

NUMBERS: tuple[str, ...] = tuple(f.number for f in FIGURES)


def expected_numbers() -> tuple[str, ...]:
    """The figure numbers the catalogue must cover: 3.2, 3.5-3.13, 4.1-4.12, 5.4-5.9, 6.2-6.19."""
    spans = ((3, (2,)), (3, range(5, 14)), (4, range(1, 13)), (5, range(4, 10)), (6, range(2, 20)))
    return tuple(f"{ch}.{i}" for ch, rng in spans for i in rng)


def figure(number: str) -> Figure:
    """The catalogue entry of one figure number, e.g. ``"5.4"``."""
    for f in FIGURES:
        if f.number == number:
            return f
    raise errors.UnknownNameError(f"unknown thesis figure {number!r}; allowed: {', '.join(NUMBERS)}")


def select(spec: str | None) -> list[Figure]:
    """Figures of a comma list such as ``"3.5,6.7"`` (None or "" or "all": every figure, in order)."""
    if spec is None or spec.strip() in ("", "all"):
        return list(FIGURES)
    out: list[Figure] = []
    for part in spec.split(","):
        num = part.strip()
        if num not in NUMBERS:
            raise errors.UnknownNameError(f"unknown thesis figure {num!r} in --figures; allowed: {', '.join(NUMBERS)}")
        if num not in [f.number for f in out]:
            out.append(figure(num))
    return sorted(out, key=lambda f: NUMBERS.index(f.number))
