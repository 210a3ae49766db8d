"""Wheel or walk odometry from a known start, with the stuck correction.

:class:`OdometryLocalizer` dead-reckons ``map_T_base = map_T_odom @ odom_T_base``. While the
navigator's laser motion check (:class:`~seeknav.planning.navigator.ScanMotionCheck`) says the
robot is stuck against something the laser cannot see (glass), the odometry runs on although
the robot does not move; :meth:`OdometryLocalizer.stuck` then resets the translation to where
the robot got stuck, keeping the heading (turning in place still worked).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2
from seeknav.localization.base import propagate_covariance, wheel_covariance
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import OccupancyGrid

__all__ = ["OdometryLocalizer"]


class OdometryLocalizer:
    """``map_T_base = map_T_odom @ odom_T_base`` from the known start; reset on a stuck event.

    Parameters
    ----------
    start
        ``map_T_base`` at the moment odometry read identity (the map frame is the frame of
        this pose: the scenario's frame when the start is known, the start itself otherwise).

    Notes
    -----
    The covariance grows along the path by :data:`~seeknav.localization.base.WHEEL_NOISE`
    (first-order propagation of each increment's error).

    Examples
    --------
    >>> loc = OdometryLocalizer(Pose2(1.0, 2.0, 0.0))
    >>> loc.update(None, Pose2(0.5, 0.0, 0.0))
    Pose2(x=1.5000, y=2.0000, theta=0.0000)
    >>> loc.stuck(Pose2(1.2, 2.0, 0.0), Pose2(0.5, 0.0, 0.0))   # it never got past x = 1.2
    >>> loc.pose(Pose2(0.5, 0.0, 0.0))
    Pose2(x=1.2000, y=2.0000, theta=0.0000)
    """

    name = "odometry"
    follows_wheels = True

    def __init__(self, start: Pose2) -> None:
        self.map_T_odom = start
        self._odom: Pose2 | None = None
        self._pose = start
        self._covariance = np.zeros((3, 3))
        self.scans = 0

    def update(self, scan: LaserScan | None, odom_T_base: Pose2) -> Pose2:
        """Move by the odometry increment since the last call (the scan is not used)."""
        if scan is not None:
            self.scans += 1
        if self._odom is not None:
            step = self._odom.between(odom_T_base)
            self._covariance = propagate_covariance(self._covariance, self._pose, step, wheel_covariance(step))
        self._odom = odom_T_base
        self._pose = self.pose(odom_T_base)
        return self._pose

    def pose(self, odom_T_base: Pose2) -> Pose2:
        """The robot's ``map_T_base`` for the odometry reading ``odom_T_base``."""
        return self.map_T_odom @ odom_T_base

    @property
    def map_T_base(self) -> Pose2:
        return self._pose

    @property
    def covariance(self) -> NDArray[np.float64]:
        return self._covariance.copy()

    def map(self) -> OccupancyGrid | None:
        """Odometry builds no map."""
        return None

    def stuck(self, then: Pose2, odom_T_base: Pose2) -> None:
        """The robot has been stuck since its estimate was ``then``: keep that translation."""
        now = self.pose(odom_T_base)
        fixed = Pose2(then.x, then.y, now.theta)  # turning still worked; the translation did not happen
        self.map_T_odom = fixed @ odom_T_base.inverse()
        self._pose = self.pose(odom_T_base)

    def wheel_odometry(self) -> Pose2 | None:
        return self._odom

    def report(self) -> dict[str, Any]:
        return {"method": self.name, "scans": self.scans}
