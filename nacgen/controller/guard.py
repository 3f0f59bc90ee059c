"""The guard of the step: an intact state, finite in-range inputs, parameters and updates.

* A state that is not intact (:func:`state_intact`: an entry non-finite or out of
  its range) is not used: the step re-initialises it from the measurement, as
  ``initial_state(y)`` does, and outputs the design's safe command
  (``Status.STATE_RESET``).
* When an input or runtime parameter is non-finite or out of range, or the
  updated state is not finite and within :data:`STATE_BOUND`, the step leaves
  its state unchanged and holds delta_c at the last achievable command.

The ``status`` diagnostic says which (:class:`~nacgen.controller.status.Status`).
Every test is a comparison, never ``fmin``/``fmax``, so NaN is never hidden;
and no division in the step divides by zero, not even in a branch that
``if_else`` discards (:func:`safe_divisor`).
"""

from __future__ import annotations

import math

import casadi as ca

from nacgen.controller.status import Status
from nacgen.design import runtime_parameters
from nacgen.limits import (
    COMMAND_BOUND,
    INPUT_BOUND,
    INTEGRITY_SLACK,
    PARAM_BOUND,
    STATE_BOUND,
)

# The bounds (nacgen.limits): inputs beyond INPUT_BOUND and runtime parameters beyond
# PARAM_BOUND are rejected; an updated state beyond STATE_BOUND (1-norm) or a command
# beyond COMMAND_BOUND counts as diverged; an incoming state is intact with its weights
# within INTEGRITY_SLACK times their norm bounds and its actuator estimate within
# INTEGRITY_SLACK times the magnitude limit (the slack lets a bound be lowered at run time
# without a reset).

#: Runtime flags, which must lie in [0, 1] (:mod:`nacgen.design.runtime_parameters`).
FLAGS = runtime_parameters.with_rule("flag")
#: Runtime gains, which must be >= 0.
GAINS = runtime_parameters.with_rule("gain")
#: Runtime limits and bounds, which must be > 0.
LIMITS = runtime_parameters.with_rule("limit")


def all_within(x: ca.SX, bound: float) -> ca.SX:
    """1 when every entry is finite and within +-bound (false for NaN: no fmin/fmax)."""
    ok = ca.SX(1)
    for i in range(x.numel()):
        ok = ca.logic_and(ok, ca.fabs(x[i]) <= bound)
    return ok


def one_norm(x: ca.SX) -> ca.SX:
    """``sum |x_i|``: NaN or inf if any entry is, at least each ``|x_i|`` otherwise.

    ``one_norm(x) <= bound`` checks finiteness and range of a whole vector at two
    operations an entry (a test per entry costs three).
    """
    total = ca.SX(0)
    for i in range(x.numel()):
        total = total + ca.fabs(x[i])
    return total


def clamp(x, lo, hi):
    """``lo <= x <= hi`` by comparisons, so that NaN propagates (fmin/fmax would hide it)."""
    return ca.if_else(x > hi, hi, ca.if_else(x < lo, lo, x))


def command_limit(magnitude_limit, design_limit: float):
    """The bound the output command is clipped to: the runtime ``magnitude_limit`` when it
    is a valid limit (``0 < limit <= PARAM_BOUND``; false for NaN), else the design's."""
    valid = ca.logic_and(magnitude_limit > 0, magnitude_limit <= PARAM_BOUND)
    return ca.if_else(valid, magnitude_limit, design_limit)


def safe_divisor(d):
    """``d``, or 1 where it is 0: SX ``if_else`` evaluates both branches, so a quotient
    that a branch discards must still not divide by zero (the C must be free of it)."""
    return ca.if_else(d != 0, d, 1.0)


def parameter_range(name: str) -> tuple[float, float, bool]:
    """``(low, high, open_low)``: the values of runtime parameter ``name`` the guard accepts
    (:func:`parameters_in_range`), ``low <= value <= high``, or ``low < value`` when
    ``open_low`` (the limits and bounds), from the rule of its declaration
    (:data:`nacgen.design.runtime_parameters.RULES`); a model estimate is any number within
    :data:`PARAM_BOUND`. For an interface that declares them (the FMU's min and max)."""
    rule = next((p.rule for p in runtime_parameters.RUNTIME_PARAMETERS if p.name == name), None)
    if rule is None:
        return -PARAM_BOUND, PARAM_BOUND, False
    low, open_low, high = runtime_parameters.RULES[rule]
    return low, PARAM_BOUND if high is None else high, open_low


def parameter_violation(name: str, value: float) -> str | None:
    """Why the guard rejects runtime parameter ``name`` at ``value`` (None if it accepts).

    The rules of :func:`parameters_in_range`, in Python, for checks before generation.
    """
    if not (math.isfinite(value) and abs(value) <= PARAM_BOUND):
        return f"not finite and within +-{PARAM_BOUND:g}"
    if name in FLAGS and not 0 <= value <= 1:
        return "outside [0, 1]"
    if name in GAINS and value < 0:
        return "negative"
    if name in LIMITS and value <= 0:
        return "not > 0"
    return None


def parameters_in_range(p: dict) -> ca.SX:
    """Runtime parameters finite and within :data:`PARAM_BOUND`, flags in [0, 1],
    gains >= 0, limits and bounds > 0 (those of ``p``: a step has its options' only)."""
    ok = all_within(ca.vertcat(*p.values()), PARAM_BOUND)
    for flag in (name for name in FLAGS if name in p):
        ok = ca.logic_and(ok, ca.logic_and(p[flag] >= 0, p[flag] <= 1))
    for gain in (name for name in GAINS if name in p):
        ok = ca.logic_and(ok, p[gain] >= 0)
    for limit in (name for name in LIMITS if name in p):
        ok = ca.logic_and(ok, p[limit] > 0)
    return ok


def inputs_ok(y, ybar, y_c, params_ok: ca.SX) -> ca.SX:
    """1 when the measurements, the command and every runtime parameter may be used."""
    return ca.logic_and(all_within(ca.vertcat(y, ybar, y_c), INPUT_BOUND), params_ok)


def norm_ok(state_next) -> ca.SX:
    """1 when the updated state is finite, its 1-norm within :data:`STATE_BOUND`."""
    return one_norm(state_next) <= STATE_BOUND


def update_ok(state_norm_ok, delta_c) -> ca.SX:
    """1 when the updated state is (``state_norm_ok``, :func:`norm_ok`) and the command
    (within :data:`COMMAND_BOUND`) is finite and in range."""
    return ca.logic_and(state_norm_ok, all_within(delta_c, COMMAND_BOUND))


#: State segments that hold past measurements or commands (checked as inputs are).
MEASURED = ("y_hist", "ybar_hist", "command_prev")
#: State segments checked by their own norm bounds.
WEIGHTS = ("V", "W")


def state_intact(x: dict, p: dict, params_ok: ca.SX) -> ca.SX:
    """1 when the incoming state may be used (0 for NaN, inf or an entry out of range).

    Ranges: the 1-norm of the reference model, compensator, observer, v history, the
    options' state (timer, windows, stack) and actuator estimate within
    :data:`STATE_BOUND` (what an update may reach), of the y (and ybar) history and the
    previous command within :data:`INPUT_BOUND` per entry (what a measurement may be),
    ``||V||_F`` and ``||W||_F`` within :data:`STATE_BOUND`; and, when the runtime
    parameters are valid (``params_ok``), ``||V||_F``, ``||W||_F`` within
    :data:`INTEGRITY_SLACK` times their norm bounds and the actuator estimate
    within :data:`INTEGRITY_SLACK` times the magnitude limit. (With invalid
    parameters the step is rejected and the state held; they do not reset it.)
    """
    linear = ca.vertcat(*(x[n] for n in x if n not in MEASURED + WEIGHTS))
    measured = ca.vertcat(*(x[n] for n in x if n in MEASURED))
    ss_v, ss_w = ca.sumsqr(x["V"]), ca.sumsqr(x["W"])
    in_range = ca.logic_and(
        ca.logic_and(one_norm(linear) <= STATE_BOUND, all_within(measured, INPUT_BOUND)),
        ca.logic_and(ss_v <= STATE_BOUND ** 2, ss_w <= STATE_BOUND ** 2))
    bounded = ca.logic_and(
        ca.logic_and(ss_v <= (INTEGRITY_SLACK * p["v_norm_bound"]) ** 2,
                     ss_w <= (INTEGRITY_SLACK * p["w_norm_bound"]) ** 2),
        ca.fabs(x["delta_c_hat"][0]) <= INTEGRITY_SLACK * p["magnitude_limit"])
    return ca.logic_and(in_range, ca.logic_or(bounded, ca.logic_not(params_ok)))


def status_word(intact: ca.SX, inputs: ca.SX, update: ca.SX, ok: ca.SX, limited: ca.SX,
                inverted: ca.SX) -> ca.SX:
    """The ``status`` diagnostic: the sum of the :class:`Status` bits that apply.

    ``ok`` is ``intact and inputs and update`` (the expression the step selects on).
    """
    return (int(Status.INPUT_REJECTED) * ca.logic_not(inputs)
            + int(Status.UPDATE_REJECTED) * ca.logic_and(ca.logic_and(intact, inputs),
                                                         ca.logic_not(update))
            + int(Status.ACTUATOR_LIMITED) * ca.logic_and(ok, limited)
            + int(Status.INVERSION_FALLBACK) * ca.logic_and(ok, ca.logic_not(inverted))
            + int(Status.STATE_RESET) * ca.logic_not(intact))
