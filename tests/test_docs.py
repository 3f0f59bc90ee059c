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


def test_a_result_key_that_names_nothing_is_an_error():
    ext = _results_extension()
    data = [{"scenario": "a", "nn": True, "x": 1.0}, {"scenario": "a", "nn": False, "x": 2.0}]
    assert ext.lookup(data, "scenario=a,nn=false.x", "here") == 2.0
    with pytest.raises(ext.ExtensionError, match="matches 2 entries"):
        ext.lookup(data, "scenario=a.x", "here")
    with pytest.raises(ext.ExtensionError, match="no 'y'"):
        ext.lookup(data, "scenario=a,nn=true.y", "here")


def test_no_page_holds_a_hand_copied_measured_table():
    ext = _results_extension()
    headers = ["| " + " | ".join(ext.VALIDATION_HEADER) + " |",
               "| metric (deg) | p50 | p95 | p99 | max |",
               "| " + " | ".join(ext.MARGINS_HEADER).strip() + " |"]
    for page in (ROOT / "docs").glob("*.md"):
        text = page.read_text()
        assert not [h for h in headers if h in text], page.name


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
    assert (out / "docs" / "cli.html").read_text().count("usage: nacgen") > 10
    assert "nacgen.controller.step" in (out / "docs" / "api" / "controller.html").read_text()
