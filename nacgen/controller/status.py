"""The status bits of the controller step: one :class:`Status` flag for Python, C and tests.

The step's ``status`` diagnostic is the sum of the bits that apply to the
sample; the generated header ``NAME_sim.h`` defines ``NAME_STATUS_<BIT>`` from
this enumeration, and the health counts of a run are taken per bit.
"""

from __future__ import annotations

import enum

import numpy as np


class Status(enum.IntFlag):
    """Bits of the step's ``status`` diagnostic."""

    INPUT_REJECTED = 1  # a non-finite or out-of-range input or runtime parameter
    UPDATE_REJECTED = 2  # the updated state or command was not finite or in range
    ACTUATOR_LIMITED = 4  # the actuator estimate delta_c_hat clipped delta_c
    INVERSION_FALLBACK = 8  # no inverse / Newton did not converge: the last command is held
    STATE_RESET = 16  # the incoming state was corrupt: re-initialised, safe command out

    @property
    def meaning(self) -> str:
        """One line on what the bit means."""
        return _MEANINGS[self]

    @property
    def key(self) -> str:
        """Its name in lower case, for JSON keys (``input_rejected``)."""
        return self.name.lower()


_MEANINGS = {
    Status.INPUT_REJECTED: "input or runtime parameter rejected: state held",
    Status.UPDATE_REJECTED: "update not finite or out of range: state held",
    Status.ACTUATOR_LIMITED: "actuator estimate limited (magnitude or rate)",
    Status.INVERSION_FALLBACK: "inversion fell back: last achievable command held",
    Status.STATE_RESET: "state corrupt: re-initialised from y, safe command output",
}

#: Bits after which the step's output state is its input state (held, bit for bit).
HELD = Status.INPUT_REJECTED | Status.UPDATE_REJECTED
#: Bits that make a run unhealthy wherever they occur.
UNHEALTHY = Status.INPUT_REJECTED | Status.UPDATE_REJECTED | Status.STATE_RESET


def holds(status: float) -> bool:
    """Whether a step with this status returned its input state unchanged (not a reset)."""
    bits = int(status) if 0 <= status < 2 ** 16 else 0
    return bool(bits & HELD) and not bits & Status.STATE_RESET


def counts(status: np.ndarray) -> dict[str, int]:
    """``{bit key: samples with the bit set}`` of a history of status values."""
    values = np.nan_to_num(np.asarray(status, dtype=float), nan=0.0).astype(np.int64)
    return {bit.key: int(np.count_nonzero(values & int(bit))) for bit in Status}
