"""Planar rigid-body geometry: the one :class:`Pose2` (SE(2)) and the one :func:`wrap_angle`.

Frames follow ROS REP 103/105: x forward, y left, angles counter-clockwise, in radians.
A pose named ``a_T_b`` maps coordinates of frame ``b`` into frame ``a``:
``p_a = a_T_b.transform_points(p_b)``, and ``a_T_c = a_T_b @ b_T_c``.

Points are ``(N, 2)`` arrays of rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Pose2", "wrap_angle", "rotation_matrix"]


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap an angle (or an array of angles) into ``[-pi, pi)``.

    Parameters
    ----------
    angle
        Angle(s) in radians, any shape.

    Returns
    -------
    float or ndarray
        Same shape as the input; a Python float for a scalar input.

    Examples
    --------
    >>> round(wrap_angle(3 * math.pi / 2), 6)
    -1.570796
    >>> wrap_angle(np.array([0.0, 2 * math.pi]))
    array([0., 0.])
    """
    wrapped = np.mod(np.asarray(angle, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    if wrapped.ndim == 0:
        return float(wrapped)
    return wrapped


def rotation_matrix(theta: float) -> NDArray[np.float64]:
    """The 2x2 rotation matrix of angle ``theta`` (radians, counter-clockwise)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, slots=True)
class Pose2:
    """A rigid transform of the plane, SE(2): translation ``(x, y)`` in metres, heading ``theta``.

    ``theta`` is kept wrapped into ``[-pi, pi)``. Poses are immutable and compose with ``@``
    (or :meth:`compose`): ``(a_T_b @ b_T_c)`` is ``a_T_c``.

    Examples
    --------
    >>> world_T_robot = Pose2(1.0, 2.0, math.pi / 2)
    >>> world_T_robot.transform_points(np.array([[1.0, 0.0]])).round(6)
    array([[1., 3.]])
    >>> (world_T_robot @ world_T_robot.inverse()).is_close(Pose2.identity())
    True
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"Pose2.{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "theta", wrap_angle(self.theta))

    # ----------------------------------------------------------------- constructors
    @classmethod
    def identity(cls) -> "Pose2":
        """The identity transform."""
        return cls(0.0, 0.0, 0.0)

    @classmethod
    def from_xy_theta(cls, x: float, y: float, theta: float) -> "Pose2":
        """From a position in metres and a heading in radians."""
        return cls(x, y, theta)

    @classmethod
    def from_xy_deg(cls, x: float, y: float, theta_deg: float) -> "Pose2":
        """From a position in metres and a heading in degrees (for user-facing input)."""
        return cls(x, y, math.radians(theta_deg))

    @classmethod
    def from_array(cls, values: ArrayLike) -> "Pose2":
        """From ``[x, y, theta]``."""
        arr = np.asarray(values, dtype=float).reshape(-1)
        if arr.shape != (3,):
            raise ValueError(f"Pose2.from_array needs 3 values [x, y, theta], got shape {arr.shape}")
        return cls(arr[0], arr[1], arr[2])

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> "Pose2":
        """From a 3x3 homogeneous matrix (the rotation part is re-orthonormalised by its angle)."""
        m = np.asarray(matrix, dtype=float)
        if m.shape != (3, 3):
            raise ValueError(f"Pose2.from_matrix needs a 3x3 matrix, got shape {m.shape}")
        return cls(m[0, 2], m[1, 2], math.atan2(m[1, 0], m[0, 0]))

    @classmethod
    def from_translation(cls, x: float, y: float) -> "Pose2":
        """A pure translation."""
        return cls(x, y, 0.0)

    @classmethod
    def from_rotation(cls, theta: float) -> "Pose2":
        """A pure rotation about the origin."""
        return cls(0.0, 0.0, theta)

    # ----------------------------------------------------------------- group operations
    def compose(self, other: "Pose2") -> "Pose2":
        """``self @ other``: apply ``other`` first, then ``self`` (``a_T_b.compose(b_T_c) == a_T_c``)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )

    def __matmul__(self, other: "Pose2") -> "Pose2":
        if not isinstance(other, Pose2):
            return NotImplemented
        return self.compose(other)

    def inverse(self) -> "Pose2":
        """The inverse transform: ``a_T_b.inverse() == b_T_a``."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(-c * self.x - s * self.y, s * self.x - c * self.y, -self.theta)

    def between(self, other: "Pose2") -> "Pose2":
        """The pose of ``other`` seen from ``self``: ``w_T_a.between(w_T_b) == a_T_b``."""
        return self.inverse().compose(other)

    # ----------------------------------------------------------------- acting on points
    def transform_points(self, points: ArrayLike) -> NDArray[np.float64]:
        """Map ``(N, 2)`` points from the child frame into the parent frame.

        A single point of shape ``(2,)`` is accepted and returned with shape ``(2,)``.
        """
        pts = np.asarray(points, dtype=float)
        single = pts.ndim == 1
        pts2 = pts.reshape(1, 2) if single else pts
        if pts2.ndim != 2 or pts2.shape[1] != 2:
            raise ValueError(f"points must have shape (N, 2), got {pts.shape}")
        c, s = math.cos(self.theta), math.sin(self.theta)
        out = np.empty_like(pts2)
        out[:, 0] = c * pts2[:, 0] - s * pts2[:, 1] + self.x
        out[:, 1] = s * pts2[:, 0] + c * pts2[:, 1] + self.y
        return out[0] if single else out

    def rotate_vectors(self, vectors: ArrayLike) -> NDArray[np.float64]:
        """Rotate ``(N, 2)`` direction vectors (no translation)."""
        vec = np.asarray(vectors, dtype=float)
        return vec @ rotation_matrix(self.theta).T

    # ----------------------------------------------------------------- conversions
    @property
    def translation(self) -> NDArray[np.float64]:
        """``[x, y]`` as an array."""
        return np.array([self.x, self.y])

    def as_array(self) -> NDArray[np.float64]:
        """``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta])

    def as_matrix(self) -> NDArray[np.float64]:
        """The 3x3 homogeneous matrix."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])

    def as_quaternion(self) -> tuple[float, float, float, float]:
        """The heading as a unit quaternion ``(qx, qy, qz, qw)`` about +z (ROS and TUM order)."""
        half = 0.5 * self.theta
        return (0.0, 0.0, math.sin(half), math.cos(half))

    @classmethod
    def from_quaternion(cls, x: float, y: float, qx: float, qy: float, qz: float, qw: float) -> "Pose2":
        """From a position and a quaternion; only the yaw of the rotation is kept."""
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return cls(x, y, yaw)

    def distance_to(self, other: "Pose2") -> float:
        """Euclidean distance between the two positions, in metres."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def is_close(self, other: "Pose2", *, atol: float = 1e-9) -> bool:
        """True when positions and headings agree within ``atol`` (headings compared wrapped)."""
        return (
            abs(self.x - other.x) <= atol
            and abs(self.y - other.y) <= atol
            and abs(wrap_angle(self.theta - other.theta)) <= atol
        )

    def __iter__(self) -> Iterable[float]:
        return iter((self.x, self.y, self.theta))

    def __repr__(self) -> str:
        return f"Pose2(x={self.x:.4f}, y={self.y:.4f}, theta={self.theta:.4f})"
