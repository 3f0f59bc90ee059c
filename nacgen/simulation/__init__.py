"""Closed-loop simulation: run set-up, the Python and C runners, metrics, scenarios, figures."""

from nacgen.simulation.history import History, Runner
from nacgen.simulation.metrics import metrics
from nacgen.simulation.scenarios import (
    ChirpCommand,
    Noise,
    PiecewiseCommand,
    Scale,
    Scenario,
    SineCommand,
    StepCommand,
    SumOfSinesCommand,
    get_scenario,
)

__all__ = ["ChirpCommand", "History", "Noise", "PiecewiseCommand", "Runner", "Scale",
           "Scenario", "SineCommand", "StepCommand", "SumOfSinesCommand", "get_scenario",
           "metrics"]
