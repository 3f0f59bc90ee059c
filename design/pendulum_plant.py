"""Propeller-driven pendulum: a second-order plant, not affine in its input (r = 2).

True plant (1): angle x1, rate x2, motor command u (normalised voltage),
    x1' = x2
    x2' = -w0^2 sin(x1) - c x2 + k_t (u + 0.5 u |u|)
with the propeller thrust linear-plus-quadratic in u, and a 0.02 s input delay.
The designer's model (3) linearises the gravity term and ignores the damping:
    y'' ~ -w0_hat^2 y + k_t_hat (u + 0.5 u |u|),
which is not affine in u, so nacgen inverts it by Newton iterations in the C step.
The network must cancel sin(y) - y, the damping and the delay.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, SineCommand, StepCommand

W0_SQUARED = 6.0  # (g / l), 1/s^2
DAMPING = 1.0  # 1/s
THRUST = 3.0  # rad/s^2 per unit command
INPUT_DELAY = 0.02  # s


def thrust(u):
    """Propeller thrust shape: u + 0.5 u |u| (strictly increasing)."""
    return u + 0.5 * u * ca.fabs(u)


def plant() -> Plant:
    """The true pendulum; measured: angle y = x1 and rate ybar = x2.

    Physical parameters (runtime inputs of the generated plant): w0^2, damping, thrust.
    """
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    p = ca.SX.sym("p", 3)
    xdot = ca.vertcat(x[1], -p[0] * ca.sin(x[0]) - p[1] * x[1] + p[2] * thrust(u))
    return Plant("pendulum", x, u, xdot, x[0], x[1], ("angle", "rate"), INPUT_DELAY,
                 output=Signal.degrees("angle"), input=Signal("u"), parameters=p,
                 parameter_names=("w0_squared", "damping", "thrust"),
                 parameter_nominal=(W0_SQUARED, DAMPING, THRUST))


def model() -> ApproximateModel:
    """``[y', y''] ~ [ybar, -w0_hat^2 y + k_t_hat thrust(u)]``: linearised, undamped."""
    y, ybar, u = ca.SX.sym("y"), ca.SX.sym("ybar"), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    derivs = ca.vertcat(ybar, -est[0] * y + est[1] * thrust(u))
    return ApproximateModel(y, ybar, u, est, ("w0_squared_hat", "thrust_hat"),
                            (W0_SQUARED, THRUST), derivs)


def scenarios() -> list[Scenario]:
    """Steps of +-40 deg, mis-estimated gravity and thrust, tight limits, a sine."""
    steps = StepCommand((0.0, 1.0, 5.0, 9.0), (0.0, 40.0, -40.0, 0.0))
    nominal = Scenario("nominal", "+-40 deg steps at 1, 5, 9 s", 13.0, steps)
    out = [nominal]
    for w, k in ((0.5, 0.7), (1.5, 1.3)):
        out.append(Scenario(f"uncertain-w{w:g}-k{k:g}", f"w0_hat^2 = {w:g} w0^2, thrust_hat = "
                            f"{k:g} k_t", 13.0, steps,
                            params={"w0_squared_hat": Scale(w), "thrust_hat": Scale(k)}))
    for hedged in (True, False):
        out.append(Scenario(f"limits-{'hedged' if hedged else 'unhedged'}",
                            f"|u| <= 0.6, rate <= 5 /s; hedging {'on' if hedged else 'off'}",
                            13.0, steps, hedging=hedged, actuator=(0.6, 5.0),
                            expect_healthy=hedged))
    out.append(Scenario("sine", "15 deg sine at 1.5 rad/s", 13.0,
                        SineCommand(15.0, 1.5, 1.0)))
    return out
