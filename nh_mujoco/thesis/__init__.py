"""The thesis, reproduced: its cases and figures (chapters 3-6), their runs, verdicts and drawings.

  catalogue   what the thesis's cases and figures are: ICs, laws, claims, gains, ERRATA applied
  runs        running them, ideal and MuJoCo (the package's only caller of ``nh_mujoco.runs.simulate``)
  quantities  what a figure plots, computed from a recorded run
  judging     whether a claim holds, and the table row of a figure with its reasons
  notes       the mechanisms behind the claims that do not hold
  figures     drawing a figure (matplotlib) and its caption

Used by ``scripts/thesis_table.py`` (docs/thesis_results.md) and ``scripts/reproduce_thesis.py``
(reports/thesis/).
"""

from nh_mujoco.thesis.catalogue import (
    BASELINES,
    CLAIMS,
    DT,
    ERRATA_APPLIED,
    FIGURES,
    HORIZON,
    ICS,
    INPUT_QUANTITIES,
    JUDGED,
    LAWS,
    NUMBERS,
    QUANTITIES,
    VEHICLE_HORIZON,
    VEHICLES,
    Figure,
    ThesisIC,
    cases,
    expected_numbers,
    figure,
    ic_by_label,
    select,
)
from nh_mujoco.thesis.figures import FIG_DPI, FIG_SIZE, FIG_SIZE_PX, caption_text, plot_figure
from nh_mujoco.thesis.judging import FAILS, HOLDS, NA, agrees, figure_row, judge, side_summary
from nh_mujoco.thesis.notes import MECHANISMS, PHYSICS_NOTES, mechanism
from nh_mujoco.thesis.quantities import Series, quantity_series, replay_internal_states
from nh_mujoco.thesis.runs import CaseCache, CaseResult, Side, run_case, run_side

__all__ = [
    "BASELINES", "CLAIMS", "DT", "ERRATA_APPLIED", "FAILS", "FIGURES", "FIG_DPI", "FIG_SIZE", "FIG_SIZE_PX",
    "HOLDS", "HORIZON", "ICS", "INPUT_QUANTITIES", "JUDGED", "LAWS", "MECHANISMS", "NA", "NUMBERS",
    "PHYSICS_NOTES", "QUANTITIES", "VEHICLES", "VEHICLE_HORIZON",
    "CaseCache", "CaseResult", "Figure", "Series", "Side", "ThesisIC",
    "agrees", "caption_text", "cases", "expected_numbers", "figure", "figure_row", "ic_by_label", "judge",
    "mechanism", "plot_figure", "quantity_series", "replay_internal_states", "run_case", "run_side", "select",
    "side_summary",
]
