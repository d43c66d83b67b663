"""Write docs/run_keys.md: the run-key table of nh_mujoco.runs.keys (checked by tests/test_run_config.py).

    python scripts/run_keys_table.py
"""

from pathlib import Path

from nh_mujoco.runs.keys import keys_markdown

if __name__ == "__main__":
    path = Path(__file__).resolve().parents[1] / "docs" / "run_keys.md"
    path.write_text(keys_markdown())
    print(f"wrote {path}")
