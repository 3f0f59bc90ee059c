"""When a margin run fails.

A run at some extra delay or gain fails when any of these holds:

1. it is not **healthy** (:mod:`nacgen.simulation.health`: a non-finite value, a
   rejected or reset step, the weights pinned at their bound);
2. its **error** ``max |y_ideal - y|`` exceeds ``factor`` (default 3) times that of
   the run at the design's own delay and gain (the reference run);
3. its error **grows**: ``max |e[k] - e[k-1]|`` (``e = y_ideal - y``) over the last
   quarter of the hold exceeds that over the quarter before it (and a floor of
   :data:`GROWTH_FLOOR` times the reference run's largest increment, below which
   increments are round-off);
4. the actuator is **saturated** late: the step's actuator estimate (whose limits
   are the true actuator's) clips delta_c anywhere in the last quarter of the hold.

The *hold* is the part of the run after the command's last change; every margin
run holds the command long enough (:mod:`nacgen.margins.search`).

Why rule 2 alone is not enough: it is a performance limit, not a test of
stability. A loop just past its stability margin grows slowly, and a run of finite
length ends before its error has reached any fixed multiple: on the committed r = 3
design with the network off the 3x rule alone puts the delay margin 15 ms beyond the loop's
instability in 60 s runs (7 ms in 120 s runs). Rule 3 decides "diverges" within
a finite run: the increments of e decay in a stable loop and grow in an unstable
one, whatever the size of e (the committed r = 3 loop without the network settles with an offset as
large as the command, so a test on |e| itself would fail a stable run). Rule 4
catches what rule 3 cannot: saturation turns an instability into a bounded limit
cycle of constant amplitude (the r = 3 design at 3x the gain), and a loop that can hold the
command only with the actuator at its limit has no authority left either.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nacgen.controller.status import Status
from nacgen.simulation.health import assess, time_at_bound
from nacgen.simulation.history import History

#: Increments below this fraction of the reference run's largest are round-off.
GROWTH_FLOOR = 1e-9
#: Share of the hold in each of the two windows of the growth and saturation tests.
WINDOW = 0.25


@dataclass(frozen=True)
class Criterion:
    """The failure rules of the module docstring, each of which can be switched off.

    Attributes
    ----------
    factor : float
        Rule 2: the error limit as a multiple of the reference run's (inf: off).
    growth, saturation : bool
        Rules 3 and 4.
    """

    factor: float = 3.0
    growth: bool = True
    saturation: bool = True


@dataclass(frozen=True)
class Verdict:
    """How one run fared.

    Attributes
    ----------
    failed : bool
        Any rule failed.
    reasons : list of str
        One entry per failed rule (empty when the run passed).
    max_ideal_error : float
        ``max |y_ideal - y|`` over the run, model units (inf when not finite).
    growth_ratio : float
        Late window's largest increment over the early one's (NaN when both are 0).
    """

    failed: bool
    max_ideal_error: float
    growth_ratio: float
    reasons: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Reference:
    """What the rules compare with: the reference run's error and largest increment."""

    max_ideal_error: float
    max_increment: float


def windows(steps: int, hold_start: int) -> tuple[slice, slice]:
    """The early and late windows of the growth test (increments ``e[k] - e[k-1]``)."""
    n = max(1, int(WINDOW * (steps - hold_start)))
    return slice(steps - 1 - 2 * n, steps - 1 - n), slice(steps - 1 - n, steps - 1)


def finite(history: History) -> bool:
    """Every number of the run finite (as :func:`nacgen.simulation.metrics.metrics`)."""
    arrays = (history.y, history.delta_c, history.diag, history.w_norm, history.v_norm)
    return bool(all(np.all(np.isfinite(a)) for a in arrays))


def reference(history: History, y_ideal: np.ndarray) -> Reference:
    """The :class:`Reference` of the run at the design's own delay and gain."""
    e = y_ideal - history.y
    return Reference(float(np.max(np.abs(e))), float(np.max(np.abs(np.diff(e)), initial=0.0)))


def judge(history: History, y_ideal: np.ndarray, hold_start: int, ref: Reference | None,
          criterion: Criterion) -> Verdict:
    """The verdict on one run; ``ref`` None judges the reference run itself (rules 1, 3, 4).

    ``hold_start`` is the sample of the command's last change.
    """
    ok = finite(history)
    healthy, reasons = assess(history, ok, time_at_bound(history))
    reasons = [f"not healthy: {'; '.join(reasons)}"] if not healthy else []
    e = y_ideal - history.y
    max_error = float(np.max(np.abs(e))) if ok else float("inf")
    if ref is not None and not max_error <= criterion.factor * ref.max_ideal_error:
        reasons.append(f"error {max_error / ref.max_ideal_error:.3g}x the reference run's "
                       f"(limit {criterion.factor:g}x)")
    early, late = windows(history.y.size, hold_start)
    de = np.abs(np.diff(e))
    d_early = float(np.max(de[early], initial=0.0))
    d_late = float(np.max(de[late], initial=0.0))
    ratio = d_late / d_early if d_early > 0 else float("nan")
    floor = GROWTH_FLOOR * (ref.max_increment if ref is not None else
                            float(np.max(de, initial=0.0)))
    if criterion.growth and ok and d_late > d_early and d_late > floor:
        reasons.append(f"growing oscillation (late/early increments {ratio:.4g})")
    status = np.nan_to_num(history.diagnostic("status")).astype(np.int64)
    if criterion.saturation and np.any(status[late.start + 1:] & int(Status.ACTUATOR_LIMITED)):
        reasons.append("actuator saturated in the last quarter of the hold")
    return Verdict(bool(reasons), max_error, ratio, reasons)
