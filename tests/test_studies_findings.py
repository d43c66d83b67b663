"""scripts/studies_findings.py: the sections of studies/README.md and README.md are what it writes from the
committed reports (reports/studies/*/summary.json), and what it writes says what the summaries say."""

import json
from pathlib import Path

from doc_numbers import script

ROOT = Path(__file__).resolve().parents[1]


def _script():
    return script("studies_findings")


def test_both_sections_are_what_the_script_writes_from_the_committed_reports():
    sf = _script()
    found = sf.summaries()
    assert list(found)[:5] == list(sf.ORDER)
    for path, body in ((sf.STUDIES_README, sf.findings_markdown(found)), (sf.README, sf.readme_markdown(found))):
        text = path.read_text()
        assert sf.check_docs.replace_section(text, sf.DOC_COMMAND, body) == text, (
            f"{path.name} is stale: run python scripts/studies_findings.py --write-docs")


def test_the_lines_say_what_the_summaries_say(tmp_path):
    sf = _script()
    friction = json.loads((ROOT / "reports" / "studies" / "friction" / "summary.json").read_text())
    lines = sf.study_section("friction", friction)
    assert lines[0].startswith(f"* **`friction`** ([report](../reports/studies/friction/report.md)): "
                               f"{friction['n_runs']} runs")
    for b in friction["boundaries"]:
        if b["axis"] == "friction":
            ok = sum(r["succeeded"] for r in b["rates"])
            n = sum(r["n"] for r in b["rates"])
            assert f"  * `{b['case']}`: {ok}/{n} succeed." in lines
            assert any(line.startswith(f"    * `friction`: {b['headline']}") for line in lines)
    fake = dict(friction, sweep_wall_time_s=100.0, n_rows=50)
    assert sf.study_section("x", fake)[0].endswith(", swept in 100 s of wall time (0.5 runs/s).")
    assert sf._wall(dict(friction, sweep_wall_time_s=None)) == ""
