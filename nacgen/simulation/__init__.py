"""Closed-loop simulation of a controller backend with the simulated plant."""

from nacgen.simulation.closed_loop import History, metrics, simulate
from nacgen.simulation.scenarios import SCENARIOS, Scenario, get_scenario

__all__ = ["SCENARIOS", "History", "Scenario", "get_scenario", "metrics", "simulate"]
