"""A campaign task that kills its own worker once (importable on the workers: tests.mc_faults)."""

from __future__ import annotations

import os
import signal

from nacgen.montecarlo.task import DesignTask


class KillOnce(DesignTask):
    """The design's task, but the first worker to reach chunk ``chunk`` SIGKILLs itself.

    ``marker`` (created with O_EXCL, holding the killed pid) makes it once per
    campaign across processes: the rerun of the chunk finds it and runs normally.
    """

    def __init__(self, marker: str, chunk: int, **task):
        super().__init__(**task)
        self.marker, self.chunk = marker, chunk

    def rows(self, chunk, timing):
        if chunk.index == self.chunk:
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, f"{os.getpid()}\n".encode())
                os.close(fd)
                os.kill(os.getpid(), signal.SIGKILL)
        return super().rows(chunk, timing)


class Slow(DesignTask):
    """The design's task, sleeping ``seconds`` before each chunk (time to kill a campaign)."""

    def __init__(self, seconds: float, **task):
        super().__init__(**task)
        self.seconds = seconds

    def rows(self, chunk, timing):
        import time

        time.sleep(self.seconds)
        return super().rows(chunk, timing)
