"""The README's replay commands and Python examples run as written (in a temporary directory)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from nh_mujoco.cli import main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def block_after(heading: str, lang: str) -> str:
    part = README.split(heading, 1)[1]
    m = re.search(rf"```{lang}\n(.*?)```", part, re.S)
    assert m, f"no {lang} block after {heading!r}"
    return m.group(1)


def commands(block: str) -> list[list[str]]:
    joined = block.replace("\\\n", " ")
    return [shlex.split(line.split("  #")[0]) for line in joined.splitlines() if line.strip()]


def test_the_replay_commands_run_and_replay_bit_for_bit(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for argv in commands(block_after("### Replaying a run", "bash")):
        assert argv[0] == "nh-mujoco"
        assert main(argv[1:]) == 0, capsys.readouterr().err
    a = (tmp_path / "runs/car_noisy/trajectory.csv").read_bytes()
    assert a == (tmp_path / "runs/car_again/trajectory.csv").read_bytes()
    assert a != (tmp_path / "runs/car_slow/trajectory.csv").read_bytes()


@pytest.mark.parametrize("heading", ["One run's whole configuration is a `RunConfig`"])
def test_the_python_examples_run(heading, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    import nh_mujoco
    exec(compile(block_after(heading, "python"), "README.md", "exec"), {"nh_mujoco": nh_mujoco})
    out = capsys.readouterr().out.split()
    assert len(out[0]) == 16 and out[3] == "2.0"
