"""PLICP laser odometry as a localizer.

Each scan is matched to the previous one (:class:`seeknav.laser.odometry.LaserOdometry`, Censi
2008) with the odometry increment as the match's initial guess, and the matched increments are
composed with the known start. Wheel slip against glass shows as a scan that does not move;
the walk's heading drift shows as the rotation the scans see, so neither enters the estimate.

The covariance adds each match's covariance (moved from the laser frame to ``base_link`` by
the mounting's adjoint) along the path; a failed match adds the odometry's.

References
----------
.. [1] A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2
from seeknav.laser.odometry import LaserOdometry
from seeknav.localization.base import ScanLocalizer, propagate_covariance, wheel_covariance
from seeknav.sensors.laser import LaserScan

__all__ = ["LaserOdometryLocalizer", "adjoint"]


def adjoint(pose: Pose2) -> NDArray[np.float64]:
    """``(3, 3)`` adjoint of an SE(2) pose: ``pose @ exp(xi) @ pose^-1 = exp(adjoint(pose) @ xi)``.

    Examples
    --------
    >>> adjoint(Pose2(0.0, 0.0, math.pi / 2)).round(6).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, -0.0], [0.0, 0.0, 1.0]]
    """
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return np.array([[c, -s, pose.y], [s, c, -pose.x], [0.0, 0.0, 1.0]])


class LaserOdometryLocalizer(ScanLocalizer):
    """PLICP scan-to-scan odometry composed with the known start.

    Parameters
    ----------
    start
        ``map_T_base`` when the odometry reads identity.
    base_T_laser
        Where the laser sits on the robot.
    """

    name = "laser-odometry"

    def __init__(self, start: Pose2, *, base_T_laser: Pose2 = Pose2()) -> None:
        super().__init__(start)
        self.base_T_laser = base_T_laser
        self._adjoint = adjoint(base_T_laser)
        self.odometry: LaserOdometry | None = None
        self.failures = 0

    def _estimate(self, scan: LaserScan, odom_T_base: Pose2) -> Pose2:
        if self.odometry is None:  # the laser odometry frame is the wheel odometry frame at the first scan
            self.odometry = LaserOdometry(base_T_laser=self.base_T_laser, start=odom_T_base)
        before = self.start @ self.odometry.pose
        step = self.odometry.update(scan, odom_T_base)
        self.failures = self.odometry.failures
        if step.source == "laser" and np.all(np.isfinite(step.match.covariance)):
            Q = self._adjoint @ step.match.covariance @ self._adjoint.T
        else:
            Q = wheel_covariance(step.increment)
        if step.source != "first":
            self._scan_covariance = propagate_covariance(self._scan_covariance, before, step.increment, Q)
        return self.start @ step.odom_T_base

    def report(self) -> dict[str, Any]:
        return {**super().report(), "match_failures": self.failures}
