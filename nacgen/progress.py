"""The progress display of nacgen's long commands: one tqdm bar on stderr.

``validate`` (its runs) and ``montecarlo`` (its runs, :class:`nacgen.montecarlo.progress.
ProgressBar`) show their progress through :func:`progress_bar`: on a terminal the line is
redrawn in place; elsewhere (a log) it is written at most every :data:`LOG_INTERVAL`
seconds, so logs stay short.
"""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

#: Seconds between two lines of the bar when the stream is not a terminal.
LOG_INTERVAL = 30.0


def progress_bar(total: int, unit: str, done: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, label: str | None = None) -> tqdm:
    """A bar of ``total`` ``unit`` (``done`` of them already: a resume, not in the rate)."""
    stream = stream or sys.stderr
    tty = bool(getattr(stream, "isatty", lambda: False)())
    return tqdm(total=total, initial=done, unit=unit, file=stream, disable=not enabled,
                desc=label, mininterval=0.1 if tty else LOG_INTERVAL, dynamic_ncols=tty,
                ascii=not tty, leave=True)
