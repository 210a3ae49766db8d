"""Simulation.add_obstacle: a box put down during a run is seen by the laser and blocks the body."""

from __future__ import annotations

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.sim import Box, Simulation, Wall, load_scenario


def test_added_box_is_seen_and_blocks() -> None:
    sim = Simulation(load_scenario("lab-five-goals"))
    before = sim.laser_ranges(Pose2(0.8, 2.6, 0.0))
    front = np.argmin(np.abs(sim.robot.laser_spec.angles()))
    assert before[front] > 2.0
    sim.add_obstacle(Box(center=(1.8, 2.6), size=(0.4, 0.4), height=0.6))
    after = sim.laser_ranges(Pose2(0.8, 2.6, 0.0))
    assert after[front] == pytest.approx(0.8, abs=1e-6)
    assert len(sim.world.boxes) == len(sim.scenario.world.boxes) + 1
    assert sim.truth.world is sim.world
    # the body stops at the box
    sim.robot.command_velocity(0.3, 0.0)
    sim.robot.step(6.0)
    assert sim.truth.pose().x < 1.6 - sim.scenario.robot.radius + 0.02
    assert sim.truth.bumps() > 0
    sim.add_obstacle(Wall((0.2, 0.2), (0.2, 0.6)))
    assert len(sim.world.walls) == len(sim.scenario.world.walls) + 1
    with pytest.raises(TypeError):
        sim.add_obstacle("box")  # type: ignore[arg-type]
