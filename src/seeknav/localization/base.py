"""The interface every localizer implements, and the part they share.

A localizer turns the robot's sensors into ``map_T_base``: :meth:`Localizer.update` takes each
tick's odometry and the scan that came with it (``None`` when none came); between scans the
estimate is the last scan's estimate moved by the odometry increment since. The map frame is
the frame of the start pose the localizer is built with.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2
from seeknav.sensors.laser import LaserScan
from seeknav.slam.ekf import OdometryMotionModel, compose_jacobians
from seeknav.slam.grid import OccupancyGrid

__all__ = ["Localizer", "ScanLocalizer", "propagate_covariance", "WHEEL_NOISE"]

WHEEL_NOISE = OdometryMotionModel()
"""The odometry noise the localizers assume between scans and when a match fails (per metre
driven and per radian turned; :class:`~seeknav.slam.ekf.OdometryMotionModel`'s defaults)."""


@runtime_checkable
class Localizer(Protocol):
    """Where the robot is.

    Lifecycle: construct with the start pose; call :meth:`update` once per tick, in time order;
    read :attr:`map_T_base`, :attr:`covariance` and :meth:`map` at any time.
    """

    name: str
    follows_wheels: bool
    """True where the estimate moves with the wheel odometry while the body stands (the stuck
    check must then compare scans, not the estimate, with the wheels)."""

    def update(self, scan: LaserScan | None, odom_T_base: Pose2) -> Pose2:
        """Add the odometry now and the new scan (``None``: none); returns ``map_T_base`` now."""
        ...

    def pose(self, odom_T_base: Pose2) -> Pose2:
        """``map_T_base`` for the odometry reading ``odom_T_base`` without a new scan."""
        ...

    @property
    def map_T_base(self) -> Pose2:
        """The estimate at the last :meth:`update`."""
        ...

    @property
    def covariance(self) -> NDArray[np.float64]:
        """``(3, 3)`` covariance of ``(x, y, theta)`` of :attr:`map_T_base` (m^2, m rad, rad^2)."""
        ...

    def map(self) -> OccupancyGrid | None:
        """The occupancy grid the localizer built (``None`` if it builds none)."""
        ...

    def stuck(self, then: Pose2, odom_T_base: Pose2) -> None:
        """The navigator found the body stuck since its estimate was ``then``."""
        ...

    def wheel_odometry(self) -> Pose2 | None:
        """The odometry ``odom_T_base`` at the last scan (``None`` before the first)."""
        ...

    def report(self) -> dict[str, Any]:
        """What the method did (JSON-friendly counts: scans, match failures, keyframes...)."""
        ...


def propagate_covariance(P: NDArray[np.float64], map_T_base: Pose2, increment: Pose2,
                         increment_covariance: NDArray[np.float64]) -> NDArray[np.float64]:
    """The covariance of ``map_T_base @ increment`` (first order).

    Parameters
    ----------
    P
        ``(3, 3)`` covariance of ``map_T_base``.
    map_T_base
        The pose before the increment.
    increment
        ``base_T_base'``.
    increment_covariance
        ``(3, 3)`` covariance of the increment in its own frame.

    Examples
    --------
    >>> P = propagate_covariance(np.zeros((3, 3)), Pose2(0, 0, math.pi / 2), Pose2(1, 0, 0), np.diag([1e-4, 4e-4, 0]))
    >>> np.round(np.diag(P), 6).tolist()   # the increment's x is the map's y
    [0.0004, 0.0001, 0.0]
    """
    _, F_pose, F_inc = compose_jacobians(map_T_base.as_array(), increment.as_array())
    out = F_pose @ P @ F_pose.T + F_inc @ increment_covariance @ F_inc.T
    return 0.5 * (out + out.T)


def wheel_covariance(increment: Pose2) -> NDArray[np.float64]:
    """``(3, 3)`` covariance of an odometry increment in its own frame (:data:`WHEEL_NOISE`)."""
    _, _, Q = WHEEL_NOISE.propagate(np.zeros(3), increment)
    return Q


class ScanLocalizer:
    """The shared part of the laser localizers: ``map_T_base`` at the last scan, odometry since.

    Subclasses implement ``_estimate(scan, odom_T_base) -> map_T_base`` at the scan and set
    ``self._scan_covariance`` there. The covariance between scans grows with the odometry since.

    Parameters
    ----------
    start
        ``map_T_base`` when the odometry reads identity (``map_T_odom``).
    """

    name = "scan"
    follows_wheels = False

    def __init__(self, start: Pose2) -> None:
        self.start = start
        self._at_scan: Pose2 | None = None
        self._odom_at_scan: Pose2 | None = None
        self._scan_covariance = np.zeros((3, 3))
        self._pose = start
        self._covariance = np.zeros((3, 3))
        self.scans = 0

    # ------------------------------------------------------------------ the lifecycle
    def update(self, scan: LaserScan | None, odom_T_base: Pose2) -> Pose2:
        if scan is not None:
            self._at_scan = self._estimate(scan, odom_T_base)
            self._odom_at_scan = odom_T_base
            self.scans += 1
        self._pose = self._extrapolate(odom_T_base)
        if self._at_scan is None:
            self._covariance = np.zeros((3, 3))
        else:
            since = self._odom_at_scan.between(odom_T_base)
            self._covariance = propagate_covariance(self._scan_covariance, self._at_scan, since,
                                                    wheel_covariance(since))
        return self._pose

    def pose(self, odom_T_base: Pose2) -> Pose2:
        return self._extrapolate(odom_T_base)

    def _extrapolate(self, odom_T_base: Pose2) -> Pose2:
        """The last scan's estimate moved by the odometry since (the start's before any)."""
        if self._at_scan is None:
            return self.start @ odom_T_base
        return self._at_scan @ self._odom_at_scan.between(odom_T_base)

    @property
    def map_T_base(self) -> Pose2:
        return self._pose

    @property
    def covariance(self) -> NDArray[np.float64]:
        return self._covariance.copy()

    def map(self) -> OccupancyGrid | None:
        return None

    def stuck(self, then: Pose2, odom_T_base: Pose2) -> None:
        """The scans, not the wheels, say whether the body moved: nothing to reset."""

    def wheel_odometry(self) -> Pose2 | None:
        return self._odom_at_scan

    def report(self) -> dict[str, Any]:
        return {"method": self.name, "scans": self.scans}

    def _estimate(self, scan: LaserScan, odom_T_base: Pose2) -> Pose2:  # pragma: no cover - abstract
        raise NotImplementedError


def sigma_summary(covariance: NDArray[np.float64]) -> dict[str, float]:
    """Standard deviations of a pose covariance for a report: ``xy_m`` (the larger axis of the
    position ellipse) and ``theta_deg``."""
    c = np.asarray(covariance, dtype=float)
    xy = float(np.sqrt(max(np.linalg.eigvalsh(c[:2, :2]).max(), 0.0)))
    return {"xy_m": round(xy, 4), "theta_deg": round(math.degrees(math.sqrt(max(c[2, 2], 0.0))), 3)}
