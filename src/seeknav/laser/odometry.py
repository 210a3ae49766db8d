"""Scan-to-scan laser odometry: each scan matched to the previous one, wheel odometry as the guess.

:class:`LaserOdometry` has a fixed lifecycle: create it, then call :meth:`LaserOdometry.update`
with every scan (in time order) and the wheel odometry at that scan; each call returns the
new ``odom_T_base`` estimate. The first scan is the origin (or ``start``).

For scans ``k-1`` and ``k`` the initial guess of the match is the wheel odometry increment
moved into the laser frame, ``laser_T_base @ (odom_{k-1}^-1 odom_k) @ base_T_laser``; the
match (:func:`~seeknav.laser.plicp.match_scans`) gives ``ref_T_cur`` and the base moves by
``base_T_laser @ ref_T_cur @ laser_T_base``. A match that fails falls back on the wheel
increment (or no motion when there is no wheel odometry), and the step says so.

References
----------
.. [1] A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from seeknav.geometry import Pose2
from seeknav.laser.plicp import DEFAULT_OPTIONS, PLICPOptions, ScanMatchResult, match_scans, plicp
from seeknav.sensors.laser import LaserScan

__all__ = ["LaserOdometry", "OdometryStep"]


@dataclass(frozen=True, slots=True, eq=False)
class OdometryStep:
    """The outcome of one :meth:`LaserOdometry.update`.

    Attributes
    ----------
    odom_T_base
        The laser odometry pose of ``base_link`` after this scan.
    increment
        ``base_{k-1}_T_base_k`` that was applied.
    match
        The scan match (``None`` for the first scan).
    source
        ``"first"``, ``"laser"`` (the match was used), ``"wheel"`` (it failed: the wheel
        increment was used) or ``"none"`` (it failed and there was no wheel odometry).
    """

    odom_T_base: Pose2
    increment: Pose2
    match: ScanMatchResult | None
    source: str


class LaserOdometry:
    """Scan-to-scan laser odometry.

    Parameters
    ----------
    base_T_laser
        Where the laser sits on the robot.
    start
        ``odom_T_base`` at the first scan.
    options
        :class:`~seeknav.laser.plicp.PLICPOptions` of every match.
    coarse_search
        Use :func:`~seeknav.laser.plicp.match_scans` (PLICP plus a coarse correlative seed
        when PLICP alone fits poorly); False: plain :func:`~seeknav.laser.plicp.plicp`.
    """

    def __init__(
        self,
        *,
        base_T_laser: Pose2 = Pose2.identity(),
        start: Pose2 = Pose2.identity(),
        options: PLICPOptions = DEFAULT_OPTIONS,
        coarse_search: bool = True,
    ) -> None:
        self.base_T_laser = base_T_laser
        self.options = options
        self.coarse_search = coarse_search
        self._pose = start
        self._prev_scan: LaserScan | None = None
        self._prev_wheel: Pose2 | None = None
        self.failures = 0

    @property
    def pose(self) -> Pose2:
        """The current ``odom_T_base`` estimate."""
        return self._pose

    def update(self, scan: LaserScan, wheel_odom_T_base: Pose2 | None = None) -> OdometryStep:
        """Match ``scan`` to the previous one and advance the pose.

        Parameters
        ----------
        scan
            The new scan (``laser`` frame).
        wheel_odom_T_base
            The wheel odometry at ``scan`` (any fixed ``odom`` frame), or ``None``.
        """
        prev_scan, prev_wheel = self._prev_scan, self._prev_wheel
        self._prev_scan, self._prev_wheel = scan, wheel_odom_T_base
        if prev_scan is None:
            return OdometryStep(self._pose, Pose2.identity(), None, "first")
        wheel_inc = None
        if prev_wheel is not None and wheel_odom_T_base is not None:
            wheel_inc = prev_wheel.between(wheel_odom_T_base)
        laser_T_base = self.base_T_laser.inverse()
        guess = Pose2.identity() if wheel_inc is None else laser_T_base @ wheel_inc @ self.base_T_laser
        matcher = match_scans if self.coarse_search else plicp
        result = matcher(prev_scan, scan, initial_guess=guess, options=self.options)
        if result.converged:
            increment, source = self.base_T_laser @ result.ref_T_cur @ laser_T_base, "laser"
        else:
            self.failures += 1
            increment, source = (wheel_inc, "wheel") if wheel_inc is not None else (Pose2.identity(), "none")
        self._pose = self._pose @ increment
        return OdometryStep(self._pose, increment, result, source)


def relative_errors(estimate: list[Pose2], reference: list[Pose2]) -> tuple[list[float], list[float]]:
    """Consecutive relative pose errors: translation (m) and |rotation| (rad) per step.

    For every ``k``, the error of the increment ``est_{k-1}^-1 est_k`` against
    ``ref_{k-1}^-1 ref_k`` (the RPE of Kuemmerle et al. 2009 at a delta of one step).
    """
    if len(estimate) != len(reference):
        raise ValueError(f"{len(estimate)} estimated poses for {len(reference)} reference poses")
    trans: list[float] = []
    rot: list[float] = []
    for k in range(1, len(estimate)):
        e = reference[k - 1].between(reference[k]).between(estimate[k - 1].between(estimate[k]))
        trans.append(math.hypot(e.x, e.y))
        rot.append(abs(e.theta))
    return trans, rot


__all__ += ["relative_errors"]
