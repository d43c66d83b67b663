"""The closed-loop figures of the thesis, chapters 3-6, regenerated: catalogue, runs, plots, table rows.

``FIGURES`` maps every figure number of 3.2, 3.5-3.13, 4.1-4.12, 5.4-5.9 and 6.2-6.19 to what the
thesis plots there: the run (plant or vehicle, law, initial condition of
:data:`nh_mujoco.thesis_cases.ICS`, gains), the quantities on its axes, the horizon, and the claim
the thesis makes about it.  Figures that are not closed-loop runs (the schematics 6.6 and 6.11) are
catalogued too, as such.  ``scripts/reproduce_thesis.py`` runs each distinct case once
(:class:`CaseCache`), plots every figure (:func:`plot_figure`) and tabulates it (:func:`figure_row`)
into ``reports/thesis/``.

What is run: the law as implemented in :mod:`nh_mujoco.controllers` (the thesis's equations with
docs/ERRATA.md applied; the items each law corrects are in :data:`ERRATA_APPLIED`), from the
thesis's initial condition, with the thesis's gains (the package defaults are the thesis's printed
values, :attr:`Figure.thesis_gains` lists the printed ones and tests/test_reproduce_thesis.py checks
them), in the ideal kinematic model (``backend="kinematic"``, dt = 0.01 s) and, for the four
vehicles, in MuJoCo (``backend="mujoco"``, physics and servo limits at their defaults).

Quantities a figure needs that the simulator does not record are computed from the recorded
trajectory with the controller's own functions: the sliding variable ``sigma = x2 + c x1`` (3.44)
(``Example31Law.sigma``), the chained coordinates (``ChainedForm.to_chained``) and chained inputs
(``ChainedForm.inputs_to_chained`` of the commanded inputs), and the adaptive estimate ``theta_hat``
of the backstepping laws, obtained by replaying the controller over the recorded states
(:func:`replay_internal_states`; the replayed commands are checked bit-identical to the recorded
ones, so the replay is the run's own controller state).
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from nh_mujoco import api, errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.ideal import RunResult, SimOptions, classify
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import get_chained
from nh_mujoco.thesis_cases import CLAIMS, HORIZON, ICS, ThesisIC
from nh_mujoco.thesis_notes import mechanism

DT = 0.01
"""Control period of every run [s] (as docs/thesis_results.md)."""
VEHICLE_HORIZON = 30.0
"""Horizon of the vehicle runs [s] (as docs/thesis_results.md); the plants use ``thesis_cases.HORIZON``."""
VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")
"""Vehicles with a MuJoCo model: their figures overlay the MuJoCo run."""
FIG_SIZE = (9.0, 5.6)
FIG_DPI = 100
FIG_SIZE_PX = (int(FIG_SIZE[0] * FIG_DPI), int(FIG_SIZE[1] * FIG_DPI))
"""Size of every PNG [px] (width, height)."""

HOLDS, FAILS, NA = "holds", "does not hold", "not applicable"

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
    (registry name), ``ic`` (label in :data:`nh_mujoco.thesis_cases.ICS`), ``gains`` (overrides of the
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

    def case_key(self, t_final: float | None = None) -> tuple:
        """Figures with equal keys show the same run."""
        return (self.vehicle, self.law, self.ic, tuple(sorted(self.gains)), self.horizon if t_final is None else t_final)


def ic_by_label(vehicle: str, label: str) -> ThesisIC:
    for ic in ICS:
        if ic.vehicle == vehicle and ic.label == label:
            return ic
    raise errors.UnknownNameError(f"no initial condition {label!r} for {vehicle} in thesis_cases.ICS")


def _ch3(law: str, first: int, name: str, gains: tuple, claims: tuple[str, str, str]) -> list[Figure]:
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


def _ch6_pair(first: int, vehicle: str, ic: str, cap: str, gains: tuple, section: str) -> list[Figure]:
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
    for f in FIGURES:
        if f.number == number:
            return f
    raise errors.UnknownNameError(f"unknown thesis figure {number!r}; allowed: {', '.join(NUMBERS)}")


def select(spec: str | None) -> list[Figure]:
    """Figures of a comma list such as ``"3.5,6.7"`` (None or "" or "all": every figure, in order)."""
    if spec is None or spec.strip() in ("", "all"):
        return list(FIGURES)
    out = []
    for part in spec.split(","):
        num = part.strip()
        if num not in NUMBERS:
            raise errors.UnknownNameError(f"unknown thesis figure {num!r} in --figures; allowed: {', '.join(NUMBERS)}")
        if num not in [f.number for f in out]:
            out.append(figure(num))
    return sorted(out, key=lambda f: NUMBERS.index(f.number))


# --- runs ------------------------------------------------------------------------------------------

@dataclasses.dataclass
class Side:
    """One backend's run of a case: the run, or why there is none (``refused``: the message)."""

    backend: str
    run: RunResult | None = None
    config: dict | None = None
    record: dict | None = None
    refused: str = ""
    seconds: float = 0.0
    xi: np.ndarray | None = None      # replayed controller states (K, k), when a figure needs them


@dataclasses.dataclass
class CaseResult:
    """The ideal run of a case and, for the vehicles, the MuJoCo run (or why there is none)."""

    key: tuple
    vehicle: str
    law: str
    ic: ThesisIC
    t_final: float
    overrides: dict
    ideal: Side
    physics: Side | None
    physics_absent: str = ""          # why there is no MuJoCo run ("" when there is one)


def run_side(vehicle: str, law: str, q0: np.ndarray, overrides: dict, t_final: float, backend: str) -> Side:
    """One ``api.simulate`` run; a q0 the backend refuses (singular at t = 0, not realisable in MuJoCo)
    is a Side with the message."""
    import time
    t0 = time.perf_counter()
    side = Side(backend)
    try:
        run = api.simulate(vehicle, law, q0=q0, t_final=t_final, dt=DT, overrides=overrides, backend=backend)
    except errors.SingularStateError as exc:
        side.refused = f"singular at t = 0: {exc}"
    except errors.BadParameterError as exc:
        if backend != "mujoco":
            raise
        side.refused = str(exc)   # "q0 = ... cannot be realised in MuJoCo: it needs ..."
    else:
        side.run, side.config = run.run(0), run.config
        rec = run.record(0)
        rec.pop("versions", None)
        side.record = rec
    side.seconds = time.perf_counter() - t0
    return side


class CaseCache:
    """Runs each distinct (vehicle, law, IC, gains, horizon) once; figures showing the same run share it."""

    def __init__(self, *, physics: bool = True, t_final: float | None = None, log=None):
        self.physics = physics
        self.t_final = t_final
        self.cases: dict[tuple, CaseResult] = {}
        self.log = log

    def get(self, fig: Figure) -> CaseResult:
        key = fig.case_key(self.t_final)
        if key not in self.cases:
            self.cases[key] = self._run(fig, key)
        return self.cases[key]

    def _run(self, fig: Figure, key: tuple) -> CaseResult:
        t_final = fig.horizon if self.t_final is None else self.t_final
        ic = fig.thesis_ic
        q0 = ic.physical()
        overrides = dict(fig.gains)
        ideal = run_side(fig.vehicle, fig.law, q0, overrides, t_final, "kinematic")
        physics, absent = None, ""
        if fig.vehicle not in VEHICLES:
            absent = f"no MuJoCo model: {fig.vehicle} is a chapter {fig.number.split('.')[0]} plant (ideal only)"
        elif not self.physics:
            absent = "MuJoCo run skipped (--no-physics)"
        else:
            physics = run_side(fig.vehicle, fig.law, q0, overrides, t_final, "mujoco")
        res = CaseResult(key, fig.vehicle, fig.law, ic, t_final, overrides, ideal, physics, absent)
        if self.log is not None:
            self.log(f"{fig.vehicle:11s} {fig.law:22s} {ic.label[:34]:34s} ideal {_side_status(ideal)} "
                     f"({ideal.seconds:.1f} s)" + (f", MuJoCo {_side_status(physics)} ({physics.seconds:.1f} s)"
                                                   if physics is not None else ""))
        return res


def _side_status(side: Side | None) -> str:
    if side is None:
        return "—"
    if side.run is None:
        return "refused" if side.backend == "mujoco" else "singular at t=0"
    return side.run.status


def replay_internal_states(side: Side, law: str, vehicle: str, overrides: dict) -> np.ndarray:
    """The controller's internal state ``xi`` at every recorded row, by stepping a fresh controller of
    the same law and gains over the recorded states (what the closed loop did, row by row).

    Raises RuntimeError if a replayed command differs from the recorded one by a single bit (the
    replay would then not be the run's controller)."""
    if side.xi is not None:
        return side.xi
    r = side.run
    ctrl = make_controller(law, vehicle, gains=overrides)
    ctrl.reset(r.q[:1], r.t[1] - r.t[0] if len(r.t) > 1 else DT)
    xi = np.empty((len(r.t), ctrl.xi.shape[1]))
    for k in range(len(r.t) - 1):
        xi[k] = ctrl.xi[0]
        with np.errstate(all="ignore"):
            u = ctrl.step(float(r.t[k]), r.q[k:k + 1])
        if not np.array_equal(u[0], r.u[k], equal_nan=True):
            raise RuntimeError(f"replay of {law} on {vehicle} differs from the run at t={r.t[k]:g}: "
                               f"{u[0].tolist()} vs {r.u[k].tolist()}")
    xi[-1] = ctrl.xi[0]
    side.xi = xi
    return xi


# --- quantities --------------------------------------------------------------------------------------

@dataclasses.dataclass
class Series:
    label: str
    t: np.ndarray
    y: np.ndarray
    step: bool = False          # inputs: drawn as zero-order hold


CHAINED_LABELS = {
    "unicycle": ("x1 = θ [rad]", "x2 = x cosθ + y sinθ [m]", "x3 = x sinθ − y cosθ [m]"),
    "car": ("x1 = x [m]", "x2 = tanφ / (l cos³θ) [1/m]", "x3 = tanθ [-]", "x4 = y [m]"),
    "car_trailer": ("x1 [m]", "x2 [1/m²]", "x3 [1/m]", "x4 = tanθ1 [-]", "x5 [m]"),
    "firetruck": ("x1 = x [m]", "x2 = tanφ0 / (l0 cos³θ0) [1/m]", "x3 = tanθ0 [-]", "x4 = y [m]",
                  "x5 of (6.36) [1/m]", "x6 = θ1 [rad]"),
}
CHAINED_INPUT_LABELS = {
    "unicycle": ("v1 = ω [rad/s]", "v2 = v − x3 ω [m/s]"),
    "car": ("v1 = cosθ · v [m/s]", "v2 [1/(m s)]"),
    "car_trailer": ("v1 [m/s]", "v2 [1/(m² s)]"),
    "firetruck": ("v1 = cosθ0 · v [m/s]", "v2 [1/(m s)]", "v3 [1/(m s)]"),
}
PLANT_UNIT = "[-]"
"""The thesis gives no units for the chapter 3/4 plants."""


def _label(model, name: str) -> str:
    return axis_label_of(name) if model.vehicle else f"{name} {PLANT_UNIT}"


def axis_label_of(name: str) -> str:
    from nh_mujoco.plotting import axis_label
    return axis_label(name)


def quantity_series(fig: Figure, case: CaseResult, side: Side, quantity: str) -> tuple[list[Series], str, list[str]]:
    """``(series, y-axis label, notes)`` of one quantity of a run (``side``)."""
    r = side.run
    model = get_model(case.vehicle)
    notes: list[str] = []
    t = r.t
    if quantity == "states":
        cls = controller_class(case.law, case.vehicle)
        order = getattr(cls, "thesis_states", ()) or model.state_names
        if tuple(order) != tuple(model.state_names):
            out = [Series(f"x{i + 1} = {_label(model, nm)}", t, model.get(r.q, nm)) for i, nm in enumerate(order)]
            return out, "states (the thesis's x1, x2, ...)", notes
        return [Series(_label(model, nm), t, model.get(r.q, nm)) for nm in model.state_names], "states", notes
    if quantity == "chained":
        form = get_chained(case.vehicle)
        params = model.params()
        with np.errstate(all="ignore"):
            x = form.to_chained(r.q, params)
        outside = form.singular.inside(r.q, params)
        if np.any(outside):
            x = np.where(outside[:, None], np.nan, x)
            notes.append(f"{side_name(side)}: the state leaves the chained-form domain at t = {t[np.argmax(outside)]:.3g} s "
                         f"({form.singular.description}); not drawn there")
        labels = CHAINED_LABELS[case.vehicle]
        return [Series(labels[i], t, x[:, i]) for i in range(form.n)], "chained coordinates", notes
    if quantity == "chained_inputs":
        form = get_chained(case.vehicle)
        params = model.params()
        k = max(len(t) - 1, 1)
        with np.errstate(all="ignore"):
            v = form.inputs_to_chained(r.q[:k], r.u[:k], params)
        labels = CHAINED_INPUT_LABELS[case.vehicle]
        tt = t[:k]
        return [Series(labels[i], tt, v[:, i], step=True) for i in range(v.shape[1])], "chained inputs", notes
    if quantity == "u":
        k = max(len(t) - 1, 1)
        return [Series(_label(model, nm), t[:k], r.u[:k, model.input_index(nm)], step=True)
                for nm in model.input_names], "control input", notes
    if quantity == "aismc_v":
        cls = controller_class(case.law, case.vehicle)
        k = max(len(t) - 1, 1)
        nm = cls.steer_input
        lab = f"v = {axis_label_of(nm)}"
        return [Series(lab, t[:k], r.u[:k, model.input_index(nm)], step=True)], "chain input v", notes
    if quantity == "sigma":
        ctrl = make_controller(case.law, case.vehicle, gains=case.overrides)
        return [Series(f"σ = x2 + c x1 {PLANT_UNIT}", t, ctrl.sigma(r.q))], "sliding variable (3.44)", notes
    if quantity == "z_backstep":
        from nh_mujoco.controllers.ch3 import backstep310_to_z
        xi = replay_internal_states(side, case.law, case.vehicle, case.overrides)
        theta = model.params().theta
        z = backstep310_to_z(r.q, xi[:, 0], theta)
        names = ("x1", "z1 = x2 + x1", "z2 = x3 + 2 z1 + θ̂", f"θ̃ = θ − θ̂ (θ = {theta:g})")
        out = [Series(f"{nm} {PLANT_UNIT}", t, z[:, i]) for i, nm in enumerate(names)]
        out.append(Series(f"θ̂ {PLANT_UNIT}", t, xi[:, 0]))
        notes.append("z1, z2, θ̂ from the recorded states and the controller's θ̂, replayed (bit-identical commands)")
        return out, "(x1, z1, z2, θ̃) of (3.22), and θ̂", notes
    if quantity == "z_rigid":
        xi = replay_internal_states(side, case.law, case.vehicle, case.overrides)
        ctrl = make_controller(case.law, case.vehicle, gains=case.overrides)
        z = ctrl.z(r.q, xi)
        theta = model.params().theta
        names = ("x1", "z1 = x1 + x2", "z2 = x3 + 2 z1 + v − θ̂")
        out = [Series(f"{nm} {PLANT_UNIT}", t, z[:, i]) for i, nm in enumerate(names)]
        out.append(Series(f"θ̃ = θ − θ̂ (θ = {theta:g}) {PLANT_UNIT}", t, theta - xi[:, 1]))
        notes.append("z from the recorded states and the controller's (v, θ̂), replayed (bit-identical commands); "
                     "the controller's z2 carries v − θ̂ for θ̂ φ(x1) (4.25)")
        return out, "(x1, z1, z2, θ̃) of (4.29)", notes
    raise errors.UnknownNameError(f"unknown quantity {quantity!r}; allowed: {', '.join(QUANTITIES)}")


def side_name(side: Side) -> str:
    return "MuJoCo" if side.backend == "mujoco" else "ideal"


# --- verdicts against the claim ---------------------------------------------------------------------

def _norm_of(series: list[Series]) -> tuple[np.ndarray, np.ndarray]:
    y = np.stack([s.y for s in series], axis=1)
    return series[0].t, np.linalg.norm(y, axis=1)


def variation_rate(series: list[Series], frac: float, where: str) -> float:
    """Total variation of the plotted inputs per second over the first or final ``frac`` of the run
    (sum over inputs of sum |u[k+1] - u[k]|, divided by the window's length) [units/s]."""
    t = series[0].t
    if len(t) < 3:
        return math.nan
    span = t[-1] - t[0]
    sel = (t <= t[0] + frac * span + 1e-12) if where == "first" else (t >= t[-1] - frac * span - 1e-12)
    idx = np.flatnonzero(sel)
    if len(idx) < 2:
        return math.nan
    tv = sum(float(np.sum(np.abs(np.diff(s.y[idx])))) for s in series)
    return tv / max(t[idx[-1]] - t[idx[0]], 1e-12)


def judge(fig: Figure, case: CaseResult, side: Side | None) -> tuple[str, str]:
    """``(holds | does not hold | not applicable, detail with the numbers)`` of the figure's claim on one run."""
    if side is None or side.run is None:
        return NA, ""
    if fig.judged == "none":
        return NA, "no claim" if fig.claim.startswith("no claim") else "qualitative claim"
    r = side.run
    if r.status in ("singular", "diverged"):
        return FAILS, f"the run stops {r.status} at t = {r.t_stop:.3g} s: {r.stop_reason}"
    if fig.judged == "run":
        status, settle = r.status, r.metrics["settling_time"]
        what, detail = "the state", r.stop_reason
    else:
        series, _, _ = quantity_series(fig, case, side, {"effort": fig.quantities[0], "sigma": "sigma"}[fig.judged])
        t, norm = _norm_of(series)
        status, settle, wmax = classify(norm, t, dataclasses.replace(SimOptions(), t_final=case.t_final, dt=DT))
        what = {"effort": "|v|", "sigma": "|σ|"}[fig.judged]
        detail = f"{what} is {status}: max {wmax:.3g} over the final 20 % (final {norm[-1]:.3g})"
    if status != "converged":
        return FAILS, f"{status}: {detail}" if fig.judged == "run" else detail
    if fig.claimed_settling is not None and settle > fig.claimed_settling + 1e-9:
        return FAILS, f"{what} settles at {settle:.2f} s, claimed {fig.claimed_settling:g} s"
    return HOLDS, f"{what} converged, settling {settle:.2f} s"


# --- rows ---------------------------------------------------------------------------------------------

def _fmt(x, spec=".3g") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def side_summary(fig: Figure, case: CaseResult | None, side: Side | None) -> dict:
    """Status, final error, settling time, stop of one run (or why there is none), for the table."""
    if case is None:
        return dict(status="—", final_error=None, settling_time=None, t_stop=None, stop_reason="")
    if side is None:
        return dict(status="not run", final_error=None, settling_time=None, t_stop=None,
                    stop_reason=case.physics_absent)
    if side.run is None:
        return dict(status="not realisable" if side.backend == "mujoco" else "singular", final_error=None,
                    settling_time=None, t_stop=0.0, stop_reason=side.refused)
    r = side.run
    m = r.metrics
    return dict(status=r.status, final_error=m["final_error_norm"], settling_time=m["settling_time"],
                t_stop=r.t_stop, stop_reason=r.stop_reason, phase_switch_time=m.get("phase_switch_time"),
                saturation_fraction=m.get("saturation_fraction"))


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


def _physics_detail(case: CaseResult) -> str:
    side = case.physics
    if side is None or side.run is None:
        return ""
    m = side.run.metrics
    parts = []
    sat = {k: v for k, v in (m.get("saturation_fraction") or {}).items() if v > 0}
    if sat:
        parts.append("servo limits acting (fraction of periods): " + ", ".join(f"{k} {v:.2f}" for k, v in sat.items()))
    sw = m.get("phase_switch_time")
    if sw is not None and case.law == "sstsmc":
        ideal_sw = case.ideal.run.metrics.get("phase_switch_time") if case.ideal.run is not None else None
        parts.append("step 3 -> 4 switch: " + (f"{sw:.2f} s" if math.isfinite(sw) else "never")
                     + (f" (ideal {ideal_sw:.2f} s)" if ideal_sw is not None and math.isfinite(ideal_sw) else ""))
    return "; ".join(parts)


def figure_row(fig: Figure, case: CaseResult | None) -> dict:
    """The table row of one figure (plain values; see scripts/reproduce_thesis.py for the Markdown)."""
    row: dict[str, Any] = dict(number=fig.number, caption=fig.caption, closed_loop=fig.closed_loop,
                               png=fig.png, claim=fig.claim)
    if not fig.closed_loop:
        row.update(what=fig.what, ideal=side_summary(fig, None, None), physics=side_summary(fig, None, None),
                   ideal_vs_claim=NA, physics_vs_claim=NA, reason=f"{fig.what}: not a closed-loop figure")
        return row
    ic = fig.thesis_ic
    row.update(vehicle=fig.vehicle, law=fig.law, ic=ic.label, ic_printed=list(ic.printed), ic_form=ic.form,
               q0=case.ic.physical().tolist(), quantities=list(fig.quantities), t_final=case.t_final,
               gains_overrides=dict(fig.gains), thesis_gains=dict(fig.thesis_gains),
               judged=fig.judged, claimed_settling=fig.claimed_settling,
               errata_applied=[f"{i}: {d}" for i, d in ERRATA_APPLIED.get((fig.vehicle, fig.law), ())],
               see_errata=list(fig.see_errata), note=fig.note)
    row["ideal"] = side_summary(fig, case, case.ideal)
    row["physics"] = side_summary(fig, case, case.physics)
    iv, idet = judge(fig, case, case.ideal)
    pv, pdet = judge(fig, case, case.physics)
    if case.physics is None:
        pv, pdet = NA, case.physics_absent
    elif case.physics.run is None:
        pv, pdet = NA, case.physics.refused
    row.update(ideal_vs_claim=iv, ideal_detail=idet, physics_vs_claim=pv, physics_detail=pdet)
    reasons = []
    if fig.judged == "none" and set(fig.quantities) & INPUT_QUANTITIES:
        reasons.append(_measured_inputs(fig, case))
    if fig.note:
        reasons.append(fig.note)
    mech = mechanism(fig.vehicle, fig.law, ic.label)
    if case.ideal.run is None:
        reasons.append(f"ideal: {case.ideal.refused}")
    elif iv == FAILS:
        reasons.append(f"ideal: {idet}" + (f". {mech}" if mech else ""))
    elif fig.judged == "none" and not set(fig.quantities) & INPUT_QUANTITIES and case.ideal.run.status != "converged":
        r = case.ideal.run
        reasons.append(f"ideal run: {r.status}: {r.stop_reason}" + (f". {mech}" if mech else ""))
    if case.physics is not None:
        p = case.physics.run
        if p is None:
            reasons.append(f"MuJoCo: {case.physics.refused}; the figure is ideal-only")
        elif pv == FAILS or (fig.judged != "none" and
                             p.status != (case.ideal.run.status if case.ideal.run is not None else "")):
            lead = f"MuJoCo: {pdet}" if pv == FAILS else f"MuJoCo run: {p.status}: {p.stop_reason}"
            note = PHYSICS_NOTES.get((fig.vehicle, fig.law), "")
            detail = _physics_detail(case)
            reasons.append(lead + (f". {note}" if note else "") + (f" ({detail})" if detail else "")
                           + " [docs/physics_results.md]")
    elif fig.vehicle not in VEHICLES:
        reasons.append("ideal only: no MuJoCo model of this plant")
    row["reason"] = ". ".join(s.rstrip(". ") for s in reasons if s)
    return row


def _measured_inputs(fig: Figure, case: CaseResult) -> str:
    """For an input figure with a qualitative claim (or none): what the plotted inputs do, measured."""
    parts = []
    for side in (case.ideal, case.physics):
        if side is None or side.run is None or len(side.run.t) < 3:
            continue
        series, _, _ = quantity_series(fig, case, side, fig.quantities[0])
        t, norm = _norm_of(series)
        fw = t >= t[-1] - 0.2 * (t[-1] - t[0]) - 1e-12
        parts.append(f"{side_name(side)}: input variation sum|Δu|/T {variation_rate(series, 0.2, 'first'):.3g}/s "
                     f"(first 20 %), {variation_rate(series, 0.2, 'final'):.3g}/s (final 20 %); "
                     f"max |input| over the final 20 % {float(np.nanmax(norm[fw])):.3g}")
    return "measured: " + "; ".join(parts) if parts else ""


# --- plotting -------------------------------------------------------------------------------------------

STYLE = {"kinematic": dict(ls="-", lw=1.6), "mujoco": dict(ls="--", lw=1.3)}
LEGEND = {"kinematic": "ideal (kinematic)", "mujoco": "MuJoCo"}
STOP_COLOR = {"kinematic": "k", "mujoco": "tab:red"}


def _short_reason(reason: str) -> str:
    """A stop reason without its time (the line gives it)."""
    return reason.rsplit(" at t=", 1)[0]


def caption_text(fig: Figure, case: CaseResult) -> str:
    """The full caption (README): what is plotted, from what, with which ERRATA."""
    ic = fig.thesis_ic
    q0 = ", ".join(f"{v:.4g}" for v in ic.physical())
    model = get_model(fig.vehicle)
    gains = case.ideal.config["gains"] if case.ideal.config else {}
    g = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in gains.items())
    errata = "; ".join(f"{i} ({d})" for i, d in ERRATA_APPLIED.get((fig.vehicle, fig.law), ()))
    text = (f"Thesis Fig. {fig.number}: {fig.caption}. Here: {fig.law} on {fig.vehicle}, IC {ic.label} "
            f"{tuple(ic.printed)} ({ic.form}) = q0 ({', '.join(model.state_names)}) = ({q0}); gains {g or 'none'}"
            f"{' (overrides: ' + str(dict(fig.gains)) + ')' if fig.gains else ' (the thesis values are the defaults)'}; "
            f"dt = {DT:g} s, horizon {case.t_final:g} s. ERRATA applied by the law's implementation: "
            f"{errata or 'none'}.")
    if fig.see_errata:
        text += f" See also ERRATA {', '.join(fig.see_errata)}."
    if fig.has_physics:
        if case.physics is None:
            text += f" Ideal only: {case.physics_absent}."
        elif case.physics.run is None:
            text += f" Ideal only: the IC cannot be realised in MuJoCo ({case.physics.refused})."
        else:
            text += (" Solid: ideal kinematic model; dashed: MuJoCo (servo layer and physics at their defaults, "
                     "same law, gains and IC; inputs as commanded by the law, before the servo limits).")
    else:
        text += " Ideal only: no MuJoCo model of this plant."
    return text


def plot_figure(fig: Figure, case: CaseResult, path: Path) -> dict:
    """Draw one figure to ``path`` (PNG, :data:`FIG_SIZE_PX`); returns {"notes": [...]}."""
    from matplotlib.lines import Line2D

    from nh_mujoco.plotting import plt

    mpl_fig = plt.figure(figsize=FIG_SIZE, dpi=FIG_DPI)
    ax = mpl_fig.add_axes((0.08, 0.25, 0.60, 0.58))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    notes: list[str] = []
    sides = [case.ideal] + ([case.physics] if case.physics is not None else [])
    handles, ylabel, t_ends, ymax = [], "", [], 0.0
    labels_done = False
    stops = []
    for side in sides:
        if side.run is None:
            continue
        for quantity in fig.quantities:
            series, ylabel, qnotes = quantity_series(fig, case, side, quantity)
            notes += qnotes
            for i, s in enumerate(series):
                kw = dict(color=colors[i % len(colors)], **STYLE[side.backend])
                lab = s.label if not labels_done else None
                if s.step:
                    ax.step(s.t, s.y, where="post", label=lab, **kw)
                else:
                    ax.plot(s.t, s.y, label=lab, **kw)
                if lab:
                    handles.append(Line2D([], [], color=kw["color"], lw=2.0, label=s.label))
                finite = s.y[np.isfinite(s.y)]
                if finite.size:
                    ymax = max(ymax, float(np.max(np.abs(finite))))
            labels_done = True
        r = side.run
        t_ends.append(r.t_stop)
        if r.status in ("singular", "diverged"):
            stops.append((side, r))
    t_end = max(t_ends) if t_ends else case.t_final
    if t_end < case.t_final - 1e-9:
        t_end = min(case.t_final, t_end * 1.1 + 2 * DT)
        notes.append(f"time axis ends at {t_end:.3g} s: the runs stop before the horizon ({case.t_final:g} s)")
    ax.set_xlim(0.0, t_end)
    if ymax > 1e3:
        ax.set_yscale("symlog", linthresh=1.0)
        ylabel += " (symlog scale)"
    for side, r in stops:
        c = STOP_COLOR[side.backend]
        ax.axvline(r.t_stop, color=c, ls=":", lw=1.2)
        ax.text(r.t_stop, 0.98, f" {side_name(side)} stops: {r.status}, t = {r.t_stop:.3g} s ",
                transform=ax.get_xaxis_transform(), rotation=90, va="top", ha="right", fontsize=7, color=c)
        notes.append(f"{side_name(side)} stops at t = {r.t_stop:.3g} s: {_short_reason(r.stop_reason)}")
    if case.physics is not None and case.physics.run is not None and \
            set(fig.quantities) & INPUT_QUANTITIES:
        notes.append("MuJoCo inputs: as commanded by the law (before the servo layer's limits)")
    if case.physics is not None and case.physics.run is None:
        notes.append(f"ideal only — MuJoCo: {case.physics.refused}")
    elif case.physics is None:
        notes.append(f"ideal only — {case.physics_absent}")
    if case.ideal.run is None:
        notes.append(f"no ideal run: {case.ideal.refused}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel + " [units in the legend]")
    ax.grid(True, alpha=0.3)
    leg1 = ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7.5, title="quantity",
                     title_fontsize=8)
    ax.add_artist(leg1)
    style_handles = [Line2D([], [], color="0.3", label=LEGEND[s.backend], **STYLE[s.backend])
                     for s in sides if s.run is not None]
    ax.legend(handles=style_handles, loc="lower left", bbox_to_anchor=(1.02, 0.0), fontsize=8, title="model",
              title_fontsize=8)
    ideal_s = case.ideal.run.status if case.ideal.run is not None else "singular at t=0"
    phys_s = ("" if case.physics is None else
              f" | MuJoCo: {case.physics.run.status if case.physics.run is not None else 'IC not realisable'}")
    errata = ", ".join(i for i, _ in ERRATA_APPLIED.get((fig.vehicle, fig.law), ()))
    title = textwrap.fill(f"Fig. {fig.number}: {fig.caption}", 115)
    mpl_fig.text(0.5, 0.985, title, ha="center", va="top", fontsize=10)
    mpl_fig.text(0.5, 0.985 - 0.032 * (title.count("\n") + 1) - 0.008,
                 f"{fig.law} on {fig.vehicle}, IC {fig.ic} | ideal: {ideal_s}{phys_s} | "
                 f"ERRATA applied: {errata or 'none'}", ha="center", va="top", fontsize=8)
    body = "\n".join(textwrap.fill(n, 150) for n in dict.fromkeys(notes))
    mpl_fig.text(0.01, 0.01, body, ha="left", va="bottom", fontsize=7)
    mpl_fig.savefig(path, dpi=FIG_DPI, metadata={"Software": None})
    plt.close(mpl_fig)
    return {"notes": list(dict.fromkeys(notes))}
