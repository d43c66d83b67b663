"""Issue 14 §3: where a truth-table verdict rests on a value the thesis does not give (SSTSMC's rho, k_return,
switch_tol), docs/thesis_results.md says which default it assumed and shows the verdict over a range of it.

The runs pinned here are single ideal runs (about a second each)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from nh_mujoco.controllers.sstsmc import SSTSMC
from nh_mujoco.thesis import cases, ic_by_label
from nh_mujoco.thesis.sensitivity import ASSUMED, SensitivityRow, depends, run_value

TABLE = Path(__file__).resolve().parents[1] / "docs" / "thesis_results.md"
F614 = "Fig. 6.14, chained"


def cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def section() -> str:
    return TABLE.read_text().split("## Sensitivity to values the thesis does not give", 1)[1]


def sensitivity_rows() -> dict[tuple[str, str, str, str, float], list[str]]:
    """(vehicle, law, IC, parameter, value) -> the row's cells, from the generated section."""
    out = {}
    for line in section().splitlines():
        c = cells(line)
        if len(c) == 8 and c[0] not in ("vehicle", "---"):
            out[(c[0], c[1], c[2], c[3].strip("`"), float(c[4].split(" ")[0]))] = c
    return out


def main_row(vehicle: str, law: str, ic: str) -> list[str]:
    for line in TABLE.read_text().split("## Sensitivity", 1)[0].splitlines():
        c = cells(line)
        if len(c) == 10 and c[0] == vehicle and c[1] == law and c[2].startswith(ic):
            return c
    raise AssertionError((vehicle, law, ic))


def test_defaults_are_the_laws_gains():
    for a in ASSUMED:
        if a.law != "sstsmc":
            continue
        for v in SSTSMC:
            assert a.default(v) == getattr(SSTSMC[v].Gains(), a.parameter)
            assert a.default(v) in a.values, (a.parameter, v)        # the default is one of the rows
    for a in ASSUMED:
        for law, ic in cases():
            if law == a.law:
                assert a.default(ic.vehicle) in a.values, (a.law, a.parameter, ic.vehicle)


def test_fig_6_14_with_rho_2_is_singular_near_0_29_s():
    res = run_value(ic_by_label("firetruck", F614), "sstsmc", "rho", 2.0, 30.0)
    assert res is not None and res["status"] == "singular"
    assert res["t_stop"] == pytest.approx(0.29, abs=0.015)


def test_fig_6_14_with_the_default_rho_is_the_truth_table_row():
    res = run_value(ic_by_label("firetruck", F614), "sstsmc", "rho", ASSUMED[0].default("firetruck"), 30.0)
    row = main_row("firetruck", "sstsmc", F614)
    assert res is not None and res["status"] == row[4]
    assert math.isclose(res["final_error"], float(row[5]), rel_tol=5e-3)


def test_generated_section_pins_the_fig_6_14_rho_rows():
    rows = sensitivity_rows()
    two = rows[("firetruck", "sstsmc", F614, "rho", 2.0)]
    assert two[5] == "singular" and float(two[7]) == pytest.approx(0.29, abs=0.015)
    four = rows[("firetruck", "sstsmc", F614, "rho", 4.0)]
    assert "*(default)*" in four[4] and four[5] == main_row("firetruck", "sstsmc", F614)[4]
    assert re.search(r"sstsmc Fig\. 6\.14, chained \(firetruck\), `rho`: 2 singular", section())


def test_generated_section_covers_every_assumed_value_and_agrees_with_the_table_at_the_default():
    rows = sensitivity_rows()
    sst = {(v, ic) for v, law, ic, _, _ in rows if law == "sstsmc"}
    assert len(sst) >= 9
    for v, ic in sst:
        main = main_row(v, "sstsmc", ic)
        for a in ASSUMED[:3]:
            for value in a.values:
                c = rows[(v, "sstsmc", ic, a.parameter, value)]
                if value == a.default(v):
                    assert "*(default)*" in c[4] and c[5] == main[4] and c[6] == main[5], (v, ic, a.parameter)


def test_header_names_the_assumed_defaults():
    head = section().split("\n\n", 2)[1]
    for a in ASSUMED[:3]:
        assert f"`{a.parameter}` = {a.default('car'):g}" in head


def test_depends_reads_a_status_change():
    def row(value: float, status: str) -> SensitivityRow:
        return SensitivityRow("firetruck", "sstsmc", F614, "rho", value, value == 4.0, status, 0.1, 30.0, 30.0)
    assert depends([row(2.0, "singular"), row(4.0, "practical")], "firetruck", "sstsmc", F614, "rho")
    assert not depends([row(3.0, "practical"), row(4.0, "practical")], "firetruck", "sstsmc", F614, "rho")
    assert not depends([row(2.0, "singular"), row(4.0, "practical")], "firetruck", "astolfi", F614, "rho")
