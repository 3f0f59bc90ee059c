"""Approximate dynamic inversion (3)/(34) and the hedge signal (35).

The pseudo-control map of (3) for the target G_d (12) is
``g_r_hat(y, ybar, u) = (y^(r) + a_{r-1} y^(r-1) + ... + a_1 y' + a_0 y) / b0``
with the derivatives from the designer's approximate model. For the R-50
model (33) and ``a = [0, 0, b0]`` this is
``(M_q^2 q + M_q b0 q + (M_delta / tau) delta_c) / b0``, whose inverse is (34).
"""

from __future__ import annotations

import casadi as ca

from nacgen.errors import DesignCheckError
from nacgen.plant.model import ApproximateModel


def pseudo_control_map(model: ApproximateModel, b0: float, a) -> ca.Function:
    """``g_r_hat(y, ybar, u, theta) -> v`` of (3), as a CasADi Function."""
    r = model.r
    if len(a) != r:
        raise DesignCheckError(f"target.a has {len(a)} entries, the model's relative degree is {r}")
    d = model.derivatives
    total = d[r - 1] + a[0] * model.y
    for i in range(1, r):
        total += a[i] * d[i - 1]
    return ca.Function("g_r_hat", [model.y, model.ybar, model.u, model.theta], [total / b0],
                       ["y", "ybar", "u", "theta"], ["v"])


def is_affine(model: ApproximateModel) -> bool:
    """Whether ``y^(r)`` of the model is affine in u."""
    gain = ca.jacobian(model.derivatives[model.r - 1], model.u)
    return not ca.depends_on(gain, model.u)


def _plain(d):
    return d


def invert(g_hat: ca.Function, y, ybar, v, theta, divisor=_plain):
    """``u = g_r_hat^{-1}(y, ybar, v)`` for a map affine in u, symbolically (34).

    ``u = (v - g_r_hat(., 0)) / (d g_r_hat / d u)``. Returns ``(u, inverted)``,
    inverted being 0 where the gain is 0 (no inverse); ``divisor`` maps the gain
    before the division (the step passes one that avoids dividing by zero).
    """
    u = ca.SX.sym("u_inv")
    g = g_hat(y, ybar, u, theta)
    gain = ca.substitute(ca.jacobian(g, u), u, 0)
    g0 = ca.substitute(g, u, 0)
    return (v - g0) / divisor(gain), gain != 0


def newton(g_hat: ca.Function, y, ybar, v, theta, u0, iterations: int, tolerance: float,
           divisor=_plain):
    """``u`` with ``g_r_hat(y, ybar, u) = v`` by a fixed number of Newton iterations from u0.

    The iteration count is fixed when the step is generated, so the C has no
    loop with a data-dependent bound. Returns ``(u, converged)``, converged
    being 1 when ``|g_r_hat(u) - v| <= tolerance (1 + |v|)`` (0 for NaN).
    ``divisor`` maps each slope before the division.
    """
    u = ca.SX.sym("u_newton")
    g = g_hat(y, ybar, u, theta)
    residual, slope = g - v, ca.jacobian(g, u)
    u_k = u0
    for _ in range(iterations):
        r, dr = ca.substitute([residual, slope], [u], [u_k])
        u_k = u_k - r / divisor(dr)
    r = ca.substitute(residual, u, u_k)
    return u_k, ca.fabs(r) <= tolerance * (1.0 + ca.fabs(v))


def hedge(g_hat: ca.Function, y, ybar, delta_c, delta_c_hat, theta):
    """``v_h = g_r_hat(., delta_c) - g_r_hat(., delta_c_hat)`` (35)."""
    return g_hat(y, ybar, delta_c, theta) - g_hat(y, ybar, delta_c_hat, theta)
