"""One section of the report: an anchor, a title, its HTML body and the commands that
reproduce it."""

from __future__ import annotations

from dataclasses import dataclass

from nacgen.report import html


@dataclass(frozen=True)
class Section:
    """A section of the report.

    Attributes
    ----------
    key : str
        The anchor (``id``) of the section.
    title : str
    body : str
        HTML.
    commands : tuple of str
        The commands that reproduce what the section shows (empty: none).
    applies : bool
        False: the body is one sentence saying why the section does not apply.
    """

    key: str
    title: str
    body: str
    commands: tuple[str, ...] = ()
    applies: bool = True

    def render(self) -> str:
        """The section as HTML."""
        state = "" if self.applies else ' data-applies="no"'
        return (f'<section id="{self.key}"{state}><h2>{html.text(self.title)}</h2>'
                f"{self.body}{html.commands(self.commands)}</section>")


def not_applicable(key: str, title: str, sentence: str) -> Section:
    """A section that does not apply to the design, with the sentence saying why."""
    return Section(key, title, html.not_applicable(sentence), applies=False)
