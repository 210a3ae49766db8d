"""Path following: regulated pure pursuit (Macenski, Singh, Martin & Gines 2023).

:class:`RegulatedPurePursuit` turns the robot's pose and the global path into a velocity
command ``(v, w)`` for a differential drive (or, through :meth:`VelocityCommand.as_step`, a
walk step for a humanoid):

1. the path is pruned to the part ahead of the robot (the closest point is searched forward
   from the last one, so a path that passes near itself is not short-cut);
2. the *lookahead point* (carrot) lies ``L = clip(|v| * lookahead_time, min_lookahead,
   max_lookahead)`` metres further along the path;
3. if the carrot is more than ``rotate_to_heading_angle`` off the robot's heading, the robot
   turns in place towards it;
4. otherwise pure pursuit's curvature ``k = 2 y / L^2`` (``y`` the carrot's lateral offset in
   ``base_link``) and the speed is *regulated*: scaled down on tight curves (turning radius
   below ``regulated_min_radius``), near obstacles (distance below ``cost_scaling_dist``) and
   when the path's end is near (``approach_dist``), never below ``min_speed``;
5. ``w = v k``, bounded by ``max_turn_rate``.

A walking humanoid moves in discrete steps, each held for a step period and bounded in
length and turn (:class:`StepLimits`). Holding a velocity command for a period
(:meth:`VelocityCommand.as_step`) overshoots at a corner: a rotate-in-place command of
``rotate_turn_rate`` turns ``rotate_turn_rate * period`` in one step however little heading
error is left, so when that is more than twice the rotate threshold the robot can turn past
the carrot, back, and past it again, without end. :meth:`RegulatedPurePursuit.compute_step` makes
*step targets* instead: the same command, turned into one step ``(dx, 0, dtheta)`` with
``|dtheta|`` never more than the carrot's bearing (one step never turns past the remaining
heading error), ``dx`` and ``dtheta`` within the walk's bounds (``dx`` shortened with
``dtheta`` so the step keeps the command's curvature) and ``dx`` never past the path's end.

All quantities are in the ``map`` frame (poses ``map_T_base``), metres, seconds and radians.

References
----------
S. Macenski, S. Singh, F. Martin, J. Gines, "Regulated pure pursuit for robot path
tracking", Autonomous Robots 47, 2023. R. C. Coulter, "Implementation of the pure pursuit
path tracking algorithm", CMU-RI-TR-92-01, 1992.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2

__all__ = ["PurePursuitParams", "RegulatedPurePursuit", "StepLimits", "VelocityCommand", "closest_on_path",
           "point_along"]


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """A velocity command for ``base_link``: forward speed ``v`` (m/s), turn rate ``w`` (rad/s)."""

    v: float = 0.0
    w: float = 0.0

    def as_step(self, period: float) -> Pose2:
        """The walk step (``base_link`` displacement) that holds this velocity for ``period``
        seconds, for a humanoid's :meth:`~seeknav.robot.Robot.command_step`. To follow a path,
        use :meth:`RegulatedPurePursuit.compute_step`, which bounds the step by the walk's limits
        and the heading error left."""
        return Pose2(self.v * period, 0.0, self.w * period)


STOP = VelocityCommand(0.0, 0.0)


@dataclass(frozen=True, slots=True)
class StepLimits:
    """What one step of a walk can do (SI units): it lasts ``period`` seconds, moves at most
    ``max_x`` metres forward or back and turns at most ``max_theta`` radians either way.

    :meth:`from_walk` reads them from a walk's parameters (anything with ``step_period``,
    ``max_step_x`` and ``max_step_theta``, such as the simulator's
    :class:`~seeknav.sim.motion.HumanoidWalkParams`).
    """

    period: float
    max_x: float
    max_theta: float

    def __post_init__(self) -> None:
        for name in ("period", "max_x", "max_theta"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"StepLimits.{name} must be a finite number > 0, got {value}")

    @classmethod
    def from_walk(cls, walk: object) -> StepLimits:
        """The limits of a walk described by ``step_period``, ``max_step_x``, ``max_step_theta``."""
        return cls(period=float(walk.step_period), max_x=float(walk.max_step_x),  # type: ignore[attr-defined]
                   max_theta=float(walk.max_step_theta))  # type: ignore[attr-defined]


def closest_on_path(points: NDArray[np.float64], xy: ArrayLike, *, start: int = 0, t: float = 0.0,
                    window: float = math.inf) -> tuple[int, float, float]:
    """The closest point to ``xy`` on the polyline ``points[start:]``.

    Only segments whose start lies within ``window`` metres of path length after the point
    ``(start, t)`` (the fraction ``t`` along segment ``start``) are searched, and segment
    ``start`` always: a segment longer than the window does not hide the next one.

    Returns
    -------
    (segment, t, distance)
        Index of the segment ``points[segment] -> points[segment + 1]``, the fraction ``t``
        along it, and the distance (m).
    """
    p = np.asarray(xy, dtype=float).reshape(2)
    pts = points
    if len(pts) == 1:
        return 0, 0.0, float(np.linalg.norm(pts[0] - p))
    a = pts[start:-1]
    b = pts[start + 1:]
    e = b - a
    seg_len = np.linalg.norm(e, axis=1)
    if math.isfinite(window):
        cum = np.concatenate(([0.0], np.cumsum(seg_len)[:-1])) - t * seg_len[0]
        keep = cum <= window
        a, e, seg_len = a[keep], e[keep], seg_len[keep]
    l2 = np.maximum(seg_len ** 2, 1e-18)
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / l2, 0.0, 1.0)
    d = np.linalg.norm(a + t[:, None] * e - p, axis=1)
    k = int(np.argmin(d))
    return start + k, float(t[k]), float(d[k])


def point_along(points: NDArray[np.float64], segment: int, t: float, distance: float) -> tuple[NDArray[np.float64], int]:
    """The point ``distance`` metres further along the polyline from ``(segment, t)``
    (the path's end if it is shorter), and the segment it lies on."""
    pts = points
    if len(pts) == 1:
        return pts[0].copy(), 0
    pos = pts[segment] + t * (pts[segment + 1] - pts[segment])
    left = distance
    i = segment
    while i < len(pts) - 1:
        nxt = pts[i + 1]
        step = float(np.linalg.norm(nxt - pos))
        if step >= left:
            return pos + (nxt - pos) * (left / max(step, 1e-12)), i
        left -= step
        pos = nxt
        i += 1
    return pts[-1].copy(), len(pts) - 2


def remaining_length(points: NDArray[np.float64], segment: int, t: float) -> float:
    """Path length (m) from ``(segment, t)`` to the end of the polyline."""
    if len(points) == 1:
        return 0.0
    pos = points[segment] + t * (points[segment + 1] - points[segment])
    rest = points[segment + 1:]
    return float(np.linalg.norm(rest[0] - pos) + np.linalg.norm(np.diff(rest, axis=0), axis=1).sum())


@dataclass(frozen=True, slots=True)
class PurePursuitParams:
    """Options of :class:`RegulatedPurePursuit` (SI units)."""

    desired_speed: float = 0.3
    max_turn_rate: float = 1.0
    lookahead_time: float = 1.5
    min_lookahead: float = 0.3
    max_lookahead: float = 0.8
    rotate_to_heading_angle: float = math.radians(50.0)
    rotate_turn_rate: float = 0.8
    regulated_min_radius: float = 0.6
    cost_scaling_dist: float = 0.45
    cost_scaling_gain: float = 1.0
    approach_dist: float = 0.5
    min_speed: float = 0.05
    search_window: float = 1.5

    def __post_init__(self) -> None:
        for name in ("desired_speed", "max_turn_rate", "lookahead_time", "min_lookahead", "max_lookahead",
                     "rotate_turn_rate", "min_speed"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PurePursuitParams.{name} must be > 0, got {getattr(self, name)}")
        if self.min_lookahead > self.max_lookahead:
            raise ValueError("PurePursuitParams.min_lookahead must be <= max_lookahead")


class RegulatedPurePursuit:
    """Regulated pure pursuit on one path (a small lifecycle: :meth:`set_path`, then
    :meth:`compute` once per control tick).

    Parameters
    ----------
    params
        Speeds, lookahead and regulation (:class:`PurePursuitParams`).

    Attributes
    ----------
    carrot, deviation, bearing, rotating
        Of the last :meth:`compute`: the lookahead point (map frame), the distance (m) from the
        path, the carrot's bearing in ``base_link`` (radians) and whether the robot turns in place.
    """

    def __init__(self, *, params: PurePursuitParams = PurePursuitParams()) -> None:
        self.params = params
        self._path: NDArray[np.float64] | None = None
        self._segment = 0
        self._t = 0.0
        self.carrot: NDArray[np.float64] | None = None
        self.deviation = 0.0
        self.bearing = 0.0
        self.rotating = False

    def set_path(self, points: ArrayLike) -> None:
        """Follow ``(N, 2)`` map points (N >= 1) from their start."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("a path needs at least one point")
        self._path = pts.copy()
        self._segment = 0
        self._t = 0.0
        self.carrot = None

    @property
    def path(self) -> NDArray[np.float64] | None:
        return self._path

    @property
    def progress(self) -> tuple[int, float]:
        """``(segment, t)`` of the robot's projection on the path."""
        return self._segment, self._t

    def remaining(self) -> float:
        """Path length (m) from the robot's projection to the end."""
        if self._path is None:
            return 0.0
        return remaining_length(self._path, self._segment, self._t)

    def compute(self, map_T_base: Pose2, *, v_now: float = 0.0, obstacle_distance: float = math.inf) -> VelocityCommand:
        """The command for this tick.

        Parameters
        ----------
        map_T_base
            The robot's pose estimate.
        v_now
            The current forward speed (m/s), for the speed-scaled lookahead.
        obstacle_distance
            Distance (m) from the robot to the nearest obstacle, for proximity regulation.
        """
        if self._path is None:
            return STOP
        p = self.params
        pts = self._path
        xy = map_T_base.translation
        seg, t, dev = closest_on_path(pts, xy, start=self._segment, t=self._t, window=p.search_window)
        if (seg, t) >= (self._segment, self._t):
            self._segment, self._t = seg, t
        self.deviation = dev
        lookahead = float(np.clip(abs(v_now) * p.lookahead_time, p.min_lookahead, p.max_lookahead))
        carrot, _ = point_along(pts, self._segment, self._t, lookahead)
        self.carrot = carrot
        local = map_T_base.inverse().transform_points(carrot)
        dist = float(np.hypot(local[0], local[1]))
        if dist < 1e-6:
            return STOP
        bearing = math.atan2(local[1], local[0])
        self.bearing = bearing
        self.rotating = abs(bearing) > p.rotate_to_heading_angle
        if self.rotating:
            return VelocityCommand(0.0, math.copysign(p.rotate_turn_rate, bearing))
        curvature = 2.0 * local[1] / (dist * dist)
        v = p.desired_speed
        if abs(curvature) > 1e-9:
            radius = 1.0 / abs(curvature)
            if radius < p.regulated_min_radius:
                v *= radius / p.regulated_min_radius
        if obstacle_distance < p.cost_scaling_dist:
            v *= min(1.0, p.cost_scaling_gain * obstacle_distance / p.cost_scaling_dist)
        rest = self.remaining()
        if rest < p.approach_dist:
            v *= rest / p.approach_dist
        v = max(v, p.min_speed)
        w = v * curvature
        if abs(w) > p.max_turn_rate:
            w = math.copysign(p.max_turn_rate, w)
            v = min(v, abs(w / curvature))
        return VelocityCommand(float(v), float(w))

    def compute_step(self, map_T_base: Pose2, *, limits: StepLimits,
                     obstacle_distance: float = math.inf) -> Pose2:
        """The next walk step (a step target in ``base_link``, for a humanoid's
        :meth:`~seeknav.robot.Robot.command_step`), made when the previous step has ended.

        The command of :meth:`compute` held for ``limits.period`` seconds, then bounded:
        ``|dtheta| <= min(limits.max_theta, |bearing|)`` with ``bearing`` the carrot's bearing
        (so a step never turns past the heading it turns to, whatever ``rotate_turn_rate``
        is), ``|dx| <= limits.max_x`` and ``dx`` no longer than the path that is left; one
        factor shortens both, so the step keeps the command's curvature ``dtheta / dx``. The
        lookahead is the one of the walk's top speed, ``min(desired_speed, max_x / period)``.

        Parameters
        ----------
        map_T_base
            The robot's pose estimate at the end of the last step.
        limits
            The walk's step period and bounds.
        obstacle_distance
            Distance (m) from the robot to the nearest obstacle, for proximity regulation.

        Returns
        -------
        Pose2
            ``(dx, 0, dtheta)``: metres forward, radians counter-clockwise; the identity when
            there is no path or the robot is on the carrot.

        Examples
        --------
        >>> follower = RegulatedPurePursuit(params=PurePursuitParams(rotate_to_heading_angle=0.1))
        >>> follower.set_path([[0.0, 0.0], [0.0, 1.0]])          # straight to the left
        >>> limits = StepLimits(period=0.4, max_x=0.06, max_theta=math.radians(20))
        >>> step = follower.compute_step(Pose2(0.0, 0.0, 1.3), limits=limits)
        >>> round(step.x, 3), round(step.theta, 3)  # 0.27 rad to go: one step turns just that
        (0.0, 0.271)
        >>> step = follower.compute_step(Pose2(0.0, 0.0, 1.3) @ step, limits=limits)
        >>> round(step.x, 3), round(step.theta, 3)  # on the heading: a full step forward
        (0.06, 0.0)
        """
        p = self.params
        cmd = self.compute(map_T_base, v_now=min(p.desired_speed, limits.max_x / limits.period),
                           obstacle_distance=obstacle_distance)
        if cmd == STOP:
            return Pose2.identity()
        dx = cmd.v * limits.period
        dtheta = cmd.w * limits.period
        # one factor for both keeps the step on the command's arc
        scale = 1.0
        turn = min(limits.max_theta, abs(self.bearing))
        if abs(dtheta) > turn:
            scale = turn / abs(dtheta)
        if not self.rotating and abs(dx) > 0:
            scale = min(scale, limits.max_x / abs(dx), self.remaining() / abs(dx))
        return Pose2(dx * scale, 0.0, dtheta * scale)
