"""The text progress bar of a campaign on stderr, advanced as chunks complete."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``[#####.....]  40% 4000/10000 runs  812 runs/s  eta 7s`` on one line.

    On a terminal the line is redrawn in place (``\\r``); otherwise a line is
    printed at most every 10 % so logs stay short.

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
        Characters of the bar.
    """

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 30):
        self.total, self.done, self.start_done = total, done, done
        self.stream = stream or sys.stderr
        self.enabled, self.width = enabled, width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last_decile = -1

    def restart(self) -> None:
        """Restart the rate clock (call when the computing starts, after cluster start-up)."""
        self.t0 = time.perf_counter()

    def line(self) -> str:
        """The current progress text."""
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        elapsed = time.perf_counter() - self.t0
        new = self.done - self.start_done
        rate = new / elapsed if elapsed > 0 and new else 0.0
        eta = f"eta {(self.total - self.done) / rate:.0f}s" if rate else "eta ?"
        return (f"[{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:3.0f}% "
                f"{self.done}/{self.total} runs  {rate:.0f} runs/s  {eta}")

    def _write(self, text: str) -> None:
        """Write and flush; a closed stream (broken pipe) silences the bar, never the campaign."""
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            self.enabled = False

    def update(self, runs: int) -> None:
        """Count ``runs`` more finished runs and redraw."""
        self.done += runs
        if not self.enabled:
            return
        if self.tty:
            self._write("\r" + self.line())
            return
        decile = int(10 * self.done / self.total) if self.total else 10
        if decile != self._last_decile:
            self._last_decile = decile
            self._write(self.line() + "\n")

    def close(self) -> None:
        """End the line (terminal only)."""
        if self.enabled and self.tty:
            self._write("\n")
