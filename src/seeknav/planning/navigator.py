"""Go to a goal: plan, follow, watch, replan, recover — a non-blocking state machine.

:class:`Navigator` is the wheeled-robot study's navigation loop with its failsafes, shaped
like a Nav2 ``NavigateToPose`` behaviour tree but as one small class whose :meth:`Navigator.tick`
never blocks: the caller reads the robot, calls ``tick`` with the pose estimate and the newest
scan, sends the returned command, and lets time pass. States::

    idle --set_goal--> planning --plan ok--> following --goal within tolerance--> succeeded
                          ^   \\--no plan--> recovering --done--> planning
                          |                     ^
                          +-- replan: off the path, path blocked, periodic --+
                                                |
                          following --progress stalled--+            (too many) --> failed

Failsafes (all measured on the pose estimate and the laser, never on ground truth):

- **off the path**: the robot is more than ``max_path_deviation`` from the path: replan;
- **blocked**: the laser marked the costmap's obstacle layer so that the path in the next
  ``blocked_check_distance`` metres (beyond the first ``robot_radius``) crosses a cell the
  robot cannot enter (Nav2's ``IsPathValid``): replan around it;
- **stalled**: the remaining distance to the goal has not shrunk by ``stall_progress`` in
  ``stall_window`` seconds: run the next recovery behaviour (back up, spin, wait; Nav2's
  recoveries), then replan;
- **stuck**: the pose estimate moved but the laser scans did not change
  (:class:`ScanMotionCheck`): the robot is pressed against something the laser does not see
  (glass) while its wheels' odometry runs on. The navigator marks the costmap's mark layer
  just ahead of where the robot got stuck, records a :class:`StuckEvent` (a localizer can
  reset its estimate to that pose) and runs a recovery before replanning;
- **provisional marks** (:meth:`Costmap.set_provisional_marks`: where an obstacle found by
  contact probably goes on) count as obstacles until they leave no path, no free goal or no
  free start: the navigator then drops them, records a ``relaxed`` event and plans on what is
  sure;
- **goal tolerance**: success within ``goal_tolerance`` metres of the goal position.

References
----------
S. Macenski, F. Martin, R. White, J. Gines Clavero, "The Marathon 2: a navigation system",
IROS 2020 (Nav2: planners, controllers and recoveries chosen by name, typed failures).
S. Macenski et al., "Regulated pure pursuit for robot path tracking", Autonomous Robots 2023.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2, wrap_angle
from seeknav.planning.behaviors import BackUp, Behavior, make_behavior
from seeknav.planning.costmap import INSCRIBED, Costmap
from seeknav.planning.errors import PlanningError
from seeknav.planning.follower import STOP, PurePursuitParams, RegulatedPurePursuit, VelocityCommand
from seeknav.planning.planners import GlobalPlanner, PlannedPath, make_planner
from seeknav.sensors.laser import LaserScan

__all__ = ["Navigator", "NavigatorParams", "NavTick", "NavEvent", "NavStatus", "ScanMotionCheck", "StuckEvent"]

NavStatus = Literal["idle", "running", "succeeded", "failed"]
NavState = Literal["idle", "planning", "following", "recovering", "succeeded", "failed"]


@dataclass(frozen=True, slots=True)
class NavigatorParams:
    """Failsafe thresholds and recovery settings of :class:`Navigator` (SI units).

    Parameters
    ----------
    goal_tolerance
        Success radius around the goal position, metres.
    max_path_deviation
        Replan when the robot is farther than this from the path, metres.
    blocked_check_distance
        Length of path ahead of the robot checked against the costmap, metres.
    stall_window, stall_progress
        A recovery starts when the distance to go has not shrunk by ``stall_progress`` metres
        in ``stall_window`` seconds.
    replan_period
        Replan at this period (s) even when nothing is wrong (``None``: never), as Nav2's
        default tree does, to use what the obstacle layer learned.
    min_replan_interval
        At most one failsafe replan per this many seconds.
    recoveries
        Recovery behaviour names (:data:`~seeknav.planning.behaviors.RECOVERIES`), used in turn.
    max_recoveries
        Give up after this many recoveries without reaching the goal.
    timeout
        Give up after this many seconds (``None``: never).
    """

    goal_tolerance: float = 0.15
    max_path_deviation: float = 0.5
    blocked_check_distance: float = 1.2
    stall_window: float = 8.0
    stall_progress: float = 0.1
    replan_period: float | None = 3.0
    min_replan_interval: float = 0.5
    recoveries: tuple[str, ...] = ("backup", "spin", "wait")
    max_recoveries: int = 6
    timeout: float | None = None


@dataclass(frozen=True, slots=True)
class NavEvent:
    """Something the navigator did: ``kind`` is ``plan``, ``replan``, ``recovery``, ``relaxed``,
    ``succeeded`` or ``failed``; ``reason`` says why (``off_path``, ``blocked``, ``stalled``,
    ``periodic``, ``no_path``...)."""

    stamp: float
    kind: str
    reason: str = ""
    detail: str = ""


@dataclass(frozen=True, slots=True)
class NavTick:
    """What one tick decided: the status, the command to send, the state and, on failure, why."""

    status: NavStatus
    command: VelocityCommand
    state: NavState
    reason: str | None = None


@dataclass(frozen=True, slots=True)
class StuckEvent:
    """The robot stopped moving while its pose estimate went on: detected at ``stamp``; the
    estimate was ``map_T_base_then`` when the scans stopped changing (at ``since``)."""

    stamp: float
    since: float
    map_T_base_then: Pose2


class ScanMotionCheck:
    """Is the robot really moving? Compare the scan now with the one ``window`` seconds ago.

    If the pose estimate translated by at least ``min_motion`` metres in that time but the
    two scans, aligned for the estimated rotation (a whole number of beams), differ by less
    than ``max_change`` metres on ``quantile`` of the beams valid in both, the robot did not
    move: it is stuck (wheel odometry runs on against an obstacle). A high quantile, not the
    median, because moving along a corridor leaves the beams on its walls unchanged (only the
    few beams on the things ahead change): with 1 cm range noise, 99 % of the differences
    between two scans from one pose stay under 4 cm, while 8 cm of travel changes every beam
    that hits something within 60 degrees of the motion by more than 4 cm.

    Parameters
    ----------
    window
        Seconds between the scans compared.
    min_motion
        Estimated translation (m) that must show in the scans.
    max_change
        Range change (m) below which the scans are "the same".
    quantile
        The share of beams that must stay within ``max_change``.
    min_beams
        Fewer common valid beams than this: no verdict.
    """

    def __init__(self, *, window: float = 0.8, min_motion: float = 0.08, max_change: float = 0.04,
                 quantile: float = 0.97, min_beams: int = 50) -> None:
        self.quantile = quantile
        self.window = window
        self.min_motion = min_motion
        self.max_change = max_change
        self.min_beams = min_beams
        self._buffer: deque[tuple[float, LaserScan, Pose2]] = deque()

    def reset(self) -> None:
        self._buffer.clear()

    def update(self, scan: LaserScan, map_T_base: Pose2) -> tuple[float, Pose2] | None:
        """Add a scan and the pose estimate at its time; ``(since, pose_then)`` when stuck."""
        now = scan.stamp
        self._buffer.append((now, scan, map_T_base))
        ref = None
        while self._buffer and self._buffer[0][0] <= now - self.window + 1e-9:
            ref = self._buffer.popleft()
        if ref is None:
            return None
        self._buffer.appendleft(ref)  # keep the newest scan old enough as the next reference
        t0, ref_scan, ref_pose = ref
        if ref_pose.distance_to(map_T_base) < self.min_motion or len(ref_scan) != len(scan):
            return None
        k = int(round(float(wrap_angle(map_T_base.theta - ref_pose.theta)) / scan.angle_increment))
        n = len(scan)
        i = np.arange(max(0, -k), min(n, n - k))
        r_now, r_ref = scan.ranges[i], ref_scan.ranges[i + k]
        ok = scan.valid_mask()[i] & ref_scan.valid_mask()[i + k]
        if ok.sum() < self.min_beams:
            return None
        if float(np.quantile(np.abs(r_now[ok] - r_ref[ok]), self.quantile)) < self.max_change:
            self._buffer.clear()
            return t0, ref_pose
        return None


def _densify(points: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """The polyline sampled every ``step`` metres (its vertices included)."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.vstack(out)


def _stretch(points: NDArray[np.float64], segment: int, t: float, skip: float, length: float) -> NDArray[np.float64]:
    """The part of the polyline from ``skip`` to ``skip + length`` metres past ``(segment, t)``."""
    from seeknav.planning.follower import point_along

    a, sa = point_along(points, segment, t, skip)
    b, sb = point_along(points, segment, t, skip + length)
    return np.vstack(([a], points[sa + 1: sb + 1], [b]))


class Navigator:
    """Drive to one goal at a time with a global planner, regulated pure pursuit and failsafes.

    Parameters
    ----------
    costmap
        The costmap to plan on; the navigator feeds it the scans it is given (its obstacle
        layer) and owns it from now on.
    planner
        A planner name (:data:`~seeknav.planning.planners.PLANNERS`) or a planner.
    planner_options
        Keyword options for a planner given by name.
    follower
        Options of the path follower.
    params
        Failsafes and recoveries.

    Examples
    --------
    >>> from seeknav.slam.grid import OccupancyGrid
    >>> grid = OccupancyGrid.from_occupancy(np.zeros((40, 40)), resolution=0.1)
    >>> nav = Navigator(Costmap(grid))
    >>> nav.set_goal((3.0, 2.0), now=0.0)
    >>> tick = nav.tick(now=0.0, map_T_base=Pose2(1.0, 1.0, 0.0))
    >>> tick.status, tick.state, tick.command.v > 0
    ('running', 'following', True)
    """

    def __init__(
        self,
        costmap: Costmap,
        *,
        planner: str | GlobalPlanner = "astar",
        planner_options: dict | None = None,
        follower: PurePursuitParams = PurePursuitParams(),
        params: NavigatorParams = NavigatorParams(),
    ) -> None:
        self.costmap = costmap
        self.planner = make_planner(planner, **(planner_options or {})) if isinstance(planner, str) else planner
        self.follower = RegulatedPurePursuit(params=follower)
        self.params = params
        self.state: NavState = "idle"
        self.goal: NDArray[np.float64] | None = None
        self.path: PlannedPath | None = None
        self.paths: list[PlannedPath] = []
        self.events: list[NavEvent] = []
        self.reason: str | None = None
        self._behavior: Behavior | None = None
        self._contact_backup: Behavior | None = None  # the recovery of the last contact
        self._recoveries = 0
        self._trigger = ""
        self._t_goal = 0.0
        self._t_plan = -math.inf
        self._progress: deque[tuple[float, float]] = deque()
        self.motion_check = ScanMotionCheck()
        self.stuck_events: list[StuckEvent] = []

    # ----------------------------------------------------------------- lifecycle
    def set_goal(self, goal: ArrayLike, *, now: float) -> None:
        """Start navigating to ``goal``, a ``(2,)`` map point in metres."""
        g = np.asarray(goal, dtype=float).reshape(-1)[:2]
        if not np.isfinite(g).all():
            raise ValueError(f"goal must be finite, got {g}")
        self.goal = g
        # backing away from a contact goes on under a new goal: turning towards it where the
        # body stands (still touching) touched the pane again at the same place
        backing = self.state == "recovering" and self._behavior is not None and self._behavior is self._contact_backup
        self.state = "recovering" if backing else "planning"
        self.path = None
        self.reason = None
        self._behavior = self._behavior if backing else None
        self._recoveries = 0
        self._t_goal = now
        self._t_plan = -math.inf
        self._trigger = "new_goal"
        self._progress.clear()

    def cancel(self) -> None:
        """Drop the goal; the next tick returns ``idle`` and a stop command."""
        self.state = "idle"
        self.goal = None
        self._behavior = None

    @property
    def replans(self) -> int:
        """Replans since the first plan of this navigator (all goals)."""
        return sum(1 for e in self.events if e.kind == "replan")

    # ----------------------------------------------------------------- the tick
    def tick(
        self,
        *,
        now: float,
        map_T_base: Pose2,
        scan: LaserScan | None = None,
        map_T_laser: Pose2 | None = None,
        v_now: float = 0.0,
    ) -> NavTick:
        """One control step; never blocks.

        A goal outside the map or on an obstacle fails at once (``goal_outside_map``,
        ``goal_occupied``); no path, or a start on an obstacle, runs the recoveries first.

        Parameters
        ----------
        now
            Time, seconds.
        map_T_base
            The robot's pose estimate in the map frame.
        scan, map_T_laser
            The newest laser scan (if any) and where it was taken; it updates the costmap's
            obstacle layer and feeds the blocked-path check.
        v_now
            The measured forward speed, m/s.
        """
        if scan is not None:
            if map_T_laser is None:
                raise ValueError("a scan needs its map_T_laser")
            self.costmap.update_from_scan(scan, map_T_laser)
            stuck = self.motion_check.update(scan, map_T_base) if self.state == "following" else None
            if stuck is not None:
                self._on_stuck(now, stuck[0], stuck[1], map_T_base)
                return self._recover(now, map_T_base, "stuck")
        if self.state in ("idle", "succeeded", "failed") or self.goal is None:
            return NavTick("idle" if self.state == "idle" else self.state, STOP, self.state, self.reason)  # type: ignore[arg-type]
        p = self.params
        to_goal = float(np.hypot(*(self.goal - map_T_base.translation)))
        if to_goal <= p.goal_tolerance:
            self.state = "succeeded"
            self.events.append(NavEvent(now, "succeeded", detail=f"{now - self._t_goal:.1f} s"))
            return NavTick("succeeded", STOP, "succeeded")
        if p.timeout is not None and now - self._t_goal > p.timeout:
            return self._fail(now, "timeout")

        if self.state == "recovering":
            assert self._behavior is not None
            status, cmd = self._behavior.tick(map_T_base, now)
            if status == "running":
                return NavTick("running", cmd, "recovering")
            self.state = "planning"
            self._progress.clear()

        if self.state == "planning":
            return self._plan(now, map_T_base)

        # following
        self._progress.append((now, to_goal))
        while self._progress and now - self._progress[0][0] > p.stall_window:
            self._progress.popleft()
        reason = self._check(now, map_T_base)
        if reason == "stalled":
            return self._recover(now, map_T_base, "stalled")
        if reason is not None:
            self._trigger = reason
            return self._plan(now, map_T_base)
        obstacle = float(self.costmap.distance_at(map_T_base.translation)[0])
        cmd = self.follower.compute(map_T_base, v_now=v_now, obstacle_distance=obstacle)
        return NavTick("running", cmd, "following")

    # ----------------------------------------------------------------- helpers
    def _check(self, now: float, map_T_base: Pose2) -> str | None:
        p = self.params
        assert self.path is not None
        if self._progress and now - self._progress[0][0] >= p.stall_window - 1e-9 and (
            min(d for _, d in self._progress) > self._progress[0][1] - p.stall_progress
        ):
            return "stalled"
        can_replan = now - self._t_plan >= p.min_replan_interval
        if not can_replan:
            return None
        seg, t = self.follower.progress
        pts = self.path.points
        from seeknav.planning.follower import closest_on_path

        _, _, dev = closest_on_path(pts, map_T_base.translation, start=seg)
        if dev > p.max_path_deviation:
            return "off_path"
        radius = self.costmap.params.robot_radius
        ahead = _stretch(pts, seg, t, radius, p.blocked_check_distance)
        if (self.costmap.cost_at(_densify(ahead, 0.5 * self.costmap.resolution)) >= INSCRIBED).any():
            return "blocked"
        if p.replan_period is not None and now - self._t_plan >= p.replan_period:
            return "periodic"
        return None

    def contact(self, now: float, map_T_base: Pose2, *, forward: bool = True) -> NavTick:
        """The body touched something (a bumper): mark the arc just ahead of it (behind it when
        ``forward`` is False) as an obstacle, record a :class:`StuckEvent` and recover, then
        replan around it. Returns the tick to command now.

        The recovery from a contact is always to back away from it (drive forwards after a
        contact behind), whichever recovery the list would give next: a robot that spins or
        waits where it stands still touches the pane, and its next move along the new plan
        touches it again at the same place (a second contact with a pane the first one marked).
        """
        self._on_stuck(now, now, map_T_base @ Pose2(-1e-3 if forward else 1e-3, 0.0, 0.0), map_T_base)
        self.events.append(NavEvent(now, "contact", "stuck", "the bumper"))
        if self.state in ("idle", "succeeded", "failed") or self.goal is None:
            return NavTick("idle" if self.state == "idle" else self.state, STOP, self.state, self.reason)  # type: ignore[arg-type]
        if self.state == "recovering":  # already backing off: the mark is enough
            return NavTick("running", STOP, "recovering")
        self._contact_backup = BackUp(forward=not forward)
        return self._recover(now, map_T_base, "stuck", behavior=self._contact_backup)

    def _on_stuck(self, now: float, since: float, then: Pose2, map_T_base: Pose2) -> None:
        """Mark an arc just ahead of where the robot got stuck (the side it was driving to)."""
        forward = then.between(map_T_base).x >= 0
        r = self.costmap.params.robot_radius + 0.5 * self.costmap.resolution
        angles = np.radians(np.arange(-40.0, 40.1, 10.0)) + (0.0 if forward else math.pi)
        local = np.column_stack((r * np.cos(angles), r * np.sin(angles)))
        self.costmap.mark_points(then.transform_points(local))
        self.stuck_events.append(StuckEvent(now, since, then))
        self.events.append(NavEvent(now, "stuck", "stuck", f"since {since:.1f} s"))

    def _plan(self, now: float, map_T_base: Pose2) -> NavTick:
        assert self.goal is not None
        trigger = self._trigger
        self._t_plan = now
        try:
            path = self.planner.plan(self.costmap, map_T_base.translation, self.goal)
        except PlanningError as exc:
            kind = type(exc).__name__
            if kind in ("NoPathFound", "GoalOccupied", "StartOccupied") and self.costmap.drop_provisional_marks():
                # where an unseen obstacle only probably goes on leaves no way: plan on what is sure
                self.events.append(NavEvent(now, "relaxed", trigger, f"provisional marks dropped: {exc}"))
                return self._plan(now, map_T_base)
            if kind in ("GoalOutsideMap", "StartOutsideMap", "GoalOccupied"):
                return self._fail(now, {"GoalOutsideMap": "goal_outside_map", "StartOutsideMap": "start_outside_map",
                                        "GoalOccupied": "goal_occupied"}[kind], str(exc))
            return self._recover(now, map_T_base, {"NoPathFound": "no_path", "StartOccupied": "start_occupied",
                                                   "EmptyMap": "empty_map"}.get(kind, "no_path"), str(exc))
        first = self.path is None
        self.path = path
        self.paths.append(path)
        self.follower.set_path(path.points)
        if trigger != "periodic":
            self.events.append(NavEvent(now, "plan" if first and trigger == "new_goal" else "replan", trigger,
                                        f"{path.length:.2f} m"))
        self.state = "following"
        self._trigger = "periodic"
        obstacle = float(self.costmap.distance_at(map_T_base.translation)[0])
        cmd = self.follower.compute(map_T_base, obstacle_distance=obstacle)
        return NavTick("running", cmd, "following")

    def _recover(self, now: float, map_T_base: Pose2, reason: str, detail: str = "", *,
                 behavior: Behavior | None = None) -> NavTick:
        """Start the next recovery behaviour (``behavior`` instead of the list's next one, where
        given), or fail after ``max_recoveries``."""
        p = self.params
        if self._recoveries >= p.max_recoveries or not p.recoveries:
            return self._fail(now, reason, detail)
        name = p.recoveries[self._recoveries % len(p.recoveries)] if behavior is None else behavior.name
        self._recoveries += 1
        self._behavior = make_behavior(name) if behavior is None else behavior
        self._behavior.start(map_T_base, now)
        self.events.append(NavEvent(now, "recovery", reason, name))
        self.state = "recovering"
        self._trigger = reason
        self._progress.clear()
        status, cmd = self._behavior.tick(map_T_base, now)
        return NavTick("running", cmd, "recovering")

    def _fail(self, now: float, reason: str, detail: str = "") -> NavTick:
        self.state = "failed"
        self.reason = reason
        self.events.append(NavEvent(now, "failed", reason, detail))
        return NavTick("failed", STOP, "failed", reason)
