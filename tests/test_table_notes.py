"""Issue 14 §2-4: the generated tables' prose is computed from their rows, deviations say over what span they
were compared, and final errors are printed to the digits that survive halving the MuJoCo timestep.

Cheap: the generated docs are read, not regenerated; the generators' helpers are called on small inputs.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import re
import sys
from pathlib import Path

import pandas as pd
import pytest

from nh_mujoco.studies.report.rendering import SHORT_COMPARISON, compared_span

ROOT = Path(__file__).resolve().parents[1]
PHYSICS = ROOT / "docs" / "physics_results.md"
THESIS = ROOT / "docs" / "thesis_results.md"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


PT = _script("physics_table")


def cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def main_rows() -> list[list[str]]:
    """The rows of the main table of docs/physics_results.md (14 cells each)."""
    text = PHYSICS.read_text().split("## Every law in MuJoCo against its ideal run", 1)[1].split("\n## ", 1)[0]
    return [cells(ln) for ln in text.splitlines() if ln.startswith("| ") and not ln.startswith("| vehicle")]


# --- typed numbers ---------------------------------------------------------------------------------------

ALLOWED = re.compile(r"step \d|Figs?\.? \d+\.\d+|IC \d|\^2|\(2a\)|(?<![\w.])[01](?![\w.])")
NUMBER = re.compile(r"(?<![\w.^])\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")


def typed_numbers(fn) -> list[str]:
    """The numbers typed into the string literals of a function's source (figure, step and IC numbers, squares
    and the constants 0 and 1 allowed; digits inside names such as x1 never match)."""
    found = []
    for node in ast.walk(ast.parse(inspect.getsource(fn).lstrip() if not inspect.getsource(fn).startswith(" ")
                                   else "if True:\n" + inspect.getsource(fn))):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            found += NUMBER.findall(ALLOWED.sub("", node.value))
    return found


NOTE_FUNCTIONS = [PT.summary, PT.main_table_text, *[f for f in PT.NOTE_TEXT.values() if f.__name__ != "<lambda>"],
                  PT._astolfi_fast_note]


@pytest.mark.parametrize("fn", NOTE_FUNCTIONS, ids=lambda f: f.__name__)
def test_physics_table_prose_has_no_typed_numbers(fn):
    assert typed_numbers(fn) == []


def test_typed_number_detector_catches_a_typed_number():
    def bad():
        return "still `not_converged` on car (1.01, 1.38) and firetruck (1.11)"
    assert typed_numbers(bad) == ["1.01", "1.38", "1.11"]


def test_astolfi_summary_numbers_are_the_rows():
    """The issue's defect: the summary said 'firetruck (1.11)' for a row reading 1.45. Every final error and
    final-window max of the fast-steering Astolfi rows is in the summary's bullet, and no other number of
    that kind."""
    rows = [r for r in main_rows() if r[1].startswith("astolfi [servo:") and r[4] != "—"]
    assert len(rows) >= 4
    bullet = next(ln for ln in PHYSICS.read_text().splitlines() if ln.startswith("- **Astolfi at"))
    for r in rows:
        assert f"{r[4].strip('*')} {r[5]} (final-window max {r[6]})" in bullet, (r[:3], bullet)


def test_remedy_summary_numbers_are_the_rows():
    rows = [r for r in main_rows() if r[1].startswith("sstsmc [remedy:") and r[0] != "unicycle" and r[4] != "—"]
    bullet = next(ln for ln in PHYSICS.read_text().splitlines() if ln.startswith("- **Car, car_trailer, firetruck"))
    for vehicle in ("car", "car_trailer", "firetruck"):
        finals = [r[5] for r in rows if r[0] == vehicle]
        assert finals, vehicle
        assert f"{vehicle} practical ({', '.join(finals)})" in bullet, (vehicle, finals, bullet)


# --- compared span ---------------------------------------------------------------------------------------

def test_deviation_cell_marks_a_short_comparison():
    res = {"dev": 0.00988, "compared_until": 0.01, "horizon": 30.0, "case": None}
    assert PT.deviation_cell(res) == "0.00988 (0.01 s of 30 s: < 10 %)"
    assert PT.deviation_cell(dict(res, compared_until=30.0)) == "0.00988"


def test_run_case_compares_over_the_time_both_runs_exist():
    """car_trailer, Astolfi, testbed IC 2: the ideal run is singular after one period, so the deviation covers
    0.01 s however long the MuJoCo run lasts (0.5 s here, to stay cheap)."""
    case = next(c for c in PT.default_cases() if (c.vehicle, c.law) == ("car_trailer", "astolfi")
                and c.ic.label.startswith("testbed IC 2"))
    res = PT.run_case(case, t_final=0.5)
    assert res["ideal"].status == "singular" and res["phys"].t_stop == pytest.approx(0.5)
    assert res["compared_until"] == pytest.approx(res["ideal"].t_stop) == pytest.approx(0.01)
    assert PT.deviation_cell(res).endswith("(0.01 s of 0.5 s: < 10 %)")


def test_physics_table_says_how_long_each_deviation_was_compared():
    """Every MuJoCo row has a 'compared until' cell; the car_trailer Astolfi rows from testbed IC 2 (ideal
    singular at 0.01 s) carry the short-comparison mark."""
    rows = [r for r in main_rows() if r[4] != "—"]
    assert rows
    for r in rows:
        until = float(r[9])
        assert 0 < until <= 60.0
        short = until < SHORT_COMPARISON * (60.0 if "[60 s]" in r[1] else 30.0)
        assert ("< 10 %)" in r[8]) == short, r[:3] + r[8:10]
    trailer = [r for r in rows if r[0] == "car_trailer" and r[1].startswith("astolfi")
               and r[2].startswith("testbed IC 2")]
    assert trailer and all("< 10 %)" in r[8] for r in trailer)


def test_study_cases_table_states_the_compared_span():
    d = pd.DataFrame({"compared_until": [30.0, 30.0, 0.5, 20.0], "t_final": [30.0] * 4})
    assert compared_span(d) == "25 (1 of 4 < 10%)"
    assert compared_span(pd.DataFrame({"x": [1.0]})) == "—"


# --- digits -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("a, b, n", [(0.0246, 0.0246, 3), (0.0246, 0.0248, 2), (0.0246, 0.0221, 1),
                                     (0.025, 0.015, 0), (1.45, 1.45, 3)])
def test_agreed_digits(a, b, n):
    assert PT.agreed_digits(a, b) == n


def test_converged_number_gives_the_spread_when_no_digit_survives():
    assert PT.converged_number(0.025, 0.015) == "0.025 (0.015–0.025)"
    assert PT.converged_number(0.0246, 0.0248) == "0.025"
    assert PT.converged_number(0.0399, 0.031) == "0.040 (0.031–0.040)"     # trailing zeros are digits too
    assert PT.converged_number(0.00140, 0.001401) == "0.00140"
    assert PT.converged_number(None, 0.1) == "—"


def test_tables_name_the_versions_that_made_them():
    import mujoco
    import numpy
    for path in (PHYSICS, THESIS, ROOT / "reports" / "thesis" / "README.md"):
        head = path.read_text().split("\n\n", 2)[1]
        assert f"MuJoCo {mujoco.__version__}, numpy {numpy.__version__}" in head, path


def test_physics_table_explains_the_digits_rule():
    text = PHYSICS.read_text()
    assert "**Digits.**" in text and f"timestep {PT.FINE_TIMESTEP:g} s" in text


# --- nh_mujoco/thesis/notes.py ------------------------------------------------------------------------

def test_mechanism_notes_format_the_ic_values_from_the_catalogue():
    from nh_mujoco.thesis import ic_by_label, mechanism
    from nh_mujoco.thesis.notes import C56, T58, U54
    car = ic_by_label("car", C56)
    by_name = dict(zip(car.order, car.printed, strict=False))
    assert f"theta(0) = {by_name['theta']:g} and psi(0) = {by_name['phi']:g}" in mechanism("car", "aismc", C56)
    assert f"theta(0) = {ic_by_label('unicycle', U54).printed[0]:g}" in mechanism("unicycle", "aismc", U54)
    assert f"x4(0) = {ic_by_label('car_trailer', T58).physical()[2]:g}" in mechanism("car_trailer", "aismc", T58)


def test_physics_notes_relay_amplitude_is_computed_from_the_gains_and_limits():
    from nh_mujoco.controllers.sstsmc import SSTSMC
    from nh_mujoco.servo import ServoLimits
    from nh_mujoco.thesis import PHYSICS_NOTES
    a = SSTSMC["car"].Gains().k_return ** 2 / (2 * ServoLimits().acceleration)
    assert f"amplitude k^2 / (2a) = {a:g} m" in PHYSICS_NOTES[("car", "sstsmc")]
    assert f"{ServoLimits().acceleration:g} m/s^2 acceleration limit" in PHYSICS_NOTES[("car", "sstsmc")]
