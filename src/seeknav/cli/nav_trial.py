"""``seeknav nav-trial``: the wheeled-robot study's navigation test in the simulator.

First a map is made: by frontier exploration (Yamauchi 1997) in a fresh run of the scenario,
mapping with the localization's poses, or read from ``--map`` (map_server YAML). Then, in
each of ``--trials`` fresh runs (seeds ``SEED+1``, ``SEED+2``...), the robot starts at the
scenario's start and drives to the scenario's goals in turn with the A* planner, regulated
pure pursuit and the failsafes of :class:`seeknav.planning.Navigator`. A goal is *reached*
when the navigator reports success and the true position (evaluation only) is within
``--reach-tolerance`` of the goal; otherwise it is *off track* with the reason (``timeout``,
``no_path``, ``stalled``, ``goal_occupied``, ``localization_error``...).

Localization (the map frame is the scenario's frame: every method starts from the known start
pose, and the exploration and each trial are fresh runs of it):

- ``odometry`` dead-reckons on the wheels; while the navigator's laser motion check says the
  robot is stuck against something the laser cannot see (glass), the translation is reset to
  where it got stuck.
- ``laser-odometry``: PLICP scan-to-scan matching (Censi 2008,
  :class:`seeknav.laser.odometry.LaserOdometry`) with the wheel increment as each match's
  initial guess; wheel slip against glass shows as a scan that does not move.
- ``slam``: grid SLAM from the start of each run; the robot localizes against the map it
  builds as it goes, while the planner uses the map made first. ``--slam-method`` picks it, as
  ``seeknav slam --method`` does: ``graph`` (the default), pose-graph SLAM
  (:class:`seeknav.slam.graph_slam.GraphSlam`, scan-to-submap matching and loop closure), or
  ``gmapping``, the Rao-Blackwellized particle filter (:class:`seeknav.slam.rbpf.RbpfSlam`,
  seeded from the run's seed).

With the laser methods the estimate stands still while the robot presses against glass, so the
navigator's stuck check compares the wheel odometry with the estimate instead: wheels that
turn while the body does not mark the costmap ahead and start a recovery. The particle filter
is the exception: it filters only every 0.5 m or 0.25 rad of odometry and its estimate follows
the wheels in between, so it keeps the navigator's scan check (as ``odometry`` does), and on a
stuck event the slip is taken out of the odometry it is given.

Bad input (the start or a goal outside the world, inside an obstacle or closer than the robot
radius to one; an empty ``--map`` or a goal outside it) exits with code 2 and one line naming
the file, line and field, before anything is written.

``--surprise-obstacle`` puts a 0.5 m box on the planned path to the second goal (45 % of the
way, if that is more than 0.9 m from the robot and from every goal) just after the robot set
off, so the goal behind it is reached only by replanning.

Writes ``DIR/nav_trial.json`` (per trial, per goal: reached, time_s, reason when off track;
``outputs`` lists the files), ``DIR/nav_trial.md`` (the study's table), ``DIR/nav_trial.png``
(the map with the paths), after exploring ``DIR/map.yaml`` + ``DIR/map.pgm``, and:

- ``DIR/run.mcap`` (with the ``foxglove`` extra), for Foxglove: ``/map`` (``foxglove.Grid``, the
  planning map, at time 0), ``/goals`` and, after exploring, ``/exploration/ground_truth``
  (``foxglove.PosesInFrame``); for each trial K (every trial's clock starts at 0):
  ``/trial_K/plan`` (``foxglove.PosesInFrame``, each plan and replan when it was made), ``/tf``
  (``foxglove.FrameTransform``, map -> ``trial_K/base_link``: the localization's pose at every
  tick), ``/trial_K/estimate`` and ``/trial_K/ground_truth`` (the estimated and the true path);
- ``DIR/map_bag/``, a ROS 2 bag (sqlite3): ``/map`` (``nav_msgs/OccupancyGrid``) and
  ``/trial_K/trajectory`` (``nav_msgs/Path``, the localization's poses with their stamps).

Ctrl-C stops the exploration or the trial in progress between two ticks: the map so far, the
trials so far (a trial cut short keeps the goals finished before) and every file above are
written, ``nav_trial.json`` says ``"status": "interrupted"`` (``"running"`` while the command
runs, ``"completed"`` after) and the command exits with 130. Files are replaced atomically, so
a rerun into the same DIR is safe.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import statistics
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from seeknav.cli.common import (
    add_json, add_localization, add_out, add_robot, add_seed, count_in, describe, ensure_out_dir, number_in,
    print_json, progress, robot_options, slam_method_of,
)
from seeknav.cli.runs import InterruptibleRun, exit_status, stop_requested

from seeknav.localization import watch_slip

NAV_ROBOT_HELP = """\
On a real robot (--robot ros2|naoqi, see seeknav find-object --help for the topics and the
options): one trial, on the robot as it is (it is not reset): place it at the scenario's start
(robot.start, in the frame of --map or of the map it explores first) and it drives to the
scenario's goals in turn. Without ground truth a goal counts as reached when the navigator says
so by the robot's own estimate (no true_error_m, no localization_error, no coverage of the
reachable free space, no bumps); --surprise-obstacle is the simulator's alone.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("nav-trial", help="map a scenario, then drive to its goals in several trials",
                       description=describe(__doc__), epilog=NAV_ROBOT_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="lab-five-goals", metavar="NAME|PATH",
                   help="a shipped scenario name or a scenario YAML file with goals (default: lab-five-goals)")
    add_out(p, "nav-trial-out")
    add_json(p)
    add_seed(p)
    p.add_argument("--trials", type=count_in(1, 1000), default=None,
                   help="number of trials (default: 3; a real robot: 1, it is not reset between trials)")
    add_localization(p, "odometry")
    p.add_argument("--map", type=Path, default=None, metavar="YAML",
                   help="use this map_server map instead of exploring first")
    p.add_argument("--planner", default="astar", help="global planner: astar or dijkstra (default: astar)")
    p.add_argument("--explore-time", type=number_in(0.0, 86400.0, lo_open=True), default=600.0, metavar="S",
                   help="simulated seconds the exploration may take (default: 600)")
    p.add_argument("--goal-timeout", type=number_in(0.0, 86400.0, lo_open=True), default=150.0, metavar="S",
                   help="simulated seconds allowed per goal (default: 150)")
    p.add_argument("--reach-tolerance", type=number_in(0.0, 10.0, lo_open=True), default=0.3, metavar="M",
                   help="true distance to the goal that counts as reached (default: 0.3)")
    p.add_argument("--surprise-obstacle", action="store_true",
                   help="drop a box on the path to the second goal during each trial (simulator only)")
    add_robot(p)
    p.set_defaults(run=run)


def _make_localizer(kind: str, scenario: Any, *, slam_method: str = "graph", seed: int = 0) -> Any:
    """The localizer named ``kind`` (:data:`~seeknav.localization.LOCALIZATIONS`) for a fresh run
    of ``scenario``: from its start, with its laser mounting."""
    from seeknav.localization import make_localizer

    return make_localizer(kind, scenario.robot.start, base_T_laser=scenario.robot.laser.base_T_laser,
                          slam_method=slam_method, seed=seed)


# ------------------------------------------------------------------------------- the run loop
def _drive(robot: Any, behaviour: Any, navigator: Any, localizer: Any, *, until: float, on_tick: Any = None,
           poses: list[Any] | None = None) -> str:
    """Tick ``behaviour`` at the laser rate until it is done or the robot's clock passes
    ``until``; ``(time, map_T_base)`` of every tick's estimate is appended to ``poses`` when
    given. ``"lost"`` when the robot stops answering (a real robot's lost connection)."""
    from seeknav.nodes.transport import NodeUnavailable

    dt = robot.laser_spec.scan_time
    seen = len(navigator.stuck_events)
    try:
        while robot.now() < until - 1e-9:
            if stop_requested():  # Ctrl-C: stop between two ticks; the command writes what is done
                robot.stop()
                return "interrupted"
            od = robot.odometry()
            scan = robot.latest_scan()
            pose = localizer.update(scan, od.odom_T_base)
            now = robot.now()
            if poses is not None:
                poses.append((now, pose))
            tick = behaviour.tick(now=now, map_T_base=pose, scan=scan,
                                  map_T_laser=None if scan is None else pose @ robot.base_T_laser, v_now=od.v)
            if len(navigator.stuck_events) > seen:
                seen = len(navigator.stuck_events)
                localizer.stuck(navigator.stuck_events[-1].map_T_base_then, od.odom_T_base)
            if on_tick is not None:
                on_tick(tick)
            if tick.status in ("succeeded", "failed", "done"):
                robot.stop()
                return tick.status
            robot.command_velocity(tick.command.v, tick.command.w)
            robot.step(dt)
    except NodeUnavailable:
        return "lost"
    robot.stop()
    return "timeout"


@contextlib.contextmanager
def _robot_for(scenario: Any, seed: int, backend: Any) -> Iterator[Any]:
    """``backend`` (a real robot, opened once for the whole command), or a fresh simulation of
    ``scenario`` with ``seed`` (:func:`seeknav.backends.open_robot`)."""
    if backend is not None:
        yield backend
        return
    from seeknav.backends import open_robot

    with open_robot("sim", scenario=scenario, seed=seed) as fresh:
        yield fresh


def reachable_free_space(grid: Any, world: Any, start_xy: tuple[float, float]) -> np.ndarray:
    """``(rows, cols)`` cells of ``grid`` that are free in the true ``world`` (centre more than
    one cell from every obstacle segment, inside the world) and connected to ``start_xy``."""
    from scipy import ndimage

    from seeknav.sim.collision import point_segment_distances

    rows, cols = grid.shape
    cells = np.indices((rows, cols)).reshape(2, -1).T
    pts = grid.cell_to_world(cells)
    segs = world.obstacle_segments()
    d = np.array([point_segment_distances(p, segs).min() for p in pts]).reshape(rows, cols)
    x0, y0, x1, y1 = world.bounds()
    inside = ((pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)).reshape(rows, cols)
    labels, _ = ndimage.label((d > grid.resolution) & inside)
    s = grid.world_to_cell(np.array([start_xy]))[0]
    if not grid.contains(s[None])[0] or labels[s[0], s[1]] == 0:
        return np.zeros((rows, cols), dtype=bool)
    return labels == labels[s[0], s[1]]


def explore(scenario: Any, *, seed: int, limit: float, costmap_params: Any, planner: str,
            show_progress: bool | None = None, localization: str = "odometry",
            slam_method: str = "graph", backend: Any = None) -> dict[str, Any]:
    """Explore ``scenario`` from its start, mapping with the poses of ``localization``
    (one of :data:`LOCALIZATIONS`; ``slam`` by ``slam_method``); the map and what it covered.
    ``backend``: the robot (:func:`seeknav.backends.open_robot`; default a fresh simulation);
    the coverage of the reachable free space needs the simulator's truth."""
    from seeknav.planning import FrontierExplorer

    with _robot_for(scenario, seed, backend) as opened:
        robot, sim = opened.robot, opened.sim
        explorer = FrontierExplorer(costmap=costmap_params, planner=planner)
        loc = _make_localizer(localization, scenario, slam_method=slam_method, seed=seed)
        watch_slip(explorer.navigator, loc)
        t0 = robot.now()
        with progress(limit, "exploring", enabled=show_progress) as update:
            status = _drive(robot, explorer, explorer.navigator, loc, until=t0 + limit,
                            on_tick=lambda _t: update(robot.now() - t0))
        elapsed = robot.now() - t0
        odom = robot.odometry().odom_T_base
    grid = explorer.map
    mapped = grid.known_mask() & (grid.logodds < 0)
    truth: dict[str, Any] = {}
    if sim is not None:
        start = scenario.robot.start
        reach = reachable_free_space(grid, sim.world, (start.x, start.y))
        total = int(reach.sum())
        truth = {"coverage_of_reachable_free": round(float((reach & mapped).sum() / total) if total else 0.0, 4),
                 "reachable_free_m2": round(total * grid.resolution ** 2, 3), "bumps": sim.truth.bumps()}
    samples = explorer.coverage
    return {
        "grid": grid,
        "truth": [] if sim is None else [s.map_T_base for s in sim.truth.trajectory()],
        "report": {
            "finished": status == "done",
            **({"reason": "connection lost"} if status == "lost" else {}),
            "time_s": round(elapsed, 2),
            "mapped_free_m2": round(float(mapped.sum()) * grid.resolution ** 2, 3),
            "frontiers_targeted": len(explorer.targets),
            "frontiers_unreachable": len(explorer.unreachable),
            "stuck_events": len(explorer.navigator.stuck_events),
            **truth,
            "localization": _localizer_report(loc, odom, sim),
            "coverage_over_time": [
                {"t": round(c.stamp, 1), "free_m2": round(c.free_m2, 3)} for c in samples[:: max(1, len(samples) // 60)]
            ],
        },
    }


def run_trial(scenario: Any, grid: Any, *, seed: int, costmap_params: Any, planner: str, goal_timeout: float,
              reach_tolerance: float, surprise: bool, localization: str = "odometry",
              slam_method: str = "graph", backend: Any = None) -> dict[str, Any]:
    """One trial: a fresh run, the goals in turn, localized by ``localization`` (one of
    :data:`LOCALIZATIONS`; SLAM, by ``slam_method``, starts afresh at the start of the trial, the
    planning map is ``grid``). ``backend``: the robot (:func:`seeknav.backends.open_robot`;
    default a fresh simulation of ``scenario`` with ``seed``). Only the simulator's truth can
    say that a goal the navigator reached is really within ``reach_tolerance``; a real robot's
    goal counts as reached by its own estimate."""
    from seeknav.planning import Costmap, Navigator, NavigatorParams
    from seeknav.sim.world import Box

    with _robot_for(scenario, seed, backend) as opened:
        robot, sim = opened.robot, opened.sim
        if surprise and sim is None:
            from seeknav.errors import BadInput

            raise BadInput("only the simulator can drop an obstacle on the path", field="--surprise-obstacle")
        loc = _make_localizer(localization, scenario, slam_method=slam_method, seed=seed)
        nav = Navigator(Costmap(grid, params=costmap_params), planner=planner,
                        params=NavigatorParams(goal_tolerance=0.15))
        watch_slip(nav, loc)
        goals: list[dict[str, Any]] = []
        paths: list[np.ndarray] = []
        plans: list[tuple[float, np.ndarray]] = []  # every plan and replan, with the time it was made
        estimate: list[tuple[float, Any]] = []
        added: list[dict[str, Any]] = []
        for i, goal in enumerate(scenario.goals):
            t0 = robot.now()
            n_events = len(nav.events)
            nav.set_goal(goal, now=t0)
            state = {"dropped": not (surprise and i == 1)}

            def drop(tick: Any, goal: Any = goal, state: dict = state) -> None:
                if state["dropped"] or nav.path is None:
                    return
                state["dropped"] = True
                pts = nav.path.points
                seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
                cum = np.concatenate(([0.0], np.cumsum(seg)))
                at = 0.45 * cum[-1]
                centre = np.array([np.interp(at, cum, pts[:, 0]), np.interp(at, cum, pts[:, 1])])
                here = sim.truth.pose().translation
                far_from_goals = min(math.dist(centre, g) for g in scenario.goals) > 0.9
                if np.linalg.norm(centre - here) > 0.9 and far_from_goals:
                    sim.add_obstacle(Box(center=tuple(centre), size=(0.5, 0.5), height=0.8))
                    added.append({"goal": i + 1, "center": [round(float(v), 3) for v in centre], "size": [0.5, 0.5],
                                  "t": round(sim.time, 2)})

            def on_tick(tick: Any, drop: Any = drop) -> None:
                drop(tick)
                if nav.path is not None and (not plans or plans[-1][1] is not nav.path.points):
                    plans.append((robot.now(), nav.path.points))

            status = _drive(robot, nav, nav, loc, until=t0 + goal_timeout, on_tick=on_tick, poses=estimate)
            if status == "interrupted":  # this goal is not done: the trial holds the goals before it
                break
            err = None
            if sim is not None:
                truth = sim.truth.pose()
                err = math.dist((truth.x, truth.y), goal)
            events = nav.events[n_events:]
            reason = None
            if status in ("timeout", "lost"):
                reason = "connection lost" if status == "lost" else "timeout"
            elif status == "failed":
                reason = nav.reason or "failed"
            elif err is not None and err > reach_tolerance:
                reason = "localization_error"
            entry = {
                "goal": i + 1,
                "xy": [float(goal[0]), float(goal[1])],
                "reached": reason is None,
                "time_s": round(robot.now() - t0, 2),
                **({} if err is None else {"true_error_m": round(err, 3)}),
                "replans": sum(1 for e in events if e.kind == "replan"),
                "recoveries": sum(1 for e in events if e.kind == "recovery"),
            }
            if reason is not None:
                entry["reason"] = reason
            goals.append(entry)
            if nav.path is not None:
                paths.append(nav.path.points)
            if status == "lost":  # nothing more can be driven
                break
            if status == "timeout":
                nav.cancel()
        odom = robot.odometry().odom_T_base
    return {
        "seed": seed,
        "goals": goals,
        "bumps": None if sim is None else sim.truth.bumps(),
        "stuck_events": len(nav.stuck_events),
        "localization": _localizer_report(loc, odom, sim),
        "added_obstacles": added,
        "truth": [] if sim is None else [s.map_T_base for s in sim.truth.trajectory()],
        "truth_stamps": [] if sim is None else [s.stamp for s in sim.truth.trajectory()],
        "estimate": estimate,
        "plans": plans,
        "world": None if sim is None else sim.world,
        "paths": paths,
    }


def _localizer_report(localizer: Any, odom_T_base: Any, sim: Any) -> dict[str, Any]:
    """The localizer's own report and its final uncertainty; with the simulator (evaluation
    only) also how far its final pose is from the true one."""
    from seeknav.localization.base import sigma_summary

    out = localizer.report()
    if sim is not None:
        final = localizer.pose(odom_T_base)
        true = sim.truth.pose()
        out["final_error_m"] = round(math.dist((final.x, final.y), (true.x, true.y)), 3)
    out["final_sigma"] = sigma_summary(localizer.covariance)
    return out


def _goal_lines(source: Any) -> list[int | None]:
    """1-based line of each item of the top-level ``goals`` list of a scenario file ([] if unknown)."""
    import yaml

    from seeknav.errors import BadInput
    from seeknav.io.text import read_text

    try:
        root = yaml.compose(read_text(source))
    except (BadInput, TypeError, yaml.YAMLError):
        return []
    for key, value in getattr(root, "value", ()):
        if getattr(key, "value", None) == "goals" and isinstance(value, yaml.SequenceNode):
            return [item.start_mark.line + 1 for item in value.value]
    return []


def check_scenario(scenario: Any, grid: Any = None, *, map_source: Any = None) -> None:
    """Reject a scenario the trial cannot run: no goals, a goal or the start outside the world or
    inside an obstacle (or closer than the robot radius to one), and, given the planning map
    ``grid`` (from ``map_source``), an empty map or a goal outside it.

    Raises
    ------
    seeknav.errors.BadInput
        Naming the file, line and field (``goals[i]``, ``robot.start``, ``map``).
    """
    from seeknav.errors import BadInput
    from seeknav.sim.collision import point_segment_distances

    src = scenario.source
    if not scenario.goals:
        raise BadInput("the scenario has no goals", source=src, field="goals")
    lines = _goal_lines(src)
    world = scenario.world
    x0, y0, x1, y1 = world.bounds()
    segs = world.obstacle_segments()
    radius = scenario.robot.radius
    start = scenario.robot.start
    places = [("robot.start", None, (start.x, start.y))]
    places += [(f"goals[{i}]", lines[i] if i < len(lines) else None, tuple(g)) for i, g in enumerate(scenario.goals)]
    for field, line, (x, y) in places:
        what = "the start" if field == "robot.start" else f"goal {int(field[6:-1]) + 1}"
        where = f"{what} ({x:.2f}, {y:.2f})"
        if not (x0 < x < x1 and y0 < y < y1):
            raise BadInput(f"{where} is outside the world [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}] m",
                           source=src, line=line, field=field)
        for k, box in enumerate(world.boxes):
            c, s_ = math.cos(box.yaw), math.sin(box.yaw)
            dx, dy = x - box.center[0], y - box.center[1]
            if abs(c * dx + s_ * dy) < box.size[0] / 2 and abs(-s_ * dx + c * dy) < box.size[1] / 2:
                raise BadInput(f"{where} is inside an obstacle (world.boxes[{k}])", source=src, line=line,
                               field=field)
        if segs.size and float(point_segment_distances(np.array([x, y]), segs).min()) < radius:
            raise BadInput(f"{where} is closer than the robot radius ({radius:.2f} m) to an obstacle",
                           source=src, line=line, field=field)
    if grid is None:
        return
    if not grid.free_mask().any():
        raise BadInput("the map is empty (no cell is known to be free)", source=map_source, field="map")
    gx0, gy0, gx1, gy1 = grid.bounds
    for i, (x, y) in enumerate(scenario.goals):
        if not (gx0 <= x < gx1 and gy0 <= y < gy1):
            raise BadInput(f"goal {i + 1} ({x:.2f}, {y:.2f}) is outside the map [{gx0:.2f}, {gx1:.2f}] x "
                           f"[{gy0:.2f}, {gy1:.2f}] m ({map_source})", source=src,
                           line=lines[i] if i < len(lines) else None, field=f"goals[{i}]")


def markdown_table(trials: list[dict[str, Any]], *, localization: str) -> str:
    n_goals = max((len(t["goals"]) for t in trials), default=0)
    head = "| trial | " + " | ".join(f"goal {g + 1}" for g in range(n_goals)) + " |"
    lines = [f"Navigation trial ({localization}): time to reach each goal, or off track with the reason", "",
             head, "|---" * (n_goals + 1) + "|"]
    for k, t in enumerate(trials):
        cells = [f"{g['time_s']:.1f} s" if g["reached"] else f"off track ({g['reason']})" for g in t["goals"]]
        lines.append(f"| {k + 1} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(path: Path, grid: Any, scenario: Any, trials: list[dict[str, Any]], world: Any) -> None:
    from seeknav.viz.world import draw_trajectory, draw_world, save_figure

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 7))
    x0, y0, x1, y1 = grid.bounds
    img = np.where(grid.known_mask(), 1.0 - grid.probability(), 0.5)
    ax.imshow(img, origin="lower", extent=(x0, x1, y0, y1), cmap="gray", vmin=0, vmax=1, alpha=0.8)
    if world is not None:
        draw_world(ax, world, goals=scenario.goals)
    else:  # a real robot: no true world, the goals on the map
        goals = np.asarray(scenario.goals, dtype=float).reshape(-1, 2)
        ax.plot(goals[:, 0], goals[:, 1], "*", color="tab:orange", ms=12, label="goals")
    colors = ["tab:blue", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for k, t in enumerate(trials):
        if t["truth"]:
            draw_trajectory(ax, t["truth"], label=f"trial {k + 1} (true path)", color=colors[k % len(colors)])
        else:
            draw_trajectory(ax, [p for _, p in t["estimate"]], label=f"trial {k + 1} (estimated path)",
                            color=colors[k % len(colors)], ls="--")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{scenario.name}: map and the paths driven")
    save_figure(fig, path)


def _path_poses(points: np.ndarray) -> list[Any]:
    """``(N, 2)`` waypoints as poses heading along the path (the last keeps the last heading)."""
    from seeknav.geometry import Pose2

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return [Pose2(float(x), float(y), 0.0) for x, y in pts]
    step = np.diff(pts, axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    heading = np.append(heading, heading[-1])
    return [Pose2(float(x), float(y), float(h)) for (x, y), h in zip(pts, heading)]


def _write_run_outputs(out: Path, grid: Any, scenario: Any, trials: list[dict[str, Any]],
                       exploration: list[Any] | None) -> dict[str, str]:
    """Write ``run.mcap`` (with the ``foxglove`` extra) and ``map_bag/`` into ``out`` (see the
    module notes); the files written, by kind, relative to ``out``."""
    from seeknav.geometry import Pose2
    from seeknav.io.foxglove import FoxgloveMcapWriter, foxglove_available
    from seeknav.io.ros2bag import Ros2BagWriter

    written: dict[str, str] = {}
    if foxglove_available():
        with FoxgloveMcapWriter(out / "run.mcap") as fox:
            fox.write_occupancy_grid("/map", 0.0, grid)
            fox.write_poses("/goals", 0.0, [Pose2(float(x), float(y), 0.0) for x, y in scenario.goals])
            if exploration:
                fox.write_poses("/exploration/ground_truth", 0.0, exploration)
            for k, t in enumerate(trials, start=1):
                ns = f"/trial_{k}"
                for stamp, points in t["plans"]:
                    fox.write_poses(f"{ns}/plan", stamp, _path_poses(points))
                for stamp, pose in t["estimate"]:
                    fox.write_transform("/tf", stamp, "map", f"trial_{k}/base_link", pose)
                end = max([s for s, _ in t["estimate"]] + t["truth_stamps"] + [0.0])
                fox.write_poses(f"{ns}/estimate", end, [p for _, p in t["estimate"]])
                if t["truth"]:
                    fox.write_poses(f"{ns}/ground_truth", end, t["truth"])
        written["mcap"] = "run.mcap"
    with Ros2BagWriter(out / "map_bag", overwrite=True) as bag:
        bag.write_occupancy_grid("/map", 0.0, grid)
        for k, t in enumerate(trials, start=1):
            stamps = [s for s, _ in t["estimate"]]
            bag.write_path(f"/trial_{k}/trajectory", max(stamps, default=0.0), [p for _, p in t["estimate"]],
                           stamps=stamps)
    written["map_bag"] = "map_bag"
    return written


def run(args: argparse.Namespace) -> int:
    with InterruptibleRun(None, command="nav-trial") as interruptible:
        return _run(args, interruptible)


def _run(args: argparse.Namespace, interruptible: InterruptibleRun) -> int:
    """The command; Ctrl-C (``interruptible``) ends the exploration or the trial in progress,
    and the outputs hold what was done (``"status": "interrupted"``, exit code 130)."""
    from seeknav.errors import BadInput
    from seeknav.io.map_server import read_map
    from seeknav.planning import PLANNERS
    from seeknav.sim.scenario import load_scenario

    robot, connection = robot_options(args)
    real = robot != "sim"
    if args.trials is None:
        args.trials = 1 if real else 3
    if args.trials < 1:
        raise BadInput(f"must be >= 1, got {args.trials}", field="--trials")
    if args.planner not in PLANNERS:
        raise BadInput(f"unknown planner {args.planner!r} (known: {', '.join(sorted(PLANNERS))})", field="--planner")
    for name in ("explore_time", "goal_timeout", "reach_tolerance"):
        value = getattr(args, name)
        if not (value > 0 and math.isfinite(value)):
            raise BadInput(f"must be a positive number, got {value}", field="--" + name.replace("_", "-"))
    slam_method = slam_method_of(args)
    if real and args.trials != 1:
        raise BadInput(f"a real robot is not reset between trials: run one at a time, got {args.trials}",
                       field="--trials")
    if real and args.surprise_obstacle:
        raise BadInput("only the simulator can drop an obstacle on the path", field="--surprise-obstacle")
    # the localization as the report and the table name it: "slam (gmapping)" for the particle filter
    label = args.localization if args.localization != "slam" or slam_method == "graph" else f"slam ({slam_method})"
    scenario = load_scenario(args.scenario)
    given = read_map(args.map) if args.map is not None else None
    if not real:  # the start and the goals against the simulator's world
        check_scenario(scenario)
        if given is not None:
            check_scenario(scenario, given, map_source=args.map)
    elif not scenario.goals:
        raise BadInput("the scenario has no goals", source=scenario.source, field="goals")
    out = ensure_out_dir(args.out)
    interruptible.start(out / "nav_trial.json")
    with contextlib.ExitStack() as stack:
        backend = None
        if real:  # one robot for the whole command: it explores, then drives to the goals from where it is
            from seeknav.backends import open_robot

            backend = stack.enter_context(open_robot(robot, scenario=scenario, camera=False, **connection))
        return _trials(args, interruptible, scenario, given, out, backend=backend, slam_method=slam_method,
                       label=label)


def _trials(args: argparse.Namespace, interruptible: InterruptibleRun, scenario: Any, given: Any, out: Path, *,
            backend: Any, slam_method: str, label: str) -> int:
    """The exploration (without ``--map``), the trials and their outputs."""
    from dataclasses import replace

    from seeknav.io.atomic import write_json_atomic, write_text_atomic
    from seeknav.io.map_server import write_map
    from seeknav.planning import CostmapParams

    seed = scenario.seed if args.seed is None else int(args.seed)
    radius = scenario.robot.radius
    cm_params = CostmapParams(robot_radius=radius + 0.06, inflation_radius=radius + 0.5)

    report: dict[str, Any] = {"scenario": scenario.name, "seed": seed, "localization": args.localization,
                              "planner": args.planner,
                              "robot": "sim" if backend is None else backend.name,
                              "ground_truth": "the simulator" if backend is None else None, "trials": []}
    if args.localization == "slam":
        report["slam_method"] = slam_method
    exploration = None
    if given is not None:
        grid = given
        report["map"] = {"source": str(args.map)}
    else:
        explored = explore(scenario, seed=seed, limit=args.explore_time, costmap_params=cm_params,
                           planner=args.planner, localization=args.localization, slam_method=slam_method,
                           backend=backend)
        grid = explored["grid"]
        exploration = explored["truth"]
        report["map"] = {"source": f"exploration ({label} poses)", **explored["report"]}
        write_map(grid, out / "map.yaml")
    trials = []
    with progress(args.trials, "trials") as update:
        for k in range(args.trials):
            if interruptible.stop_requested:
                break
            t = run_trial(scenario, grid, seed=seed + 1 + k, costmap_params=replace(cm_params, unknown="lethal"),
                          planner=args.planner, goal_timeout=args.goal_timeout,
                          reach_tolerance=args.reach_tolerance, surprise=args.surprise_obstacle,
                          localization=args.localization, slam_method=slam_method, backend=backend)
            trials.append(t)
            update(k + 1)
    times = [g["time_s"] for t in trials for g in t["goals"] if g["reached"]]
    n = sum(len(t["goals"]) for t in trials)
    report["trials"] = [{"seed": t["seed"], "bumps": t["bumps"], "stuck_events": t["stuck_events"],
                         "localization": t["localization"], "added_obstacles": t["added_obstacles"],
                         "goals": t["goals"]} for t in trials]
    report["summary"] = {
        "goals_reached": len(times),
        "goals_total": n,
        "median_time_s": round(statistics.median(times), 2) if times else None,
    }
    table = markdown_table(trials, localization=label)
    write_text_atomic(out / "nav_trial.md", table)
    _figure(out / "nav_trial.png", grid, scenario, trials, trials[-1]["world"] if trials else scenario.world)
    written = _write_run_outputs(out, grid, scenario, trials, exploration)
    report["outputs"] = {"report": "nav_trial.json", "table": "nav_trial.md", "picture": "nav_trial.png",
                         **({} if given is not None else {"map": "map.yaml", "image": "map.pgm"}), **written}
    interruptible.finish(report, done={"trials": len(trials), "goals_done": n, "goals_reached": len(times)})
    write_json_atomic(out / "nav_trial.json", report)
    if args.json:
        print_json(report)
    else:
        print(table, end="")
        s = report["summary"]
        med = "n/a" if s["median_time_s"] is None else f"{s['median_time_s']:.1f} s"
        print(f"reached {s['goals_reached']}/{s['goals_total']} goals, median time {med}")
        print(f"wrote {out}/: " + " ".join(report["outputs"].values()))
    return exit_status(report, 0)
