"""Sensor seam types: laser scans and their specs, and the pinhole camera."""

from seeknav.sensors.camera import CameraMount, PinholeCamera, nao_head_camera, wheeled_robot_camera
from seeknav.sensors.laser import (
    HOKUYO_URG04LX,
    SICK_LMS200_1DEG,
    SICK_LMS200_1DEG_181,
    SICK_LMS200_HALF_DEG,
    SICK_LMS200_HALF_DEG_361,
    LaserScan,
    LaserSpec,
    sick_lms_for_beams,
)

__all__ = [
    "LaserScan",
    "LaserSpec",
    "HOKUYO_URG04LX",
    "SICK_LMS200_1DEG",
    "SICK_LMS200_1DEG_181",
    "SICK_LMS200_HALF_DEG",
    "SICK_LMS200_HALF_DEG_361",
    "sick_lms_for_beams",
    "PinholeCamera",
    "CameraMount",
    "nao_head_camera",
    "wheeled_robot_camera",
]
