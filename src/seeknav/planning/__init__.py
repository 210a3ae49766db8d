"""Planning: costmaps, global planners, path following with failsafes, frontier exploration.

Pure algorithms: no I/O, printing or plotting, and no simulator. Inputs are occupancy grids
(:class:`~seeknav.slam.grid.OccupancyGrid`), poses (:class:`~seeknav.geometry.Pose2`, ``map``
frame) and laser scans; outputs are paths, velocity commands and statuses.
"""

from seeknav.planning.behaviors import RECOVERIES, BackUp, Spin, Wait, make_behavior
from seeknav.planning.costmap import FREE, INSCRIBED, LETHAL, UNKNOWN, Costmap, CostmapParams
from seeknav.planning.errors import (
    EmptyMap,
    GoalOccupied,
    GoalOutsideMap,
    NoPathFound,
    PlanningError,
    StartOccupied,
    StartOutsideMap,
    UnknownPlanner,
)
from seeknav.planning.follower import PurePursuitParams, RegulatedPurePursuit, StepLimits, VelocityCommand
from seeknav.planning.frontier import ExplorationParams, Frontier, FrontierExplorer, find_frontiers
from seeknav.planning.grid_search import GridPath, astar_grid, cost_to_go, dijkstra_grid
from seeknav.planning.navigator import NavEvent, Navigator, NavigatorParams, NavTick
from seeknav.planning.planners import PLANNERS, PlannedPath, make_planner, register_planner, smooth_path

__all__ = [
    "Costmap", "CostmapParams", "FREE", "INSCRIBED", "LETHAL", "UNKNOWN",
    "PlanningError", "StartOccupied", "GoalOccupied", "NoPathFound", "StartOutsideMap", "GoalOutsideMap",
    "EmptyMap", "UnknownPlanner",
    "GridPath", "astar_grid", "dijkstra_grid", "cost_to_go",
    "PlannedPath", "PLANNERS", "make_planner", "register_planner", "smooth_path",
    "RegulatedPurePursuit", "PurePursuitParams", "StepLimits", "VelocityCommand",
    "Spin", "BackUp", "Wait", "RECOVERIES", "make_behavior",
    "Navigator", "NavigatorParams", "NavTick", "NavEvent",
    "Frontier", "find_frontiers", "FrontierExplorer", "ExplorationParams",
]
