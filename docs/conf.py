"""Sphinx configuration of the nacgen documentation.

Build from the repository root (the site's sources are the repository's own Markdown
pages, so a link between them reads the same on the site as in the repository)::

    .venv/bin/pip install -e '.[docs]'
    .venv/bin/sphinx-build -W -n -c docs . docs/_build/html

Sphinx, as python-control and acados do: myst-parser reads the Markdown pages as they are,
numpydoc the docstrings, autodoc the modules (``docs/_ext/nacgen_api.py`` lists them from
the package, so a new module cannot be left out), ``docs/_ext/nacgen_cli.py`` renders the
command line from :func:`nacgen.cli.build_parser` (its ``--help``, verbatim), and
``docs/_ext/nacgen_results.py`` the measured tables from the committed result files.
MkDocs with mkdocstrings would do the pages and the API as well, but its strict mode does
not check the docstrings' own cross-references, and the CLI and the result tables would be
plugins of another ecosystem; Sphinx does all of it with one tool and fails on any warning.
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import nacgen  # noqa: E402

project = "nacgen"
author = "the nacgen developers"
copyright = "the nacgen developers"
release = version = nacgen.__version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "nacgen_api",
    "nacgen_cli",
    "nacgen_results",
]

# The repository root is the source folder; only these files are pages of the site.
root_doc = "docs/index"
include_patterns = ["README.md", "docs/**", "design/README.md", "design/studies/sweeps.md",
                    "tests/README.md"]
exclude_patterns = [
    # Folders holding no page, left out of the search for pages (.venv alone took 10 s).
    ".venv", ".git", "generated", "nacgen", "benchmarks", "build", "dist", "*-out",
    "docs/_build/**",
    "docs/_ext/**",
    # The files the commands write: the pages render their numbers (nacgen_results).
    "docs/validation/**", "docs/montecarlo/**", "docs/margins/**", "docs/misra/**",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}

myst_enable_extensions = ["colon_fence"]   # no dollarmath: a "$" in prose stays a "$"
myst_heading_anchors = 3
# A link to a file that is no page (a design file, a source file) is a missing reference,
# which -W turns into an error; the pages name such files by their path in backticks.

# Every reference must resolve (-n), with the documented exceptions below. A reference in a
# docstring to a module constant or a helper the reference does not document (about fifty
# today) is left as text, not a failure: ``-D nacgen_strict_docstrings=1`` lists them.
nitpicky = True
nacgen_strict_docstrings = False
nitpick_ignore_regex = [
    # Type names in annotations that no inventory of this build holds.
    (r"py:.*", r"(ca|casadi|ct|np|npt)\..*"),
    (r"py:.*", r"casadi\b.*|control\b.*|numpy\b.*|distributed\b.*|dask\b.*|tomlkit\b.*"),
    (r"py:class", r"(optional|default.*|callable|array_like|array|sequence|mapping)"),
    # The standard library's (no inventory is fetched: the build runs offline).
    (r"py:.*", r"(enum|collections|typing|pathlib|dataclasses|argparse|abc|os|io)\..*"),
    # A private base class (``_Name``), which the reference leaves out.
    (r"py:class", r"nacgen\..*\._\w+"),
]

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"            # numpydoc's Parameters sections say the types
numpydoc_show_class_members = False   # autodoc lists the members once
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"nacgen {release}"
html_static_path: list[str] = []
