"""Options of the weight laws (27), each off by default (docs/extensions.md).

* anti-windup of the weights: while the actuator estimate is limited, the training terms
  stop (``freeze``) and the damping may grow (``leak``);
* a pause of the training on a sustained command (``hold_time``, ``hold_ramp``);
* the e-modification (Narendra and Annaswamy 1987): damping ``k |xi|`` instead of ``k``;
* the Q-modification (Volyanskyy, Haddad and Calise 2009): W fitted to a moving window of
  the model error, estimated from the observer (19) without a derivative of y;
* concurrent learning (Chowdhary and Johnson 2011): W fitted at a stack of recorded points.

Every function builds SX expressions, branch-free: comparisons, not fmin/fmax, so NaN
propagates to the guard, and no divisor that can be 0 (:func:`guard.safe_divisor`).
"""

from __future__ import annotations

import casadi as ca

from nacgen.controller import guard, network


def weights_limited(delta_c, hedged, nn_enabled) -> ca.SX:
    """1 while the weights are limited: the hedge's limits change the command (``hedged``:
    the command after the limits the hedge (35) reacts to) and the network is on."""
    return ca.logic_and(hedged != delta_c, nn_enabled > 0)


def hold_timer(timer, previous, y_c, hold_time, hold_ramp, sample_time: float) -> ca.SX:
    """The timer after this sample: the seconds the command has stayed exactly equal to the
    previous sample's, 0 on any change, at most ``hold_time + hold_ramp``."""
    top = hold_time + hold_ramp
    counted = timer + sample_time
    return ca.if_else(y_c == previous, ca.if_else(counted > top, top, counted), 0.0)


def hold_gate(timer, hold_time, hold_ramp) -> ca.SX:
    """``clamp((hold_time + hold_ramp - timer) / hold_ramp, 0, 1)``: 1 until the command has
    been held ``hold_time``, then falling to 0 over ``hold_ramp``."""
    ramp = (hold_time + hold_ramp - timer) / guard.safe_divisor(hold_ramp)
    return guard.clamp(ramp, 0.0, 1.0)


def damping(k, xi, kind: str, limited=None, leak=None):
    """The damping gain of (27): ``k`` (the paper's, a sigma-modification) or ``k |xi|``
    (``kind = "e"``, the e-modification), times ``1 + leak`` while ``limited`` (when given)."""
    gain = k * ca.fabs(xi) if kind == "e" else k
    if limited is not None:  # limited is 0 or 1
        gain = gain * (1.0 + leak * limited)
    return gain


def model_error_sample(h, e, eta, e_hat, cbar, v_ad) -> ca.SX:
    """``Delta_hat = v_ad - h . nu``: the model error of this sample, from the observer's
    innovation ``nu = [e; eta] - Cbar E_hat`` (``h``: :func:`nacgen.design.linear.
    model_error_estimator`, the left inverse of its DC gain)."""
    nu = ca.vertcat(e, eta) - ca.mtimes(ca.DM(cbar), e_hat)
    return v_ad - ca.mtimes(ca.DM(h), nu)


def blocks(line, size: int) -> list:
    """The consecutive blocks of ``size`` entries of a delay line, newest first."""
    return [line[i * size:(i + 1) * size] for i in range(line.numel() // size)]


def window_sums(sigma_line, delta_line, n_sigma: int, sample_time: float):
    """``(S, D)``: the rectangle-rule integrals over the window of sigma_bar and of the model
    error's samples, ``T_s`` times the sums of the lines."""
    total = blocks(sigma_line, n_sigma)[0]
    for block in blocks(sigma_line, n_sigma)[1:]:
        total = total + block
    return sample_time * total, sample_time * ca.sum1(delta_line)


def window_full(sigma_line, n_sigma: int) -> ca.SX:
    """1 when every sample of the window holds data (each sigma_bar's bias entry is 1, 0
    in a window not yet filled since the start or a reset)."""
    bias = [block[0] for block in blocks(sigma_line, n_sigma)]
    return ca.sum1(ca.vertcat(*bias)) == len(bias)


def q_fit_rate(w_w, s, d):
    """``(W^T S - D) S``: the gradient in W of ``r^2 / 2``, r = ``W^T S - D`` the window's
    residual of the current W against the model error."""
    return (ca.dot(w_w, s) - d) * s


def cl_record(stack_mu, stack_delta, count, mu, delta_mean, spacing: int, full):
    """The stack of concurrent learning after this sample, and its counter.

    Every ``spacing`` samples (the counter reaching ``spacing``, then 0), when the Q window
    is ``full``, ``(mu, delta_mean)`` is pushed on the stack (newest first, the oldest
    dropped); otherwise the stack is kept.
    """
    due = count + 1 >= spacing
    record = ca.logic_and(due, full)
    pushed_mu = network.shift_in(stack_mu, mu)
    pushed_delta = network.shift_in(stack_delta, delta_mean)
    return (ca.if_else(record, pushed_mu, stack_mu), ca.if_else(record, pushed_delta, stack_delta),
            ca.if_else(due, 0.0, count + 1))


def cl_rate(v_w, w_w, stack_mu, stack_delta, a: float):
    """``sum_j m_j sigma_bar_j (W^T sigma_bar_j - Delta_hat_j)``, sigma_bar_j =
    ``sigma_bar(V^T mu_j)`` at the current V, m_j the bias entry of mu_j (1 for a recorded
    point, 0 for an empty slot)."""
    n_mu = v_w.shape[0]
    total = None
    for j, mu_j in enumerate(blocks(stack_mu, n_mu)):
        sigma_bar, _ = network.hidden(v_w, mu_j, a)
        term = mu_j[0] * sigma_bar * (ca.dot(w_w, sigma_bar) - stack_delta[j])
        total = term if total is None else total + term
    return total
