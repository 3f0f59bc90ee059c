"""MISRA C:2012 findings (cppcheck's misra addon) on the generated R-50 C against the deviation
record docs/misra/r50_pitch.json: no rule may appear that is not recorded for a file, and no
recorded count may grow."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from nacgen.errors import BuildError
from nacgen.verify import misra

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated" / "r50_pitch"
RECORD = ROOT / "docs" / "misra" / "r50_pitch.json"
MARKDOWN = RECORD.with_suffix(".md")
REGENERATE = misra.regenerate_command("r50_pitch")
RATIONALE = misra.load_rationale(RECORD.parent)


def _require_cppcheck() -> None:
    if shutil.which("cppcheck") is None:
        pytest.skip("cppcheck is not installed (CI installs it: apt-get install -y cppcheck)")


@pytest.fixture(scope="module")
def record() -> dict:
    return json.loads(RECORD.read_text())


@pytest.fixture(scope="module")
def current() -> dict[str, dict[str, int]]:
    _require_cppcheck()
    return misra.analyse(GENERATED)


def _describe(record: dict) -> str:
    return (f"record made with {record['tool']}, this is {misra.cppcheck_version()}; "
            f"if the change is intended, regenerate: {REGENERATE}")


def test_every_analysed_file_is_recorded(record, current):
    assert set(current) <= set(record["files"]), _describe(record)
    analysed = {p.name for p in misra.misra_files(GENERATED)}
    assert analysed <= set(record["files"]) <= analysed | {p.name for p in GENERATED.glob("*.h")}


def test_no_rule_appears_that_is_not_recorded(record, current):
    new = misra.compare(record["files"], current).new
    assert new == [], "\n".join(f"{f}: rule {r} ({n}x) not in the record" for f, r, n in new) \
        + "\n" + _describe(record)


def test_no_recorded_count_grows(record, current):
    grown = misra.compare(record["files"], current).grown
    assert grown == [], "\n".join(f"{f}: rule {r} {old} -> {now}" for f, r, old, now in grown) \
        + "\n" + _describe(record)


def test_markdown_record_matches_the_counts(record):
    assert MARKDOWN.read_text() == misra.render_markdown(record, REGENERATE, RATIONALE), \
        f"docs/misra/r50_pitch.md is not rendered from the .json: {REGENERATE}"


def test_the_addon_reports_known_violations(tmp_path):
    """A snippet with goto, malloc and an unbraced loop: the addon runs and the parse counts."""
    _require_cppcheck()
    src = tmp_path / "bad.c"
    src.write_text("#include <stdlib.h>\n"
                   "int f(int x) {\n"
                   "  int i;\n"
                   "  double* p = malloc(8);\n"
                   "  for (i = 0; i < 3; ++i) x += i;\n"
                   "  if (x > 0) { goto out; }\n"
                   "  free(p);\n"
                   "out:\n"
                   "  return x;\n"
                   "}\n")
    counts = misra.rule_counts(misra.run_cppcheck([src]))
    assert set(counts) == {"bad.c"}
    for rule in ("15.1", "15.6", "21.3"):
        assert counts["bad.c"].get(rule, 0) >= 1, (rule, counts)
    assert not list(tmp_path.glob("*.dump")), "cppcheck wrote beside the sources"


def test_compare_finds_new_rules_and_growth():
    recorded = {"a.c": {"10.3": 5, "15.5": 2}}
    same = misra.compare(recorded, {"a.c": {"10.3": 5, "15.5": 1}})
    assert same.ok
    result = misra.compare(recorded, {"a.c": {"10.3": 6, "21.3": 1}, "b.c": {"2.2": 1}})
    assert result.new == [("a.c", "21.3", 1), ("b.c", "2.2", 1)]
    assert result.grown == [("a.c", "10.3", 5, 6)]
    assert not result.ok


def test_parse_output_rejects_failed_analysis():
    good = "x.c|3|style|misra-c2012-15.1|Text of MISRA C:2012 rule 15.1 not available\n"
    info = "nofile|0|information|toomanyconfigs|Too many #ifdef configurations\n"
    assert misra.parse_output(good + info) == [
        misra.CppcheckFinding("x.c", 3, "style", "misra-c2012-15.1")]
    with pytest.raises(BuildError, match="syntaxError"):
        misra.parse_output("x.c|1|error|syntaxError|syntax error\n")
    with pytest.raises(BuildError, match="Did not find addon"):
        misra.parse_output("Did not find addon misra.py\n")
    with pytest.raises(BuildError, match="did not read the rules file"):
        misra.parse_output("x.c|3|style|misra-c2012-15.1|misra violation (use --rule-texts=<file>"
                           " to get proper output)\n")


def test_every_recorded_rule_has_a_rationale(record):
    rules = {r for counts in record["files"].values() for r in counts}
    assert rules <= set(RATIONALE)
    with pytest.raises(BuildError, match="no rationale for rule"):
        misra.render_markdown({**record, "files": {"x.c": {"99.9": 1}}}, REGENERATE, RATIONALE)
