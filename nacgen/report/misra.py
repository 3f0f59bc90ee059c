"""The MISRA C:2012 deviation summary: the design's record ``docs/misra/NAME.json``
(:mod:`nacgen.verify.misra`), rule by rule, with the rationale of each rule."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section, not_applicable

KEY, TITLE = "misra", "MISRA C:2012 deviations"


def section(ev: Evidence) -> Section:
    record = ev.misra
    if record is None:
        return not_applicable(KEY, TITLE, "No MISRA deviation record for this design "
                              f"(docs/misra/{ev.design.spec.name}.json in the project).")
    from nacgen.verify.misra import load_rationale, regenerate_command, rule_key

    rationale = load_rationale(ev.misra_file.parent)
    files = record["files"]
    rules = sorted({rule for counts in files.values() for rule in counts}, key=rule_key)
    rows = [(rule, sum(c.get(rule, 0) for c in files.values()),
             ", ".join(f"{name} {c[rule]}" for name, c in files.items() if rule in c),
             rationale.get(rule, "-")) for rule in rules]
    body = (html.paragraph(f"Tool: {record['tool']}; read from {ev.shown(ev.misra_file)}. "
                           "A count is the number of lines with a finding of the rule.")
            + html.table(("rule", "lines", "per file", "rationale or fix"), rows,
                         caption="Findings by rule"))
    return Section(KEY, TITLE, body, (regenerate_command(ev.design.spec.name),))
