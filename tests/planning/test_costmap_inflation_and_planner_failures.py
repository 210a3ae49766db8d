"""Costmap inflation and unknown-space policy; planner registry and typed failures."""

from __future__ import annotations

import numpy as np
import pytest

from seeknav.errors import SeeknavError
from seeknav.geometry import Pose2
from seeknav.planning.planners import path_length
from seeknav.planning import (
    INSCRIBED,
    LETHAL,
    UNKNOWN,
    Costmap,
    CostmapParams,
    EmptyMap,
    GoalOccupied,
    GoalOutsideMap,
    NoPathFound,
    PlanningError,
    StartOccupied,
    StartOutsideMap,
    UnknownPlanner,
    make_planner,
)
from seeknav.sensors.laser import LaserSpec
from seeknav.slam.grid import OccupancyGrid

RES = 0.05


def room(*, walls: bool = True, unknown_right: bool = False) -> OccupancyGrid:
    """A 4 x 3 m known-free room (80 x 60 cells) with occupied border cells."""
    occ = np.zeros((60, 80))
    if walls:
        occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    if unknown_right:
        occ[:, 60:] = -1
    return OccupancyGrid.from_occupancy(occ, resolution=RES)


def test_inflation_radius_and_decay_are_respected() -> None:
    grid = OccupancyGrid.from_occupancy(np.zeros((60, 60)), resolution=RES)
    grid.logodds[30, 30] = 4.0
    params = CostmapParams(robot_radius=0.2, inflation_radius=0.6, cost_scaling=5.0)
    cm = Costmap(grid, params=params)
    d = np.hypot(*(np.indices(grid.shape) - 30)) * RES
    cost = cm.cost
    assert cost[30, 30] == LETHAL
    assert (cost[(d > 0) & (d <= 0.2)] == INSCRIBED).all()
    ring = (d > 0.2) & (d <= 0.6)
    assert (cost[ring] < INSCRIBED).all() and (cost[ring] > 0).all()
    assert (cost[d > 0.6] == 0).all()
    # the cost decays with distance
    order = np.argsort(d[ring])
    assert (np.diff(cost[ring][order].astype(int)) <= 0).all()
    expected = np.floor(252 * np.exp(-5.0 * (d[ring] - 0.2)))
    np.testing.assert_array_equal(cost[ring], expected.astype(np.uint8))
    # the input grid is not changed
    assert grid.logodds[30, 30] == 4.0 and cm.static is not grid


@pytest.mark.parametrize("policy, expected", [("lethal", UNKNOWN), ("free", 0), ("penalized", 150)])
def test_unknown_space_policy(policy: str, expected: int) -> None:
    occ = np.zeros((40, 40))
    occ[:, 20:] = -1
    cm = Costmap(OccupancyGrid.from_occupancy(occ, resolution=RES),
                 params=CostmapParams(unknown=policy, unknown_cost=150))
    assert cm.cost[10, 35] == expected
    assert cm.cost[10, 5] == 0


def test_obstacle_layer_marks_from_a_scan_and_clears_again() -> None:
    cm = Costmap(room(), params=CostmapParams(robot_radius=0.2, inflation_radius=0.4))
    spec = LaserSpec("test", angle_min=-0.5, angle_increment=0.01, n_beams=101, range_min=0.05,
                     range_max=4.0, rate_hz=10)
    laser = Pose2(0.5, 1.5, 0.0)
    # something 1 m ahead of the laser
    cm.update_from_scan(spec.scan(np.where(np.abs(spec.angles()) < 0.05, 1.0, np.inf)), laser)
    hit = cm.world_to_cell([[1.5, 1.5]])[0]
    assert cm.cost[hit[0], hit[1]] == LETHAL
    assert cm.cost[hit[0], hit[1] - 2] == INSCRIBED
    # it went away: the beams pass through, a few scans clear it
    for _ in range(4):
        cm.update_from_scan(spec.scan(np.full(spec.n_beams, np.inf)), laser)
    assert cm.cost[hit[0], hit[1]] < INSCRIBED
    # marks are not cleared by the laser
    cm.mark_points([[1.5, 1.5]])
    cm.update_from_scan(spec.scan(np.full(spec.n_beams, np.inf)), laser)
    assert cm.cost[hit[0], hit[1]] == LETHAL


@pytest.mark.parametrize("name", ["astar", "dijkstra"])
def test_planners_by_name_agree_and_keep_clear_of_walls(name: str) -> None:
    grid = room()
    grid.logodds[0:45, 40] = 4.0  # a wall from the bottom, a gap of 0.7 m at the top
    cm = Costmap(grid, params=CostmapParams(robot_radius=0.2, inflation_radius=0.5))
    path = make_planner(name).plan(cm, (0.5, 0.5), (3.5, 0.5))
    other = make_planner("dijkstra" if name == "astar" else "astar").plan(cm, (0.5, 0.5), (3.5, 0.5))
    assert path.cost == pytest.approx(other.cost, rel=1e-9)
    assert path.planner == name
    assert np.allclose(path.points[0], (0.5, 0.5)) and np.allclose(path.points[-1], (3.5, 0.5))
    # it goes through the gap: up above y = 2.25 m
    assert path.points[:, 1].max() > 2.25
    # every point of the (smoothed) path keeps the robot radius from the walls
    dense = np.vstack([a + (b - a) * t for a, b in zip(path.points[:-1], path.points[1:])
                       for t in np.linspace(0, 1, 20)[:, None]])
    assert (cm.distance_at(dense) > 0.2).all()
    raw = path_length(cm.cell_to_world(path.cells))
    assert path.length < raw - 0.05  # smoothing shortened the grid path
    assert len(path.points) < len(path.cells) / 4


def test_typed_failures() -> None:
    cm = Costmap(room(unknown_right=True), params=CostmapParams(robot_radius=0.2, inflation_radius=0.4))
    astar = make_planner("astar")
    with pytest.raises(GoalOutsideMap, match="outside the map"):
        astar.plan(cm, (1.0, 1.0), (9.0, 1.0))
    with pytest.raises(StartOutsideMap):
        astar.plan(cm, (-3.0, 1.0), (1.0, 1.0))
    with pytest.raises(GoalOccupied, match="on an obstacle"):
        astar.plan(cm, (1.0, 1.0), (0.01, 1.0))
    with pytest.raises(GoalOccupied, match="robot radius"):
        astar.plan(cm, (1.0, 1.0), (0.12, 1.0))
    with pytest.raises(GoalOccupied, match="unknown"):
        astar.plan(cm, (1.0, 1.0), (3.5, 1.0))
    with pytest.raises(StartOccupied):
        astar.plan(cm, (0.01, 1.0), (1.0, 1.0))
    walled = room()
    walled.logodds[:, 40] = 4.0
    with pytest.raises(NoPathFound):
        astar.plan(Costmap(walled), (0.5, 1.5), (3.5, 1.5))
    empty = OccupancyGrid(resolution=RES, shape=(20, 20))
    with pytest.raises(EmptyMap):
        astar.plan(Costmap(empty), (0.2, 0.2), (0.7, 0.7))
    with pytest.raises(UnknownPlanner, match="astar"):
        make_planner("rrt")
    # one family, rooted in SeeknavError
    for exc in (StartOccupied, GoalOccupied, NoPathFound, GoalOutsideMap, EmptyMap):
        assert issubclass(exc, PlanningError) and issubclass(exc, SeeknavError)


def test_start_in_the_inscribed_zone_can_leave() -> None:
    cm = Costmap(room(), params=CostmapParams(robot_radius=0.25, inflation_radius=0.5))
    path = make_planner("astar").plan(cm, (0.12, 1.5), (2.0, 1.5))
    assert path.points[-1][0] == pytest.approx(2.0)


def test_provisional_marks_are_obstacles_until_dropped() -> None:
    from seeknav.planning import LETHAL

    grid = OccupancyGrid.from_occupancy(np.zeros((40, 40)), resolution=0.05)
    cm = Costmap(grid, params=CostmapParams(robot_radius=0.2, inflation_radius=0.4))
    cm.mark_points([[0.5, 0.5]])
    cm.set_provisional_marks([[1.5, 1.5], [1.0, 1.5]])
    assert cm.cost_at([[0.5, 0.5], [1.5, 1.5], [1.0, 1.5]]).tolist() == [LETHAL] * 3
    cm.set_provisional_marks([[1.5, 1.5]])  # replaces, never adds
    assert int(cm.cost_at([[1.0, 1.5]])[0]) < LETHAL and len(cm.provisional_marks) == 1
    assert cm.drop_provisional_marks() and not cm.drop_provisional_marks()
    assert int(cm.cost_at([[1.5, 1.5]])[0]) == 0 and int(cm.cost_at([[0.5, 0.5]])[0]) == LETHAL  # sure marks stay
    cm.set_provisional_marks([[1.5, 1.5]])
    cm.clear_marks()
    assert len(cm.marks) == 0 and len(cm.provisional_marks) == 0
    with pytest.raises(ValueError, match="finite"):
        cm.set_provisional_marks([[np.nan, 0.0]])
