"""Summary numbers of a run, in the unit shown of the plant's output, and its health."""

from __future__ import annotations

import math

import numpy as np

from nacgen.compat import deprecated_metric_aliases
from nacgen.controller.status import counts
from nacgen.design.linear import ReferenceModel
from nacgen.plant.model import Signal
from nacgen.simulation.health import Reach, assess, ideal_response, lost_reference, time_at_bound
from nacgen.simulation.history import History


def _rms(x: np.ndarray) -> float:
    """rms of ``x``; inf or NaN for a run that overflowed, without numpy's warning (the run's
    ``finite``/``healthy`` say it, in one line)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sqrt(np.mean(x ** 2)))


#: The output is on the wrong side of a non-zero command when beyond zero by this share of it.
WRONG_SIDE = 0.1
#: Runs at least twice this long report ``late_early_ratio`` over their first and last such span.
DRIFT_SPAN = 100.0


def wrong_side_s(y: np.ndarray, y_c: np.ndarray, dt: float) -> float:
    """Seconds with y on the other side of zero from a non-zero command y_c, by more than
    :data:`WRONG_SIDE` of the command (an infeasible hold must never do that)."""
    wrong = (y_c != 0) & (np.sign(y_c) * y < -WRONG_SIDE * np.abs(y_c))
    return float(np.count_nonzero(wrong)) * dt


def drift_metrics(e_ideal: np.ndarray, dt: float, window: float) -> dict:
    """``rms_ideal_error_window`` (over the last ``window`` s; None without one) and
    ``late_early_ratio`` (rms ideal error of the last :data:`DRIFT_SPAN` s over the first's;
    None for a run shorter than twice that), in model units."""
    n = e_ideal.size
    last = int(round(window / dt)) if window > 0 and dt > 0 else 0
    span = int(round(DRIFT_SPAN / dt)) if dt > 0 else 0
    ratio = None
    if span and n >= 2 * span:
        early = _rms(e_ideal[:span])
        ratio = _rms(e_ideal[-span:]) / early if early > 0 else None
    return {"rms_ideal_error_window": _rms(e_ideal[-last:]) if last else None,
            "late_early_ratio": ratio}


def metrics(history: History, output: Signal, reference: ReferenceModel,
            window: float = 0.0, y_ideal: np.ndarray | None = None,
            reach: Reach | None = None) -> dict:
    """Summary numbers of a run.

    ``rms_error``/``max_error`` are of ``y_rm - y`` (y_rm the hedged reference model's
    trajectory: a held or reset step reports the state's own y_rm, never 0),
    ``rms_ideal_error``/``max_ideal_error`` of ``y_ideal - y`` (the reference model without
    hedging, :func:`~nacgen.simulation.health.ideal_response`), ``rms_command_error`` of
    ``y_c - y``, ``max_abs_y_c`` the command's peak,
    ``rms_true_ideal_error``/``max_true_ideal_error`` of ``y_ideal - y_true`` (y is the
    measured output, the true one plus the output disturbance; without one they are the
    ideal errors), all in the output's unit shown (``unit``); ``max_abs_delta_c`` in the
    input's model unit; ``count_<bit>`` the samples with each status bit;
    ``time_at_weight_bound_s``; ``healthy`` and its ``reasons``; ``wrong_side_s``
    (:func:`wrong_side_s`), and of :func:`drift_metrics` ``rms_ideal_error_window`` over the
    scenario's last ``window`` s and ``late_early_ratio``. ``max_norm_W``/``max_norm_V`` the
    largest ``||W||_F``/``||V||_F``; ``lost_reference``
    (:func:`~nacgen.simulation.health.lost_reference`, also a reason of ``healthy``).
    ``reach`` (the true plant's DC gain and the reference model's settling time) enables the
    latch-up reason. The ``*_deg`` keys of nacgen 0.1 follow for one release (deprecated),
    for an output shown in degrees only (:func:`~nacgen.compat.deprecated_metric_aliases`).
    ``y_ideal`` may pass the ideal response already computed (by
    :func:`~nacgen.simulation.health.ideal_responses` for a batch: the same numbers).
    """
    if y_ideal is None:
        y_ideal = ideal_response(reference, history.y_c, float(history.y[0]))
    e = history.diagnostic("y_rm") - history.y
    e_ideal = y_ideal - history.y
    ec = history.y_c - history.y
    arrays = (history.y, history.delta_c, history.diag, history.w_norm, history.v_norm)
    finite = bool(all(np.all(np.isfinite(a)) for a in arrays))
    e_true = y_ideal - history.true_output
    model_units = {"rms_error": _rms(e), "max_error": float(np.max(np.abs(e))),
                   "rms_ideal_error": _rms(e_ideal),
                   "max_ideal_error": float(np.max(np.abs(e_ideal))),
                   "rms_command_error": _rms(ec),
                   "max_abs_y_c": float(np.max(np.abs(history.y_c))),
                   "rms_true_ideal_error": _rms(e_true),
                   "max_true_ideal_error": float(np.max(np.abs(e_true)))}
    dt = float(history.t[1] - history.t[0]) if history.t.size > 1 else 0.0
    drift = drift_metrics(e_ideal, dt, window)
    windowed = drift["rms_ideal_error_window"]
    at_bound = time_at_bound(history)
    healthy, reasons = assess(history, finite, at_bound, e_ideal, reach)
    return {
        **{key: output.shown(value) for key, value in model_units.items()},
        "rms_ideal_error_window": None if windowed is None else output.shown(windowed),
        "late_early_ratio": drift["late_early_ratio"],
        "wrong_side_s": wrong_side_s(history.y, history.y_c, dt),
        "lost_reference": lost_reference(e_ideal, history.y_c),
        "unit": output.unit,
        "max_abs_delta_c": float(np.max(np.abs(history.delta_c))),
        "max_abs_W": history.max_abs_w,
        "max_abs_V": history.max_abs_v,
        "max_norm_W": float(np.max(history.w_norm)),
        "max_norm_V": float(np.max(history.v_norm)),
        "time_at_weight_bound_s": at_bound,
        **{f"count_{key}": n for key, n in counts(history.diagnostic("status")).items()},
        "finite": finite,
        "healthy": healthy,
        "reasons": reasons,
        "steps": int(history.t.size),
        "wall_s": history.wall_s,
        **deprecated_metric_aliases(model_units, output),
    }


#: A scenario's scored error with the network more than this share above the error
#: without it is a network that made the scenario worse (it must never; a tenth leaves
#: room for the noise of one run) ...
NETWORK_WORSE = 0.10
#: ... when the two differ by more than this share of the command's peak: two errors below
#: a hundredth of the command are both tracking, whatever their ratio (the r = 3 design's
#: recover-0 settles within 0.007 deg with the network and 0.001 deg without, after 5.35 deg).
NETWORK_FLOOR = 0.01


def network_excess(on: dict, off: dict, scenario) -> float:
    """How much worse the run with the network (summary ``on``) is than the run without
    (``off``): ``e_on / e_off - 1`` of their :func:`scored_error`, or 0 when it is not
    worse, or worse by at most :data:`NETWORK_FLOOR` times the command's peak."""
    e_on, e_off = scored_error(on, scenario), scored_error(off, scenario)
    floor = NETWORK_FLOOR * max(on.get("max_abs_y_c", 0.0), off.get("max_abs_y_c", 0.0))
    if e_on - e_off <= floor:
        return 0.0
    return math.inf if e_off <= 0 else e_on / e_off - 1.0


def scored_error(row: dict, scenario) -> float:
    """The error scored: the ideal error (over the window when there is one), but the error
    against the hedged reference for a scenario with its own, tighter actuator (the ideal
    response is out of that actuator's reach by construction: hedging is what it tests)."""
    if scenario.actuator is not None:
        return row["rms_error"]
    window = row.get("rms_ideal_error_window")
    return row["rms_ideal_error"] if window is None else window
