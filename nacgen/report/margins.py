"""Time-delay and gain margins, network on and off, with their curves (``nacgen margin``'s
object and figure, computed for the report on the generated C closed loop)."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import Evidence, MarginEvidence
from nacgen.report.section import Section

#: The rows of the margins table: (label, key of ``nacgen margin --json``).
ROWS = (("delay margin, extra (s)", "delay_margin_s"), ("total delay (s)", "total_delay_s"),
        ("own delay (s)", "own_delay_s"), ("delay resolution (s)", "resolution_s"),
        ("gain margin, low", "gain_margin_low"), ("gain margin, high", "gain_margin_high"),
        ("run length (s)", "run_s"), ("hold (s)", "hold_s"),
        ("error limit factor", "factor"),
        ("reference max |y_ideal - y|", "reference_max_ideal_error"), ("runs", "runs"))
#: The linear loop's rows (network off only).
LINEAR_ROWS = (("linear delay margin (s)", "linear_delay_margin_s"),
               ("linear delay margin, eigenvalues (s)", "linear_delay_margin_eig_s"),
               ("linear gain margin, low", "linear_gain_margin_low"),
               ("linear gain margin, high", "linear_gain_margin_high"),
               ("linear phase margin (deg)", "linear_phase_margin_deg"),
               ("linear crossover (rad/s)", "linear_crossover_rad_s"))


def _label(m: MarginEvidence) -> str:
    return "network on" if m.nn else "network off"


def failures(m: MarginEvidence) -> list[str]:
    """The first failing run of each search, as text."""
    return [f"{kind}: first failure at {f['at']:.6g}: {'; '.join(f['reasons'])}"
            for kind, f in m.summary["failures"].items() if f is not None]


def section(ev: Evidence) -> Section:
    found = ev.margins
    rows = [(label, *(m.summary.get(key) for m in found)) for label, key in ROWS]
    rows += [(label, *(m.summary.get(key) for m in found)) for label, key in LINEAR_ROWS
             if any(key in m.summary for m in found)]
    table = html.table(("margin", *(_label(m) for m in found)), rows,
                       caption="Margins by search on the generated C closed loop (-: "
                       "not found within the scanned range)")
    notes = "".join(html.paragraph(f"{_label(m)}, {text}") for m in found
                    for text in failures(m))
    figures = "".join(html.figure(m.figure, f"{ev.design.spec.name}: max |y_ideal - y| "
                                  f"against extra input delay and against the gain on the "
                                  f"plant's input, {_label(m)}") for m in found)
    scenario = found[0].summary["scenario"] if found else "margin"
    return Section("margins", "Margins", html.paragraph(
        f"Scenario {scenario!r}; a run fails when unhealthy, its error beyond the factor "
        "times the reference run's, growing, or saturated late (docs/margins.md).")
        + table + notes + figures,
        (f"nacgen margin {ev.design_file}", f"nacgen margin {ev.design_file} --no-nn"))
