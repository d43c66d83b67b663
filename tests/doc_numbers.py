"""What the tests that check a doc's measured numbers share (docs/documentation.md: a ``checked by``
passage's numbers are recomputed and compared as written)."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def find_one(text: str, pattern: str) -> tuple[str, ...]:
    """The groups of the one match of ``pattern`` in ``text`` (a space matches any whitespace run, so a
    sentence may wrap)."""
    rx = re.compile(r"\s+".join(pattern.split(" ")), re.S)
    found = rx.findall(text)
    assert len(found) == 1, f"expected one match of {pattern!r}, found {len(found)}"
    return found[0] if isinstance(found[0], tuple) else (found[0],)


def as_written(written: str, actual: float) -> bool:
    """``actual`` rounds to ``written`` (1.0e-3, 0.052, 6.9, 7e10: half a unit of the last digit shown)."""
    mantissa, _, exp = written.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    unit = 10.0 ** (-decimals + (int(exp) if exp else 0))
    return abs(actual - float(written)) <= 0.5 * unit * (1 + 1e-9)


def check_written(written: str, actual: float, what: str, doc: str) -> None:
    assert as_written(written, actual), f"{what}: {doc} says {written}, measured {actual:.6g}"


def script(name: str) -> Any:
    """``scripts/<name>.py`` as a module, loaded once per process (scripts/ on the path: they import
    check_docs)."""
    if name not in sys.modules:
        scripts = str(ROOT / "scripts")
        if scripts not in sys.path:
            sys.path.insert(0, scripts)
        spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]
