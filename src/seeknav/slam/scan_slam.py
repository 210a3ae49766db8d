"""The interface of laser grid SLAM: scans and odometry in, poses and a map out.

Both grid SLAM methods (the pose graph of :mod:`seeknav.slam.graph_slam` and the
Rao-Blackwellized particle filter of :mod:`seeknav.slam.rbpf`) implement :class:`ScanSlam`,
so the ``seeknav slam`` command, the benchmarks and the missions use either by name.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from seeknav.geometry import Pose2
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import OccupancyGrid

__all__ = ["ScanSlam"]


@runtime_checkable
class ScanSlam(Protocol):
    """Online laser SLAM.

    Lifecycle: construct with the laser's mounting (``base_T_laser``), options and a
    ``numpy.random.Generator``; call :meth:`update` once per scan in time order; read
    :meth:`trajectory` and :meth:`grid` at any time (they reflect every correction so far).
    """

    def update(self, scan: LaserScan, odom_T_base: Pose2) -> Pose2:
        """Add one scan with the odometry pose at its time; returns ``map_T_base`` now."""
        ...

    def trajectory(self) -> list[Pose2]:
        """``map_T_base`` of every scan given so far, in order, as currently estimated."""
        ...

    def grid(self) -> OccupancyGrid:
        """The occupancy grid of the current estimate."""
        ...
