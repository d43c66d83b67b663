"""Packaging and self-containment: the wheel carries the MJCF files, and the repository cites no file
outside itself. All cheap: pyproject.toml, the file tree and ``git ls-files``; nothing is built."""

from __future__ import annotations

import fnmatch
import importlib.resources
import re
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]
VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")

# Background files that lived outside the repository; their content is in docs/ now. Spelled in pieces
# so that this file does not match itself.
OUTSIDE = ("../" + "shared", "MUJOCO" + "_NOTES", "STYLE" + ".md")


def tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in out.split("\0") if name and (ROOT / name).is_file()]


def text_of(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        return None


# --- the wheel carries the models --------------------------------------------------------------------


def test_packages_list_is_the_package_tree():
    """pyproject lists its packages (find() cannot see models/ under its installed name): every folder of
    nh_mujoco/ with an __init__.py, nh_mujoco.models and one entry per folder of models/."""
    code = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "nh_mujoco").rglob("__init__.py")}
    model_dirs = {f"nh_mujoco.models.{p.name}" for p in (ROOT / "models").iterdir()
                  if p.is_dir() and p.name != "__pycache__"}
    assert SETUPTOOLS["package-dir"] == {"nh_mujoco.models": "models"}
    assert (ROOT / "models" / "__init__.py").is_file()
    listed = set(SETUPTOOLS["packages"])
    expected = code | {"nh_mujoco.models"} | model_dirs
    assert listed == expected, f"missing from packages: {sorted(expected - listed)}; not in the tree: " \
                               f"{sorted(listed - expected)}"


def test_package_data_covers_every_model_file():
    """Every file in models/ is shipped: __init__.py as code, the rest by a package-data pattern (patterns
    match names inside each package folder)."""
    patterns = [pat for key, pats in SETUPTOOLS["package-data"].items() if key in ("*", "nh_mujoco.models")
                or key.startswith("nh_mujoco.models.") for pat in pats]
    files = [p for p in (ROOT / "models").rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    assert len([p for p in files if p.suffix == ".xml"]) >= 13
    for path in files:
        if path.name == "__init__.py":
            continue
        assert any(fnmatch.fnmatch(path.name, pat) for pat in patterns), \
            f"models/{path.relative_to(ROOT / 'models')} matches no package-data pattern {patterns}"


def test_models_dir_has_every_vehicle():
    from nh_mujoco.physics import MODELS_DIR, load_spec

    for vehicle in VEHICLES:
        for name in ("scene.xml", f"{vehicle}.xml"):
            assert (MODELS_DIR / vehicle / name).is_file(), MODELS_DIR / vehicle / name
    assert load_spec("car") is not None  # includes of ../common/*.xml resolve from MODELS_DIR


def test_installed_package_data_has_the_models():
    """importlib.resources finds the files as the package nh_mujoco.models (an install of this checkout,
    editable or wheel; a checkout on PYTHONPATH without an install has no such package)."""
    try:
        root = importlib.resources.files("nh_mujoco.models")
    except ModuleNotFoundError:
        pytest.skip("nh_mujoco.models is not installed (a checkout on PYTHONPATH)")
    for vehicle in VEHICLES:
        for name in ("scene.xml", f"{vehicle}.xml", "README.md"):
            assert root.joinpath(vehicle, name).is_file(), f"nh_mujoco.models lacks {vehicle}/{name}"
    for name in ("defaults.xml", "floor.xml", "materials.xml", "options.xml", "tractor.xml"):
        assert root.joinpath("common", name).is_file(), f"nh_mujoco.models lacks common/{name}"


def test_license_is_the_declared_one():
    assert PYPROJECT["project"]["license"] == "Apache-2.0"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "END OF TERMS AND CONDITIONS" in text  # the full text, not a notice


# --- self-contained: no citation of files outside the repository ------------------------------------


def test_no_file_cites_background_outside_the_repository():
    hits = []
    for path in tracked_files():
        text = text_of(path)
        if text is None:
            continue
        for i, line in enumerate(text.splitlines(), 1):
            for word in OUTSIDE:
                if word in line:
                    hits.append(f"{path.relative_to(ROOT)}:{i}: cites {word!r} (outside the repository; "
                                f"cite docs/ instead)")
    assert not hits, "\n".join(hits)


DOC_REF = re.compile(r"(?<![\w/.])docs/([\w.-]+\.md)")
TEST_REF = re.compile(r"tests/(test_\w+\.py)::(test_\w+)")


def test_every_cited_doc_exists():
    missing = []
    for path in tracked_files():
        text = text_of(path)
        if text is None:
            continue
        for i, line in enumerate(text.splitlines(), 1):
            for name in DOC_REF.findall(line):
                if not (ROOT / "docs" / name).is_file():
                    missing.append(f"{path.relative_to(ROOT)}:{i}: docs/{name} does not exist")
    assert not missing, "\n".join(missing)


def test_every_test_named_in_docs_exists():
    """docs/*.md name the tests that check their facts as tests/<file>::<test>; each must exist."""
    named, missing = 0, []
    for doc in sorted((ROOT / "docs").glob("*.md")):
        for file, name in TEST_REF.findall(doc.read_text()):
            named += 1
            src = ROOT / "tests" / file
            if not src.is_file() or not re.search(rf"def {name}\(", src.read_text()):
                missing.append(f"docs/{doc.name} names tests/{file}::{name}, which does not exist")
    assert not missing, "\n".join(missing)
    assert named >= 10
