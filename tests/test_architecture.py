"""Imports flow one way: kinematics <- controllers <- ideal <- servo <- physics.  Controllers, the
kinematic models and the ideal simulator must not load MuJoCo (or anything of the physics side)."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "nh_mujoco"
LAYERS = {"kinematics": 0, "controllers": 1, "ideal": 2, "servo": 3, "physics": 4, "comparison": 5, "rendering": 5,
          "studies": 6}


def test_kinematic_side_does_not_load_mujoco():
    code = ("import sys, nh_mujoco.controllers, nh_mujoco.ideal, nh_mujoco.kinematics.chained, nh_mujoco.servo;"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control')"
            " or m.startswith('nh_mujoco.physics'));"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the kinematic side imported: {out}"


def test_no_upward_imports_between_layers():
    for layer, rank in LAYERS.items():
        for path in (PKG / layer).rglob("*.py") if (PKG / layer).is_dir() else []:
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.ImportFrom) and node.module:
                    names = [node.module]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                for name in names:
                    parts = name.split(".")
                    if parts[0] == "nh_mujoco" and len(parts) > 1 and parts[1] in LAYERS:
                        assert LAYERS[parts[1]] <= rank, f"{path.relative_to(PKG)} imports {name} (upward)"
