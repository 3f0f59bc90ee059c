"""Health of a run: the errors against a reference that a rejected step cannot zero, the
status bits counted, the weights' time at their bound, and a ``healthy`` verdict.

A run is healthy when none of these reasons applies (:func:`assess`):

* a number is not finite;
* a step was rejected or reset (:data:`nacgen.controller.status.UNHEALTHY`);
* the weights were pinned at their norm bound (at it for more than
  :data:`PINNED_FRACTION` of the run);
* **latch-up** (:func:`latch_up`): the actuator held at its magnitude limit for longer than
  :data:`LATCH_SETTLINGS` settling times of the reference model while the command is within
  the plant's reach (:class:`Reach`): a loop that can follow the command does not sit at its
  limit that long unless it has latched;
* **reference lost** (:func:`lost_reference`): ``max |y_ideal - y|`` beyond
  :data:`LOST_FACTOR` times the command's peak: the output went to the wrong side of zero or
  oscillates wider than the command;
* **weights drifting** (:func:`weight_drift`): the weights' excursion from their initial
  guess keeps growing: its peak over the run's last quarter is more than
  :data:`DRIFT_GROWTH` times its peak over the second quarter (and beyond
  :data:`DRIFT_FLOOR` of its bound) while the command did not grow. An adaptation that
  converges peaks with the commands and stays; one that drifts towards a burst does not,
  and this shows in a run of any length.

The ideal error ``y_ideal - y`` compares the output with the reference model's
response to the command *without hedging* (:func:`ideal_response`): a hedged
reference may lag the command, but one that wanders away from it, or a dead
controller whose hedged reference sits still, shows here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nacgen.controller.status import UNHEALTHY, Status, counts
from nacgen.design.linear import ReferenceModel
from nacgen.simulation.history import History

#: The weights count as pinned when at their norm bound for more than this share of a run.
PINNED_FRACTION = 0.05
#: A weight norm within this relative distance of its bound counts as at the bound.
AT_BOUND = 1e-9
#: A latch-up: the actuator at its magnitude limit for longer than this many settling times
#: of the reference model with the command within reach. Five settling times is long
#: past any transient the reference model asks for (the r = 3 design: 5 x 2 s = 10 s).
LATCH_SETTLINGS = 5.0
#: The command is within reach when ``|y_c|`` is at most this share of the DC limit
#: (``magnitude_limit * |G(0)|``, the largest output the input can hold at steady state).
REACH = 0.9
#: The applied input counts as at its magnitude limit within this relative distance: an
#: anti-windup that holds it a hair inside the limit is as latched (the r = 3 design with
#: ``limited = "freeze"`` and no hold pause sits at 0.99-1.00 of the limit for the last 80 s
#: after a 3 deg command returned to 0, only 31 % of the samples exactly at it). A command
#: within reach (:data:`REACH`) needs at most about 90 % of the limit at steady state.
AT_LIMIT = 0.05
#: The reference is lost when ``max |y_ideal - y|`` exceeds this many times ``max |y_c|``.
LOST_FACTOR = 2.0
#: Drift: the weights' excursion over the last quarter more than this many times the second
#: quarter's ...
DRIFT_GROWTH = 2.0
#: ... and beyond this share of its norm bound (a small excursion may grow harmlessly) ...
DRIFT_FLOOR = 0.1
#: ... while the command's peak over the last quarter is at most this many times the second
#: quarter's (larger commands may ask for larger weights).
COMMAND_GROWTH = 1.25


@dataclass(frozen=True)
class Reach:
    """What the true plant can hold, for the latch-up test (:func:`latch_up`).

    Attributes
    ----------
    dc_limits : dict
        Magnitude limit -> the largest ``|y|`` the true plant holds at steady state within
        it (:func:`nacgen.simulation.feasibility.dc_reach`), for the limits of the design
        and its scenarios; another limit scales the nearest one in proportion.
    settling_time : float
        The reference model's 2 % settling time, s (``4 / min |Re p|`` over its poles).
    """

    dc_limits: dict
    settling_time: float

    def dc_limit(self, magnitude_limit: float) -> float:
        """The largest output held at steady state within ``magnitude_limit``."""
        if magnitude_limit in self.dc_limits:
            return self.dc_limits[magnitude_limit]
        known = min(self.dc_limits, key=lambda m: abs(m - magnitude_limit))
        return self.dc_limits[known] * magnitude_limit / known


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


def _sample_time(history: History) -> float:
    return float(history.t[1] - history.t[0]) if history.t.size > 1 else 0.0


def _longest(mask: np.ndarray) -> tuple[int, int]:
    """``(length, start)`` of the longest stretch of True in ``mask`` ((0, 0) for none)."""
    if not mask.any():
        return 0, 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    starts, ends = edges[::2], edges[1::2]
    i = int(np.argmax(ends - starts))
    return int(ends[i] - starts[i]), int(starts[i])


def latch_up(history: History, reach: Reach) -> str | None:
    """The latch-up reason of a run, or None.

    The actuator is latched when the applied input sits at the run's magnitude limit
    (``History.magnitude_limit``) for longer than :data:`LATCH_SETTLINGS` settling times
    of the reference model while ``|y_c| <= REACH`` times the true plant's DC limit: the
    command is one the plant can hold, yet the input stays pinned (the network's memory
    of a saturated phase, a wound-up state). A command beyond reach saturates by right.
    """
    limit, dt = history.magnitude_limit, _sample_time(history)
    if not (np.isfinite(limit) and dt > 0):
        return None
    with np.errstate(invalid="ignore"):
        at_limit = np.abs(history.delta_applied) >= limit * (1.0 - AT_LIMIT)
        within = np.abs(history.y_c) <= REACH * reach.dc_limit(limit)
    length, start = _longest(at_limit & within)
    if length * dt <= LATCH_SETTLINGS * reach.settling_time:
        return None
    return (f"latch-up: actuator at its limit for {length * dt:.3g} s from "
            f"{history.t[start]:.3g} s with the command within reach")


def lost_reference(e_ideal: np.ndarray, y_c: np.ndarray) -> bool:
    """Whether ``max |y_ideal - y|`` exceeds :data:`LOST_FACTOR` times ``max |y_c|`` (False
    without a command, and for a non-finite run, which ``finite`` reports): the output went
    to the wrong side of zero or oscillates wider than the command (a saturated
    oscillation that never trips the guard or pins the weights shows here)."""
    with np.errstate(invalid="ignore", over="ignore"):
        peak, worst = float(np.max(np.abs(y_c))), float(np.max(np.abs(e_ideal)))
    return bool(peak > 0 and worst > LOST_FACTOR * peak)


def excursion(history: History) -> np.ndarray:
    """The weights' excursion from their initial guess at each sample, as a share of the
    norm bounds: ``max(||W|| / W_bound, (||V|| - ||V_first||) / V_bound)``, floored at 0
    (W0 = 0; ``||V|| - ||V0||`` is a lower bound of ``||V - V0||`` from the norms the runs
    record)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        w = history.w_norm / history.w_bound
        v = (history.v_norm - history.v_norm[0]) / history.v_bound
        return np.maximum(np.maximum(w, v), 0.0)


def _quarter_peaks(x: np.ndarray) -> list[float]:
    n = x.size
    return [float(np.max(x[i * n // 4:(i + 1) * n // 4], initial=0.0)) for i in range(4)]


def weight_drift(history: History) -> str | None:
    """The drift reason of a run, or None (module docstring: the excursion's peak over the
    last quarter against the second quarter's, the command's peaks likewise)."""
    if history.t.size < 8:
        return None
    q = _quarter_peaks(excursion(history))
    c = _quarter_peaks(np.abs(np.asarray(history.y_c, dtype=float)))
    if not (q[3] > DRIFT_GROWTH * q[1] and q[3] > DRIFT_FLOOR
            and c[3] <= COMMAND_GROWTH * c[1]):
        return None
    return (f"weights drifting: excursion {100 * q[1]:.3g} % of the bound in the second "
            f"quarter, {100 * q[3]:.3g} % in the last")


def assess(history: History, finite: bool, at_bound_s: float,
           e_ideal: np.ndarray | None = None, reach: Reach | None = None
           ) -> tuple[bool, list[str]]:
    """``(healthy, reasons)`` of a run (reasons empty when healthy).

    ``e_ideal`` (``y_ideal - y``) enables the reference-lost reason, ``reach`` the
    latch-up; without them those are not judged (the margin search judges its own runs).
    """
    reasons = [] if finite else ["non-finite values"]
    bit_counts = counts(history.diagnostic("status"))
    for bit in Status:
        if bit & UNHEALTHY and bit_counts[bit.key]:
            reasons.append(f"{bit_counts[bit.key]} steps {bit.key.replace('_', ' ')}")
    duration = float(history.t.size * _sample_time(history))
    if duration and at_bound_s > PINNED_FRACTION * duration:
        reasons.append(f"weights at their norm bound for {at_bound_s:.3g} s "
                       f"({100 * at_bound_s / duration:.0f} % of the run)")
    if finite:
        if reach is not None:
            reasons.append(latch_up(history, reach))
        if e_ideal is not None and lost_reference(e_ideal, history.y_c):
            ratio = float(np.max(np.abs(e_ideal)) / np.max(np.abs(history.y_c)))
            reasons.append(f"reference lost: max |y_ideal - y| {ratio:.3g}x the command's peak "
                           f"(limit {LOST_FACTOR:g}x)")
        reasons.append(weight_drift(history))
    reasons = [r for r in reasons if r]
    return not reasons, reasons
