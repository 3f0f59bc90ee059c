"""The guard of the step: finite, in-range inputs, parameters and updates, or the state holds.

When an input or runtime parameter is non-finite or out of range, or the
updated state is not finite and within :data:`STATE_BOUND`, the step leaves
its state unchanged and holds delta_c at the last achievable command; the
``status`` diagnostic says why (:class:`~nacgen.controller.status.Status`).
Every test is a comparison, never ``fmin``/``fmax``, so NaN is never hidden;
and no division in the step divides by zero, not even in a branch that
``if_else`` discards (:func:`safe_divisor`).
"""

from __future__ import annotations

import casadi as ca

from nacgen.controller.status import Status

#: Inputs y, ybar, y_c beyond this magnitude are rejected by the guard.
INPUT_BOUND = 1e6
#: Runtime parameters beyond this magnitude are rejected by the guard.
PARAM_BOUND = 1e12
#: An updated state entry beyond this magnitude counts as diverged.
STATE_BOUND = 1e12
#: A command beyond this magnitude counts as diverged.
COMMAND_BOUND = 1e300

#: Runtime flags, which must lie in [0, 1].
FLAGS = ("nn_enabled", "hedging_enabled")
#: Runtime gains, which must be >= 0.
GAINS = ("gamma_v", "gamma_w", "k")
#: Runtime limits and bounds, which must be > 0.
LIMITS = ("magnitude_limit", "rate_limit", "v_norm_bound", "w_norm_bound")


def all_within(x: ca.SX, bound: float) -> ca.SX:
    """1 when every entry is finite and within +-bound (false for NaN: no fmin/fmax)."""
    ok = ca.SX(1)
    for i in range(x.numel()):
        ok = ca.logic_and(ok, ca.fabs(x[i]) <= bound)
    return ok


def clamp(x, lo, hi):
    """``lo <= x <= hi`` by comparisons, so that NaN propagates (fmin/fmax would hide it)."""
    return ca.if_else(x > hi, hi, ca.if_else(x < lo, lo, x))


def safe_divisor(d):
    """``d``, or 1 where it is 0: SX ``if_else`` evaluates both branches, so a quotient
    that a branch discards must still not divide by zero (the C must be free of it)."""
    return ca.if_else(d != 0, d, 1.0)


def parameters_in_range(p: dict) -> ca.SX:
    """Runtime parameters finite and within :data:`PARAM_BOUND`, flags in [0, 1],
    gains >= 0, limits and bounds > 0."""
    ok = all_within(ca.vertcat(*p.values()), PARAM_BOUND)
    for flag in FLAGS:
        ok = ca.logic_and(ok, ca.logic_and(p[flag] >= 0, p[flag] <= 1))
    for gain in GAINS:
        ok = ca.logic_and(ok, p[gain] >= 0)
    for limit in LIMITS:
        ok = ca.logic_and(ok, p[limit] > 0)
    return ok


def inputs_ok(y, ybar, y_c, p: dict) -> ca.SX:
    """1 when the measurements, the command and every runtime parameter may be used."""
    return ca.logic_and(all_within(ca.vertcat(y, ybar, y_c), INPUT_BOUND), parameters_in_range(p))


def update_ok(state_next, delta_c) -> ca.SX:
    """1 when the updated state and the command are finite and within their bounds."""
    return ca.logic_and(all_within(state_next, STATE_BOUND), all_within(delta_c, COMMAND_BOUND))


def status_word(inputs: ca.SX, update: ca.SX, ok: ca.SX, limited: ca.SX, inverted: ca.SX
                ) -> ca.SX:
    """The ``status`` diagnostic: the sum of the :class:`Status` bits that apply.

    ``ok`` is ``inputs and update`` (the same expression the step selects on).
    """
    return (int(Status.INPUT_REJECTED) * ca.logic_not(inputs)
            + int(Status.UPDATE_REJECTED) * ca.logic_and(inputs, ca.logic_not(update))
            + int(Status.ACTUATOR_LIMITED) * ca.logic_and(ok, limited)
            + int(Status.INVERSION_FALLBACK) * ca.logic_and(ok, ca.logic_not(inverted)))
