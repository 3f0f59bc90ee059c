"""The approximate inversion (34) and the hedge (35) for the R-50 model (33)."""

import casadi as ca
import numpy as np
import pytest

from nacgen.controller import inversion
from tests.helpers import design_module

r50 = design_module("r50_pitch")


@pytest.fixture(scope="module")
def g_hat():
    return inversion.pseudo_control_map(r50.model(), 25.0, [0.0, 0.0, 25.0])


@pytest.mark.parametrize("m_q,m_d", [(-6.9424, -38.6265), (-3.5, -58.0), (-10.4, -19.3)])
def test_inverse_is_34(g_hat, m_q, m_d):
    b0, tau = 25.0, r50.TAU
    v, q = ca.SX.sym("v"), ca.SX.sym("q")
    u, inverted = inversion.invert(g_hat, ca.SX(0.1), q, v, ca.vertcat(m_q, m_d))
    assert float(ca.evalf(inverted)) == 1.0
    f = ca.Function("u", [v, q], [u])
    for vv, qv in [(0.3, -0.2), (-1.5, 0.7), (0.0, 0.0)]:
        expected = tau / m_d * (b0 * vv - m_q * (m_q + b0) * qv)
        assert float(f(vv, qv)) == pytest.approx(expected, rel=1e-13, abs=1e-15)
        # and it is the inverse of g_r_hat
        assert float(g_hat(0.1, qv, f(vv, qv), [m_q, m_d])) == pytest.approx(vv, abs=1e-12)


def test_hedge_is_35(g_hat):
    b0, tau, m_d = 25.0, r50.TAU, -30.0
    v_h = inversion.hedge(g_hat, 0.1, 0.4, 0.2, 0.05, ca.DM([-5.0, m_d]))
    assert float(v_h) == pytest.approx(m_d / (b0 * tau) * (0.2 - 0.05), rel=1e-13)


def test_affine_detection():
    assert inversion.is_affine(r50.model())
    model = r50.model()
    non_affine = ca.vertcat(model.derivatives[:2], model.derivatives[2] + ca.sin(model.u))
    from dataclasses import replace
    assert not inversion.is_affine(replace(model, derivatives=non_affine))


def test_pseudo_control_map_is_g_d_weighted(g_hat):
    """v = (y''' + b0 y'') / b0 with y'' = M_q q, y''' = M_q^2 q + M_d / tau u  (33)."""
    m_q, m_d, q, u = -6.9, -38.6, 0.3, 0.02
    expected = (m_q**2 * q + m_d / r50.TAU * u + 25.0 * m_q * q) / 25.0
    assert float(g_hat(0.0, q, u, [m_q, m_d])) == pytest.approx(expected, rel=1e-14)
    assert np.isfinite(expected)
