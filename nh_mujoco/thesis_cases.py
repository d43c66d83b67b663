"""The initial conditions the thesis prints, the claims it makes, and which laws run from them.

Used by ``scripts/thesis_table.py`` (the truth table, docs/thesis_results.md) and by
the tests that pin each law's status.  ICs are kept in the form the thesis prints
them (its own state order, or chained coordinates) and converted here, once.
"""

from __future__ import annotations

import dataclasses

import numpy as np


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

    def physical(self, model_params=None) -> np.ndarray | None:
        from nh_mujoco.kinematics import get_model
        from nh_mujoco.kinematics.chained import get_chained
        m = get_model(self.vehicle)
        if self.form == "physical":
            return np.asarray(self.printed, dtype=float)
        if self.form == "thesis":
            q = np.empty(m.n)
            for name, val in zip(self.order, self.printed, strict=False):
                q[m.index(name)] = val
            return q
        p = m.params() if model_params is None else model_params
        return get_chained(self.vehicle).from_chained(np.asarray([self.printed], float), p)[0]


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


def cases():
    """(law, ThesisIC) pairs of the truth table, in table order."""
    for vehicle, laws in LAWS.items():
        for law in laws:
            for ic in ICS:
                if ic.vehicle == vehicle:
                    yield law, ic


# Horizon of the plant runs [s]; vehicles use the table's default (30 s).
HORIZON = {"example31": 10.0, "backstep310": 20.0, "rigid_body": 30.0, "endi": 30.0}


def run_case(law: str, ic: ThesisIC, t_final: float = 30.0, dt: float = 0.01) -> dict:
    """Run ``law`` from ``ic`` in the ideal model; a q0 in a singular set is a ``singular`` row at t = 0."""
    from nh_mujoco import api, errors
    q0 = ic.physical()
    t_f = HORIZON.get(ic.vehicle, t_final)
    try:
        r = api.simulate(ic.vehicle, law, q0=q0, t_final=t_f, dt=dt).run(0)
    except errors.SingularStateError as exc:
        return dict(status="singular", reason=f"at t=0: {exc}", err=None, settle=None, t_stop=0.0,
                    q0=q0, t_final=t_f, switch=None)
    return dict(status=r.status, reason=r.stop_reason, err=r.metrics["final_error_norm"],
                settle=r.metrics["settling_time"], t_stop=r.t_stop, q0=q0, t_final=t_f,
                switch=r.metrics.get("phase_switch_time"))
