"""The API reference: ``{nacgen-api} PACKAGE`` documents a package and every module in it.

The modules are listed from the package itself (``pkgutil``), so the reference cannot
leave a new module out; each gets a section with ``automodule`` and its members.
"""

from __future__ import annotations

import importlib
import pkgutil
import re

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles


def modules_of(package: str, shallow: bool = False) -> list[str]:
    """The package and its modules, recursively, private ones (``_name``) and the
    deprecated aliases of renamed modules (``nacgen.compat.MOVED_MODULES``) left out;
    ``shallow``: its own modules only, no subpackage."""
    from nacgen.compat import MOVED_MODULES

    root = importlib.import_module(package)
    names = [package]
    walk = pkgutil.iter_modules if shallow else pkgutil.walk_packages
    for info in walk(root.__path__, prefix=f"{package}."):
        if shallow and info.ispkg:
            continue
        if info.name in MOVED_MODULES:
            continue
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


class ApiDirective(SphinxDirective):
    """``.. nacgen-api:: nacgen.plant``: one section per module of the package
    (``:shallow:``: its own modules, not its subpackages')."""

    required_arguments = 1
    option_spec = {"shallow": directives.flag}

    def run(self) -> list[nodes.Node]:
        names = modules_of(self.arguments[0], "shallow" in self.options)
        lines: list[str] = []
        for name in names:
            lines += [f"``{name}``", "-" * (len(name) + 4), "",
                      f".. automodule:: {name}", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source=self.get_source_info()[0]),
                                 container)
        return container.children


#: Inline literals (````...````), kept as they are by :func:`bars_literal`.
LITERAL = re.compile(r"(``.+?``)")


def bars_literal(app, what, name, obj, options, lines: list[str]) -> None:
    """Docstrings write ``|x|`` for an absolute value or a norm, never an rST
    substitution: escape each bar outside inline literals, so it reads as written."""
    for i, line in enumerate(lines):
        parts = LITERAL.split(line)
        lines[i] = "".join(part if part.startswith("``") else part.replace("|", r"\|")
                           for part in parts)


def docstring_reference(app, domain, node) -> bool | None:
    """Leave a Python reference of a docstring that resolves to nothing as text (True),
    unless ``nacgen_strict_docstrings``; the pages' own references stay checked."""
    if app.config.nacgen_strict_docstrings or domain is None or domain.name != "py":
        return None
    return True if "docstring of" in (node.source or "") else None


def numpydoc_template_once() -> None:
    """numpydoc compiles its docstring template anew for every docstring (3,000 here, two
    thirds of the build's time): compile it once. ``numpydoc.numpydoc.get_doc_object`` is
    the hook numpydoc's own ``setup(app, get_doc_object_)`` sets."""
    import numpydoc.docscrape_sphinx as scrape
    import numpydoc.numpydoc as numpydoc

    made: dict = {}

    def get_doc_object(obj, what=None, doc=None, config=None, builder=None):
        config = {} if config is None else config
        if "template" not in made:
            found = scrape.get_doc_object(obj, what, doc, config, builder)
            made["template"] = config["template"]
            return found
        config["template"] = made["template"]
        return scrape.get_doc_object_orig(obj, what=what, doc=doc, config=config,
                                          class_doc=scrape.SphinxClassDoc,
                                          func_doc=scrape.SphinxFunctionDoc,
                                          obj_doc=scrape.SphinxObjDoc)

    numpydoc.get_doc_object = get_doc_object


def setup(app):
    numpydoc_template_once()
    app.add_config_value("nacgen_strict_docstrings", False, "env", bool)
    app.connect("warn-missing-reference", docstring_reference)
    app.add_directive("nacgen-api", ApiDirective)
    app.connect("autodoc-process-docstring", bars_literal, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
