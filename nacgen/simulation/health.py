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


def _advance(phi: list, gamma: list, x: list, command):
    """One step ``x <- phi x + gamma command`` written out, for floats or arrays of runs alike."""
    new = []
    for row, g in zip(phi, gamma, strict=True):
        acc = row[0] * x[0]
        for i in range(1, len(row)):
            acc = acc + row[i] * x[i]
        new.append(acc + g * command)
    return new


def ideal_response(rm: ReferenceModel, y_c: np.ndarray, y0: float) -> np.ndarray:
    """y_ideal: the reference model (30) driven by ``y_c`` alone (no hedge), from rest at y0.

    The same zero-order-hold discretisation as the step's reference model, sampled
    like the step's ``y_rm`` diagnostic (before each update). The arithmetic is
    that of :func:`ideal_responses` (the same products and sums in the same
    order), so one run gives the same bits either way.
    """
    phi, gamma = rm.discrete.phi.tolist(), rm.discrete.gamma[:, 0].tolist()
    x = [float(y0)] + [0.0] * (len(phi) - 1)
    out = np.empty(len(y_c))
    for k, command in enumerate(np.asarray(y_c, dtype=float).tolist()):
        out[k] = x[0]
        x = _advance(phi, gamma, x, command)
    return out


def ideal_responses(rm: ReferenceModel, y_c: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """:func:`ideal_response` of many runs at once: ``y_c`` (runs, samples), ``y0`` (runs,).

    Equal bit for bit to :func:`ideal_response` run by run (elementwise products
    and sums over the runs, in its order); runs that share a command and y0 are
    computed once.
    """
    y_c, y0 = np.asarray(y_c, dtype=float), np.asarray(y0, dtype=float)
    keys = np.concatenate([y0[:, None], y_c], axis=1)
    ids: dict[bytes, int] = {}  # each distinct (y0, command), numbered as first seen
    inverse = np.array([ids.setdefault(row.tobytes(), len(ids)) for row in keys])
    unique = keys[np.unique(inverse, return_index=True)[1]]
    if len(unique) == 1:  # one command for all (a scenario's): the scalar loop is faster
        return np.repeat(ideal_response(rm, unique[0, 1:], unique[0, 0])[None], len(keys), 0)
    phi, gamma = rm.discrete.phi.tolist(), rm.discrete.gamma[:, 0].tolist()
    commands = unique[:, 1:]
    x = [unique[:, 0].copy()] + [np.zeros(len(unique)) for _ in range(len(phi) - 1)]
    out = np.empty_like(commands)
    for k in range(commands.shape[1]):
        out[:, k] = x[0]
        x = _advance(phi, gamma, x, commands[:, k])
    return out[inverse]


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
