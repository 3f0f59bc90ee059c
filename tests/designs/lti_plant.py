"""A linear plant given as a ``control.StateSpace`` (no CasADi), for the margin tests.

A lightly damped second-order system with an input delay,
``y'' = -SPRING y - DAMPING y' + GAIN u(t - DELAY)``, y and y' measured. The designer's
model knows only the input gain (``y'' ~ gain_hat u``), so with the network off the
loop holds a step with an offset from the unmodelled spring.
"""

import control as ct
import numpy as np

from nacgen.plant.model import ApproximateModel, Plant, Signal
from nacgen.simulation.scenarios import Scenario, StepCommand

SPRING, DAMPING, GAIN, DELAY = 10.0, 0.4, 3.0, 0.02


def state_space() -> ct.StateSpace:
    """The plant: states [y, y'], outputs [y, y']."""
    return ct.ss([[0.0, 1.0], [-SPRING, -DAMPING]], [[0.0], [GAIN]], np.eye(2), 0)


def plant() -> Plant:
    return Plant.from_state_space("lti", state_space(), DELAY, output=Signal.degrees("y"),
                                  input=Signal("u"), state_names=("y", "yd"))


def model() -> ApproximateModel:
    import casadi as ca

    y, ybar, u = ca.SX.sym("y"), ca.SX.sym("ybar"), ca.SX.sym("u")
    gain = ca.SX.sym("gain_hat", 1)
    return ApproximateModel(y, ybar, u, gain, ("gain_hat",), (GAIN,),
                            ca.vertcat(ybar, gain[0] * u))


def scenarios() -> list[Scenario]:
    return [Scenario("nominal", "+-20 deg steps at 1 and 5 s", 10.0,
                     StepCommand((0.0, 1.0, 5.0), (0.0, 20.0, -20.0)))]
