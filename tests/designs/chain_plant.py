"""A triple integrator with lag, exactly matched by its approximate model (for tests).

``y''' = -25 y'' + 40 u``, all derivatives measured, no delay: the inversion
error Delta is zero, so the linear parts alone must make y follow y_rm.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal

LAG, GAIN = 25.0, 40.0


def plant() -> Plant:
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u")
    xdot = ca.vertcat(x[1], x[2], -LAG * x[2] + GAIN * u)
    return Plant("chain", x, u, xdot, x[0], x[1:], ("y", "yd", "ydd"), 0.0,
                 output=Signal.degrees("y"))


def model() -> ApproximateModel:
    y, ybar, u = ca.SX.sym("y"), ca.SX.sym("ybar", 2), ca.SX.sym("u")
    gain = ca.SX.sym("gain", 1)
    derivs = ca.vertcat(ybar[0], ybar[1], -LAG * ybar[1] + gain[0] * u)
    return ApproximateModel(y, ybar, u, gain, ("gain_hat",), (GAIN,), derivs)
