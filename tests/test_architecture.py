"""The shape of the library: free of the committed plants' names, small functions.

The committed designs are examples of the method; the library in ``nacgen/`` must work
for any plant, so it may not name one (the bundled example's file name aside: that is
data, :data:`nacgen.cli.BUNDLED_DESIGN`). A long function hides several jobs: none of
``nacgen/`` is longer than :data:`MAX_FUNCTION_LINES`.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys

from nacgen.design.spec import load_design
from tests.helpers import ROOT

LIBRARY = ROOT / "nacgen"
#: Words that name a committed plant or its domain (file names such as r50_pitch.toml
#: are words joined by underscores, which the word boundaries leave out).
PLANT_WORDS = re.compile(r"\b(helicopter|pendulum|R-?50|missile|roll[ -]rate|wing[ -]rock|"
                         r"flight)\b", re.IGNORECASE)
#: The longest function of the library, in lines (docstring included).
MAX_FUNCTION_LINES = 80


def _library_files(*suffixes: str):
    for path in sorted(LIBRARY.rglob("*")):
        if path.suffix in suffixes and "headers" not in path.relative_to(LIBRARY).parts:
            yield path


def test_the_library_names_no_plant():
    hits = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
            for path in _library_files(".py", ".c", ".h", ".toml", ".ld")
            for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
            if PLANT_WORDS.search(line)]
    assert not hits, "\n".join(hits)


def test_the_plant_word_pattern_finds_what_it_should():
    """The pattern itself: it must not be a test that can never fail."""
    assert PLANT_WORDS.search("the committed helicopter design")
    assert PLANT_WORDS.search("R-50's recover-0")
    assert not PLANT_WORDS.search('BUNDLED_DESIGN = "r50_pitch.toml"')


def test_the_tests_readme_names_every_test_file():
    """tests/README.md says what each group guards against: a new file must be placed."""
    readme = (ROOT / "tests" / "README.md").read_text(encoding="utf-8")
    unnamed = [p.name for p in sorted((ROOT / "tests").glob("*.py"))
               if p.name != "__init__.py" and f"`{p.name}`" not in readme]
    assert not unnamed, f"tests/README.md does not name {', '.join(unnamed)}"


def _long_functions(tree: ast.AST, limit: int) -> list[tuple[str, int, int]]:
    return [(node.name, node.lineno, node.end_lineno - node.lineno + 1)
            for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > limit]


def test_no_function_of_the_library_is_longer_than_the_limit():
    long = [f"{path.relative_to(ROOT)}:{line} {name}: {length} lines"
            for path in _library_files(".py")
            for name, line, length in _long_functions(
                ast.parse(path.read_text(encoding="utf-8")), MAX_FUNCTION_LINES)]
    assert not long, "\n".join(long)


def test_the_length_check_sees_a_long_function():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    assert _long_functions(ast.parse(f"def f():\n{body}\n"), MAX_FUNCTION_LINES) == [
        ("f", 1, MAX_FUNCTION_LINES + 1)]


#: The study scripts that moved from design/ to design/studies/ (a thin file at the old path).
MOVED_STUDIES = ("compare_options.py", "sweep_r50.py", "tradeoff.py")


def test_design_holds_design_files_and_the_studies_their_own_folder():
    """design/: design files (TOML, plant modules; tune-start/, the designs before tuning),
    the 0.1 table, its README, studies/ and
    the thin files at the studies' old paths; nothing else."""
    design = ROOT / "design"
    others = sorted(p.name for p in design.iterdir()
                    if not (p.suffix == ".toml" or p.name.endswith("_plant.py")
                            or p.name in ("README.md", "studies", "tune-start", "__pycache__")))
    assert others == sorted(MOVED_STUDIES)
    for name in MOVED_STUDIES:
        assert (design / "studies" / name).is_file()
        assert len((design / name).read_text().splitlines()) < 10  # thin: runs the new one
    starts = sorted((design / "tune-start").glob("*.toml"))  # design files: they stay
    assert starts
    for start in starts:
        spec = load_design(start)
        for ref in (spec.plant, spec.model, spec.scenarios):
            assert (start.parent / ref.rpartition(":")[0]).resolve().is_file(), (start, ref)


def test_a_study_at_its_old_path_warns_and_runs_the_new_one():
    old = subprocess.run([sys.executable, "design/tradeoff.py", "--help"], cwd=ROOT,
                         capture_output=True, text=True, check=False)
    assert old.returncode == 0, old.stderr
    assert "DeprecationWarning: design/tradeoff.py moved to design/studies/tradeoff.py" \
        in old.stderr
    new = subprocess.run([sys.executable, "design/studies/tradeoff.py", "--help"], cwd=ROOT,
                         capture_output=True, text=True, check=False)
    assert new.returncode == 0 and "Warning" not in new.stderr, new.stderr
    assert old.stdout == new.stdout and new.stdout.startswith("usage: tradeoff.py")
