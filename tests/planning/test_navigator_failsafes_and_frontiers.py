"""The navigator's failsafes (blocked path, off the path, stalled, stuck), frontier detection,
and exploration of a small simulated room."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.planning import (
    INSCRIBED,
    Costmap,
    CostmapParams,
    FrontierExplorer,
    Navigator,
    NavigatorParams,
    find_frontiers,
)
from seeknav.planning.frontier import frontier_mask
from seeknav.planning.navigator import ScanMotionCheck
from seeknav.sensors.laser import HOKUYO_URG04LX
from seeknav.sim import Box, Simulation, parse_scenario
from seeknav.slam.grid import OccupancyGrid

RES = 0.05

CORRIDOR = """
name: corridor
seed: 3
world:
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 3], [0, 3]], closed: true}
robot:
  kind: differential
  start: {x: 0.6, y: 1.5, theta_deg: 0}
  radius: 0.2
  camera: null
goals:
  - [5.3, 1.5]
"""

SMALL_ROOM = """
name: small-room
seed: 5
world:
  walls:
    - {polyline: [[0, 0], [4, 0], [4, 3], [0, 3]], closed: true}
    - {start: [2.0, 0.0], end: [2.0, 1.8]}
  boxes:
    - {center: [3.1, 2.2], size: [0.4, 0.4], height: 0.6}
robot:
  kind: differential
  start: {x: 0.7, y: 0.8, theta_deg: 90}
  radius: 0.2
  camera: null
"""


def known_room(width: float, height: float) -> OccupancyGrid:
    cols, rows = round(width / RES), round(height / RES)
    occ = np.zeros((rows, cols))
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = 100
    return OccupancyGrid.from_occupancy(occ, resolution=RES)


def drive(sim: Simulation, nav: Navigator, *, limit: float) -> str:
    robot = sim.robot
    start = sim.scenario.robot.start
    while sim.time < limit:
        od = robot.odometry()
        pose = start @ od.odom_T_base
        scan = robot.latest_scan()
        tick = nav.tick(now=sim.time, map_T_base=pose, scan=scan,
                        map_T_laser=None if scan is None else pose @ robot.base_T_laser, v_now=od.v)
        if tick.status in ("succeeded", "failed"):
            return tick.status
        robot.command_velocity(tick.command.v, tick.command.w)
        robot.step(0.1)
    return "timeout"


def test_a_box_dropped_on_the_path_triggers_a_replan_and_the_goal_is_still_reached() -> None:
    scenario = parse_scenario(CORRIDOR)
    sim = Simulation(scenario)
    params = CostmapParams(robot_radius=0.26, inflation_radius=0.6)
    nav = Navigator(Costmap(known_room(6.0, 3.0), params=params), params=NavigatorParams(replan_period=None))
    goal = scenario.goals[0]
    nav.set_goal(goal, now=0.0)
    assert drive(sim, nav, limit=0.5) == "timeout"  # planned and set off
    first = nav.path.points.copy()
    assert np.abs(first[:, 1] - 1.5).max() < 0.05  # straight down the middle
    box = Box(center=(3.0, 1.5), size=(0.6, 0.6), height=0.6)
    sim.add_obstacle(box)
    assert drive(sim, nav, limit=90.0) == "succeeded"
    assert math.dist(sim.truth.pose().translation, goal) < 0.3
    replans = [e for e in nav.events if e.kind == "replan"]
    assert replans and replans[0].reason == "blocked"
    # the new path goes round the box, with the robot's radius to spare
    final = nav.paths[1].points  # the plan made when the box was seen
    assert np.abs(final[:, 1] - 1.5).max() > 0.5
    truth = np.array([[s.map_T_base.x, s.map_T_base.y] for s in sim.truth.trajectory()])
    near = np.abs(truth[:, 0] - 3.0) < 0.3
    assert (np.abs(truth[near, 1] - 1.5) > 0.3 + 0.2).all()
    assert sim.truth.bumps() == 0


def test_off_path_and_stall_failsafes() -> None:
    cm = Costmap(known_room(6.0, 3.0), params=CostmapParams(robot_radius=0.2, inflation_radius=0.5))
    nav = Navigator(cm, params=NavigatorParams(replan_period=None, stall_window=4.0, min_replan_interval=0.0))
    nav.set_goal((5.0, 1.5), now=0.0)
    nav.tick(now=0.0, map_T_base=Pose2(1.0, 1.5, 0.0))
    assert nav.state == "following"
    # the robot is suddenly 1 m off the path: replan from there
    nav.tick(now=0.1, map_T_base=Pose2(2.0, 2.5, 0.0))
    assert nav.events[-1].kind == "replan" and nav.events[-1].reason == "off_path"
    assert np.allclose(nav.path.points[0], (2.0, 2.5))
    # then it does not move for longer than the stall window: a recovery, backing up first
    t = 0.2
    while t < 5.0 and nav.state == "following":
        tick = nav.tick(now=t, map_T_base=Pose2(2.0, 2.5, 0.0))
        t += 0.1
    assert nav.state == "recovering"
    assert nav.events[-1].kind == "recovery" and nav.events[-1].reason == "stalled"
    assert tick.command.v < 0 and tick.command.w == 0.0
    # within the goal tolerance: success and a stop
    tick = nav.tick(now=t, map_T_base=Pose2(4.9, 1.5, 0.0))
    assert tick.status == "succeeded" and tick.command.v == 0.0


def test_recoveries_run_out_into_a_typed_failure() -> None:
    grid = known_room(4.0, 2.0)
    grid.logodds[:, 40] = 4.0  # the goal is walled off
    nav = Navigator(Costmap(grid), params=NavigatorParams(recoveries=("wait",), max_recoveries=2))
    nav.set_goal((3.0, 1.0), now=0.0)
    t, tick = 0.0, None
    while t < 20.0:
        tick = nav.tick(now=t, map_T_base=Pose2(1.0, 1.0, 0.0))
        if tick.status != "running":
            break
        t += 0.1
    assert tick.status == "failed" and tick.reason == "no_path"
    assert [e.detail for e in nav.events if e.kind == "recovery"] == ["wait", "wait"]


def test_scan_motion_check_tells_stuck_from_moving() -> None:
    spec = HOKUYO_URG04LX
    angles = spec.angles()
    rng = np.random.default_rng(0)
    wall = 2.0 / np.maximum(np.cos(angles), 0.3)  # a wall 2 m ahead, seen from x = 0

    def scan(x: float, t: float):
        return spec.scan(np.minimum(wall - x / np.maximum(np.cos(angles), 0.3), 3.9) + rng.normal(0, 0.01, angles.size),
                         stamp=t)

    check = ScanMotionCheck()
    # the estimate moves 0.3 m/s but the scans stay the same: stuck
    results = [check.update(scan(0.0, 0.1 * k), Pose2(0.03 * k, 0.0, 0.0)) for k in range(12)]
    stuck = [r for r in results if r is not None]
    assert stuck and stuck[0][1].x < 0.1
    check.reset()
    # really moving: never stuck
    results = [check.update(scan(0.03 * k, 0.1 * k), Pose2(0.03 * k, 0.0, 0.0)) for k in range(12)]
    assert all(r is None for r in results)


def test_frontier_detection_on_a_known_grid() -> None:
    occ = -np.ones((20, 30))
    occ[0:20, 0:12] = 100  # walls round a known free region ...
    occ[1:19, 1:12] = 0  # ... rows 1-18, cols 1-11; unknown from col 12 on
    occ[1:5, 10:12] = 100  # an obstacle at the boundary hides its top
    occ[15:17, 20:25] = 0  # a free patch of 10 cells inside the unknown
    grid = OccupancyGrid.from_occupancy(occ, resolution=0.1)
    expected = np.zeros(occ.shape, dtype=bool)
    expected[5:19, 11] = True
    expected[15:17, 20:25] = True
    np.testing.assert_array_equal(frontier_mask(grid), expected)
    fronts = find_frontiers(grid, min_size=5)
    assert [f.size for f in fronts] == [14, 10]  # largest first
    np.testing.assert_allclose(fronts[0].centroid, (1.15, 1.2))
    np.testing.assert_allclose(fronts[1].centroid, (2.25, 1.6))
    assert fronts[0].length == pytest.approx(1.4)
    assert [f.size for f in find_frontiers(grid, min_size=11)] == [14]  # the patch is too small
    # the grid is not changed, and a fully known grid has no frontier
    assert np.array_equal(grid.to_occupancy() == -1, occ == -1)
    closed = np.full((10, 10), 100.0)
    closed[1:9, 1:9] = 0
    assert find_frontiers(OccupancyGrid.from_occupancy(closed, resolution=0.1), min_size=1) == []


def test_exploration_covers_a_small_room() -> None:
    scenario = parse_scenario(SMALL_ROOM)
    sim = Simulation(scenario)
    robot = sim.robot
    start = scenario.robot.start
    explorer = FrontierExplorer(costmap=CostmapParams(robot_radius=0.26, inflation_radius=0.6))
    status = "running"
    while sim.time < 240.0:
        od = robot.odometry()
        pose = start @ od.odom_T_base  # mapping with odometry poses
        scan = robot.latest_scan()
        tick = explorer.tick(now=sim.time, map_T_base=pose, scan=scan,
                             map_T_laser=None if scan is None else pose @ robot.base_T_laser, v_now=od.v)
        status = tick.status
        if status == "done":
            break
        robot.command_velocity(tick.command.v, tick.command.w)
        robot.step(0.1)
    assert status == "done"
    from seeknav.cli.nav_trial import reachable_free_space

    grid = explorer.map
    reach = reachable_free_space(grid, sim.world, (start.x, start.y))
    mapped = grid.known_mask() & (grid.logodds < 0)
    assert (reach & mapped).sum() / reach.sum() >= 0.95
    # the room behind the partition was visited (it is not visible from the start)
    truth = np.array([[s.map_T_base.x, s.map_T_base.y] for s in sim.truth.trajectory()])
    assert (truth[:, 0] > 2.3).any()
    # coverage grows over time
    free = [c.free_m2 for c in explorer.coverage]
    assert free[-1] > 1.5 * free[0]


GLASS = CORRIDOR.replace("    - {polyline: [[0, 0], [6, 0], [6, 3], [0, 3]], closed: true}",
                         "    - {polyline: [[0, 0], [6, 0], [6, 3], [0, 3]], closed: true}\n"
                         "    - {start: [1.2, 0.5], end: [1.2, 2.5], glass: true}")


def test_a_bumper_contact_marks_what_the_laser_does_not_see_and_starts_a_recovery() -> None:
    from seeknav.robot import TappedRobot, bumped

    sim = Simulation(parse_scenario(GLASS), seed=1)
    robot = TappedRobot(sim.robot)
    nav = Navigator(Costmap(known_room(6.0, 3.0), params=CostmapParams(robot_radius=0.2, inflation_radius=0.5)),
                    params=NavigatorParams(replan_period=None))
    start = sim.scenario.robot.start
    nav.set_goal((5.3, 1.5), now=0.0)
    robot.command_velocity(0.3, 0.0)  # straight at the glass, 0.4 m ahead of the body
    while not bumped(robot) and sim.time < 10.0:
        robot.step(0.1)
    assert sim.time < 10.0 and not bumped(robot)  # one contact, reported once
    pose = start @ robot.odometry().odom_T_base
    ahead = pose.transform_points(np.array([[0.25, 0.0]]))
    assert nav.costmap.cost_at(ahead)[0] < INSCRIBED  # the laser saw nothing there
    tick = nav.contact(sim.time, pose)
    assert nav.costmap.cost_at(ahead)[0] >= INSCRIBED  # the bumper did
    assert tick.state == "recovering" and [e.kind for e in nav.events][-2:] == ["contact", "recovery"]
    assert nav.stuck_events and nav.stuck_events[-1].map_T_base_then.distance_to(pose) < 0.01
    assert not bumped(object())  # a robot without a bumper never reports a contact


def _room_with_two_doors() -> Costmap:
    """6 x 3 m, a wall across at x = 3 with a door at each end (y < 0.9 and y > 2.1)."""
    grid = known_room(6.0, 3.0)
    occ = grid.to_occupancy()
    occ[round(0.9 / RES):round(2.1 / RES), round(3.0 / RES)] = 100
    return Costmap(OccupancyGrid.from_occupancy(occ, resolution=RES),
                   params=CostmapParams(robot_radius=0.2, inflation_radius=0.4))


def test_provisional_marks_are_avoided_while_there_is_a_way_and_dropped_when_there_is_none() -> None:
    upper_door = np.column_stack([np.full(20, 3.0), np.linspace(2.1, 3.0, 20)])
    lower_door = np.column_stack([np.full(20, 3.0), np.linspace(0.0, 0.9, 20)])
    start, goal = Pose2(1.0, 1.5, 0.0), np.array([5.0, 1.5])
    # one door assumed closed: the way goes by the other, the marks stay
    nav = Navigator(_room_with_two_doors(), params=NavigatorParams(replan_period=None))
    nav.costmap.set_provisional_marks(upper_door)
    nav.set_goal(goal, now=0.0)
    assert nav.tick(now=0.0, map_T_base=start).status == "running"
    crossing = nav.path.points[np.argmin(np.abs(nav.path.points[:, 0] - 3.0))]
    assert crossing[1] < 0.9 and len(nav.costmap.provisional_marks) == len(upper_door)
    assert "relaxed" not in [e.kind for e in nav.events]
    # both assumed closed: no way on the assumption, so the navigator plans on what is sure
    nav = Navigator(_room_with_two_doors(), params=NavigatorParams(replan_period=None))
    nav.costmap.set_provisional_marks(np.vstack((upper_door, lower_door)))
    nav.set_goal(goal, now=0.0)
    assert nav.tick(now=0.0, map_T_base=start).status == "running" and nav.path is not None
    assert [e.kind for e in nav.events][:2] == ["relaxed", "plan"] and len(nav.costmap.provisional_marks) == 0
    # sure marks are never dropped: both doors marked for sure leave no way at all
    nav = Navigator(_room_with_two_doors(), params=NavigatorParams(replan_period=None, max_recoveries=0))
    nav.costmap.mark_points(np.vstack((upper_door, lower_door)))
    nav.set_goal(goal, now=0.0)
    tick = nav.tick(now=0.0, map_T_base=start)
    assert tick.status == "failed" and tick.reason == "no_path"


def test_exploration_drops_provisional_marks_that_hide_the_last_frontier() -> None:
    occ = -np.ones((30, 60))  # 3 x 1.5 m
    occ[:, :31] = 100
    occ[1:29, 1:30] = 0  # known free x < 1.5 m, a wall at x = 1.5 with a door at 0.5 < y < 1.0
    occ[10:20, 30] = 0
    occ[10:20, 31] = 0  # the door, and the known free cells beyond it: a frontier at x = 1.6
    grid = OccupancyGrid.from_occupancy(occ, resolution=0.05)
    explorer = FrontierExplorer(resolution=0.05, costmap=CostmapParams(robot_radius=0.15, inflation_radius=0.3))
    explorer.map = grid
    explorer.costmap.set_static(grid)
    across = np.column_stack([np.full(31, 0.8), np.linspace(0.0, 1.5, 31)])  # a pane assumed across the room
    explorer.costmap.set_provisional_marks(across)
    target = explorer._select(Pose2(0.4, 0.75, 0.0))
    assert target is not None and target[0] > 1.4  # through the door, once the marks were dropped
    assert len(explorer.costmap.provisional_marks) == 0 and explorer.unreachable == []
