"""``report.md`` of a comparison directory: the figures, the error budget, the metrics, the video
and the full configuration in one Markdown page that travels with its files.

Written by ``Comparison.save`` and again by ``nh-mujoco compare --video`` / ``nh-mujoco render``
once the video exists (the report is made from the directory's files, so it can be regenerated).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from nh_mujoco.comparison.fileformat import read_comparison

STAGE_NAMES = {"ideal_fine": "continuous / fine ideal", "ideal": "ideal reference", "servo_limits": "+ servo limits",
               "actuator_lag": "+ actuator lag", "mujoco": "MuJoCo"}
"""Short names of the stages for the verdict table."""
FIGURES = (("overlay.png", "Reference-point paths of every stage, and the deviations against time"),
           ("states.png", "Each state and input against time: ideal reference vs MuJoCo"),
           ("lag_fit.png", "The servo layer's MuJoCo step response and the first-order lag fitted to it"))


def _fmt(x: Any, fmt: str = ".4g") -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return format(x, fmt)
    return str(x)


def write_report(directory: Path | str, name: str | None = None) -> Path:
    """Write ``directory/report.md`` from the directory's comparison.json and files; ``name``: the
    directory as the report names it (default: ``directory``; the final path when written in a
    temporary directory).  Reads comparison.json of format 1 (stages lettered a .. e) and 2."""
    from nh_mujoco.comparison.compare import budget_markdown
    d = Path(directory)
    rec = read_comparison(d / "comparison.json")
    cfg, m = rec["config"], rec["metrics"]
    dev = m["physics_vs_ideal"]
    title = cfg.get("controller_title") or cfg["controller"]
    lines = [f"# {cfg['controller']} on {cfg['vehicle']}: ideal kinematics vs MuJoCo physics", "",
             f"{title}; initial state q0 = {[round(v, 6) for v in cfg['q0']]}"
             + (f" (chained {cfg['q0_chained']})" if cfg.get("q0_chained") else "")
             + f"; horizon {cfg['t_final']:g} s, control period dt = {cfg['dt']:g} s"
             + (f"; ground friction {cfg['friction']:g}" if cfg.get("friction") is not None else "")
             + (f"; overrides {cfg['overrides']}" if cfg.get("overrides") else "") + ".", "",
             "## Verdict", "",
             "| run | status | final ‖q−q*‖ | settling time [s] | stopped at [s] |", "|---|---|---|---|---|"]
    for key in ("ideal", "mujoco"):
        lines.append(f"| {STAGE_NAMES[key]} | {m['status'][key]} | {_fmt(m['final_error_norm'][key], '.3g')} | "
                     f"{_fmt(m['settling_time'][key])} | {_fmt(m['t_stop'][key])} |")
    lines += ["", f"MuJoCo vs ideal reference, reference point: max position deviation "
                  f"**{dev['max_position_deviation']:.4g} m**, RMS {dev['rms_position_deviation']:.4g} m, final "
                  f"{dev['final_position_deviation']:.4g} m; max {m['heading_state']} deviation "
                  f"{dev['max_heading_deviation']:.4g} rad (compared until t = {dev['compared_until']:.4g} s).", ""]
    lines += ["## Video", ""]
    if (d / "video.mp4").is_file():
        lines += ["The MuJoCo run replayed from its recorded states (`states.npz`), the ideal run as a translucent "
                  "ghost and a blue trail, the MuJoCo path red, the goal gold.", "",
                  '<video src="video.mp4" controls width="640"></video>', "", "[video.mp4](video.mp4)", ""]
    elif (d / "states.npz").is_file():
        lines += ["No video yet: `nh-mujoco render " + str(name or d) + "` renders one from the recorded states.", ""]
    else:
        lines += ["No video: the MuJoCo states were not recorded (run `nh-mujoco compare ... --video`).", ""]
    lines += ["## Error budget", "",
              "Each stage adds one effect to the one before it; deviations of the reference point in metres.", "",
              budget_markdown(rec["budget"]), ""]
    for row in rec["budget"]:
        lines.append(f"- **{row['key']}** — {row['label']}: {row.get('description', '')}")
    lines += ["", "## Figures", ""]
    for name, caption in FIGURES:
        if (d / name).is_file():
            lines += [f"![{caption}]({name})", "", f"*{caption}.*", ""]
    lines += ["## Physics metrics", "", "| metric | value |", "|---|---|"]
    for limit, frac in sorted(m["saturation_fraction"].items()):
        lines.append(f"| servo limit `{limit}` active (fraction of periods) | {frac:.3g} |")
    slip = m["slip"]
    lines += [f"| max wheel slip speed [m/s] | {slip['max_over_wheels']:.3g} |",
              f"| RMS wheel slip speed, worst wheel [m/s] | {slip['rms_max_over_wheels']:.3g} |",
              f"| max wheel normal force / vehicle weight | {m['max_normal_force_over_weight']:.3g} |"]
    for name, tau in m["lag_tau"].items():
        lines.append(f"| fitted lag of `{name}` [ms] | {tau * 1e3:.3g} |")
    lines += ["", "## Full configuration", "", "```json",
              json.dumps({"config": cfg, "versions": rec["versions"]}, indent=2), "```", ""]
    path = d / "report.md"
    path.write_text("\n".join(lines))
    return path
