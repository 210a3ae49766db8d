"""One localization stack: where the robot is (``map_T_base`` with its covariance) and the map.

Every method is a :class:`~seeknav.localization.base.Localizer` with one small lifecycle:
construct it with the start pose (``map_T_base`` when the odometry read identity) and the
laser's mounting, then call ``update(scan, odom_T_base)`` at every tick (``scan`` is ``None``
when no new scan came); read ``map_T_base``, ``covariance`` and ``map()`` at any time. The
missions, ``seeknav nav-trial`` and the benchmarks choose a method by name
(:func:`make_localizer`):

- ``odometry``: wheel or walk odometry from the known start
  (:class:`~seeknav.localization.odometry.OdometryLocalizer`);
- ``laser-odometry``: PLICP scan-to-scan matching (Censi 2008) with the odometry increment as
  each match's guess (:class:`~seeknav.localization.laser_odometry.LaserOdometryLocalizer`);
- ``slam``: grid SLAM from the start, localizing against the map it builds: pose-graph SLAM
  (``graph``, :class:`~seeknav.slam.graph_slam.GraphSlam`) or the Rao-Blackwellized particle
  filter (``gmapping``, :class:`~seeknav.slam.rbpf.RbpfSlam`)
  (:class:`~seeknav.localization.slam.SlamLocalizer`).

:func:`watch_slip` gives a navigator the stuck check that suits a localizer (wheels that turn
while a laser estimate stands still, :class:`~seeknav.localization.slip.WheelSlipCheck`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from seeknav.geometry import Pose2

if TYPE_CHECKING:  # the classes load on first use (PEP 562), so that the CLI starts fast
    from seeknav.localization.base import Localizer

__all__ = ["Localizer", "OdometryLocalizer", "LaserOdometryLocalizer", "SlamLocalizer", "ParticleSlamLocalizer",
           "WheelSlipCheck", "watch_slip", "make_localizer", "make_scan_slam", "LOCALIZATIONS", "SLAM_METHODS"]

LOCALIZATIONS = ("odometry", "laser-odometry", "slam")
"""The names :func:`make_localizer` knows (the ``--localization`` choices)."""
SLAM_METHODS = ("graph", "gmapping")
"""The names of the grid SLAM methods (``seeknav slam --method``, ``--slam-method``)."""

_WHERE = {"Localizer": "base", "OdometryLocalizer": "odometry", "LaserOdometryLocalizer": "laser_odometry",
          "SlamLocalizer": "slam", "ParticleSlamLocalizer": "slam", "make_scan_slam": "slam",
          "WheelSlipCheck": "slip", "watch_slip": "slip"}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(import_module(f"seeknav.localization.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'seeknav.localization' has no attribute {name!r}")


def make_localizer(kind: str, start: Pose2, *, base_T_laser: Pose2 = Pose2(), slam_method: str = "graph",
                   seed: int = 0, loop_closure: bool = True) -> "Localizer":
    """The localizer named ``kind`` (one of :data:`LOCALIZATIONS`).

    Parameters
    ----------
    kind
        ``odometry``, ``laser-odometry`` or ``slam``.
    start
        ``map_T_base`` when the odometry reads identity (``map_T_odom``): the known start pose,
        or the start pose composed with the inverse of the odometry read there.
    base_T_laser
        Where the laser sits on the robot.
    slam_method
        With ``slam``: one of :data:`SLAM_METHODS`.
    seed
        Seeds the particle filter's generator.
    loop_closure
        With ``slam (graph)``: close loops.

    Raises
    ------
    ValueError
        An unknown ``kind`` or ``slam_method``.

    Examples
    --------
    >>> loc = make_localizer("odometry", Pose2(1.0, 0.0, 0.0))
    >>> loc.update(None, Pose2(0.5, 0.0, 0.0))
    Pose2(x=1.5000, y=0.0000, theta=0.0000)
    """
    if kind == "odometry":
        from seeknav.localization.odometry import OdometryLocalizer

        return OdometryLocalizer(start)
    if kind == "laser-odometry":
        from seeknav.localization.laser_odometry import LaserOdometryLocalizer

        return LaserOdometryLocalizer(start, base_T_laser=base_T_laser)
    if kind == "slam":
        from seeknav.localization.slam import ParticleSlamLocalizer, SlamLocalizer

        if slam_method == "gmapping":
            return ParticleSlamLocalizer(start, base_T_laser=base_T_laser, seed=seed)
        if slam_method != "graph":
            raise ValueError(f"unknown SLAM method {slam_method!r} (known: {', '.join(SLAM_METHODS)})")
        return SlamLocalizer(start, base_T_laser=base_T_laser, method=slam_method, seed=seed,
                             loop_closure=loop_closure)
    raise ValueError(f"unknown localization {kind!r} (known: {', '.join(LOCALIZATIONS)})")
