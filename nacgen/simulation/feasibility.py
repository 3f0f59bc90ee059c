"""Which sustained commands a plant can follow: the input that tracks the reference exactly.

For the true plant linearised at rest, ``x' = A x + B u``, ``y = C x`` of relative degree
r (``C A^(r-1) B != 0``), the output follows the reference model's response y_d exactly
when ``u = (y_d^(r) - C A^r x) / (C A^(r-1) B)``: the plant's zero dynamics driven by the
reference (the causal inverse). A zero of the plant in the right half plane makes that
input grow like ``exp(z t)`` even for a constant command: the committed r = 3
design's output has a zero at +0.0139 rad/s, so holding it exactly for 120 s needs about
0.55 rad of cyclic per degree, while its DC gain alone would allow 2.7 deg within the
0.35 rad limit. A hold is *feasible* when this input stays within the actuator's magnitude
and rate limits over the hold; :func:`hold_limits` gives the largest such amplitude and the DC
bound.

The input delay only shifts that input in time and is left out; the linearisation is at the
origin with the plant's nominal parameters (a first-order sizing for a nonlinear plant).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import casadi as ca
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
    import control as ct  # here: seconds of start-up a cached preparation does not pay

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


def dc_gain(plant: Plant) -> float:
    """``|G(0)|`` of the plant linearised at rest: the output per unit input held at steady
    state (inf for a plant with an integrator, whose output a constant input does not hold)."""
    import control as ct

    a, b, c = plant.linearization()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control warns for a singular A
        gain = abs(float(np.real(ct.dcgain(ct.ss(a, b, c, 0)))))
    return gain if np.isfinite(gain) else float("inf")


def frequency_gain(plant: Plant, omega: float, bandwidth: float = 0.0, damping: float = 0.7
                   ) -> float:
    """``|G(j omega)|`` of the plant linearised at rest, with an unmodelled second-order
    actuator (unit DC gain, ``bandwidth`` rad/s, ``damping``) in series when bandwidth > 0."""
    a, b, c = plant.linearization()
    g = complex((c @ np.linalg.solve(1j * omega * np.eye(a.shape[0]) - a,
                                     b.astype(complex)))[0, 0])
    if bandwidth > 0:
        g *= bandwidth ** 2 / (bandwidth ** 2 - omega ** 2 + 2j * damping * bandwidth * omega)
    return abs(g)


#: Output steps per linear DC limit of the steady-state continuation of :func:`dc_reach`.
REACH_LEVELS = 20
#: The continuation goes at most this many linear DC limits far.
REACH_SPAN = 4.0
#: Bisections of the last step, where the input leaves its limit or the branch ends.
REACH_BISECTIONS = 10


def _equilibrium_function(plant: Plant) -> ca.Function:
    """``(z, y_target) -> (F, dF/dz)`` with ``z = [x; u]`` and ``F = [f(x, u); g(x) - y_target]``
    at the nominal parameters: its roots are the true plant's steady states at that output."""
    xdot, y, _ = plant.nominal()
    z = ca.vertcat(plant.x, plant.u)
    target = ca.SX.sym("y_target")
    residual = ca.vertcat(xdot, y - target)
    return ca.Function("equilibrium", [z, target], [residual, ca.jacobian(residual, z)])


def _newton(fun: ca.Function, z: np.ndarray, target: float, iterations: int = 30
            ) -> np.ndarray | None:
    """A root of ``fun`` near ``z`` (None when Newton does not converge)."""
    for _ in range(iterations):
        residual, jac = (np.array(m, dtype=float) for m in fun(z, target))
        if not np.all(np.isfinite(residual)):
            return None
        if np.max(np.abs(residual)) <= 1e-10 * (1.0 + abs(target)):
            return z
        try:
            z = z - np.linalg.solve(jac, residual.ravel())
        except np.linalg.LinAlgError:
            return None
    return None


def _held(fun: ca.Function, z: np.ndarray, level: float, limit: float) -> np.ndarray | None:
    """The steady state at output ``level`` continued from ``z``, if its input is in the limit."""
    z_next = _newton(fun, z, level)
    return z_next if z_next is not None and abs(z_next[-1]) <= limit else None


def dc_reach(plant: Plant, magnitude_limit: float) -> float:
    """The largest ``|y|`` the *true* plant holds at steady state with ``|u| <= magnitude_limit``,
    in both directions from rest (the smaller of the two), in the output's model unit.

    The steady states ``f(x, u) = 0`` with ``g(x) = y`` are followed from rest in output
    steps of :data:`REACH_LEVELS` per linear DC limit (``|G(0)| magnitude_limit``,
    :func:`dc_gain`), each by Newton from the last, until the input leaves the limit or no
    steady state continues the branch (an output the plant cannot hold at any input: a
    softening nonlinearity); that last step is bisected. The search stops at
    :data:`REACH_SPAN` linear DC limits (a plant that holds more is credited that much).
    A linear plant gives its linear DC limit; a quadratic damping (the r = 1 design's)
    a third of it.
    A plant with an integrator holds any output: inf.
    """
    linear = dc_gain(plant) * magnitude_limit
    if not np.isfinite(linear):
        return float("inf")
    fun = _equilibrium_function(plant)
    step = linear / REACH_LEVELS
    reach = []
    for sign in (1.0, -1.0):
        z, good, bad = np.zeros(plant.n + 1), 0.0, None
        while good < REACH_SPAN * linear - step / 2:
            z_next = _held(fun, z, sign * (good + step), magnitude_limit)
            if z_next is None:
                bad = good + step
                break
            z, good = z_next, good + step
        for _ in range(REACH_BISECTIONS if bad is not None else 0):
            mid = 0.5 * (good + bad)
            z_mid = _held(fun, z, sign * mid, magnitude_limit)
            if z_mid is None:
                bad = mid
            else:
                z, good = z_mid, mid
        reach.append(good)
    return float(min(reach))


#: A saturated open-loop response escapes when its state leaves this bound (or is not
#: finite): a finite escape time, not the steady growth of an integrator (a double
#: integrator's output under a held input grows as t^2 and comes back with the opposite input).
ESCAPE_BOUND = 1e100


def saturated_escape(plant: Plant, magnitude_limit: float, duration: float,
                     sample_time: float) -> bool:
    """Whether the *true* plant, from rest, leaves :data:`ESCAPE_BOUND` within ``duration``
    s with its input held at ``+magnitude_limit`` or at ``-magnitude_limit`` (RK4 steps of
    ``sample_time``): a finite escape (a softening spring), after which no input brings it
    back. A command beyond reach then drives the loop to the escape: the classes beyond
    reach are left out for such a plant (:mod:`nacgen.simulation.operation`).
    """
    from nacgen.plant.discrete import rk4_step

    step, p = rk4_step(plant), plant.nominal_parameters
    n = int(np.ceil(duration / sample_time))
    x = ca.SX.sym("x", plant.n)
    for u in (magnitude_limit, -magnitude_limit):
        held = ca.Function("held", [x], [step(x, u, sample_time, p)])
        states = np.array(held.mapaccum(n)(np.zeros(plant.n)))  # one call: every sample
        if not (np.all(np.isfinite(states)) and np.max(np.abs(states)) <= ESCAPE_BOUND):
            return True
    return False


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
    dc = dc_gain(plant) * magnitude_limit
    tracked = min(magnitude_limit / peak if peak > 0 else np.inf,
                  rate_limit / rate if rate > 0 else np.inf)
    return HoldLimits(tracked=float(tracked), dc=float(dc), input_per_unit=peak,
                      rate_per_unit=rate)
