"""Named layouts of the flat vectors the controller step reads and writes."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Layout:
    """An ordered list of named segments ``(name, size)`` of one flat vector."""

    entries: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        """Length of the whole vector."""
        return sum(n for _, n in self.entries)

    @property
    def names(self) -> tuple[str, ...]:
        """Segment names, in order."""
        return tuple(name for name, _ in self.entries)

    def slices(self) -> dict[str, slice]:
        """Segment name -> slice of the flat vector."""
        out, start = {}, 0
        for name, n in self.entries:
            out[name] = slice(start, start + n)
            start += n
        return out

    def split(self, vec) -> dict:
        """Segments of ``vec`` (an SX column or a numpy vector) by name."""
        return {name: vec[s] for name, s in self.slices().items()}

    def join_sx(self, parts: dict) -> ca.SX:
        """The flat SX vector from segments given by name (all names required)."""
        return ca.vertcat(*[ca.reshape(parts[name], -1, 1) for name in self.names])

    def join(self, parts: dict) -> np.ndarray:
        """The flat numpy vector from segments given by name (all names required)."""
        return np.concatenate([np.ravel(np.asarray(parts[name], dtype=float), order="F")
                               for name in self.names])

    def to_record(self) -> list[dict]:
        """JSON-ready description: name, offset and size of each segment."""
        return [{"name": name, "offset": s.start, "size": s.stop - s.start}
                for name, s in self.slices().items()]
