"""The command-line reference: ``.. nacgen-cli::`` renders ``nacgen --help`` and each
command's ``nacgen COMMAND --help``, from :func:`nacgen.cli.build_parser`, as literal text
(the help is plain text: it is shown as the terminal shows it, never parsed as markup).
"""

from __future__ import annotations

import argparse
import os

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

#: The width the help is wrapped to (argparse reads it from ``COLUMNS``).
WIDTH = 92


def commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The sub-commands of ``parser``, in the order ``--help`` lists them."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def help_text(parser: argparse.ArgumentParser) -> str:
    """``parser.format_help()`` at :data:`WIDTH` columns."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH)
    try:
        return parser.format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def literal(text: str) -> nodes.literal_block:
    """A literal block shown as plain text (no highlighting)."""
    block = nodes.literal_block(text, text)
    block["language"] = "text"
    return block


class CliDirective(SphinxDirective):
    """A section per command, its ``--help`` as a literal block."""

    def run(self) -> list[nodes.Node]:
        from nacgen.cli import build_parser

        parser = build_parser()
        out: list[nodes.Node] = [literal(help_text(parser))]
        for name, sub in commands(parser).items():
            section = nodes.section(ids=[nodes.make_id(f"nacgen-{name}")])
            section += nodes.title(text=f"nacgen {name}")
            section += literal(help_text(sub))
            out.append(section)
        return out


def setup(app):
    app.add_directive("nacgen-cli", CliDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
