"""What the study tests share (tests/test_studies.py, tests/test_study_scale.py): study files and helpers."""

from pathlib import Path

import pandas as pd

from nh_mujoco.studies import execute, store

TINY = """
[study]
name = "tiny"
[base]
vehicle = "car"
controller = "homogeneous_tv"
t_final = 2.0
dt = 0.01
[initial]
coords = "chained"
points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]
[grid]
friction = [0.1, 1.0]
"""

MIXED = """
seeds = {count = 2, first = 5}
[study]
name = "mixed"
[base]
vehicle = "unicycle"
controller = "aicardi"
t_final = 1.0
[initial]
coords = "physical"
points = [[-1.0, 1.0, 2.0], [0.5, 0.5, 0.0]]
[grid]
latency = [0, 2]
friction = [0.3, 1]
[[zip]]
noise.x = [0.0, 0.001]
noise.theta = [0.0, 0.002]
[sample]
n = 3
seed = 11
wheel_kv = {dist = "uniform", low = 2.0, high = 6.0}
gamma = {dist = "choice", values = [0.5, 1.0]}
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def frame(root: Path) -> pd.DataFrame:
    """Rows of a results dir, sorted by run-id, without the non-deterministic column."""
    df = store.ResultStore(root).read()
    df = df.drop(columns=list(execute.NONDETERMINISTIC)).sort_values("run_id").reset_index(drop=True)
    return df[sorted(df.columns)]
