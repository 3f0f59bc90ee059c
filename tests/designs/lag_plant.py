"""Plant module of the lag design: the starter's first-order plant (written by `nacgen new`
for relative degree 1 and T_s = 0.01 s) with a true damping a third of the model's; its
unmodelled second-order actuator near the crossover is in lag.toml's [true_plant] (issue 18).

Three functions, referenced from lag.toml:

* plant()     -> nacgen.plant.Plant: the true plant (1), xdot = f(x, u), controlled
                 output y = g(x), further measured outputs ybar, input delay, and the
                 names and units shown of y and u (Signal);
* model()     -> nacgen.plant.ApproximateModel: the designer's estimates of
                 [y', ..., y^(r)] from (y, ybar, u) and uncertain parameter estimates (3);
                 only y^(r) may depend on u; if it is not affine in u, nacgen inverts
                 it by Newton iterations (see [inversion] in lag.toml);
* scenarios() -> list of nacgen.simulation.scenarios.Scenario, one named "nominal".

Everything else (integrator chain, G_d, compensator, Abar, P, K, network sizes,
hedge) is derived from lag.toml. Its numbers were derived by `nacgen new` from the
relative degree (1) and the sample time (0.01 s) for robustness: see its comments.
"""

import casadi as ca

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scale, Scenario, StepCommand

# TODO: your plant's constants.
DAMPING = -1.5       # 1/s: the model's
TRUE_DAMPING = -0.5  # 1/s: the true plant's (a third of what the designer assumed)
QUADRATIC = 0.5      # unmodelled quadratic damping
GAIN = 2.0           # control power
INPUT_DELAY = 0.02   # s, a multiple of sample_time / plant_substeps


def plant() -> Plant:
    """TODO: the true plant. Here: y' = a y - c y|y| + b u, with y the only output."""
    x = ca.SX.sym("x", 1)
    u = ca.SX.sym("u")
    y = x[0]
    xdot = ca.vertcat(TRUE_DAMPING * y - QUADRATIC * y * ca.fabs(y) + GAIN * u)
    # TODO: the output's name and the unit its commands and errors are shown in
    # (Signal.degrees("name") for an output in radians shown in degrees).
    return Plant("lag", x, u, xdot, y, ca.SX(0, 1), ("y",), INPUT_DELAY,
                 output=Signal("y"), input=Signal("u"))


def model() -> ApproximateModel:
    """TODO: the designer's model. Here: y' ~ a_hat y + b_hat u (affine in u)."""
    y, ybar, u = ca.SX.sym("y"), ca.SX(0, 1), ca.SX.sym("u")
    est = ca.SX.sym("estimates", 2)
    return ApproximateModel(y, ybar, u, est, ("a_hat", "b_hat"), (DAMPING, GAIN),
                            est[0] * y + est[1] * u)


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
