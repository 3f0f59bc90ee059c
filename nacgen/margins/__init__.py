"""Time-delay and gain margins of a design: by search on the generated C closed loop,
and, with the network off, of the linear loop by python-control.

::

    from nacgen import pipeline
    from nacgen.margins import margins

    result = margins(pipeline.prepare("design/my_plant.toml"), nn=False)
    result.delay, result.gain_low, result.gain_high    # (last passing, first failing)
    result.linear.delay_margin_s                       # PM / crossover of the linear loop

* :mod:`nacgen.margins.criterion`: when a run fails (health, the error against
  the reference run, growth, late saturation), and why the error rule alone is
  not enough;
* :mod:`nacgen.margins.search`: the runs, scans and bisections;
* :mod:`nacgen.margins.loop`: the linear loop (controller from the step's
  Jacobians, plant with an exact fractional delay) and its margins;
* :mod:`nacgen.margins.report`: JSON, text and the figure of ``nacgen margin``.
"""

from nacgen.margins.criterion import Criterion, Verdict
from nacgen.margins.loop import LinearMargins, linear_margins
from nacgen.margins.search import MarginResult, margins

__all__ = ["Criterion", "LinearMargins", "MarginResult", "Verdict", "linear_margins",
           "margins"]
