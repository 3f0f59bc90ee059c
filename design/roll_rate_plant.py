"""Roll rate of a missile airframe: a first-order controlled output (r = 1).

True plant (1): roll rate p (controlled and only measured output), a slow coupled
mode x2 (e.g. a flexible or lateral mode), aileron command u:
    p'  = L_p p - L_pp p |p| + 1.5 x2 + L_d u
    x2' = -0.5 x2 + 0.3 p
with a 0.02 s input delay. The designer's model (3) keeps only the linear roll
damping and the control power:
    y' ~ L_p_hat y + L_d_hat u,
affine in u; the network must cancel the quadratic damping, the coupled mode and
the delay. Only p is measured, so ybar is empty.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, SineCommand, StepCommand

L_P = -2.0  # 1/s
L_PP = 0.8  # 1/rad
L_D = 4.0  # 1/s^2 per rad of aileron
INPUT_DELAY = 0.02  # s


def plant() -> Plant:
    """The true roll dynamics; measured: y = p only.

    Physical parameters (runtime inputs of the generated plant): L_p, L_pp, L_d.
    """
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    c = ca.SX.sym("c", 3)
    p = x[0]
    xdot = ca.vertcat(c[0] * p - c[1] * p * ca.fabs(p) + 1.5 * x[1] + c[2] * u,
                      -0.5 * x[1] + 0.3 * p)
    return Plant("roll_rate", x, u, xdot, p, ca.SX(0, 1), ("p", "x2"), INPUT_DELAY,
                 output=Signal.degrees("p", per_second=True), input=Signal("delta_a", "rad"),
                 parameters=c, parameter_names=("L_p", "L_pp", "L_d"),
                 parameter_nominal=(L_P, L_PP, L_D))


def model() -> ApproximateModel:
    """``y' ~ L_p_hat y + L_d_hat u``."""
    y, ybar, u = ca.SX.sym("y"), ca.SX(0, 1), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    return ApproximateModel(y, ybar, u, est, ("L_p_hat", "L_d_hat"), (L_P, L_D),
                            est[0] * y + est[1] * u)


def scenarios() -> list[Scenario]:
    """Roll-rate steps of +-60 deg/s, mis-estimated damping and control power, limits, sine."""
    steps = StepCommand((0.0, 1.0, 4.0, 7.0), (0.0, 60.0, -60.0, 0.0))
    nominal = Scenario("nominal", "+-60 deg/s roll-rate steps at 1, 4, 7 s", 10.0, steps)
    out = [nominal]
    for lp, ld in ((0.5, 0.6), (1.5, 1.4)):
        out.append(Scenario(f"uncertain-p{lp:g}-d{ld:g}", f"L_p_hat = {lp:g} L_p, L_d_hat = "
                            f"{ld:g} L_d", 10.0, steps,
                            params={"L_p_hat": Scale(lp), "L_d_hat": Scale(ld)}))
    for hedged in (True, False):
        out.append(Scenario(f"limits-{'hedged' if hedged else 'unhedged'}",
                            f"|u| <= 0.3 rad, rate <= 3 rad/s; hedging {'on' if hedged else 'off'}",
                            10.0, steps, hedging=hedged, actuator=(0.3, 3.0),
                            expect_healthy=hedged))
    out.append(Scenario("sine", "40 deg/s sine at 2 rad/s", 10.0, SineCommand(40.0, 2.0, 1.0)))
    return out
