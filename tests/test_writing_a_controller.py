"""docs/writing_a_controller.md: every command of the tutorial runs (from a copy of examples/) and
prints what the tutorial shows (``[...]`` there stands for a wall time)."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from nh_mujoco import cli

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "writing_a_controller.md"


def console_blocks(text: str) -> list[tuple[str, list[str]]]:
    """(command, expected output lines) of every ``$ nh-mujoco ...`` line of the ```console blocks."""
    out: list[tuple[str, list[str]]] = []
    for block in re.findall(r"```console\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            if line.startswith("$ "):
                out.append((line[2:], []))
            elif out:
                out[-1][1].append(line)
    return out


def matches(expected: str, actual: str) -> bool:
    pattern = ".*".join(re.escape(part) for part in expected.split("[...]"))
    return re.fullmatch(pattern, actual) is not None


def test_the_tutorial_lists_its_commands():
    commands = [c for c, _ in console_blocks(DOC.read_text())]
    assert len(commands) >= 9 and all(c.startswith("nh-mujoco ") for c in commands)
    kinds = {c.split()[1] for c in commands}
    assert {"run", "compare", "render", "sweep", "sweep-report"} <= kinds


@pytest.mark.slow
def test_every_command_of_the_tutorial_prints_what_it_shows(tmp_path, monkeypatch, capsys):
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    for command, expected in console_blocks(DOC.read_text()):
        argv = shlex.split(command)[1:]
        rc = cli.main(argv)
        out, err = capsys.readouterr()
        want_error = bool(expected) and expected[0].startswith("nh-mujoco: error:")
        assert rc == (2 if want_error else 0), (command, err)
        actual = (err if want_error else out).splitlines()
        assert len(actual) == len(expected), (command, actual)
        for e, a in zip(expected, actual, strict=True):
            assert matches(e, a), (command, e, a)


@pytest.mark.slow
def test_the_python_example_of_the_tutorial_converges(tmp_path, monkeypatch):
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    (code,) = [b for b in re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S) if "import nh_mujoco" in b]
    scope: dict = {}
    exec(compile(code, str(DOC), "exec"), scope)
    assert scope["run"].run(0).status == "converged"
