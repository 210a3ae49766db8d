"""The landmark EKF-SLAM of the walking robot, set up for where its motion comes from.

The landmark mission, the SLAM node that serves its filter and that node's client all build the
same filter: :class:`~seeknav.slam.ekf.EkfSlam` over a :class:`~seeknav.slam.ekf.WalkMotionModel`,
new landmarks only from recognized (labelled) observations. What differs is the motion it is
given: the walk's own odometry reports the steps as planned, so the model adds the walk's
calibrated heading drift; an increment measured by the laser (PLICP laser odometry or SLAM,
:mod:`seeknav.localization`) already holds the real turn, so the model adds none. Both keep the
walk's step errors (conservative for a scan match), so a SLAM node that is told only the drift
(:class:`seeknav.nodes.slam.SlamService`) runs the very filter the mission would run in process.
"""

from __future__ import annotations

from seeknav.geometry import Pose2
from seeknav.slam.ekf import EkfSlam, WalkMotionModel

__all__ = ["walk_motion_model", "landmark_ekf"]


def walk_motion_model(localization: str, drift_per_m: float = 0.0) -> WalkMotionModel:
    """The walk's motion model for increments from ``localization``.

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
    """
    return WalkMotionModel(heading_drift_per_m=drift_per_m if localization == "odometry" else 0.0)


def landmark_ekf(*, localization: str, drift_per_m: float = 0.0, initial_pose: Pose2 = Pose2()) -> EkfSlam:
    """The landmark mission's EKF-SLAM: :func:`walk_motion_model`, labelled new landmarks only."""
    return EkfSlam(walk_motion_model(localization, drift_per_m), initial_pose=initial_pose, new_landmarks="labelled")
