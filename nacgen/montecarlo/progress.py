"""The progress bar of a campaign on stderr, advanced as chunks complete
(:func:`nacgen.progress.progress_bar`, tqdm)."""

from __future__ import annotations

import time
from typing import TextIO

from nacgen.progress import progress_bar


class ProgressBar:
    """A campaign's runs as a tqdm bar: done/total, runs/s, eta.

    Parameters
    ----------
    total : int
        Runs in the campaign.
    done : int
        Runs already done (a resume), not counted in the rate.
    stream : file, optional
        Default ``sys.stderr``.
    enabled : bool
        False: print nothing.
    width : int
        Unused (tqdm sizes the bar); kept for the callers of nacgen 0.2.
    """

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 30):
        self.total, self.done = total, done
        self._bar = progress_bar(total, "runs", done, stream, enabled)

    @property
    def enabled(self) -> bool:
        """Whether the bar is still shown (a closed stream switches it off)."""
        return not self._bar.disable

    def restart(self) -> None:
        """Restart the rate clock (call when the computing starts, after cluster start-up)."""
        self._bar.start_t = self._bar.last_print_t = time.time()

    def line(self) -> str:
        """The current progress text."""
        return str(self._bar)

    def _guarded(self, action) -> None:
        """A closed stream (broken pipe) silences the bar, never the campaign."""
        try:
            action()
        except (OSError, ValueError):
            self._bar.disable = True

    def update(self, runs: int) -> None:
        """Count ``runs`` more finished runs and redraw."""
        self.done += runs
        self._guarded(lambda: self._bar.update(runs))

    def close(self) -> None:
        """End the bar."""
        self._guarded(self._bar.close)
