"""Imports flow one way, as the README's Layout section says:

    kinematics <- controllers <- ideal <- servo <- physics <- runs <- comparison / rendering
    <- studies / thesis <- api (facade) <- cli

Every module of the package has a layer (a module no table names fails the test); every import of a
package module, in every form (``import nh_mujoco.a.b``, ``from nh_mujoco.a import b``, ``from
nh_mujoco import a``, relative imports, ``importlib.import_module("nh_mujoco.a")``), inside functions
too, goes to its own layer or one below; no module imports another module's private (underscore)
names or reaches them as attributes.  Controllers, the kinematic models and the ideal simulator do
not load MuJoCo.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "nh_mujoco"
ORDER = (("errors", "progress", "jit"), ("kinematics",), ("controllers",), ("ideal",), ("servo",), ("physics",),
         ("runs",), ("comparison", "rendering"), ("studies", "thesis"), ("api",), ("cli",))
"""Layers, lowest first; the names are subpackages or top-level modules of nh_mujoco."""
RANK = {name: rank for rank, names in enumerate(ORDER) for name in names}
TOP_LEVEL = {"__init__": "api"}
"""Top-level modules that belong to a layer of another name (the package itself is the facade)."""


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return TOP_LEVEL["__init__"]
    head = parts[1]
    return TOP_LEVEL.get(head, head)


MODULES = sorted(PKG.rglob("*.py"))


def is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:])
    return (PKG / rel).is_dir() or (PKG / rel).with_suffix(".py").is_file()


def imports_of(path: Path) -> list[tuple[int, str, list[str]]]:
    """``(line, imported module, imported names)`` of every package import in ``path``."""
    tree = ast.parse(path.read_text())
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names if a.name.split(".")[0] == "nh_mujoco"]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            if base.split(".")[0] != "nh_mujoco":
                continue
            for a in node.names:        # a name that is a module is an import of that module
                sub = f"{base}.{a.name}"
                if is_module(sub):
                    out.append((node.lineno, sub, []))
                else:
                    out.append((node.lineno, base, [a.name]))
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and str(node.args[0].value).startswith("nh_mujoco"):
                out.append((node.lineno, str(node.args[0].value), []))
    return out


def test_every_module_has_a_layer():
    unknown = [module_name(p) for p in MODULES if layer_of(module_name(p)) not in RANK]
    assert not unknown, f"modules in no layer of ORDER (add them, and to the README's Layout): {unknown}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_go_down_or_stay_in_their_layer(path):
    me = module_name(path)
    mine = RANK[layer_of(me)]
    for line, target, _ in imports_of(path):
        other = layer_of(target)
        assert other in RANK, f"{me}:{line} imports {target}, which is in no layer"
        assert RANK[other] <= mine, (f"{me}:{line} imports {target}: layer {other!r} is above {layer_of(me)!r} "
                                     f"(order: {' <- '.join('/'.join(n) for n in ORDER)})")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_no_private_names_across_modules(path):
    me = module_name(path)
    tree = ast.parse(path.read_text())
    aliases: dict[str, str] = {}
    for line, target, names in imports_of(path):
        bad = [n for n in names if n.startswith("_") and not n.startswith("__")]
        assert not bad or target == me, f"{me}:{line} imports private {bad} from {target}"
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("nh_mujoco"):
            for a in node.names:
                aliases[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("nh_mujoco"):
                    aliases[a.asname or a.name.split(".")[0]] = a.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            pytest.fail(f"{me}:{node.lineno} reaches the private {node.value.id}.{node.attr}")


def test_the_readme_layout_states_the_same_order():
    text = (ROOT / "README.md").read_text()
    m = re.search(r"Imports flow one way: ([^\n]+(?:\n[^\n]+)?)", text)
    assert m, "README.md has no 'Imports flow one way:' sentence"
    stated = [part.strip(" .`,;") for part in re.split(r"<-|←", m.group(1).split(";")[0])]
    stated = [re.sub(r"\s*\(.*?\)", "", s).strip() for s in stated]
    expected = [" / ".join(names) for names in ORDER[1:]]     # the base (errors, progress, jit) is everyone's
    assert stated == expected, f"README says {stated}; the architecture test checks {expected}"


def test_kinematic_side_does_not_load_mujoco():
    code = ("import sys, nh_mujoco.controllers, nh_mujoco.ideal, nh_mujoco.kinematics.chained, nh_mujoco.servo;"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control')"
            " or m.startswith('nh_mujoco.physics'));"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the kinematic side imported: {out}"


def test_the_checker_sees_every_import_form(tmp_path):
    """The checker itself: relative, from-package, plain and importlib imports are all found."""
    probe = PKG / "comparison" / "_probe_for_test.py"
    probe.write_text("from .. import api\nfrom ..studies import spec\nimport nh_mujoco.cli\n"
                     "def f():\n    import importlib\n    return importlib.import_module('nh_mujoco.thesis')\n")
    try:
        found = {t for _, t, _ in imports_of(probe)}
    finally:
        probe.unlink()
    assert found == {"nh_mujoco.api", "nh_mujoco.studies.spec", "nh_mujoco.cli", "nh_mujoco.thesis"}
