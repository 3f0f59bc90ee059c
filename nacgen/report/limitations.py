"""Known limitations: every run that is unhealthy or expected to fail, stated, from the
validation campaign, the design file's ``[operation] known_unhealthy``, the Monte Carlo
campaign and the target checks."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import Evidence
from nacgen.report.section import Section
from nacgen.validation import unexpected_failures


def expectation(ev: Evidence, scenario: str) -> str:
    """What the design expects of a scenario's runs."""
    if ev.design.scenarios[scenario].expect_healthy:
        return "expected healthy"
    from nacgen.simulation.operation import known_by

    patterns = known_by(scenario, ev.design.spec.operation.known_unhealthy)
    return ("expected unhealthy (the design file's [operation] known_unhealthy: "
            + ", ".join(patterns) + ")" if patterns
            else "expected unhealthy (so declared by the scenario library)")


def validation_rows(ev: Evidence) -> list[tuple]:
    """Every unhealthy run, and every run of a scenario expected to fail."""
    return [(r["scenario"], "on" if r["nn"] else "off", "yes" if r["healthy"] else "no",
             expectation(ev, r["scenario"]), "; ".join(r["reasons"]) or "-")
            for r in ev.validation.rows
            if not r["healthy"] or not ev.design.scenarios[r["scenario"]].expect_healthy]


def _montecarlo(ev: Evidence) -> str:
    c = ev.montecarlo
    if c is None:
        return ""
    s = c.summary
    reasons = "; ".join(f"{reason} ({n} runs)" for reason, n in s["unhealthy_reasons"].items())
    return html.paragraph(f"Monte Carlo: {s['runs'] - s['healthy']} of {s['runs']} runs "
                          f"unhealthy" + (f": {reasons}." if reasons else "."))


def _target(ev: Evidence) -> str:
    if ev.target is None:
        return ""
    from nacgen.target.report import failures

    failed = failures(ev.target)
    return html.paragraph("Target: " + ("; ".join(failed) if failed else "no check failed."))


def section(ev: Evidence) -> Section:
    rows = validation_rows(ev)
    unexpected = unexpected_failures(ev.design, ev.validation.rows)
    summary = html.paragraph(
        f"Validation: {sum(1 for r in ev.validation.rows if not r['healthy'])} of "
        f"{len(ev.validation.rows)} runs unhealthy, {len(unexpected)} of them in scenarios "
        "expected healthy.")
    table = html.table(("scenario", "network", "healthy", "expectation", "reasons"), rows,
                       caption="Runs unhealthy or expected to fail") if rows else \
        html.paragraph("Every validation run is healthy, and no scenario is expected to fail.")
    return Section("limitations", "Known limitations",
                   summary + table + _montecarlo(ev) + _target(ev))
