"""The linear parts of the step: reference model (30), compensator (17), observer (19)-(20).

Each is advanced exactly for inputs held over the sample (zero-order hold; the
matrices come from :mod:`nacgen.design.linear`). The hedge v_h (35) enters the
reference model's update from k to k+1, so v_rm(k) does not depend on v_h(k).
"""

from __future__ import annotations

import casadi as ca

from nacgen.controller.guard import clamp
from nacgen.design.linear import Compensator, LinearDesign, ReferenceModel


def reference_model_pseudo_control(rm: ReferenceModel, lin: LinearDesign, x_rm, y_c):
    """v_rm of (13): ``(y_rm^(r) + a . x_rm) / b0`` with ``y_rm^(r) = f_rm(x_rm, y_c)`` (30).

    ``x_rm = [y_rm, ..., y_rm^(r-1)]`` (phase variables); returns v_rm.
    """
    f_rm = -ca.mtimes(ca.DM(rm.alpha[None, :]), x_rm) + rm.alpha[0] * y_c
    return (f_rm + ca.mtimes(ca.DM(lin.a[None, :]), x_rm)) / lin.b0


def reference_model_update(rm: ReferenceModel, x_rm, y_c, v_h):
    """x_rm(k+1) of (30) with the hedge (35): ``y_rm^(r) = f_rm(x_rm, y_c) - b0 v_h``."""
    return ca.mtimes(ca.DM(rm.discrete.phi), x_rm) + ca.mtimes(ca.DM(rm.discrete.gamma),
                                                                ca.vertcat(y_c, v_h))


def compensator_output(comp: Compensator, eta, e):
    """v_dc of (17): ``c_c eta + d_c e``, driven by the tracking error ``e = y_rm - y``."""
    return ca.mtimes(ca.DM(comp.c_c), eta) + float(comp.d_c[0, 0]) * e


def compensator_update(comp: Compensator, eta, e):
    """eta(k+1) of (17): ``eta' = A_c eta + b_c e``, discretised."""
    return ca.mtimes(ca.DM(comp.discrete.phi), eta) + ca.mtimes(ca.DM(comp.discrete.gamma), e)


def integrator_update(eta_next, eta, frozen=None, bound=None):
    """eta(k+1) with integral action's options: the integrator (eta's first entry, xi' = e)
    keeps its value while ``frozen`` (conditional integration) and is clamped to
    ``+-bound`` (when given) after the update."""
    integrator = eta_next[0]
    if frozen is not None:
        integrator = ca.if_else(frozen, eta[0], integrator)
    if bound is not None:
        integrator = clamp(integrator, -bound, bound)
    return ca.vertcat(integrator, *[eta_next[i] for i in range(1, eta_next.numel())])


def observer_update(lin: LinearDesign, e_hat, e, eta):
    """E_hat(k+1) of the error observer (19)-(20): ``(Abar - K Cbar) E_hat + K z``, z = [e; eta]."""
    z = ca.vertcat(e, eta)
    return ca.mtimes(ca.DM(lin.observer.phi), e_hat) + ca.mtimes(ca.DM(lin.observer.gamma), z)


def training_signal(lin: LinearDesign, e_hat):
    """The scalar ``xi = E_hat^T P bbar`` of the weight laws (27)."""
    return ca.mtimes(ca.mtimes(e_hat.T, ca.DM(lin.p)), ca.DM(lin.bbar))
