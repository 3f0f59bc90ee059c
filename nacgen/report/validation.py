"""The validation campaign: every scenario with the network on and off, health and its
reasons, the status counts, the figures (``nacgen validate``'s ``summary.json`` and PNGs)."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import VALIDATION_DIR, Evidence
from nacgen.report.section import Section
from nacgen.validation import COLUMNS, ERROR_COLUMNS

#: The table's columns: those of ``summary.md``, and the reasons of an unhealthy run.
TABLE_COLUMNS = (*COLUMNS, "reasons")
#: The status counts of a run (``count_*`` of its summary).
COUNT_COLUMNS = tuple(c for c in COLUMNS if c.startswith("count_"))


def headers(unit: str) -> list[str]:
    """The table's headers (error columns with the output's unit)."""
    return [f"{c} ({unit})" if unit and c in ERROR_COLUMNS else c for c in TABLE_COLUMNS]


def _value(row: dict, column: str):
    value = row.get(column)
    return "; ".join(value) if column == "reasons" else value


def status_counts(rows: list[dict]) -> list[tuple]:
    """Per network setting: runs, healthy, unhealthy, and each status count summed."""
    out = []
    for nn in (True, False):
        runs = [r for r in rows if r["nn"] == nn]
        healthy = sum(1 for r in runs if r["healthy"])
        out.append(("on" if nn else "off", len(runs), healthy, len(runs) - healthy,
                    *(sum(int(r[c]) for r in runs) for c in COUNT_COLUMNS)))
    return out


def section(ev: Evidence) -> Section:
    v, design = ev.validation, ev.design
    rows, unit = v.rows, design.output.unit
    origin = (f"Read from {ev.shown(v.source)}/summary.json (written by nacgen validate)."
              if v.source is not None else
              "No committed validation of this design's scenario library was found "
              f"({VALIDATION_DIR}/{design.spec.name}/): the campaign ran for this report.")
    table = html.table(headers(unit), [[_value(r, c) for c in TABLE_COLUMNS] for r in rows],
                       caption="Every run of the scenario library",
                       row_classes=["" if r["healthy"] else "unhealthy" for r in rows])
    counts = html.table(("network", "runs", "healthy", "unhealthy", *COUNT_COLUMNS),
                        status_counts(rows), caption="Health and status counts (steps with "
                        "each status bit, summed over the runs)")
    figures = []
    if "summary.png" in v.figures:
        figures.append(html.figure(v.figures["summary.png"],
                                   f"{design.spec.name}: rms tracking error of every run, "
                                   "network on and off"))
    for name, scenario in design.scenarios.items():
        png = v.figures.get(f"{name}.png")
        if png is not None:
            figures.append(html.figure(png, f"{design.spec.name}, scenario {name} "
                                       f"({scenario.description}): output, reference model, "
                                       "command, error, actuator, network signals and "
                                       "weight norms, network on and off"))
    out = ev.shown(v.source) if v.source else f"{VALIDATION_DIR}/{design.spec.name}"
    return Section("validation", "Validation", html.paragraph(origin) + table + counts
                   + "".join(figures), (f"nacgen validate {ev.design_file} --out {out}",))
