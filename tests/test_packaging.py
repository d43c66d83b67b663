"""Packaging: the wheel carries the MJCF files. All cheap: pyproject.toml and the file tree; nothing is built."""

from __future__ import annotations

import fnmatch
import importlib.resources
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]
VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")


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
