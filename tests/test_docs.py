"""The documentation: the site builds with warnings as errors, its measured tables come
from the committed result files, and no file cites a document the repository lacks."""

from __future__ import annotations

import copy
import fnmatch
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: A cited document: a path or file name ending in .md, .rst or .pdf, or the bare name of a
#: notes file (``READING-NOTES``, ``DESIGN-NOTES``).
CITATION = re.compile(r"(?<![\w./<>-])((?:\.{1,2}/)?[\w*][\w./<>*-]*\.(?:md|rst|pdf)"
                      r"|\b(?:[A-Z]+-)+NOTES\b)(?![\w-])")
#: Not a citation: an attribute (``self.md.x``, ``self.md =``) or a dotted module name
#: (``docutils.parsers.rst``), or a file a test writes (``folder / "notes.md"``).
NOT_CITATION = (re.compile(r"\w+\.md(\.\w|\s*=[^=])|\w+(\.\w+)+\.rst\b"),
                re.compile(r"/ [\"']$"))
#: This file: its citations are the check's own examples, of missing documents too.
OWN_EXAMPLES = "tests/test_docs.py"
#: Placeholders in a cited path (``docs/validation/NAME/summary.md``): any one name.
PLACEHOLDER = re.compile(r"<[^>]+>|\b(NAME|DESIGN|SCENARIO)\b")


def repository_files(root: Path) -> list[str]:
    """The repository's files, as git tracks them (a clean clone's), relative, posix."""
    if (root / ".git").exists():
        out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True,
                             check=True)
        return [p for p in out.stdout.decode().split("\0") if p and (root / p).exists()]
    skip = {".git", ".venv", "__pycache__", "_build"}
    return [p.relative_to(root).as_posix() for p in root.rglob("*")
            if p.is_file() and not skip & set(p.relative_to(root).parts)]


def resolves(token: str, where: str, files: set[str]) -> bool:
    """Whether a cited document exists: relative to the citing file, to the repository
    root or to docs/; a bare file name anywhere in the repository."""
    pattern = PLACEHOLDER.sub("*", token)
    if "/" not in pattern:
        names = {f.rsplit("/", 1)[-1] for f in files}
        return any(fnmatch.fnmatchcase(n, pattern) for n in names) or any(
            fnmatch.fnmatchcase(n, pattern + ".md") for n in names)
    for base in (os.path.dirname(where), "", "docs"):
        candidate = os.path.normpath(os.path.join(base, pattern)).replace(os.sep, "/")
        if any(fnmatch.fnmatchcase(f, candidate) for f in files):
            return True
    return False


def missing_citations(root: Path) -> list[str]:
    """``path:line: token`` for every cited document that is not in the repository."""
    files = repository_files(root)
    present = set(files)
    found = []
    for name in files:
        if name.startswith("generated/") or name == OWN_EXAMPLES:
            continue
        try:
            text = (root / name).read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # a binary file cites nothing
        for match in CITATION.finditer(text):
            token = match.group(1)
            if NOT_CITATION[0].match(text, match.start()) or NOT_CITATION[1].search(
                    text[max(0, match.start() - 3):match.start()]):
                continue
            if not resolves(token, name, present):
                line = text.count("\n", 0, match.start()) + 1
                found.append(f"{name}:{line}: {token}")
    return found


def test_no_file_cites_a_document_the_repository_lacks():
    assert missing_citations(ROOT) == []


def test_the_citation_check_finds_a_missing_document(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "page.md").write_text("see [it](other.md)\n")
    (tmp_path / "docs" / "other.md").write_text("x\n")
    (tmp_path / "docs" / "validation" / "r50").mkdir(parents=True)
    (tmp_path / "docs" / "validation" / "r50" / "page.md").write_text("x\n")
    (tmp_path / "mod.py").write_text(
        '"""As READING-NOTES says; docs/page.md and docs/validation/NAME/page.md."""\n'
        'self.md = 1\npath = folder / "scratch.md"\nimport docutils.parsers.rst\n'
        "# the notes: shared/paper/notes.md\n")
    assert missing_citations(tmp_path) == ["mod.py:1: READING-NOTES",
                                           "mod.py:5: shared/paper/notes.md"]


# --- the measured tables ---------------------------------------------------------------

def _results_extension():
    spec = importlib.util.spec_from_file_location("nacgen_results",
                                                  ROOT / "docs" / "_ext" / "nacgen_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_validation_table_is_the_summary():
    ext = _results_extension()
    runs = json.loads((ROOT / "docs/validation/r50_pitch/summary.json").read_text())
    rows = {row[0]: row for row in ext.validation_rows(runs)}
    assert len(rows) == len(runs) // 2
    on = next(r for r in runs if r["scenario"] == "nominal" and r["nn"])
    assert rows["nominal"][2] == format(on["rms_ideal_error"], ".3g")
    changed = copy.deepcopy(runs)
    next(r for r in changed if r["scenario"] == "nominal" and r["nn"])["rms_ideal_error"] = 7.25
    assert ext.validation_rows(changed)[0][2] == "7.25"
    unhealthy = next(r for r in runs if not r["healthy"])
    assert ext.healthy_text(unhealthy).startswith("no: ")


def test_the_montecarlo_and_margins_tables_are_the_results():
    ext = _results_extension()
    summary = json.loads((ROOT / "docs/montecarlo/r50_pitch/summary.json").read_text())
    header, rows = ext.montecarlo_rows(summary)
    assert header[0] == f"metric ({summary['unit']})"
    assert [r[0] for r in rows] == summary["error_metrics"]
    assert rows[0][4] == format(summary["metrics"][rows[0][0]]["max"], ".3g")
    on, off = (json.loads((ROOT / f"docs/margins/r50_pitch_{k}.json").read_text())
               for k in ("nn", "no-nn"))
    table = ext.margins_rows(on, off)
    assert table[0][1].startswith(format(on["delay_margin_s"], ".3g") + " s")
    assert table[1][3] == str(off["runs"])
    assert format(off["linear_delay_margin_s"], ".6g") in table[2][1]


def test_the_options_table_is_the_benchmark_file():
    """docs/extensions.md's cost table: each row of benchmarks/options.json, the change
    against the committed design computed from its instructions."""
    ext = _results_extension()
    record = json.loads((ROOT / "benchmarks" / "options.json").read_text())
    rows = ext.options_rows(record)
    assert [r[0] for r in rows] == [o["option"] for o in record["options"]]
    first, q = record["options"][0], record["options"][5]
    assert rows[0][1] == format(first["instructions_per_step"], ".0f")  # no change shown
    change = 100 * (q["instructions_per_step"] / first["instructions_per_step"] - 1)
    assert rows[5][1] == f"{q['instructions_per_step']:.0f} ({change:+.1f} %)"
    assert rows[5][2:] == [str(q["n_instructions"]), str(q["state"])]


def test_the_target_table_is_the_reports():
    ext = _results_extension()
    folder = ROOT / "docs" / "target" / "r50_pitch"
    reports = {tuple(p.stem.rsplit("-", 1)): json.loads(p.read_text())
               for p in folder.glob("*.json") if not p.stem.endswith("-exact")}
    assert ("cortex-m4f", "float") in reports
    header, rows = ext.target_rows(reports, {})
    column = header.index("cortex-m4f float")
    report = reports[("cortex-m4f", "float")]
    cells = {row[0]: row[column] for row in rows}
    assert cells["stack, static bound / measured (B)"] == (
        f"{report['stack_bytes']} / {report['stack']['measured_bytes']}")
    assert cells["controller objects, text / rodata / data / bss (B)"].startswith(
        f"{report['text_bytes']} / ")
    changed = copy.deepcopy(report)
    changed["stack_bytes"] = 4321
    header, rows = ext.target_rows({("cortex-m4f", "float"): changed},
                                   {("cortex-m4f", "float"): {"pil_bit_identical": True}})
    cells = {row[0]: row[1] for row in rows}
    assert cells["stack, static bound / measured (B)"].startswith("4321 / ")
    assert cells["bit for bit with --exact"] == "yes"


def test_a_changed_result_file_changes_the_built_page(tmp_path):
    """A number is the file's when the page is built: the same build, after the file
    changed, shows the new value (Sphinx reads the page again: the role notes the file)."""
    src = tmp_path / "src"
    (src / "docs").mkdir(parents=True)
    (src / "docs" / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(ROOT / 'docs' / '_ext')!r})\n"
        "extensions = ['myst_parser', 'nacgen_results']\nroot_doc = 'docs/index'\n"
        "exclude_patterns = ['out', 'doctrees']\n")
    (src / "docs" / "index.md").write_text(
        "# T\n\nThe step takes {result}`r.json:runs.kind=c.us|.3g` us; "
        "{result}`r.json:flags` and {result}`r.json:ok`; {result}`r.json:s|.3g*1000` ms.\n")

    def build(us: float) -> str:
        (src / "r.json").write_text(json.dumps(
            {"runs": [{"kind": "c", "us": us}, {"kind": "py", "us": 9.0}],
             "flags": ["a", "b"], "ok": True, "s": 0.00525}))
        run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html",
                              "-d", "doctrees", "-c", "docs", ".", "out"],
                             cwd=src, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr[-2000:]
        return (src / "out" / "docs" / "index.html").read_text()

    first = build(1.2345)
    assert ">1.23<" in first and ">a, b<" in first and ">yes<" in first and ">5.25<" in first
    assert ">7.25<" in build(7.25)


def test_a_result_key_that_names_nothing_is_an_error():
    ext = _results_extension()
    data = [{"scenario": "a", "nn": True, "x": 1.0}, {"scenario": "a", "nn": False, "x": 2.0}]
    assert ext.lookup(data, "scenario=a,nn=false.x", "here") == 2.0
    with pytest.raises(ext.ExtensionError, match="matches 2 entries"):
        ext.lookup(data, "scenario=a.x", "here")
    with pytest.raises(ext.ExtensionError, match="no 'y'"):
        ext.lookup(data, "scenario=a,nn=true.y", "here")
    runs = {"worst": [{"plant.M_q": 0.7, "scenario": "delay-0.06"}], "a": {"b": [3, 4]}}
    assert ext.lookup(runs, "worst.0.plant.M_q", "here") == 0.7
    assert ext.lookup(runs, "worst.scenario=delay-0.06.plant.M_q", "here") == 0.7
    assert ext.lookup(runs, "a.b.1", "here") == 4


def test_no_page_holds_a_hand_copied_measured_table():
    ext = _results_extension()
    headers = ["| " + " | ".join(ext.VALIDATION_HEADER) + " |",
               "| metric (deg) | p50 | p95 | p99 | max |",
               "| " + " | ".join(ext.MARGINS_HEADER).strip() + " |"]
    for page in (ROOT / "docs").glob("*.md"):
        text = page.read_text()
        assert not [h for h in headers if h in text], page.name


# --- no retyped number -----------------------------------------------------------------

#: The pages of measured results: every number on them is rendered from a result file (a
#: ``{result}`` role or a table directive), but those :data:`NOT_MEASURED` and
#: :data:`INPUTS` name.
MEASURED_PAGES = ("docs/design-quality.md", "docs/performance.md", "docs/target.md",
                  "docs/reliability.md", "docs/validation.md", "docs/margins.md",
                  "docs/montecarlo.md", "README.md", "docs/extensions.md",
                  "design/README.md")
#: Where no number is a measurement: fenced blocks (commands, code, directives), code spans
#: (commands, keys, file names, values of a design file), ``{result}`` roles, link targets.
NOT_TEXT = re.compile(r"^[ \t]*(`{3,}|:{3,}).*?^[ \t]*\1[ \t]*$|\{result\}`[^`]*`|`[^`]+`"
                      r"|\]\([^)]*\)",
                      re.S | re.M)
#: A numeral: digits, with thousands commas, a fraction and an exponent.
NUMERAL = re.compile(r"(?<![\w.])\d(?:,?\d)*(?:\.\d+)?(?:e[-+]?\d+)?(?![\w]|-[a-z])", re.I)
#: Numbers that are not measurements on any page: an equation number ``(27)``, an issue's
#: number, a name with digits (``R-50``, ``SHA-256``, ``MISRA C:2012``), a rule's,
#: a status bit's, a release of nacgen or Python, a stated bound (a goal or a limit: ``<= 0.3``,
#: ``+-50 %``).
NOT_MEASURED = re.compile(r"\(\d{1,2}\)|\bissues? \d+|\b[A-Za-z]+[-:]\d+\b"
                          r"|(?:<=|>=|<|>|\+-) ?\d[\d.,]*"
                          r"|\b[Rr]ules? \d+(?:\.\d+)?(?:(?:/|, | and | or )\d+(?:\.\d+)?)*"
                          r"|\bstatus \d+"
                          r"|\b(?:nacgen|Python) \d+(?:\.\d+)+")
#: Per page, the numbers stated as inputs, verbatim: design parameters, the parameters of a
#: test, documented constants (``nacgen.limits``' bounds are stated by ``limits.STATED``).
INPUTS: dict[str, tuple[str, ...]] = {
    "docs/design-quality.md": (   # the tuner's settings and the targets' own numbers
        "(6 significant digits)", "(each set scaled by one factor, 0.5-2x)",
        "beyond 5 % of the samples", "(late/early above 1.2)", "last 60 s",
        "within 10 s", "600 s run: last 100 s within 1.2x of the first", "the 600 s run"),
    "docs/margins.md": (   # the searches' settings, and the unit circle
        "Extra delays of 0, T_s, 2 T_s", "(1024 RK4 substeps", "(default T_s / 10",
        "scanned geometrically from 1 over 0.01..100 and bisected to 0.2 %",
        "at 0.5 s", "(default 60)", "a chunk of 32 scan points", "(`--factor`, default 3)",
        "the 3x rule", "= 1/|L|", "z = 1", "crosses 1 twice"),
    "docs/montecarlo.md": (   # the campaigns' settings
        "250 runs by default", "OpenBLAS threads 1", "95 % Clopper-Pearson", "(default 3;",
        "10,000 runs of 20 s, seed 1", "chunks of 250", "| 2 workers | 1 worker |"),
    "docs/validation.md": ("over a hold's last 60 s", "for at most 5 % of the run",
                           "(T_s = 0.01 s)"),
    "README.md": ("0.03 s input delay", "| 3 |", "| 2 |", "| 1 |", "(removed in 0.3)",
                  "0.1's spelling", "0.1's convention", "exits 1", "exit code 2"),
    "docs/target.md": (   # the float epsilons, the exception frame, the board's clock
        "(8 float epsilons)", "26 words with the FP context", "the 25 MHz clock",
        "below 3 KB"),
    "docs/extensions.md": (   # the keys' defaults and limits, counts of the text, citations
        "within 1e12 in 1-norm", "r - 1", "r + 1", "at most 1 s", "Praly 1992", "Control*, 2013",
        "Def. 11.3", "set to 0", "in [0, 1]", "(1 when neither", "default 10", "`hold_ramp` 1 s",
        "returned to 0", "Kokotovic 1983", "TAC 32(2), 1987", "Networks 20(11), 2009",
        "if H0 = 0", "its poles, 20-28 rad/s", "k - 1", "default 1", "T_q^2",
        "n2 = 10: 12 entries", "at most 1000 samples", "34(2), 2011", "T_q / 2",
        "(1 for a recorded point, 0 for a", "at most 50", "0 (the default)", "n2 + 2",
        "rows of 5 and 20 samples"),
    "design/README.md": (   # the designs' parameters, the runs' settings, the list's items
        "r = 3, 0.03 s delay", "r = 2", "r = 1", "1 when every target", "1. **", "2. **",
        "3. **", "4. **", "5. **", "6. **", "7. **", "8. **", "9. **", "10. **", "11. **",
        "b0 = 1/tau = 25", "b0 = 10 and b0 = 40", "b0 = 25,", "b0 = 1, a = 0", "about 1.5 s",
        "(omega 2.5, zeta 0.8) against 0.03 s", "omega 3 rad/s", "roll 0.25 s",
        "2-3x the fastest", "[-6, -8, -10]", "[-20 .. -28] (2-2.8x)", "[-5.1, -7.7]",
        "[-16.7 .. -21.2] (2.2-2.8x)", "-8 and -25 (3.1x)", "at 0.2 deg", "20 s error",
        "below 1.2", "above 1.2", "k of 1 and 2", "600 s", "k = 3 on", "0.2 s delay",
        "k = 5.07", "k = 6 and 8", "k = 0.126", "k = 0.001", "k = 0.1 pins", "a bound of 5",
        "k = 0", "3 T_s", "(R-50 0.03 s, pendulum and roll 0.02", "d = 0.01 and 0.05 s",
        "8-11 sigmoids (R-50 10; pendulum 11 after tuning, from 8; roll 8)",
        "seed 1, the default", "100 evaluations", "k 2 -> 5.07", "60 evaluations with one",
        "(45 of 60 evaluations", "3 and 6 deg held 60 s, then 0",
        "-0.35 rad, for the 120 s after", "last 30 s", "`hold_time` 5 (ramp 1 s)",
        "4 s (ramp 1 s)", "4.5 s with a 0.5 s ramp", "hold 4 s", "`gamma_w` 0.35", "at 10 deg",
        "for 120 s within 0.35 rad", "of the 120 (", "0 = none",
        # the [uncertainty] sections' ranges
        "`nominal`, 20 s", "tau 0.03-0.05 s around 0.04",
        "delay 0.02-0.06 s (2/3 to 2x the designed-for 0.03",
        "0.1 deg on theta and 0.5 deg/s on q", "around 60 rad/s truncated to 30-150",
        "deg, 13 s", "damping 0.5-1.5x", "normal(1, 0.1) truncated to 0.7-1.3",
        "delay 0.01-0.03 s", "noise up to 0.1 deg, 0.5 deg/s", "deg/s, 10 s", "L_pp 0.5-1.5x",
        "normal(1.8, 0.2) clipped to 1.2-2.0 rad", "noise up to 0.5 deg/s"),
    "docs/reliability.md": (   # the tests' parameters and the documented tolerances
        "100,000 random states", "NaN, +-inf, +-1e308", "hypothesis (300 examples)",
        "NaN, +-inf, +-1e308, subnormals, 0 and +-1e12", "the 20 s nominal closed loop",
        "(to 1e-12)", "600 s of repeated steps and 60 s", "the last 100 s tracking within 3x",
        "calls of 100,000 steps"),
}


def stated_inputs(page: str) -> tuple[str, ...]:
    """The phrases of ``page`` that state an input, not a measurement."""
    from nacgen import limits

    bounds = tuple(limits.STATED.values()) if page == "docs/reliability.md" else ()
    return INPUTS.get(page, ()) + bounds


def retyped_numbers(text: str, inputs: tuple[str, ...] = ()) -> list[str]:
    """``line: number`` for every numeral of a measured page's ``text`` that no result file
    renders: outside code, roles and directives, not an input or an equation number."""
    def blank(match: re.Match) -> str:
        return "\n" * match.group(0).count("\n") or " "

    for phrase in sorted(inputs, key=len, reverse=True):
        text = re.sub(r"\s+".join(map(re.escape, phrase.split())), blank, text)
    text = NOT_MEASURED.sub(blank, NOT_TEXT.sub(blank, text))
    return [f"{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
            for m in NUMERAL.finditer(text)]


@pytest.mark.parametrize("page", MEASURED_PAGES)
def test_no_measured_number_is_retyped(page):
    assert retyped_numbers((ROOT / page).read_text(encoding="utf-8"),
                           stated_inputs(page)) == [], page


def test_the_scanner_finds_a_retyped_number():
    page = "docs/performance.md"
    text = (ROOT / page).read_text(encoding="utf-8")
    role = "{result}`benchmarks/results.json:ctypes_step_us`"
    assert role in text
    shown = format(json.loads((ROOT / "benchmarks/results.json").read_text())
                   ["ctypes_step_us"], ".3g")
    retyped = text.replace(role, shown, 1)
    line = text[:text.index(role)].count("\n") + 1
    assert retyped_numbers(retyped, stated_inputs(page)) == [f"{line}: {shown}"]
    assert retyped_numbers("as (27) says, issue 21 on R-50: `--runs 10000`, {result}`f:k`,"
                           " [a](b/2.md)\n```\n3.5\n```\nn1 <= 100 and 0.25 s",
                           ("n1 <= 100",)) == ["5: 0.25"]


def test_the_api_reference_has_a_page_per_subpackage():
    import pkgutil

    import nacgen

    packages = {m.name for m in pkgutil.iter_modules(nacgen.__path__) if m.ispkg}
    pages = {p.stem for p in (ROOT / "docs" / "api").glob("*.rst")} - {"index"}
    index = (ROOT / "docs" / "api" / "index.rst").read_text()
    assert pages == packages | {"nacgen"}
    assert all(f"   {name}\n" in index for name in pages)


# --- the build -------------------------------------------------------------------------

def test_the_documentation_builds_without_a_warning(tmp_path):
    """``sphinx-build -W -n``: a warning, a broken link or reference, a result file that
    lacks a number the pages show, fails; the tables carry the committed numbers."""
    out = tmp_path / "html"
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-n", "-q", "-b", "html",
                          "-d", str(tmp_path / "doctrees"), "-c", "docs", ".", str(out)],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-4000:]
    validation = (out / "docs" / "validation.html").read_text()
    for name in ("r50_pitch", "pendulum", "roll_rate"):
        runs = json.loads((ROOT / f"docs/validation/{name}/summary.json").read_text())
        for run_ in runs:
            assert f"<p>{format(run_['rms_ideal_error'], '.3g')}</p>" in validation
    summary = json.loads((ROOT / "docs/montecarlo/r50_pitch/summary.json").read_text())
    montecarlo = (out / "docs" / "montecarlo.html").read_text()
    assert f">{summary['healthy']}<" in montecarlo
    bench = json.loads((ROOT / "benchmarks/results.json").read_text())
    performance = (out / "docs" / "performance.html").read_text()
    assert f">{format(bench['ctypes_step_us'], '.3g')}<" in performance
    report = json.loads((ROOT / "docs/target/r50_pitch/cortex-m4f-float.json").read_text())
    assert f"<p>{report['stack_bytes']} / " in (out / "docs" / "target.html").read_text()
    assert (out / "docs" / "cli.html").read_text().count("usage: nacgen") > 10
    assert "nacgen.controller.step" in (out / "docs" / "api" / "controller.html").read_text()
