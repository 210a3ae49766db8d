"""The pinhole camera: intrinsics, its mounting on the robot, projection and bearings.

Frames: the robot's ``base_link`` (x forward, y left, z up, REP 103) and the camera's
*optical* frame (z forward along the optical axis, x right, y down, as ROS ``*_optical_frame``
and OpenCV use). Pixel ``(u, v)`` has ``u`` growing to the right and ``v`` downwards, with the
centre of the top-left pixel at ``(0, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2

__all__ = ["CameraMount", "PinholeCamera", "nao_head_camera", "wheeled_robot_camera"]

# Columns: the optical frame's x (right), y (down), z (forward) axes in base_link coordinates.
_BASE_R_OPTICAL_LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _rot_z(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True, slots=True)
class CameraMount:
    """Where the camera sits on the robot: ``base_T_camera``.

    Parameters
    ----------
    x, y, z
        Position of the optical centre in ``base_link``, metres (``z`` is the height above the floor).
    yaw
        Rotation about base z, radians (0: looking forward, positive: looking left).
    pitch
        Rotation about the camera's left axis, radians (positive: looking down, as in ROS).
    """

    x: float = 0.0
    y: float = 0.0
    z: float = 0.5
    yaw: float = 0.0
    pitch: float = 0.0

    @property
    def base_R_optical(self) -> NDArray[np.float64]:
        """3x3 rotation from the optical frame into ``base_link``."""
        return _rot_z(self.yaw) @ _rot_y(self.pitch) @ _BASE_R_OPTICAL_LEVEL

    @property
    def translation(self) -> NDArray[np.float64]:
        """``[x, y, z]`` of the optical centre in ``base_link``."""
        return np.array([self.x, self.y, self.z])

    def planar(self) -> Pose2:
        """The mounting as a planar pose ``base_T_camera`` (heading = yaw)."""
        return Pose2(self.x, self.y, self.yaw)


@dataclass(frozen=True, slots=True)
class PinholeCamera:
    """A pinhole camera with no lens distortion.

    Parameters
    ----------
    width, height
        Image size in pixels.
    fx, fy
        Focal lengths in pixels.
    cx, cy
        Principal point in pixels.
    mount
        ``base_T_camera``, where the camera sits on the robot.
    name
        A human-readable model name.

    Examples
    --------
    >>> cam = nao_head_camera()
    >>> uv, ok = cam.project(np.array([[0.0, 0.0, 2.0]]))
    >>> uv.round(1), bool(ok[0])
    (array([[320., 240.]]), True)
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    mount: CameraMount = field(default_factory=CameraMount)
    name: str = "pinhole"

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError(f"PinholeCamera size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"PinholeCamera focal lengths must be positive, got {self.fx}, {self.fy}")

    # ----------------------------------------------------------------- constructors
    @classmethod
    def from_fov(
        cls,
        width: int,
        height: int,
        *,
        hfov_deg: float,
        vfov_deg: float | None = None,
        mount: CameraMount | None = None,
        name: str = "pinhole",
    ) -> "PinholeCamera":
        """A camera from its image size and field of view (degrees), principal point centred.

        ``vfov_deg=None`` gives square pixels (``fy = fx``).
        """
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        fy = fx if vfov_deg is None else (height / 2.0) / math.tan(math.radians(vfov_deg) / 2.0)
        return cls(
            width=width,
            height=height,
            fx=fx,
            fy=fy,
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
            mount=mount or CameraMount(),
            name=name,
        )

    def with_mount(self, mount: CameraMount) -> "PinholeCamera":
        """The same intrinsics on another mounting."""
        return replace(self, mount=mount)

    # ----------------------------------------------------------------- intrinsics
    @property
    def K(self) -> NDArray[np.float64]:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov(self) -> float:
        """Horizontal field of view, radians."""
        return 2.0 * math.atan((self.width / 2.0) / self.fx)

    @property
    def vfov(self) -> float:
        """Vertical field of view, radians."""
        return 2.0 * math.atan((self.height / 2.0) / self.fy)

    @property
    def is_level(self) -> bool:
        """True when the optical axis is horizontal (no pitch)."""
        return abs(self.mount.pitch) < 1e-12

    # ----------------------------------------------------------------- camera frame
    def project(self, points_camera: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project ``(N, 3)`` points of the optical frame to ``(N, 2)`` pixels ``(u, v)``.

        Returns the pixels and a mask that is True for points in front of the camera
        (``z > 0``); pixels of points behind it are NaN.
        """
        p = np.asarray(points_camera, dtype=float).reshape(-1, 3)
        z = p[:, 2]
        front = z > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(front, self.fx * p[:, 0] / z + self.cx, np.nan)
            v = np.where(front, self.fy * p[:, 1] / z + self.cy, np.nan)
        return np.column_stack((u, v)), front

    def unproject(self, pixels: ArrayLike, depth: ArrayLike) -> NDArray[np.float64]:
        """The ``(N, 3)`` optical-frame points at ``depth`` (metres along z) behind ``(N, 2)`` pixels."""
        uv = np.asarray(pixels, dtype=float).reshape(-1, 2)
        z = np.broadcast_to(np.asarray(depth, dtype=float), (uv.shape[0],))
        x = (uv[:, 0] - self.cx) / self.fx * z
        y = (uv[:, 1] - self.cy) / self.fy * z
        return np.column_stack((x, y, z))

    def rays(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Unit ``(N, 3)`` ray directions of ``(N, 2)`` pixels in ``base_link``."""
        d = self.unproject(pixels, 1.0)
        d = d @ self.mount.base_R_optical.T
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def bearing(self, u: ArrayLike, v: ArrayLike | None = None) -> NDArray[np.float64] | float:
        """Bearing in ``base_link`` (radians, counter-clockwise from x) of pixel column ``u``.

        ``v`` defaults to the principal row; for a level camera the bearing does not depend on it.
        """
        uu = np.asarray(u, dtype=float)
        vv = np.full_like(uu, self.cy) if v is None else np.broadcast_to(np.asarray(v, float), uu.shape)
        d = self.rays(np.column_stack((uu.reshape(-1), vv.reshape(-1))))
        b = np.arctan2(d[:, 1], d[:, 0]).reshape(uu.shape)
        return float(b) if b.ndim == 0 else b

    def column_of_bearing(self, bearing: ArrayLike) -> NDArray[np.float64] | float:
        """Pixel column ``u`` that looks along ``bearing`` (base frame, radians); level cameras only."""
        if not self.is_level:
            raise ValueError("column_of_bearing needs a level camera (mount.pitch == 0)")
        b = np.asarray(bearing, dtype=float) - self.mount.yaw
        u = self.cx - self.fx * np.tan(b)
        u = np.where(np.abs(np.cos(b)) > 1e-9, u, np.nan)
        return float(u) if u.ndim == 0 else u

    def in_image(self, pixels: ArrayLike) -> NDArray[np.bool_]:
        """True for ``(N, 2)`` pixels that fall on the image."""
        uv = np.asarray(pixels, dtype=float).reshape(-1, 2)
        return (
            (uv[:, 0] >= -0.5)
            & (uv[:, 0] < self.width - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] < self.height - 0.5)
        )

    # ----------------------------------------------------------------- world frame
    def world_T_optical(self, world_T_base: Pose2) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rotation ``(3, 3)`` and position ``(3,)`` of the optical frame in the world."""
        world_R_base = _rot_z(world_T_base.theta)
        R = world_R_base @ self.mount.base_R_optical
        t = world_R_base @ self.mount.translation + np.array([world_T_base.x, world_T_base.y, 0.0])
        return R, t

    def projection_matrix(self, world_T_base: Pose2) -> NDArray[np.float64]:
        """The 3x4 matrix ``P = K [R | t]`` mapping homogeneous world points to pixels."""
        R, t = self.world_T_optical(world_T_base)
        R_cw = R.T
        return self.K @ np.hstack((R_cw, (-R_cw @ t).reshape(3, 1)))

    def world_to_camera(self, points_world: ArrayLike, world_T_base: Pose2) -> NDArray[np.float64]:
        """``(N, 3)`` world points expressed in the optical frame."""
        R, t = self.world_T_optical(world_T_base)
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        return (p - t) @ R

    def project_world(
        self, points_world: ArrayLike, world_T_base: Pose2
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project ``(N, 3)`` world points for a robot at ``world_T_base``; see :meth:`project`."""
        return self.project(self.world_to_camera(points_world, world_T_base))


def nao_head_camera(*, mount: CameraMount | None = None) -> PinholeCamera:
    """The NAO head camera: 640x480, about 60.9 x 47.6 degrees field of view, level at 0.48 m."""
    return PinholeCamera.from_fov(
        640,
        480,
        hfov_deg=60.9,
        vfov_deg=47.6,
        mount=mount or CameraMount(x=0.05, y=0.0, z=0.48),
        name="NAO head camera",
    )


def wheeled_robot_camera(*, mount: CameraMount | None = None) -> PinholeCamera:
    """The wheeled robot's grayscale camera: 1024x768, 60 degrees horizontal, level at 0.35 m."""
    return PinholeCamera.from_fov(
        1024,
        768,
        hfov_deg=60.0,
        mount=mount or CameraMount(x=0.10, y=0.0, z=0.35),
        name="wheeled robot camera",
    )
