"""Regenerate the golden comparison metrics (tests/golden/*.json) and print what changed.

    python scripts/update_golden.py                 # the regular cases (15 s)
    python scripts/update_golden.py --slow          # also the 30 s cases
    python scripts/update_golden.py --case car__astolfi__t15 --check   # compare only, write nothing
    python scripts/update_golden.py --converged     # only the converged pins (tests/golden/converged/)

Each case is recomputed with nh_mujoco.comparison.compare; for every pinned metric that moved beyond
its tolerance (nh_mujoco/thesis/golden.py) the diff line says from what to what.  Exit code 1 with
--check when something moved.

The converged pins (issue 11; ``CONVERGED_CASES``, tests/golden/converged/: each vehicle's baseline
from each realisable thesis IC, 60 s) are written from the run at timestep 0.002 and always part of a
run without ``--case`` (``--converged``: only them); with ``--check`` they are also compared at 0.001.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from nh_mujoco.runs.files import to_jsonable
from nh_mujoco.thesis.golden import CASES, CONVERGED_CASES, CONVERGED_DIR, check, converged_document, document

GOLDEN_DIR = Path(__file__).resolve().parents[1] / "tests" / "golden"


def update(path: Path, doc: dict, label: str, t0: float, *, write: bool) -> bool:
    """Compare ``doc`` with the golden file ``path`` (print what moved), write it if ``write``; True
    if a pinned metric moved."""
    if path.exists():
        msgs = check(json.loads(path.read_text()), doc["metrics"])
        status = "unchanged (within tolerance)" if not msgs else f"{len(msgs)} metric(s) moved"
    else:
        msgs, status = [], "new"
    print(f"{label}: {status} [{time.perf_counter() - t0:.1f} s]")
    for msg in msgs:
        print(f"  {msg}")
    if write:
        path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return bool(msgs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slow", action="store_true", help="also the slow (30 s) cases")
    ap.add_argument("--case", action="append", default=[], help="only this case (repeatable); names: "
                    + ", ".join(c.name for c in CASES))
    ap.add_argument("--check", action="store_true", help="compare only; write nothing")
    ap.add_argument("--converged", action="store_true", help="only the converged pins (tests/golden/converged/)")
    args = ap.parse_args(argv)
    names = {c.name for c in CASES} | {c.name for c in CONVERGED_CASES}
    for name in args.case:
        if name not in names:
            ap.error(f"unknown case {name!r}; allowed: {', '.join(sorted(names))}")
    if args.case:
        todo = [c for c in CASES if c.name in args.case]
        conv = [c for c in CONVERGED_CASES if c.name in args.case]
    else:
        todo = [] if args.converged else [c for c in CASES if args.slow or not c.slow]
        conv = list(CONVERGED_CASES)
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    moved = 0
    for case in todo:
        t0 = time.perf_counter()
        doc = to_jsonable(document(case, case.run()))
        moved += update(GOLDEN_DIR / f"{case.name}.json", doc, case.name, t0, write=not args.check)
    (GOLDEN_DIR / CONVERGED_DIR).mkdir(parents=True, exist_ok=True)
    for cc in conv:
        for ts in (cc.checked_at if args.check else (cc.timestep,)):
            t0 = time.perf_counter()
            doc = to_jsonable(converged_document(cc, cc.run(ts)))
            moved += update(GOLDEN_DIR / CONVERGED_DIR / f"{cc.name}.json", doc,
                            f"{CONVERGED_DIR}/{cc.name} @ timestep {ts:g}", t0, write=not args.check)
    if not args.check:
        print(f"wrote {len(todo) + len(conv)} file(s) to {GOLDEN_DIR}")
    return 1 if (args.check and moved) else 0


if __name__ == "__main__":
    sys.exit(main())
