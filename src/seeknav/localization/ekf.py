"""The landmark EKF-SLAM of the walking robot, set up for where its motion comes from.

The landmark mission, the SLAM node that serves its filter and that node's client all build the
same filter: :class:`~seeknav.slam.ekf.EkfSlam`, new landmarks only from recognized (labelled)
observations. What differs is the motion it is given:

- the walk's own odometry reports the steps as planned, so the walk's model
  (:class:`~seeknav.slam.ekf.WalkMotionModel`) adds the walk's calibrated heading drift and each
  step's error;
- PLICP laser odometry holds the real turn (no drift), but its scan-to-scan errors add up as
  the walk's steps do: the walk's model without the drift;
- SLAM localizes every scan against the map it built, so its increments are as good as the
  difference of two scan-to-map matches and do not wander: a motion model whose variances grow
  with the distance and the turn the increments measure (:data:`SLAM_INCREMENT_MODEL`, an
  :class:`~seeknav.slam.ekf.OdometryMotionModel`), not with time. With the walk's model here (a
  degree per step, and every scan's sub-degree jitter counted as a step) the filter held its
  heading an order of magnitude less certain than it was, so every landmark fix moved the heading
  instead of refining the landmark: in a 16-sided hall the pose ended 2-3 degrees and 13 cm off
  while SLAM alone stayed within half a degree and 3 cm.

A SLAM node that is told only the drift (:class:`seeknav.nodes.slam.SlamService`) runs the very
filter the mission would run in process with the walk's odometry.
"""

from __future__ import annotations

import math

from seeknav.geometry import Pose2
from seeknav.slam.ekf import EkfSlam, OdometryMotionModel, WalkMotionModel

__all__ = ["walk_motion_model", "landmark_ekf", "SLAM_INCREMENT_MODEL"]

SLAM_INCREMENT_MODEL = OdometryMotionModel(
    translation_var_per_m=0.01**2, translation_var_per_rad=0.002**2, lateral_var_per_m=0.01**2,
    rotation_var_per_m=math.radians(0.5) ** 2, rotation_var_per_rad=math.radians(1.0) ** 2,
    floor=(1e-8, math.radians(0.02) ** 2),
)
"""The error of an increment of laser SLAM's pose: a centimetre per metre walked, half a degree
per metre and a degree per radian turned (standard deviations per square root; a scan-to-map
match is good to about 2 cm and half a degree, and does not accumulate)."""


def walk_motion_model(localization: str, drift_per_m: float = 0.0) -> WalkMotionModel | OdometryMotionModel:
    """The motion model for the walk's increments from ``localization`` (module docs).

    Parameters
    ----------
    localization
        ``odometry`` (the walk's own odometry) or a laser method (``laser-odometry``, ``slam``).
    drift_per_m
        The walk's calibrated heading drift, rad/m (used with ``odometry`` only).

    Examples
    --------
    >>> walk_motion_model("laser-odometry", 0.05).heading_drift_per_m
    0.0
    >>> walk_motion_model("slam") is SLAM_INCREMENT_MODEL
    True
    """
    if localization == "slam":
        return SLAM_INCREMENT_MODEL
    return WalkMotionModel(heading_drift_per_m=drift_per_m if localization == "odometry" else 0.0)


def landmark_ekf(*, localization: str, drift_per_m: float = 0.0, initial_pose: Pose2 = Pose2()) -> EkfSlam:
    """The landmark mission's EKF-SLAM: :func:`walk_motion_model`, labelled new landmarks only."""
    return EkfSlam(walk_motion_model(localization, drift_per_m), initial_pose=initial_pose, new_landmarks="labelled")
