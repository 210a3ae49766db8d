"""The built-in simulator: worlds, scenarios, motion, laser ray casting and camera rendering.

>>> from seeknav.sim import Simulation, load_scenario
>>> sim = Simulation(load_scenario("nao-three-landmarks"))
>>> scan = sim.robot.latest_scan()
>>> len(scan)
682
"""

from seeknav.sim.scenario import Scenario, load_scenario, parse_scenario, scenario_names
from seeknav.sim.simulator import GroundTruth, Simulation, SimRobot, TruthSample
from seeknav.sim.world import Box, Poster, Wall, World

__all__ = [
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "scenario_names",
    "Simulation",
    "SimRobot",
    "GroundTruth",
    "TruthSample",
    "World",
    "Wall",
    "Box",
    "Poster",
]
