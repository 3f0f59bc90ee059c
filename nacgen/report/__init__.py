"""``nacgen report``: one self-contained HTML file of a design's evidence.

::

    from nacgen.report import gather, render, write_report

    evidence = gather("design/r50_pitch.toml", montecarlo="docs/montecarlo/r50_pitch")
    html = render(evidence)                      # one page, no external resource
    write_report(evidence, "report.html")        # atomically; refuses what nacgen did not write

The stages: :mod:`nacgen.report.evidence` reads the result files of the other commands
(and runs what has none); one module per section formats them (identity, design,
equations, validation, margins, montecarlo, target, misra, limitations);
:mod:`nacgen.report.document` assembles the page.
"""

from nacgen.report.document import render, write_report
from nacgen.report.evidence import Evidence, ReportInputError, gather

__all__ = ["Evidence", "ReportInputError", "gather", "render", "write_report"]
