"""Simulation block: the closed loop (a plain function), the scenario registry and the recorder.

``fly(name, config)`` runs physics at the base tick and every other block at its own rate:
motion capture and IMU -> state estimator -> controller -> allocation -> motors -> world.
"""

from aerotact.sim.loop import FlightResult, fly
from aerotact.sim.scenarios import SCENARIOS, Scenario, get_scenario

__all__ = ["FlightResult", "SCENARIOS", "Scenario", "fly", "get_scenario"]
