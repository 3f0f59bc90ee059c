"""The map from the paper's equations to the Python functions and the C symbols.

One source each: the table "Equation -> code" of ``docs/equations.md`` (equation, what,
where in Python), read as written; the C symbols of an equation are the macros of the
controller's interface (:func:`nacgen.codegen.interface.macro`) whose declared meaning
cites it: the state segments (:data:`nacgen.controller.step.STATE_MEANINGS`), the
diagnostics (:data:`~nacgen.controller.step.DIAGNOSTIC_MEANINGS`) and the runtime
parameters (:data:`nacgen.design.runtime_parameters.RUNTIME_PARAMETERS`). All of them are
computed in one C function, ``NAME_controller_step``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import nacgen
from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section, not_applicable

#: The page holding the table, in the nacgen source tree.
EQUATIONS_PAGE = Path(nacgen.__file__).resolve().parent.parent / "docs" / "equations.md"
#: The heading of the table in that page.
TABLE_HEADING = "## Equation -> code"
_NUMBERS = re.compile(r"\((\d+)\)(?:\s*-\s*\((\d+)\))?")


@dataclass(frozen=True)
class EquationRow:
    """One row of the table: the equations (as written), what they are, where in Python."""

    equations: str
    what: str
    where: str

    @property
    def numbers(self) -> set[int]:
        """The equation numbers of the row (``(19)-(20)`` is 19 and 20)."""
        return cited(self.equations)


def cited(text: str) -> set[int]:
    """The equation numbers ``(n)`` a text cites, ranges ``(a)-(b)`` expanded."""
    out: set[int] = set()
    for first, last in _NUMBERS.findall(text):
        out.update(range(int(first), int(last or first) + 1))
    return out


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def read_table(page: Path = EQUATIONS_PAGE) -> list[EquationRow]:
    """The rows of the page's equation table (empty when the page or table is missing)."""
    try:
        lines = page.read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    if TABLE_HEADING not in lines:
        return []
    rows, started = [], False
    for line in lines[lines.index(TABLE_HEADING) + 1:]:
        if line.startswith("|"):
            cells = _cells(line)
            if started and len(cells) == 3 and not set(cells[0]) <= set("- "):
                rows.append(EquationRow(*(c.replace("`", "") for c in cells)))
            started = True
        elif started:
            break
    return rows


def c_symbols(design_name: str, state_names: list[str]) -> list[tuple[str, str]]:
    """``(macro, meaning)`` of every state segment, runtime parameter and diagnostic of the
    design's generated interface."""
    from nacgen.codegen.interface import macro
    from nacgen.controller.step import DIAGNOSTIC_MEANINGS, DIAGNOSTICS, STATE_MEANINGS
    from nacgen.design.runtime_parameters import RUNTIME_PARAMETERS

    out = [(macro(design_name, "STATE", n) + "_OFFSET", STATE_MEANINGS.get(n, ""))
           for n in state_names]
    out += [(macro(design_name, "PARAM", p.name), p.meaning) for p in RUNTIME_PARAMETERS]
    out += [(macro(design_name, "DIAG", n), DIAGNOSTIC_MEANINGS[n]) for n in DIAGNOSTICS]
    return out


def section(ev: Evidence) -> Section:
    key, title = "equations", "The paper's equations in the code"
    rows = read_table()
    if not rows:
        return not_applicable(key, title, f"The equation map ({EQUATIONS_PAGE.name} of the "
                              "nacgen source tree) is not in this installation.")
    name = ev.record["name"]
    params = {e["name"] for e in ev.record["step"]["param_layout"]}
    symbols = [(m, meaning) for m, meaning in
               c_symbols(name, [e["name"] for e in ev.record["step"]["state_layout"]])
               if "_PARAM_" not in m or m.split("_PARAM_", 1)[1].lower() in params]
    table = []
    for row in rows:
        found = [m for m, meaning in symbols if row.numbers & cited(meaning)]
        table.append((row.equations, row.what, row.where, ", ".join(found) or "-"))
    step = f"{name}_controller_step"
    body = (html.paragraph(f"Every C symbol below is an index or offset into the vectors of "
                           f"{step} ({name}_controller.h), the one C function that computes "
                           f"the step; the Python column is the implementation it is "
                           f"generated from.")
            + html.table(("eq.", "what", "Python", "C symbols"), table,
                         caption=f"Equation -> code (from docs/{EQUATIONS_PAGE.name})"))
    return Section(key, title, body, (f"nacgen generate {ev.design_file}",))
