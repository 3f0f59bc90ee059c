"""The single-hidden-layer network (21), (26), (28), its input (25) and weight laws (27).

Shapes, with ``n_mu`` the length of the input mu (25) including its bias 1:
``V`` is n_mu x n2 (its first row holds the hidden biases b_v θ_v),
``W`` is (n2 + 1) x 1 (its first entry is the output bias b_w θ_w).
The hidden vector is augmented with that bias entry: ``sigma_bar = [1; sigma]``,
and ``sigma'`` is (n2 + 1) x n2 with a zero first row (docs/reading-notes.md).
"""

from __future__ import annotations

import casadi as ca

from nacgen.controller.guard import safe_divisor


def sigmoid(z, a: float):
    """The activation (28): ``1 / (1 + exp(-a z))``, elementwise."""
    return 1.0 / (1.0 + ca.exp(-a * z))


def hidden(v_w, mu, a: float):
    """``sigma_bar = [1; sigma(V^T mu)]`` and ``sigma'`` of (28), for weights V."""
    z = ca.mtimes(v_w.T, mu)
    s = sigmoid(z, a)
    n2 = z.shape[0]
    sigma_bar = ca.vertcat(1.0, s)
    sigma_prime = ca.vertcat(ca.DM.zeros(1, n2), ca.diag(a * s * (1.0 - s)))
    return sigma_bar, sigma_prime


def output(v_w, w_w, mu, a: float):
    """Network output ``v_ad = W^T sigma_bar(V^T mu)`` (21)."""
    sigma_bar, _ = hidden(v_w, mu, a)
    return ca.mtimes(w_w.T, sigma_bar)


def weight_rates(v_w, w_w, mu, xi, v0, w0, gamma_v, gamma_w, k, a: float):
    """Right-hand sides of the weight laws (27).

    ``xi`` is the scalar training signal ``E_hat^T P bbar``.

    Returns
    -------
    v_dot, w_dot
        ``-Gamma_V [mu xi W^T sigma' + k (V - V0)]`` and
        ``-Gamma_W [(sigma_bar - sigma' V^T mu) xi + k (W - W0)]``.
    """
    sigma_bar, sigma_prime = hidden(v_w, mu, a)
    v_dot = -gamma_v * (ca.mtimes(mu * xi, ca.mtimes(w_w.T, sigma_prime)) + k * (v_w - v0))
    w_dot = -gamma_w * ((sigma_bar - ca.mtimes(sigma_prime, ca.mtimes(v_w.T, mu))) * xi
                        + k * (w_w - w0))
    return v_dot, w_dot


def network_input(y, v_hist, y_hist, r: int, n1: int, spacing: int, y_scale: float,
                  v_scale: float) -> ca.SX:
    """mu of (25) with (8): ``[1, v(k-1), v(k-1-m), ..., y(k), y(k-m), ...]``, normalised.

    n1 samples of y and n1 - r of v, ``m = spacing`` samples apart. The newest v
    is v(k-1), where (25) has v(t): that breaks the algebraic loop v -> mu ->
    v_ad -> v (the network never sees the pseudo-control it is computing).
    """
    v_samples = [v_hist[i * spacing] for i in range(n1 - r)]
    y_samples = [y] + [y_hist[i * spacing - 1] for i in range(1, n1)]
    return ca.vertcat(1.0, *[s / v_scale for s in v_samples], *[s / y_scale for s in y_samples])


def ybar_input(ybar, ybar_hist, samples: int, spacing: int, scale: float) -> ca.SX:
    """Samples of the further measured outputs for mu (an extension of (25), optional):
    ``[ybar(k), ybar(k-m), ...]`` (``samples`` of each entry), normalised by ``scale``.

    ``ybar_hist`` holds past vectors of ybar, newest first, one block of len(ybar) each.
    """
    n = int(ybar.numel())
    blocks = [ybar] + [ybar_hist[(i * spacing - 1) * n:(i * spacing) * n]
                       for i in range(1, samples)]
    return ca.vertcat(*blocks) / scale


def shift_in(line: ca.SX, sample: ca.SX) -> ca.SX:
    """A delay line of (25) advanced by one sample: ``[sample, line[:-len(sample)]]``."""
    n, k = line.numel(), sample.numel()
    if n == 0:
        return line
    return ca.vertcat(sample, *[line[i] for i in range(n - k)])


def norm_bound(x, bound):
    """``x`` scaled onto ``||x||_F <= bound`` when outside (NaN propagates to the guard)."""
    norm = ca.sqrt(ca.sumsqr(x))
    return x * ca.if_else(norm > bound, bound / safe_divisor(norm), 1.0)


def smooth_projection(weights, rate, bound, epsilon: float):
    """The projection operator ``Proj(weights, rate)`` on ``||weights||_F <= bound`` (an
    extension of (27), docs/extensions.md; Pomet and Praly 1992, Lavretsky and Wise 2013,
    Def. 11.3).

    With ``f = ((1 + eps) ||weights||^2 - bound^2) / (eps bound^2)`` (0 on the inner sphere of
    radius ``bound / sqrt(1 + eps)``, 1 on the bound) the outward part of ``rate`` along
    ``weights`` is removed in proportion to f:
    ``rate - weights (weights . rate) / ||weights||^2 f`` where ``f > 0`` and
    ``weights . rate > 0``; elsewhere ``rate`` itself. Inside the inner sphere the law is
    the paper's; a weight on the bound stops growing continuously.
    """
    norm2 = ca.sumsqr(weights)
    bound2 = bound * bound
    f = ((1.0 + epsilon) * norm2 - bound2) / safe_divisor(epsilon * bound2)
    outward = ca.dot(weights, rate)
    active = ca.logic_and(f > 0, outward > 0)
    return rate - ca.if_else(active, f * outward / safe_divisor(norm2), 0.0) * weights


def weight_update(v_w, w_w, v_dot, w_dot, gate, v_bound, w_bound):
    """(V, W) after one explicit Euler step of (27), each projected onto its norm ball.

    ``gate`` is ``nn_enabled * T_s``: the weights are frozen when the network is off.
    """
    return norm_bound(v_w + gate * v_dot, v_bound), norm_bound(w_w + gate * w_dot, w_bound)
