"""The report page: the sections in order, a table of contents, written atomically."""

from __future__ import annotations

import datetime
from pathlib import Path

from nacgen import __version__
from nacgen.fileio import write_file
from nacgen.outputs import claim_file
from nacgen.report import (
    design,
    equations,
    html,
    identity,
    limitations,
    margins,
    misra,
    montecarlo,
    target,
    validation,
)
from nacgen.report.evidence import Evidence, gather
from nacgen.report.section import Section

#: The ``generator`` of every report page: how nacgen knows a report it wrote.
GENERATOR = "nacgen report"
_MARK = f'<meta name="generator" content="{GENERATOR}'.encode()
#: The sections, in the page's order.
SECTIONS = (identity.section, design.plant_section, design.linear_section, equations.section,
            validation.section, margins.section, montecarlo.section, target.section,
            misra.section, limitations.section)


def sections(ev: Evidence) -> list[Section]:
    """Every section of the report of ``ev``."""
    return [make(ev) for make in SECTIONS]


def render(ev: Evidence) -> str:
    """The report as one HTML page (no script, no external resource)."""
    parts = sections(ev)
    name = ev.design.spec.name
    toc = "".join(f'<li><a href="#{s.key}">{html.text(s.title)}</a>'
                  + ("" if s.applies else " (does not apply)") + "</li>" for s in parts)
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return ("<!DOCTYPE html>\n"
            f'<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="generator" content="{GENERATOR} {html.text(__version__)}">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{html.text(name)}: verification report</title>"
            f"<style>{html.STYLE}</style></head><body>"
            f"<h1>{html.text(name)}: verification report</h1>"
            + html.paragraph(f"Written by nacgen {__version__} on {stamp} from "
                             f"{ev.design_file}.")
            + f'<nav aria-label="contents"><ol>{toc}</ol></nav>'
            + "".join(s.render() for s in parts) + "</body></html>\n")


def written_report(path: Path) -> bool:
    """Whether ``path`` is a report nacgen wrote (its ``generator`` meta tag)."""
    try:
        with open(path, "rb") as f:
            return _MARK in f.read(4096)
    except OSError:
        return False


def write_report(out: str | Path, design_file: str | Path, force: bool = False,
                 **options) -> tuple[Path, Evidence]:
    """Gather the evidence of ``design_file`` (:func:`~nacgen.report.evidence.gather`,
    with ``options``) and write its report to ``out``, atomically (a temporary file
    renamed). ``out`` is checked and locked before any work.

    Raises
    ------
    GenerationError
        ``out`` exists and is not a report nacgen wrote (unless ``force``), or is a folder;
        or the generated files are missing or stale.
    ReportInputError
        A given result folder is not one.
    """
    with claim_file(out, force, written_report) as path:
        ev = gather(design_file, **options)
        return write_file(path, render(ev)), ev
