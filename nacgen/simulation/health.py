"""Health of a run: the errors against a reference that a rejected step cannot zero, the
status bits counted, the weights' time at their bound, and a ``healthy`` verdict.

A run is healthy when every number is finite, no step was rejected or reset
(:data:`nacgen.controller.status.UNHEALTHY`), and the weights were not pinned at
their norm bound (at it for more than :data:`PINNED_FRACTION` of the run). The
ideal error ``y_ideal - y`` compares the output with the reference model's
response to the command *without hedging* (:func:`ideal_response`): a hedged
reference may lag the command, but one that wanders away from it, or a dead
controller whose hedged reference sits still, shows here.
"""

from __future__ import annotations

import numpy as np

from nacgen.controller.status import UNHEALTHY, Status, counts
from nacgen.design.linear import ReferenceModel
from nacgen.simulation.history import History

#: The weights count as pinned when at their norm bound for more than this share of a run.
PINNED_FRACTION = 0.05
#: A weight norm within this relative distance of its bound counts as at the bound.
AT_BOUND = 1e-9


def ideal_response(rm: ReferenceModel, y_c: np.ndarray, y0: float) -> np.ndarray:
    """y_ideal: the reference model (30) driven by ``y_c`` alone (no hedge), from rest at y0.

    The same zero-order-hold discretisation as the step's reference model, sampled
    like the step's ``y_rm`` diagnostic (before each update).
    """
    phi, gamma = rm.discrete.phi, rm.discrete.gamma[:, 0]
    x = np.zeros(phi.shape[0])
    x[0] = y0
    out = np.empty(len(y_c))
    for k, command in enumerate(y_c):
        out[k] = x[0]
        x = phi @ x + gamma * command
    return out


def time_at_bound(history: History) -> float:
    """Seconds during which ||W|| or ||V|| sat at its norm bound."""
    at = ((history.w_norm >= history.w_bound * (1 - AT_BOUND))
          | (history.v_norm >= history.v_bound * (1 - AT_BOUND)))
    dt = float(history.t[1] - history.t[0]) if history.t.size > 1 else 0.0
    return float(np.count_nonzero(at)) * dt


def assess(history: History, finite: bool, at_bound_s: float) -> tuple[bool, list[str]]:
    """``(healthy, reasons)`` of a run (reasons empty when healthy)."""
    reasons = [] if finite else ["non-finite values"]
    bit_counts = counts(history.diagnostic("status"))
    for bit in Status:
        if bit & UNHEALTHY and bit_counts[bit.key]:
            reasons.append(f"{bit_counts[bit.key]} steps {bit.key.replace('_', ' ')}")
    duration = float(history.t.size * (history.t[1] - history.t[0])) if history.t.size > 1 \
        else 0.0
    if duration and at_bound_s > PINNED_FRACTION * duration:
        reasons.append(f"weights at their norm bound for {at_bound_s:.3g} s "
                       f"({100 * at_bound_s / duration:.0f} % of the run)")
    return not reasons, reasons
