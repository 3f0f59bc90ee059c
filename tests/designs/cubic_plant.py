"""Plant module of the cubic design: the starter's second-order plant (written by `nacgen
new` for relative degree 2 and T_s = 0.01 s) with an unmodelled softening cubic spring and a
constant bias in its true dynamics (issue 23); the sensor bias is in cubic.toml's [true_plant].

Three functions, referenced from cubic.toml:

* plant()     -> nacgen.plant.Plant: the true plant (1), xdot = f(x, u), controlled
                 output y = g(x), further measured outputs ybar, input delay, and the
                 names and units shown of y and u (Signal);
* model()     -> nacgen.plant.ApproximateModel: the designer's estimates of
                 [y', ..., y^(r)] from (y, ybar, u) and uncertain parameter estimates (3);
                 only y^(r) may depend on u; if it is not affine in u, nacgen inverts
                 it by Newton iterations (see [inversion] in cubic.toml);
* scenarios() -> list of nacgen.simulation.scenarios.Scenario, one named "nominal".

Everything else (integrator chain, G_d, compensator, Abar, P, K, network sizes,
hedge) is derived from cubic.toml. Its numbers were derived by `nacgen new` from the
relative degree (2) and the sample time (0.01 s) for robustness: see its comments.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, StepCommand

# TODO: your plant's constants.
OMEGA = 1.0          # rad/s, natural frequency
ZETA = 0.3           # damping ratio
QUADRATIC = 0.5      # unmodelled quadratic damping of the rate
GAIN = 2.0           # control power
CUBIC = 0.02         # unmodelled softening spring: +CUBIC y^3 (escapes beyond ~7 with u = 0)
BIAS = 0.1           # unmodelled constant acceleration
INPUT_DELAY = 0.02   # s, a multiple of sample_time / plant_substeps


def plant() -> Plant:
    """TODO: the true plant. Here: y'' = -w^2 y - 2 zeta w y' - c y'|y'| + b u, measured y
    and y' (ybar)."""
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    y, yd = x[0], x[1]
    xdot = ca.vertcat(yd, -OMEGA ** 2 * y - 2 * ZETA * OMEGA * yd
                      - QUADRATIC * yd * ca.fabs(yd) + CUBIC * y ** 3 + BIAS + GAIN * u)
    return Plant("cubic", x, u, xdot, y, yd, ("y", "yd"), INPUT_DELAY,
                 output=Signal("y"), input=Signal("u"))


def model() -> ApproximateModel:
    """TODO: the designer's model. Here: y' = ybar, y'' ~ -w_hat^2 y - 2 zeta w ybar + b_hat u."""
    y, yd, u = ca.SX.sym("y"), ca.SX.sym("yd"), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    second = -est[0] * y - 2 * ZETA * OMEGA * yd + est[1] * u
    return ApproximateModel(y, yd, u, est, ("w2_hat", "b_hat"), (OMEGA ** 2, GAIN),
                            ca.vertcat(yd, second))


def scenarios() -> list[Scenario]:
    """TODO: your scenarios; commands are in the output's unit shown (Signal above)."""
    steps = StepCommand((0.0, 1, 4, 7), (0.0, 0.5, -0.5, 0.0))
    estimate = "b_hat"
    return [
        Scenario("nominal", "+-0.5 steps", 10, steps),
        Scenario(f"uncertain-{estimate}0.5", f"{estimate} = 0.5 its true value", 10,
                 steps, params={estimate: Scale(0.5)}),
        Scenario("limits-hedged", "|u| <= 0.3", 10, steps, actuator=(0.3, 5.0)),
        Scenario("limits-unhedged", "|u| <= 0.3, no hedging", 10, steps, hedging=False,
                 actuator=(0.3, 5.0), expect_healthy=False),
    ]
