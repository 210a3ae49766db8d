"""The planner node: ``/map`` (latched) + ``/goal_pose`` + the robot's pose -> ``/plan``.

The map arrives transient-local, so a planner that starts after the mapper published still
plans on the latest map; a newer map replaces it (stale ones, by stamp, are dropped). The
start is the latest ``/slam/pose`` (``PoseStamped`` in ``map``), or the goal message's
``start`` if none came. A failure (start or goal occupied, no path) is published as an empty
path and logged with its reason, as Nav2's planner server reports it.
"""

from __future__ import annotations

import time
from seeknav.errors import SeeknavError
from seeknav.geometry import Pose2
from seeknav.io.ros_msgs import grid_from_msg, path_msg, pose_from_msg, time_from_msg
from seeknav.nodes import protocol as P
from seeknav.nodes.keys import LATCHED_QOS
from seeknav.nodes.transport import Node
from seeknav.nodes.validate import WireGuard

__all__ = ["serve_planner"]


def serve_planner(node: Node, *, planner: str = "astar", robot_radius: float = 0.2, log=print,
                  stop=lambda: False) -> dict[str, int]:
    """Plan on every new goal (and replan on every new map) until ``stop()``; returns counts."""
    from seeknav.planning.costmap import Costmap, CostmapParams
    from seeknav.planning.planners import make_planner

    search = make_planner(planner)
    params = CostmapParams(robot_radius=robot_radius)
    plans = node.publisher(P.PLAN, "nav_msgs/msg/Path", LATCHED_QOS)
    maps = node.subscription(P.MAP, "nav_msgs/msg/OccupancyGrid", LATCHED_QOS)
    goals = node.subscription(P.GOAL, "geometry_msgs/msg/PoseStamped", LATCHED_QOS)
    poses = node.subscription(P.SLAM_POSE, "geometry_msgs/msg/PoseStamped")
    guard = WireGuard(log)
    costmap = None
    goal = None
    start = None
    counts = {"maps": 0, "plans": 0, "failures": 0}
    log(f"planner: {planner}, waiting for {P.MAP} and {P.GOAL}")
    while not stop():
        changed = False
        for item in guard.take(maps, P.MAP, "nav_msgs/msg/OccupancyGrid"):
            costmap = Costmap(grid_from_msg(item.msg).grid, params=params)
            counts["maps"] += 1
            changed = True
        for item in guard.take(goals, P.GOAL, "geometry_msgs/msg/PoseStamped"):
            goal = item.msg
            changed = True
        for item in guard.take(poses, P.SLAM_POSE, "geometry_msgs/msg/PoseStamped"):
            start = pose_from_msg(item.msg.pose)
        if changed and costmap is not None and goal is not None:
            target = pose_from_msg(goal.pose)
            stamp = time_from_msg(goal.header.stamp)
            origin = start
            if origin is None:
                log("planner: no /slam/pose yet; planning from the map origin")
                origin = Pose2()
            try:
                result = search.plan(costmap, [origin.x, origin.y], [target.x, target.y])
            except (SeeknavError, ValueError) as err:
                counts["failures"] += 1
                log(f"planner: no plan: {err}")
                plans.publish(path_msg(stamp, []))
                continue
            waypoints = [Pose2(float(x), float(y), 0.0) for x, y in result.points]
            plans.publish(path_msg(stamp, waypoints))
            counts["plans"] += 1
            log(f"planner: {len(waypoints)} waypoints, cost {result.cost:.2f} m")
        time.sleep(0.02)
    return counts
