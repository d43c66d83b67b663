"""Videos of the headline cases: each vehicle's best-performing law in MuJoCo, with the ideal ghost.

    python scripts/render_gallery.py [--out reports/gallery] [--seconds 30] [--speed 3]

For each vehicle, its baseline that converges in MuJoCo at the package defaults (docs/baselines.md;
first section of docs/physics_results.md) runs from its thesis (or testbed) initial condition; the
run is recorded and rendered at 640x480, 30 fps, ``--speed`` simulated seconds per video second
(a 30 s run in 10 s), tracking camera. Writes ``<vehicle>.mp4``, ``contact_sheet.png``
(four frames of each video, one row per vehicle), ``README.md`` (the cases, statuses and deviations)
and ``gallery.json`` (full config of every run, versions).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nh_mujoco import api
from nh_mujoco.rendering import VideoOptions, render_video, replay_of
from nh_mujoco.runs.files import to_jsonable
from nh_mujoco.thesis import ICS

ROOT = Path(__file__).resolve().parents[1]

# vehicle: (law, gains, IC label, why it is the headline case)
CASES = {
    "unicycle": ("aicardi_stop", {}, "Fig. 5.4, (theta, x, y)",
                 "the baseline that converges in MuJoCo at the defaults (docs/baselines.md; the published "
                 "polar law spins at e ~ 5e-5 m)"),
    "car": ("homogeneous_tv_stop", {}, "Figs 6.7/6.16/6.17, chained",
            "the baseline that converges in MuJoCo at the defaults (docs/baselines.md; homogeneous_tv "
            "stays practical at 0.025)"),
    "car_trailer": ("homogeneous_tv_stop", {}, "testbed IC 1 (not in thesis)",
                    "the baseline that converges in MuJoCo at the defaults (docs/baselines.md)"),
    "firetruck": ("homogeneous_tv_stop", {}, "Fig. 6.12, chained",
                  "the baseline that converges in MuJoCo at the defaults (docs/baselines.md)"),
}
SHEET_FRAMES = 4
THUMB = (320, 240)


def _ic(vehicle: str, label: str):
    for ic in ICS:
        if ic.vehicle == vehicle and ic.label == label:
            return ic
    raise SystemExit(f"no IC {label!r} for {vehicle} in nh_mujoco/thesis/catalogue.py")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "gallery"))
    ap.add_argument("--seconds", type=float, default=30.0, help="horizon of each run [s]")
    ap.add_argument("--speed", type=float, default=3.0, help="simulated seconds per video second")
    ap.add_argument("--vehicles", default=",".join(CASES), help="comma list (default: all four)")
    ap.add_argument("--sheet-only", action="store_true", help="only rebuild contact_sheet.png from the videos in --out")
    a = ap.parse_args(argv)
    vehicles = [v.strip() for v in a.vehicles.split(",")]
    for v in vehicles:
        if v not in CASES:
            ap.error(f"unknown vehicle {v!r}; allowed: {', '.join(CASES)}")
    if a.sheet_only:
        sheet_only(Path(a.out), vehicles)
        print(f"wrote {Path(a.out) / 'contact_sheet.png'}")
        return 0
    opt = VideoOptions(speed=a.speed, progress=sys.stderr.isatty())
    opt.validate()
    out = Path(a.out)
    tmp = Path(tempfile.mkdtemp(prefix=".gallery.",
                                dir=out.absolute().parent if out.absolute().parent.exists() else None))
    start = time.perf_counter()
    rows, sheet_rows, records = [], [], {}
    try:
        for vehicle in vehicles:
            law, gains, label, why = CASES[vehicle]
            ic = _ic(vehicle, label)
            t0 = time.perf_counter()
            run = api.simulate(vehicle, law, q0=ic.physical(), gains=gains, backend="mujoco", t_final=a.seconds,
                               dt=0.01, record_states=opt.fps * opt.speed, with_reference=True)
            replay = replay_of(run, ideal=run.reference, states=run.states(0))
            info = render_video(replay, tmp / f"{vehicle}.mp4", opt)
            sheet_rows.append(_video_frames(tmp / f"{vehicle}.mp4"))
            r, ref = run.run(0), run.reference.run(0)
            dev = np.hypot(r.q[:, 0] - ref.q[: len(r.q), 0], r.q[:, 1] - ref.q[: len(r.q), 1]).max()
            rows.append(f"| {vehicle} | `{law}` {gains or ''} | {label} | "
                        f"{ref.status} ({ref.metrics['final_error_norm']:.3g}) "
                        f"| {r.status} ({r.metrics['final_error_norm']:.3g}) | {dev:.3g} | "
                        f"[{vehicle}.mp4]({vehicle}.mp4) "
                        f"({info['frames']} frames, {info['duration']:.1f} s) | {why} |")
            records[vehicle] = {"run": run.record(), "video": info}
            print(f"{vehicle}: {law} MuJoCo {r.status}, ideal {ref.status}, max deviation {dev:.3g} m; "
                  f"{info['frames']} frames [{time.perf_counter() - t0:.1f} s]", flush=True)
        _contact_sheet(sheet_rows, vehicles, tmp / "contact_sheet.png")
        (tmp / "gallery.json").write_text(json.dumps(to_jsonable({"cases": records, "versions": api.versions(),
                                                                  "command": "python scripts/render_gallery.py"}),
                                                     indent=2) + "\n")
        (tmp / "README.md").write_text("\n".join([
            "# Gallery: each vehicle's best law in MuJoCo, with the ideal ghost", "",
            "Generated by `python scripts/render_gallery.py` (do not edit by hand). Each video replays the recorded "
            f"MuJoCo run ({a.seconds:g} s, dt = 0.01 s, physics and servo limits at their defaults) at {a.speed:g}x, "
            "640x480, 30 fps, tracking camera; the ideal kinematic run of the same law from the same state is the "
            "translucent ghost and the blue trail, the MuJoCo path is red, the goal gold. Why each law: "
            "[docs/physics_results.md](../../docs/physics_results.md).", "",
            "![contact sheet](contact_sheet.png)", "",
            f"*Contact sheet: {SHEET_FRAMES} frames of each video (t = 0 to {a.seconds:g} s), "
            "one row per vehicle.*", "",
            "| vehicle | law (gains) | initial condition | ideal (final ‖q−q*‖) | MuJoCo (final ‖q−q*‖) "
            "| max position deviation [m] | video | why this law |",
            "|---|---|---|---|---|---|---|---|", *rows, ""]))
        if out.exists():
            shutil.rmtree(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp.rename(out)
        umask = os.umask(0)
        os.umask(umask)
        out.chmod(0o777 & ~umask)     # mkdtemp made it private
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"wrote {out}/ in {time.perf_counter() - start:.0f} s")
    return 0


def _video_frames(path: Path) -> list[np.ndarray]:
    """:data:`SHEET_FRAMES` frames of the mp4, evenly spaced from the first to the last (decoded, so the
    sheet shows exactly the video)."""
    import imageio.v2 as imageio
    with imageio.get_reader(path) as reader:
        frames = [np.asarray(f) for f in reader]
    picks = np.linspace(0, len(frames) - 1, SHEET_FRAMES).round().astype(int)
    return [frames[i] for i in picks]


def _contact_sheet(rows: list[list[np.ndarray]], labels: list[str], path: Path) -> None:
    from PIL import Image, ImageDraw
    w, h = THUMB
    pad = 4
    sheet = Image.new("RGB", (SHEET_FRAMES * (w + pad) + pad, len(rows) * (h + pad) + pad), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, frames in enumerate(rows):
        for j, f in enumerate(frames):
            sheet.paste(Image.fromarray(f).resize(THUMB, Image.LANCZOS), (pad + j * (w + pad), pad + i * (h + pad)))
        x, y = pad + w - 8 - draw.textlength(labels[i]), pad + i * (h + pad) + 4
        draw.rectangle([x - 4, y - 2, pad + w - 2, y + 14], fill=(0, 0, 0))
        draw.text((x, y), labels[i], fill=(255, 220, 0))
    sheet.save(path, optimize=True)


def sheet_only(out: Path, vehicles: list[str]) -> None:
    """Rebuild contact_sheet.png from the videos already in ``out``."""
    _contact_sheet([_video_frames(out / f"{v}.mp4") for v in vehicles], vehicles, out / "contact_sheet.png")


if __name__ == "__main__":
    sys.exit(main())
