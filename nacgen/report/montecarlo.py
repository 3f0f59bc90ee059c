"""The Monte Carlo summary: a campaign folder of ``nacgen montecarlo`` (``summary.json``
and figures), or a small campaign run for the report (``--runs N``)."""

from __future__ import annotations

from nacgen.report import html
from nacgen.report.evidence import REPORT_SEED, Evidence
from nacgen.report.section import Section, not_applicable

KEY, TITLE = "montecarlo", "Monte Carlo"
#: The statistics of each metric, in the table's order.
STATS = ("p50", "p95", "p99", "max", "mean", "n_nonfinite")


def command(ev: Evidence) -> str:
    """The ``nacgen montecarlo`` command of the campaign (seed from its manifest)."""
    c = ev.montecarlo
    seed = (c.manifest or {}).get("seed", REPORT_SEED if c.source is None else None)
    out = c.source or "montecarlo-out"
    return (f"nacgen montecarlo {ev.design_file} --runs {c.summary['runs']}"
            + (f" --seed {seed}" if seed is not None else "") + f" --figures --out {out}")


def section(ev: Evidence) -> Section:
    c = ev.montecarlo
    if c is None:
        return not_applicable(KEY, TITLE, "No Monte Carlo campaign for this report: give "
                              "a campaign folder (--montecarlo DIR) or run a small one "
                              "(--runs N).")
    s = c.summary
    origin = (f"Read from {c.source}/summary.json (written by nacgen montecarlo)."
              if c.source is not None else
              f"A campaign of {s['runs']} runs (seed {REPORT_SEED}) run for this report.")
    ci = s["healthy_interval"]
    head = html.definitions([
        ("runs", s["runs"]), ("healthy", s["healthy"]),
        ("healthy fraction", s["healthy_fraction"]),
        (f"{100 * ci['confidence']:g} % {ci['method']} interval",
         f"[{html.number(ci['lower'])}, {html.number(ci['upper'])}]"),
        ("model", "; ".join(s["model"]))])
    unit = s.get("unit") or "the output's unit"
    metrics = html.table(("metric", *STATS),
                         [(name, *(m[k] for k in STATS)) for name, m in s["metrics"].items()],
                         caption=f"Metrics over the runs (errors in {unit})")
    reasons = html.table(("unhealthy reason", "runs"), list(s["unhealthy_reasons"].items()),
                         caption="Why runs were unhealthy") if s["unhealthy_reasons"] else \
        html.paragraph("No run was unhealthy.")
    figures = "".join(html.figure(png, f"{ev.design.spec.name} Monte Carlo: {name}")
                      for name, png in c.figures.items())
    return Section(KEY, TITLE, html.paragraph(origin) + head + metrics + reasons + figures,
                   (command(ev),))
