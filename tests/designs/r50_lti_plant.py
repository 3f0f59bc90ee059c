"""The R-50 pitch plant (9)-(10) written as a ``control.StateSpace``: no CasADi.

The matrices are typed from the stability-derivative table of
``design/r50_pitch_plant.py`` (nominal M_q, M_delta, tau); the model and the
scenarios are that module's. The tests check that this plant gives the same step
and the same closed loop as the CasADi one.
"""

import importlib.util
from pathlib import Path

import control as ct
import numpy as np

from nacgen.plant.model import Plant, Signal

_path = Path(__file__).resolve().parents[2] / "design" / "r50_pitch_plant.py"
_spec = importlib.util.spec_from_file_location("tests_r50_source", _path)
R50 = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(R50)


def state_space() -> ct.StateSpace:
    """x = [u, q, theta, beta, w, delta], input delta_c, outputs [theta, q]."""
    d, tau = R50.DERIVATIVES, R50.TAU
    a = np.array([
        [d["Xu"], d["Xq"], d["Xth"], d["Xb"], d["Xw"], d["Xd"]],
        [d["Mu"], d["Mq"], 0.0, d["Mb"], d["Mw"], d["Md"]],
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [d["Bu"], -1.0, 0.0, d["Bb"], 0.0, d["Bd"]],
        [d["Zu"], d["Zq"], d["Zth"], d["Zb"], d["Zw"], d["Zd"]],
        [0.0, 0.0, 0.0, 0.0, 0.0, -1.0 / tau],
    ])
    b = np.array([[0.0], [0.0], [0.0], [0.0], [0.0], [1.0 / tau]])
    c = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]])
    return ct.ss(a, b, c, np.zeros((2, 1)))


def plant() -> Plant:
    return Plant.from_state_space("r50_pitch", state_space(), R50.INPUT_DELAY,
                                  output=Signal.degrees("theta"),
                                  input=Signal("delta_c", "rad"), state_names=R50.STATE_NAMES)


model = R50.model
scenarios = R50.scenarios
