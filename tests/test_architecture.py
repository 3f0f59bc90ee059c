"""The shape of the library: free of the committed plants' names, small functions.

The committed designs are examples of the method; the library in ``nacgen/`` must work
for any plant, so it may not name one (the bundled example's file name aside: that is
data, :data:`nacgen.cli.BUNDLED_DESIGN`). A long function hides several jobs: none of
``nacgen/`` is longer than :data:`MAX_FUNCTION_LINES`.
"""

from __future__ import annotations

import ast
import re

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
