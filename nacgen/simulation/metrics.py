"""Summary numbers of a run, in the unit shown of the plant's output."""

from __future__ import annotations

import numpy as np

from nacgen.compat import deprecated_metric_aliases
from nacgen.plant.model import Signal
from nacgen.simulation.history import History


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


def metrics(history: History, output: Signal) -> dict:
    """Summary numbers of a run.

    ``rms_error``/``max_error`` are of ``y_rm - y`` (y_rm the hedged reference
    model's output), ``rms_command_error`` of ``y_c - y``, in the output's unit
    shown (``unit``); ``max_abs_delta_c`` in the input's model unit. The
    ``*_deg`` keys of nacgen 0.1 follow for one release (deprecated).
    """
    e = history.diagnostic("y_rm") - history.y
    ec = history.y_c - history.y
    arrays = (history.y, history.delta_c, history.diag, history.w_norm, history.v_norm)
    finite = bool(all(np.all(np.isfinite(a)) for a in arrays))
    model_units = {"rms_error": _rms(e), "max_error": float(np.max(np.abs(e))),
                   "rms_command_error": _rms(ec)}
    return {
        **{key: output.shown(value) for key, value in model_units.items()},
        "unit": output.unit,
        "max_abs_delta_c": float(np.max(np.abs(history.delta_c))),
        "max_abs_W": history.max_abs_w,
        "max_abs_V": history.max_abs_v,
        "finite": finite,
        "steps": int(history.t.size),
        "wall_s": history.wall_s,
        **deprecated_metric_aliases(model_units),
    }
