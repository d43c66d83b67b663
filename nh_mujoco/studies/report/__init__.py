"""Study reports: plots and a Markdown summary with the boundary where each law stops working.

    from nh_mujoco.studies.report import write_report
    write_report("results/friction", "reports/studies/friction")

Modules: :mod:`~nh_mujoco.studies.report.analysis` (levels, rates, boundaries; no matplotlib),
:mod:`~nh_mujoco.studies.report.rendering` (plots, Markdown), :mod:`~nh_mujoco.studies.report.files`
(:func:`write_report`: the report directory).

Definitions (written into every report):

* **success**: status ``converged`` or ``practical`` (the verdicts of ``nh_mujoco.ideal``: the error
  ``|q - q*|`` <= ``tol`` over at least the final window, or <= ``practical_radius`` over the final
  window). Rows with status ``error`` (the run raised: e.g. an initial state the vehicle cannot
  realise) have no verdict; they are counted and listed, not in the rates.
* **levels of an axis**: its distinct values when it has at most :data:`MAX_DISCRETE` of them, else
  ``bins`` quantile bins (sampled parameters, initial-condition coordinates, ``q0_norm`` =
  ``|q0 - q*|``); text columns are categories (no order, no boundary).
* **works at a level**: the success rate of the level's runs (over every other axis) is >=
  ``threshold`` (default 0.5).
* **boundary**: between two neighbouring levels where *works* changes; reported with both levels, their
  rates and run counts (for bins: the edge between them) and an interpolated crossing of the threshold
  (linear in the axis, or in its logarithm when the levels are positive and span a factor >= 10) —
  an estimate between the two levels, not a measured value.  For the two heatmap axes the boundary
  along each is also given at every level of the other.

Files: ``report.md``, ``heatmap.png`` (success rate over two axes, one panel per case unless an axis is
``case``), ``vs_<axis>.png`` (final error and max position deviation against each axis: per case the
median, the interquartile band, the min-max range and every run, x for failures), ``deviations.png``
(distributions of the max position and heading deviations), ``summary.json`` (the numbers of the
Markdown, for machines) and, when the part files total less than 8 MB, ``results.parquet`` (every row).
"""

from __future__ import annotations

from nh_mujoco.studies.report.analysis import (
    MAX_DISCRETE,
    SUCCESS,
    VERDICTS,
    Analysis,
    Boundary,
    Level,
    Levels,
    Rate,
    Transition,
    analyse,
    axis_columns,
    boundary,
    levels_of,
    load,
    missing_runs,
    rates_of,
)
from nh_mujoco.studies.report.files import write_report
from nh_mujoco.studies.report.rendering import (
    RESULTS_COPY_LIMIT,
    markdown,
    plot_deviations,
    plot_heatmap,
    plot_vs_axis,
)

__all__ = ["MAX_DISCRETE", "RESULTS_COPY_LIMIT", "SUCCESS", "VERDICTS", "Analysis", "Boundary", "Level", "Levels",
           "Rate", "Transition", "analyse", "axis_columns", "boundary", "levels_of", "load", "markdown",
           "missing_runs", "plot_deviations", "plot_heatmap", "plot_vs_axis", "rates_of", "write_report"]
