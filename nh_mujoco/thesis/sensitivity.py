"""Verdicts that rest on a value the thesis does not give: the default assumed, and the verdict over a range of it.

Chapter 6 gives no ``rho``, ``switch_tol`` or ``k_return`` for SSTSMC (docs/ERRATA.md 6.6, 6.12), and the
baselines' gains are not the thesis's: the package assumes defaults (``nh-mujoco list``).  :data:`ASSUMED`
names each such value with the small range it is tried over; :func:`sensitivity_rows` runs every truth-table
case of the law (ideal model, the table's settings) at each value, the default included, so that
docs/thesis_results.md can say which verdicts depend on the assumption.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Iterator

from nh_mujoco.controllers import make_controller
from nh_mujoco.thesis.catalogue import ThesisIC, cases
from nh_mujoco.thesis.runs import run_side


@dataclasses.dataclass(frozen=True)
class Assumed:
    """A gain of ``law`` that the thesis does not give: its name, the values tried and where that is recorded."""

    law: str
    parameter: str
    values: tuple[float, ...]
    source: str

    def default(self, vehicle: str) -> float:
        """The package's default for ``vehicle`` (read from the law's gains, never typed here)."""
        return float(getattr(make_controller(self.law, vehicle).gains, self.parameter))


ASSUMED: tuple[Assumed, ...] = (
    Assumed("sstsmc", "rho", (2.0, 3.0, 4.0, 6.0), "ERRATA 6.12: not given in chapter 6"),
    Assumed("sstsmc", "k_return", (0.5, 1.0, 2.0, 4.0), "ERRATA 6.6: not given"),
    Assumed("sstsmc", "switch_tol", (1e-4, 1e-3, 1e-2), "ERRATA 6.6: not given"),
    Assumed("aicardi", "k", (1.5, 3.0, 6.0), "baseline: the heading gain, not from the thesis"),
    Assumed("astolfi", "k", (0.5, 1.0, 1.5), "baseline: the x1 gain, not from the thesis (k = 2 is a pole)"),
    Assumed("homogeneous_tv", "k_h", (2.5, 5.0, 10.0), "baseline designed here: the chain gain"),
)
"""The values the truth table assumes (chapter 6's SSTSMC gains, and one gain of each baseline), each with the
range its verdicts are shown over."""


@dataclasses.dataclass(frozen=True)
class SensitivityRow:
    """One ideal run of a truth-table case with one assumed value changed."""

    vehicle: str
    law: str
    ic: str
    parameter: str
    value: float
    is_default: bool
    status: str
    final_error: float | None
    t_stop: float
    t_final: float


def law_cases(law: str) -> Iterator[ThesisIC]:
    """The truth-table ICs of ``law``, in table order."""
    for case_law, ic in cases():
        if case_law == law:
            yield ic


def run_value(ic: ThesisIC, law: str, parameter: str, value: float, t_final: float) -> dict[str, Any] | None:
    """Status, final error and stop time of ``law`` from ``ic`` with ``parameter = value``; None when the q0 is
    refused at t = 0."""
    side = run_side(ic.vehicle, law, ic.physical(), {parameter: value}, t_final, "kinematic")
    if side.run is None:
        return None
    r = side.run
    return dict(status=r.status, final_error=r.metrics["final_error_norm"], t_stop=r.t_stop)


def sensitivity_rows(t_final: float = 30.0, assumed: tuple[Assumed, ...] = ASSUMED) -> list[SensitivityRow]:
    """Every (case, assumed value): the ideal verdict; cases refused at t = 0 are left out."""
    rows = []
    for a in assumed:
        for ic in law_cases(a.law):
            for value in a.values:
                res = run_value(ic, a.law, a.parameter, value, t_final)
                if res is None:          # q0 outside the law's chart: singular at t = 0 whatever the gains
                    break
                rows.append(SensitivityRow(ic.vehicle, a.law, ic.label, a.parameter, value,
                                           value == a.default(ic.vehicle), res["status"], res["final_error"],
                                           res["t_stop"], t_final))
    return rows


def depends(rows: list[SensitivityRow], vehicle: str, law: str, ic: str, parameter: str) -> bool:
    """Whether the status of one case changes over the values of ``parameter``."""
    key = (vehicle, law, ic, parameter)
    return len({r.status for r in rows if (r.vehicle, r.law, r.ic, r.parameter) == key}) > 1
