"""docs/thesis_results.md is what the code does: every row re-run and compared."""

import math
import re
from pathlib import Path

import pytest

from nh_mujoco.ideal import STATUSES
from nh_mujoco.thesis import ICS, LAWS, cases, run_case

TABLE = Path(__file__).resolve().parents[1] / "docs" / "thesis_results.md"


def table_rows():
    rows = {}
    for line in TABLE.read_text().splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if len(cells) != 10 or cells[0] in ("vehicle", "---"):
            continue
        vehicle, law, ic = cells[0], cells[1].replace(" (baseline)", ""), cells[2].rsplit(": (", 1)[0]
        rows[(vehicle, law, ic)] = (cells[4], cells[5])
    return rows


def test_table_was_made_with_the_default_settings():
    text = TABLE.read_text()
    assert "dt = 0.01 s" in text and "vehicle horizon 30 s" in text


def test_table_covers_every_case():
    assert set(table_rows()) == {(ic.vehicle, law, ic.label) for law, ic in cases()}
    # every printed thesis IC of every vehicle and plant is in the case list
    assert {ic.vehicle for ic in ICS} == set(LAWS)


def _row_params() -> list:
    """Every row: the first of each (law, vehicle) in the default suite, the others slow."""
    seen: set = set()
    out = []
    for law, ic in cases():
        first = (law, ic.vehicle) not in seen
        seen.add((law, ic.vehicle))
        out.append(pytest.param(law, ic, id=f"{law}-{ic.label}", marks=[] if first else [pytest.mark.slow]))
    return out


@pytest.mark.parametrize("law, ic", _row_params())
def test_row_matches_a_fresh_run(law, ic):
    status, err = table_rows()[(ic.vehicle, law, ic.label)]
    assert status in STATUSES
    res = run_case(law, ic)
    assert res["status"] == status
    if err != "—":
        assert math.isclose(res["err"], float(err), rel_tol=5e-3, abs_tol=1e-9)
    else:
        assert res["err"] is None or not math.isfinite(res["err"])


def test_readme_quotes_the_tables_count_of_claims_that_hold():
    table = re.search(r"(\d+) of (\d+) thesis claims hold in the ideal model", TABLE.read_text())
    readme = (TABLE.parents[1] / "README.md").read_text()
    quoted = re.search(r"(\d+) of the thesis's (\d+) claims hold", readme)
    assert table and quoted, "the count sentence is missing from docs/thesis_results.md or README.md"
    assert quoted.groups() == table.groups()
