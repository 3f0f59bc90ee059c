"""sigma', the network output and the weight laws (27) against finite differences."""

import casadi as ca
import numpy as np
import pytest

from nacgen.controller import network

A_SIG = 1.7
RNG = np.random.default_rng(42)
N_MU, N2 = 4, 3


def _num(expr, *syms):
    return ca.Function("f", list(syms), [expr])


@pytest.fixture(scope="module")
def syms():
    v = ca.SX.sym("V", N_MU, N2)
    w = ca.SX.sym("W", N2 + 1)
    mu = ca.SX.sym("mu", N_MU)
    return v, w, mu


def _point():
    return RNG.normal(size=(N_MU, N2)), RNG.normal(size=N2 + 1), RNG.normal(size=N_MU)


def test_sigma_prime_is_the_derivative_of_sigma():
    z = ca.SX.sym("z", 5)
    s = network.sigmoid(z, A_SIG)
    zv = RNG.normal(size=5)
    f = _num(s, z)
    h = 1e-6
    fd = np.array([(np.array(f(zv + h * np.eye(5)[i])) - np.array(f(zv - h * np.eye(5)[i])))
                   .ravel()[i] / (2 * h) for i in range(5)])
    sv = 1 / (1 + np.exp(-A_SIG * zv))
    np.testing.assert_allclose(fd, A_SIG * sv * (1 - sv), rtol=1e-7)


def test_hidden_layer_shapes_and_bias_row(syms):
    v, _, mu = syms
    sigma_bar, sigma_prime = network.hidden(v, mu, A_SIG)
    assert sigma_bar.shape == (N2 + 1, 1)
    assert sigma_prime.shape == (N2 + 1, N2)
    vv, _, mv = _point()
    sp = np.array(_num(sigma_prime, v, mu)(vv, mv))
    assert np.all(sp[0] == 0)
    z = vv.T @ mv
    s = 1 / (1 + np.exp(-A_SIG * z))
    np.testing.assert_allclose(np.diag(sp[1:]), A_SIG * s * (1 - s), rtol=1e-14)
    np.testing.assert_allclose(sp[1:] - np.diag(np.diag(sp[1:])), 0)
    sb = np.array(_num(sigma_bar, v, mu)(vv, mv)).ravel()
    np.testing.assert_allclose(sb, np.concatenate([[1.0], s]), rtol=1e-14)


def _fd_grad(f, x, h=1e-6):
    g = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        d = np.zeros_like(x)
        d[idx] = h
        g[idx] = (float(f(x + d)) - float(f(x - d))) / (2 * h)
    return g


def test_weight_laws_are_gradient_descent_on_xi_v_ad(syms):
    """With k = 0: W' = -Gamma_W xi (sigma_bar - sigma' V^T mu) and V' = -Gamma_V xi dv_ad/dV.

    dv_ad/dW = sigma_bar and dv_ad/dV = mu W^T sigma' are checked by finite
    differences of v_ad = W^T sigma_bar(V^T mu); the W law's extra term
    -sigma' V^T mu is the first-order Taylor correction of (26).
    """
    v, w, mu = syms
    vv, wv, mv = _point()
    xi, gv, gw = 0.37, 2.0, 3.0
    out = _num(network.output(v, w, mu, A_SIG), v, w, mu)
    v_dot, w_dot = network.weight_rates(v, w, mu, xi, ca.DM.zeros(N_MU, N2),
                                        ca.DM.zeros(N2 + 1), gv, gw, 0.0, A_SIG)
    vd = np.array(_num(v_dot, v, w, mu)(vv, wv, mv))
    wd = np.array(_num(w_dot, v, w, mu)(vv, wv, mv)).ravel()
    assert vd.shape == (N_MU, N2)
    dv = _fd_grad(lambda x: out(x, wv, mv), vv)
    np.testing.assert_allclose(vd, -gv * xi * dv, rtol=1e-6, atol=1e-9)
    dw = _fd_grad(lambda x: out(vv, x, mv), wv)
    sigma_prime = np.array(_num(network.hidden(v, mu, A_SIG)[1], v, mu)(vv, mv))
    np.testing.assert_allclose(wd, -gw * xi * (dw - sigma_prime @ (vv.T @ mv)), rtol=1e-6,
                               atol=1e-9)


def test_weight_laws_by_hand():
    """n_mu = 2, n2 = 1, a = 1, V = 0: sigma = 1/2, sigma' = [0; 1/4]."""
    v = ca.DM.zeros(2, 1)
    w = ca.DM([0.5, 2.0])
    mu = ca.DM([1.0, 3.0])
    v_dot, w_dot = network.weight_rates(v, w, mu, xi=2.0, v0=ca.DM.zeros(2, 1),
                                        w0=ca.DM([0.5, 1.0]), gamma_v=1.0, gamma_w=1.0, k=0.1,
                                        a=1.0)
    # V' = -(mu * xi * W^T sigma' + k V) = -(mu * 2 * (2 * 1/4)) = -[1, 3]
    np.testing.assert_allclose(np.array(v_dot).ravel(), [-1.0, -3.0])
    # W' = -((sigma_bar - sigma' V^T mu) xi + k (W - W0)) = -([1, 1/2] * 2 + 0.1 [0, 1])
    np.testing.assert_allclose(np.array(w_dot).ravel(), [-2.0, -1.1])


def test_e_modification_pulls_towards_initial_weights(syms):
    v, w, mu = syms
    vv, wv, mv = _point()
    v0, w0 = RNG.normal(size=(N_MU, N2)), RNG.normal(size=N2 + 1)
    v_dot, w_dot = network.weight_rates(v, w, mu, 0.0, ca.DM(v0), ca.DM(w0), 2.0, 3.0, 0.5, A_SIG)
    vd = np.array(_num(v_dot, v, w, mu)(vv, wv, mv))
    wd = np.array(_num(w_dot, v, w, mu)(vv, wv, mv)).ravel()
    np.testing.assert_allclose(vd, -2.0 * 0.5 * (vv - v0), rtol=1e-14)
    np.testing.assert_allclose(wd, -3.0 * 0.5 * (wv - w0), rtol=1e-14)
