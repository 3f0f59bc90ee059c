"""Closed-loop simulation: run set-up, the Python and C runners, metrics, scenarios, figures."""

from nacgen.simulation.history import History, Runner
from nacgen.simulation.metrics import metrics
from nacgen.simulation.scenarios import (
    Noise,
    Scale,
    Scenario,
    SineCommand,
    StepCommand,
    get_scenario,
)

__all__ = ["History", "Noise", "Runner", "Scale", "Scenario", "SineCommand", "StepCommand",
           "get_scenario", "metrics"]
