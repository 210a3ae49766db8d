"""Which stuck check suits a localizer: against glass the wheels turn while the body stands.

The navigator's own check (:class:`~seeknav.planning.navigator.ScanMotionCheck`) compares the
scans with an estimate that moved: right for localizers whose estimate follows the wheels
(odometry, the particle filter between its steps). A laser localizer's estimate stands still
while the robot presses against glass, so :class:`WheelSlipCheck` compares the wheel odometry
with the estimate instead.
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Any

from seeknav.geometry import Pose2
from seeknav.sensors.laser import LaserScan

if TYPE_CHECKING:
    from seeknav.localization.base import Localizer

__all__ = ["WheelSlipCheck", "watch_slip"]


class WheelSlipCheck:
    """The navigator's stuck check for a laser localizer: the wheels turn, the body does not.

    Takes the place of :class:`seeknav.planning.navigator.ScanMotionCheck` (same ``update`` /
    ``reset``). When the wheels translated by at least ``min_motion`` metres in ``window``
    seconds while the estimate moved less than ``max_ratio`` of that, the robot is stuck
    against something the laser does not see. The navigator then marks its costmap just ahead
    of the pose it is given (on the side the wheels drove to) and recovers.

    Parameters
    ----------
    localizer
        The localizer (its wheel odometry at each scan).
    window, min_motion, max_ratio
        As described above (seconds, metres, a fraction).
    """

    def __init__(self, localizer: "Localizer", *, window: float = 0.8, min_motion: float = 0.08,
                 max_ratio: float = 0.25) -> None:
        self.localizer = localizer
        self.window = window
        self.min_motion = min_motion
        self.max_ratio = max_ratio
        self._buffer: deque[tuple[float, Pose2, Pose2]] = deque()

    def reset(self) -> None:
        self._buffer.clear()

    def update(self, scan: LaserScan, map_T_base: Pose2) -> tuple[float, Pose2] | None:
        """Add a scan and the estimate at its time; ``(since, map_T_base_then)`` when stuck."""
        wheel = self.localizer.wheel_odometry()
        if wheel is None:
            return None
        now = scan.stamp
        self._buffer.append((now, wheel, map_T_base))
        ref = None
        while self._buffer and self._buffer[0][0] <= now - self.window + 1e-9:
            ref = self._buffer.popleft()
        if ref is None:
            return None
        self._buffer.appendleft(ref)
        t0, ref_wheel, ref_pose = ref
        moved = ref_wheel.between(wheel)
        wheel_m = math.hypot(moved.x, moved.y)
        if wheel_m < self.min_motion or ref_pose.distance_to(map_T_base) >= self.max_ratio * wheel_m:
            return None
        self._buffer.clear()
        # the body stands where it is now; the pose a millimetre behind it along the wheels'
        # motion tells the navigator which side the obstacle is on
        return t0, map_T_base @ Pose2(-math.copysign(1e-3, moved.x), 0.0, 0.0)


def watch_slip(navigator: Any, localizer: "Localizer") -> None:
    """Give ``navigator`` the stuck check that suits ``localizer``: :class:`WheelSlipCheck`
    where the estimate stands still while the wheels slip, the navigator's own scan check where
    it follows the wheels."""
    if not localizer.follows_wheels:
        navigator.motion_check = WheelSlipCheck(localizer)
