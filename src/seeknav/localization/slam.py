"""Grid SLAM as a localizer: the robot localizes against the map it builds as it goes.

:func:`make_scan_slam` is the one place a method name becomes a
:class:`~seeknav.slam.scan_slam.ScanSlam`: ``graph`` (pose-graph SLAM,
:class:`~seeknav.slam.graph_slam.GraphSlam`: scan-to-submap matching and loop closure) or
``gmapping`` (the Rao-Blackwellized particle filter, :class:`~seeknav.slam.rbpf.RbpfSlam`,
Grisetti et al. 2007). The SLAM's ``map`` frame is the frame of the poses it is given, so it
is given ``start @ odom_T_base``: its map frame is the start's.

Covariance: the particle filter's is the weighted spread of its particles' poses; pose-graph
SLAM matches every scan against its submap, so its pose is as good as one scan-to-map match
(:attr:`SlamLocalizer.match_sigma`) unless the match fell back on odometry, when the odometry's
error since the last match is added.

References
----------
.. [1] G. Grisetti, C. Stachniss, W. Burgard, "Improved techniques for grid mapping with
   Rao-Blackwellized particle filters", IEEE Trans. Robotics 23(1), 2007.
.. [2] W. Hess, D. Kohler, H. Rapp, D. Andor, "Real-time loop closure in 2D LIDAR SLAM",
   ICRA 2016.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2, wrap_angle
from seeknav.localization import SLAM_METHODS
from seeknav.localization.base import ScanLocalizer, propagate_covariance, wheel_covariance
from seeknav.localization.odometry import OdometryLocalizer
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import OccupancyGrid
from seeknav.slam.scan_slam import ScanSlam

__all__ = ["SLAM_METHODS", "make_scan_slam", "SlamLocalizer", "ParticleSlamLocalizer", "particle_covariance"]


def make_scan_slam(method: str, base_T_laser: Pose2, *, seed: int = 0, loop_closure: bool = True) -> ScanSlam:
    """The grid SLAM named ``method`` (one of :data:`SLAM_METHODS`).

    Parameters
    ----------
    method
        ``graph`` or ``gmapping``.
    base_T_laser
        Where the laser sits on the robot.
    seed
        Seeds the generator the SLAM is given (the particle filter draws from it).
    loop_closure
        For ``graph``: close loops.

    Raises
    ------
    ValueError
        An unknown method.
    ImportError
        ``gmapping`` where its compiled parts are not installed.
    """
    rng = np.random.default_rng(seed)
    if method == "graph":
        from seeknav.slam.graph_slam import GraphSlam, GraphSlamOptions

        return GraphSlam(base_T_laser, options=GraphSlamOptions(loop_closure=loop_closure), rng=rng)
    if method == "gmapping":
        from seeknav.slam.rbpf import RbpfSlam

        return RbpfSlam(base_T_laser, rng=rng)
    raise ValueError(f"unknown SLAM method {method!r} (known: {', '.join(SLAM_METHODS)})")


def particle_covariance(poses: list[Pose2], weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(3, 3)`` weighted covariance of particle poses (headings about their weighted mean).

    Examples
    --------
    >>> c = particle_covariance([Pose2(0, 0, 0.1), Pose2(0.2, 0, -0.1)], np.array([0.5, 0.5]))
    >>> np.round(np.diag(c), 4).tolist()
    [0.01, 0.0, 0.01]
    """
    p = np.array([q.as_array() for q in poses], dtype=float).reshape(-1, 3)
    w = np.asarray(weights, dtype=float).reshape(-1)
    w = w / w.sum()
    mean_theta = math.atan2(float(w @ np.sin(p[:, 2])), float(w @ np.cos(p[:, 2])))
    d = np.column_stack([p[:, 0] - w @ p[:, 0], p[:, 1] - w @ p[:, 1], wrap_angle(p[:, 2] - mean_theta)])
    return (d * w[:, None]).T @ d


class SlamLocalizer(ScanLocalizer):
    """Grid SLAM from the start of the run (module docs).

    Parameters
    ----------
    start
        ``map_T_base`` when the odometry reads identity.
    base_T_laser
        Where the laser sits on the robot.
    method
        One of :data:`SLAM_METHODS`.
    seed
        Seeds the SLAM's generator.
    loop_closure
        For ``graph``: close loops.
    match_sigma
        ``(sigma_x, sigma_y, sigma_theta)`` of one scan-to-map match, metres and radians.
    """

    name = "slam"

    def __init__(self, start: Pose2, *, base_T_laser: Pose2 = Pose2(), method: str = "graph", seed: int = 0,
                 loop_closure: bool = True, match_sigma: tuple[float, float, float] = (0.02, 0.02, math.radians(0.5))
                 ) -> None:
        super().__init__(start)
        self.method = method
        self.slam: Any = make_scan_slam(method, base_T_laser, seed=seed, loop_closure=loop_closure)
        self.match_sigma = match_sigma
        self._fallbacks = 0

    def _estimate(self, scan: LaserScan, odom_T_base: Pose2) -> Pose2:
        before = self._at_scan
        pose = self.slam.update(scan, self.start @ odom_T_base)
        self._scan_covariance = self._covariance_at_scan(before, odom_T_base)
        return pose

    def _covariance_at_scan(self, before: Pose2 | None, odom_T_base: Pose2) -> NDArray[np.float64]:
        floor = np.diag(np.square(self.match_sigma))
        stats = getattr(self.slam, "stats", None)
        if not isinstance(stats, dict) or before is None:
            return floor
        fallbacks = int(stats.get("odometry_fallbacks", 0))
        if fallbacks == self._fallbacks:
            return floor
        self._fallbacks = fallbacks  # this scan was placed by odometry: its error adds up
        since = self._odom_at_scan.between(odom_T_base)
        return propagate_covariance(self._scan_covariance, before, since, wheel_covariance(since))

    def map(self) -> OccupancyGrid:
        """The SLAM's occupancy grid of its current estimate."""
        return self.slam.grid()

    def report(self) -> dict[str, Any]:
        out = {**super().report(), "slam_method": self.method}
        if self.method == "gmapping":
            steps = self.slam.steps
            out.update(particles=self.slam.options.particles, filter_steps=len(steps),
                       resamplings=sum(1 for s in steps if s.resampled))
        else:
            stats = self.slam.stats  # closures that became edges (verified ones may wait, then be dropped)
            out.update(keyframes=self.slam.keyframe_count, loop_closures_accepted=stats["loop_accepted"],
                       loop_closures_tried=stats["loop_attempts"])
        return out


class ParticleSlamLocalizer(SlamLocalizer):
    """The particle filter (``gmapping``) as a localizer.

    It filters only every ``linear_update`` metres or ``angular_update`` radians of odometry;
    between its steps the estimate is the last step's pose moved by the wheel odometry, so it
    moves while the wheels slip against glass. The navigator's scan check then finds the robot
    stuck (as for ``odometry``), and the slip is taken out of the odometry the filter is given
    (the translation since the robot got stuck, as :class:`OdometryLocalizer` does): its next
    step starts where the robot is, not where the wheels say. The covariance is the particles'
    spread (:func:`particle_covariance`) with the match floor added.
    """

    follows_wheels = True

    def __init__(self, start: Pose2, *, base_T_laser: Pose2 = Pose2(), seed: int = 0) -> None:
        super().__init__(start, base_T_laser=base_T_laser, method="gmapping", seed=seed)
        self._wheels = OdometryLocalizer(Pose2.identity())  # wheel odometry without the slips

    def update(self, scan: LaserScan | None, odom_T_base: Pose2) -> Pose2:
        return super().update(scan, self._wheels.pose(odom_T_base))

    def pose(self, odom_T_base: Pose2) -> Pose2:
        return self._extrapolate(self._wheels.pose(odom_T_base))

    def _covariance_at_scan(self, before: Pose2 | None, odom_T_base: Pose2) -> NDArray[np.float64]:
        floor = np.diag(np.square(self.match_sigma))
        return particle_covariance(self.slam.particle_poses(), self.slam.weights()) + floor

    def stuck(self, then: Pose2, odom_T_base: Pose2) -> None:
        """Stuck since the estimate was ``then``: the wheels' translation since then did not happen."""
        map_T_odom = self.pose(odom_T_base) @ self._wheels.pose(odom_T_base).inverse()
        self._wheels.stuck(map_T_odom.inverse() @ then, odom_T_base)
