"""scripts/reproduce_thesis.py and nh_mujoco/thesis/: the catalogue covers every thesis figure,
a reduced run writes what it says (PNGs, README rows whose statuses are the runs' own, results.json with the
full configuration), and bad input exits with code 2."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from nh_mujoco import api
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.thesis import (
    FAILS,
    FIG_SIZE_PX,
    FIGURES,
    HOLDS,
    HORIZON,
    JUDGED,
    NA,
    QUANTITIES,
    VEHICLE_HORIZON,
    CaseCache,
    expected_numbers,
    figure,
    figure_row,
    judge,
    plot_figure,
    quantity_series,
)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "reproduce_thesis.py"
T_REDUCED = 4.0


def load_script():
    spec = importlib.util.spec_from_file_location("reproduce_thesis", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def table_cells(readme: str, number: str) -> list[str]:
    rows = [line for line in readme.splitlines() if line.startswith(f"| {number} |")]
    assert len(rows) == 1, f"README has {len(rows)} rows for Fig. {number}"
    return [c.strip() for c in re.split(r"(?<!\\)\|", rows[0].strip().strip("|"))]


# --- the catalogue ---------------------------------------------------------------------------------

def test_catalogue_covers_every_figure_number_exactly_once():
    numbers = [f.number for f in FIGURES]
    want = expected_numbers()
    assert len(want) == 46 and want[0] == "3.2" and want[-1] == "6.19"
    assert numbers == list(want)                 # each exactly once, in thesis order, nothing else
    assert len(set(numbers)) == len(numbers)


def test_catalogue_entries_are_runnable_and_use_the_thesis_gains():
    not_closed = [f.number for f in FIGURES if not f.closed_loop]
    assert not_closed == ["6.6", "6.11"]          # the two schematics
    for f in FIGURES:
        if not f.closed_loop:
            assert f.what and not f.vehicle and f.png == ""
            continue
        assert f.thesis_ic.vehicle == f.vehicle
        assert f.quantities and set(f.quantities) <= set(QUANTITIES), f.number
        assert f.judged in JUDGED
        assert f.horizon == HORIZON.get(f.vehicle, VEHICLE_HORIZON)
        assert f.png == f"fig_{f.number.replace('.', '_')}.png"
        gains = dataclasses.replace(controller_class(f.law, f.vehicle).Gains(), **dict(f.gains))
        for name, value in f.thesis_gains:        # what the thesis prints for the figure is what runs
            assert getattr(gains, name) == value, (f.number, name)
    # chapters 5 and 6 print gains for every figure; figures of one run share one case
    assert all(f.thesis_gains for f in FIGURES if f.closed_loop and f.number[0] in "56")
    assert len({figure(n).case_key() for n in ("6.7", "6.8", "6.17", "6.19")}) == 1
    assert figure("6.16").case_key() != figure("6.17").case_key()         # AISMC vs SSTSMC, same IC
    assert len({f.case_key() for f in FIGURES if f.closed_loop}) == 21


def test_backstepping_coordinates_start_at_the_printed_values():
    """Figs 3.2 and 4.1 print their IC in z-coordinates; the replayed controller states give them back."""
    cache = CaseCache(physics=False, t_final=1.0)
    for number, printed in (("3.2", (1.0, 2.0, 3.0)), ("4.1", (0.2, 0.5, 0.8))):
        fig = figure(number)
        case = cache.get(fig)
        series, _, _ = quantity_series(fig, case, case.ideal, fig.quantities[0])
        assert [s.y[0] for s in series[:3]] == pytest.approx(printed, abs=1e-12)
        assert len(series[0].y) == len(case.ideal.run.t) == 101


def test_a_claimed_settling_time_is_checked():
    """STA converges (settling 5.39 s): the claim holds as printed (no time given), fails against 4 s."""
    fig = figure("3.8")
    case = CaseCache(physics=False).get(fig)
    verdict, detail = judge(fig, case, case.ideal)
    assert verdict == HOLDS and "5.39" in detail
    verdict, detail = judge(dataclasses.replace(fig, claimed_settling=4.0), case, case.ideal)
    assert verdict == FAILS and "settles at 5.39 s, claimed 4 s" in detail


def test_ic_not_realisable_in_mujoco_gives_an_ideal_only_row(tmp_path):
    fig = figure("5.6")                           # car, steering -1.73 rad: beyond the servo's ctrlrange
    case = CaseCache(t_final=2.0).get(fig)
    assert case.physics is not None and case.physics.run is None
    assert "cannot be realised in MuJoCo" in case.physics.refused and "steer_fl" in case.physics.refused
    row = figure_row(fig, case)
    assert row["physics"]["status"] == "not realisable" and row["physics_vs_claim"] == NA
    assert case.physics.refused in row["reason"]
    assert row["ideal"]["status"] == "singular" and row["ideal_vs_claim"] == FAILS
    assert row["ideal"]["t_stop"] == pytest.approx(1.2)
    plot = plot_figure(fig, case, tmp_path / fig.png)
    assert any("ideal only" in n for n in plot["notes"]) and any("stops at t = 1.2 s" in n for n in plot["notes"])
    assert Image.open(tmp_path / fig.png).size == FIG_SIZE_PX


# --- a reduced run of the script -------------------------------------------------------------------

@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis") / "report"
    code = load_script().main(["--out", str(out), "--figures", "6.7,3.6", "--t-final", str(T_REDUCED)])
    assert code == 0
    return out


def _non_blank(path: Path) -> None:
    img = Image.open(path)
    assert img.size == FIG_SIZE_PX
    grey = np.asarray(img.convert("L"), dtype=float)
    assert grey.std() > 10.0                      # not a flat image
    assert np.mean(grey < 200) > 0.01             # lines and text drawn
    colours = np.asarray(img.convert("RGB")).reshape(-1, 3)
    assert len(np.unique(colours, axis=0)) > 50   # curves in several colours, anti-aliased
    assert path.stat().st_size < 150_000


def test_reduced_run_writes_the_figures(reduced):
    assert sorted(p.name for p in reduced.iterdir()) == ["README.md", "fig_3_6.png", "fig_6_7.png", "results.json"]
    for name in ("fig_3_6.png", "fig_6_7.png"):
        _non_blank(reduced / name)


def test_readme_rows_carry_the_statuses_of_the_runs(reduced):
    readme = (reduced / "README.md").read_text()
    rows = [line for line in readme.splitlines() if re.match(r"\| \d\.\d+ \|", line)]
    assert len(rows) == 2
    # Fig. 3.6: SMC on Example 3.1, ideal only
    q0 = figure("3.6").thesis_ic.physical()
    smc = api.simulate("example31", "smc", q0=q0, t_final=T_REDUCED, dt=0.01).run(0)
    c = table_cells(readme, "3.6")
    assert c[4] == smc.status and float(c[5]) == pytest.approx(smc.metrics["final_error_norm"], rel=5e-3)
    assert c[7] == "not run" and c[11] == NA and "![Fig. 3.6](fig_3_6.png)" in c[13]
    # Fig. 6.7: SSTSMC on the car, ideal and MuJoCo
    q0 = figure("6.7").thesis_ic.physical()
    ideal = api.simulate("car", "sstsmc", q0=q0, t_final=T_REDUCED, dt=0.01).run(0)
    phys = api.simulate("car", "sstsmc", q0=q0, t_final=T_REDUCED, dt=0.01, backend="mujoco").run(0)
    c = table_cells(readme, "6.7")
    assert c[4] == ideal.status and c[7] == phys.status
    assert float(c[5]) == pytest.approx(ideal.metrics["final_error_norm"], rel=5e-3)
    assert float(c[8]) == pytest.approx(phys.metrics["final_error_norm"], rel=5e-3)
    # 4 s: still in step 3, far from the goal: the claim "converges to zero" does not hold in either
    assert ideal.status == "not_converged" and c[10] == c[11] == f"**{FAILS}**"
    assert "![Fig. 6.7](fig_6_7.png)" in c[13]
    assert "sstsmc on car" in c[2] and "(0.3, 0.4, 0.2, 0.5)" in c[2]


def test_results_json_holds_the_full_configuration(reduced):
    res = json.loads((reduced / "results.json").read_text())
    assert res["generator"] == "scripts/reproduce_thesis.py"
    cfg = res["config"]
    assert cfg["figures"] == ["3.6", "6.7"] and cfg["t_final_override"] == T_REDUCED and cfg["dt"] == 0.01
    assert cfg["physics"] is True and cfg["physics_options"]["servo"]["speed"] == 2.0
    assert cfg["sim_options"]["dt"] == 0.01 and cfg["png"]["size_px"] == list(FIG_SIZE_PX)
    assert {"mujoco", "numpy", "matplotlib", "python"} <= set(res["versions"])
    assert [r["number"] for r in res["rows"]] == ["3.6", "6.7"]
    assert len(res["runs"]) == 2
    car = next(v for k, v in res["runs"].items() if k.startswith("car/sstsmc/"))
    assert car["figures"] == ["6.7"]
    for side in ("ideal", "physics"):
        rc = car[side]["config"]
        assert rc["controller"] == "sstsmc" and rc["gains"]["k1"] == 4.0 and rc["gains"]["k2"] == 10.0
        assert rc["options"]["t_final"] == T_REDUCED and len(rc["q0"]) == 4
        assert car[side]["status"] in ("converged", "practical", "not_converged", "singular", "diverged")
    assert car["physics"]["config"]["backend"] == "mujoco" and car["physics"]["config"]["physics"]["timestep"] == 0.002
    row = res["rows"][1]
    assert row["ideal"]["status"] == car["ideal"]["status"] and row["errata_applied"]
    assert res["summary"]["figures"] == 2 and res["summary"]["claims_judged_ideal"] == 2


# --- bad input ---------------------------------------------------------------------------------------

def test_unknown_figure_exits_2_naming_the_allowed_numbers(tmp_path, capsys):
    code = load_script().main(["--out", str(tmp_path / "x"), "--figures", "9.9"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "'9.9'" in err and "3.2, 3.5," in err and "6.19" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("t_final, word", [("0", "must be > 0"), ("1.005", "integer multiple"), ("abc", "number")])
def test_bad_t_final_exits_2(tmp_path, capsys, t_final, word):
    code = load_script().main(["--out", str(tmp_path / "x"), "--figures", "3.6", "--t-final", t_final])
    assert code == 2 and word in capsys.readouterr().err


def test_a_foreign_directory_is_not_replaced(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("keep")
    code = load_script().main(["--out", str(tmp_path), "--figures", "3.6", "--t-final", "1"])
    assert code == 2 and "not an output of" in capsys.readouterr().err
    assert (tmp_path / "mine.txt").read_text() == "keep"
