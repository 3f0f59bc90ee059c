"""Which sustained commands a plant can follow: the input that tracks the reference exactly.

For the true plant linearised at rest, ``x' = A x + B u``, ``y = C x`` of relative degree
r (``C A^(r-1) B != 0``), the output follows the reference model's response y_d exactly
when ``u = (y_d^(r) - C A^r x) / (C A^(r-1) B)``: the plant's zero dynamics driven by the
reference (the causal inverse). A zero of the plant in the right half plane makes that
input grow like ``exp(z t)`` even for a constant command: the committed helicopter
design's output has a zero at +0.0139 rad/s, so holding it exactly for 120 s needs about
0.55 rad of cyclic per degree, while its DC gain alone would allow 2.7 deg within the
0.35 rad limit. A hold is *feasible* when this input stays within the actuator's magnitude
and rate limits over the hold; :func:`hold_limits` gives the largest such amplitude and the DC
bound.

The input delay only shifts that input in time and is left out; the linearisation is at the
origin with the plant's nominal parameters (a first-order sizing for a nonlinear plant).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from nacgen.design.linear import ReferenceModel
from nacgen.errors import DesignCheckError
from nacgen.plant.model import Plant


@dataclass(frozen=True)
class HoldLimits:
    """The largest hold amplitudes, in the output's model unit.

    Attributes
    ----------
    tracked : float
        Largest step the plant can follow along the reference model's response for the
        whole hold within both actuator limits (the causal inverse of the module docstring).
    dc : float
        ``magnitude_limit * |G(0)|``: the largest output the input can hold at steady state.
    input_per_unit : float
        ``max |u|`` of the exact-tracking input for a unit step held as long.
    rate_per_unit : float
        ``max |u'|`` of that input.
    """

    tracked: float
    dc: float
    input_per_unit: float
    rate_per_unit: float


def _relative_degree(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> int:
    """The smallest r with ``C A^(r-1) B != 0``."""
    m = c
    for r in range(1, a.shape[0] + 1):
        if abs(float((m @ b)[0, 0])) > 1e-12 * max(1.0, np.linalg.norm(m) * np.linalg.norm(b)):
            return r
        m = m @ a
    raise DesignCheckError("the linearised plant's output does not depend on its input")


def tracking_input(plant: Plant, rm: ReferenceModel, t: np.ndarray) -> np.ndarray:
    """The input that makes the linearised plant follow ``rm``'s unit-step response exactly.

    ``t`` are equally spaced sample times from 0; the step is at t = 0. The zero
    dynamics and the reference model are advanced together, exactly for the
    held step (python-control's ``forced_response`` of the augmented system).
    """
    a, b, c = plant.linearization()
    r = _relative_degree(a, b, c)
    if r != rm.a.shape[0]:
        raise DesignCheckError(f"the linearised plant has relative degree {r}, the reference "
                               f"model order {rm.a.shape[0]}")
    c_ar = c @ np.linalg.matrix_power(a, r)
    gain = float((c @ np.linalg.matrix_power(a, r - 1) @ b)[0, 0])
    b_rm = rm.b[:, :1]  # the command input (the hedge input is not used)
    # y_d^(r) = last row of the reference model's derivative
    yd_x, yd_u = rm.a[-1:, :], b_rm[-1:, :]
    n, n_rm = a.shape[0], rm.a.shape[0]
    big_a = np.block([[a - b @ c_ar / gain, b @ yd_x / gain], [np.zeros((n_rm, n)), rm.a]])
    big_b = np.vstack([b @ yd_u / gain, b_rm])
    big_c = np.hstack([-c_ar / gain, yd_x / gain])
    big_d = yd_u / gain
    response = ct.forced_response(ct.ss(big_a, big_b, big_c, big_d), t, np.ones_like(t))
    return np.asarray(response.outputs).ravel()


def hold_limits(plant: Plant, rm: ReferenceModel, duration: float, magnitude_limit: float,
                rate_limit: float, sample_time: float) -> HoldLimits:
    """The largest step the plant can hold for ``duration`` s, and the DC bound.

    Linear in the amplitude: the limit is ``min(magnitude_limit / max|u|,
    rate_limit / max|u'|)`` of :func:`tracking_input` (u' by differences at the
    sample time).
    """
    t = np.arange(0.0, duration + sample_time / 2, sample_time)
    u = tracking_input(plant, rm, t)
    if not np.all(np.isfinite(u)):
        raise DesignCheckError("the exact-tracking input of the linearised plant overflows "
                               f"within {duration:g} s")
    peak = float(np.max(np.abs(u)))
    rate = float(np.max(np.abs(np.diff(u)))) / sample_time if u.size > 1 else 0.0
    a, b, c = plant.linearization()
    dc = abs(float(ct.dcgain(ct.ss(a, b, c, 0)))) * magnitude_limit
    tracked = min(magnitude_limit / peak if peak > 0 else np.inf,
                  rate_limit / rate if rate > 0 else np.inf)
    return HoldLimits(tracked=float(tracked), dc=float(dc), input_per_unit=peak,
                      rate_per_unit=rate)
