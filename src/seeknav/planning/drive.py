"""Localization for driving: odometry poses in the map frame, with the stuck correction.

:class:`OdometryLocalizer` dead-reckons ``map_T_base = map_T_odom @ odom_T_base`` from a known
start pose. While the navigator's laser motion check
(:class:`~seeknav.planning.navigator.ScanMotionCheck`) says the robot is stuck against
something the laser cannot see (glass), wheel odometry runs on although the robot does not
move; :meth:`OdometryLocalizer.stuck` then resets the translation to where the robot got
stuck, keeping the heading (turning in place still worked). This is how ``seeknav nav-trial``
and the find-object mission localize; it uses poses only, never ground truth.
"""

from __future__ import annotations

from seeknav.geometry import Pose2

__all__ = ["OdometryLocalizer"]


class OdometryLocalizer:
    """``map_T_base = map_T_odom @ odom_T_base`` from the known start; reset on a stuck event.

    Parameters
    ----------
    start
        ``map_T_base`` at the moment odometry read identity (the map frame is the frame of
        this pose: the scenario's frame when the start is known, the start itself otherwise).

    Examples
    --------
    >>> loc = OdometryLocalizer(Pose2(1.0, 2.0, 0.0))
    >>> loc.pose(Pose2(0.5, 0.0, 0.0))
    Pose2(x=1.5000, y=2.0000, theta=0.0000)
    >>> loc.stuck(Pose2(1.2, 2.0, 0.0), Pose2(0.5, 0.0, 0.0))   # it never got past x = 1.2
    >>> loc.pose(Pose2(0.5, 0.0, 0.0))
    Pose2(x=1.2000, y=2.0000, theta=0.0000)
    """

    name = "odometry"

    def __init__(self, start: Pose2) -> None:
        self.map_T_odom = start

    def observe(self, scan: object, odom_T_base: Pose2) -> None:
        """Wheel odometry uses no scans (the laser-based localizers do)."""

    def pose(self, odom_T_base: Pose2) -> Pose2:
        """The robot's ``map_T_base`` for the odometry reading ``odom_T_base``."""
        return self.map_T_odom @ odom_T_base

    def stuck(self, then: Pose2, odom_T_base: Pose2) -> None:
        """The robot has been stuck since its estimate was ``then``: keep that translation."""
        now = self.pose(odom_T_base)
        fixed = Pose2(then.x, then.y, now.theta)  # turning still worked; the translation did not happen
        self.map_T_odom = fixed @ odom_T_base.inverse()
