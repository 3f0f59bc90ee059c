"""Approximate dynamic inversion (3)/(34) and the hedge signal (35).

The pseudo-control map of (3) for the target G_d (12) is
``g_r_hat(y, ybar, u) = (y^(r) + a_{r-1} y^(r-1) + ... + a_1 y' + a_0 y) / b0``
with the derivatives from the designer's approximate model. For the paper's
model (33) and ``a = [0, 0, b0]`` this is
``(M_q^2 q + M_q b0 q + (M_delta / tau) delta_c) / b0``, whose inverse is (34).
"""

from __future__ import annotations

import casadi as ca

from nacgen.controller.guard import clamp, safe_divisor
from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel


def pseudo_control_map(model: ApproximateModel, b0: float, a) -> ca.Function:
    """``g_r_hat(y, ybar, u, p_hat) -> v`` of (3), as a CasADi Function."""
    r = model.r
    if len(a) != r:
        raise DesignCheckError(f"target.a has {len(a)} entries, the model's relative degree is {r}")
    d = model.derivatives
    total = d[r - 1] + a[0] * model.y
    for i in range(1, r):
        total += a[i] * d[i - 1]
    return ca.Function("g_r_hat", [model.y, model.ybar, model.u, model.parameters], [total / b0],
                       ["y", "ybar", "u", "p_hat"], ["v"])


def is_affine(model: ApproximateModel) -> bool:
    """Whether ``y^(r)`` of the model is affine in u."""
    gain = ca.jacobian(model.derivatives[model.r - 1], model.u)
    return not ca.depends_on(gain, model.u)


def _plain(d):
    return d


def invert(g_hat: ca.Function, y, ybar, v, p_hat, divisor=_plain):
    """``u = g_r_hat^{-1}(y, ybar, v)`` for a map affine in u, symbolically (34).

    ``u = (v - g_r_hat(., 0)) / (d g_r_hat / d u)``. Returns ``(u, inverted)``,
    inverted being 0 where the gain is 0 (no inverse); ``divisor`` maps the gain
    before the division (the step passes one that avoids dividing by zero).
    """
    u = ca.SX.sym("u_inv")
    g = g_hat(y, ybar, u, p_hat)
    gain = ca.substitute(ca.jacobian(g, u), u, 0)
    g0 = ca.substitute(g, u, 0)
    return (v - g0) / divisor(gain), gain != 0


def newton(g_hat: ca.Function, y, ybar, v, p_hat, u0, iterations: int, tolerance: float,
           divisor=_plain):
    """``u`` with ``g_r_hat(y, ybar, u) = v`` by a fixed number of Newton iterations from u0.

    The iteration count is fixed when the step is generated, so the C has no
    loop with a data-dependent bound. Returns ``(u, converged)``, converged
    being 1 when ``|g_r_hat(u) - v| <= tolerance (1 + |v|)`` (0 for NaN).
    ``divisor`` maps each slope before the division.
    """
    u = ca.SX.sym("u_newton")
    g = g_hat(y, ybar, u, p_hat)
    residual, slope = g - v, ca.jacobian(g, u)
    u_k = u0
    for _ in range(iterations):
        r, dr = ca.substitute([residual, slope], [u], [u_k])
        u_k = u_k - r / divisor(dr)
    r = ca.substitute(residual, u, u_k)
    return u_k, ca.fabs(r) <= tolerance * (1.0 + ca.fabs(v))


def hedge(g_hat: ca.Function, y, ybar, delta_c, delta_c_hat, p_hat):
    """``v_h = g_r_hat(., delta_c) - g_r_hat(., delta_c_hat)`` (35)."""
    return g_hat(y, ybar, delta_c, p_hat) - g_hat(y, ybar, delta_c_hat, p_hat)


def approximate_inversion(model: ApproximateModel, g_hat: ca.Function, y, ybar, v, p_hat,
                          prev, iterations: int, tolerance: float, limit=None,
                          fallback: str = "best"):
    """delta_c of (3)/(34): exact when the model is affine in u, else Newton from ``prev``.

    When there is no inverse (zero control power) delta_c holds ``prev``, the last
    achievable command. When Newton's residual test fails, ``fallback`` decides:
    ``"hold"`` holds ``prev``; ``"best"`` (the default) takes, of ``prev``, the
    input-range ends ``-limit``, ``+limit`` and Newton's last iterate (clamped into the
    range), the one whose
    pseudo-control is nearest to v (:func:`best_candidate`): the achievable extreme
    in the right direction when v is beyond what the input can deliver. Returns
    ``(delta_c, inverted)``.
    """
    if is_affine(model):
        delta_c, inverted = invert(g_hat, y, ybar, v, p_hat, safe_divisor)
        return ca.if_else(inverted, delta_c, prev), inverted
    delta_c, inverted = newton(g_hat, y, ybar, v, p_hat, prev, iterations, tolerance,
                               safe_divisor)
    held = prev
    if fallback == "best":
        held = best_candidate(g_hat, y, ybar, v, p_hat,
                              [prev, -limit, limit, clamp(delta_c, -limit, limit)])
    return ca.if_else(inverted, delta_c, held), inverted


def best_candidate(g_hat: ca.Function, y, ybar, v, p_hat, candidates: list):
    """The candidate u whose ``g_r_hat(., u)`` is nearest to v (a NaN residual never wins;
    ties keep the earlier candidate)."""
    best = candidates[0]
    best_error = ca.fabs(g_hat(y, ybar, best, p_hat) - v)
    for candidate in candidates[1:]:
        error = ca.fabs(g_hat(y, ybar, candidate, p_hat) - v)
        better = error < best_error
        best = ca.if_else(better, candidate, best)
        best_error = ca.if_else(better, error, best_error)
    return best


def actuator_estimate(delta_c, prev, rate_limit, magnitude_limit, sample_time: float):
    """delta_c_hat of Fig. 5: delta_c after the known rate limit, then the magnitude limit."""
    step_max = rate_limit * sample_time
    return clamp(clamp(delta_c, prev - step_max, prev + step_max), -magnitude_limit,
                 magnitude_limit)
