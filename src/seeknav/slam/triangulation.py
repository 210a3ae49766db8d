"""Linear triangulation (DLT) of a 3D point seen in two or more views.

The wheeled robot's way of locating its target: the object is recognized in two images taken
from poses a baseline apart, each image with its 3x4 projection matrix ``P = K [R | t]``
(:meth:`seeknav.sensors.PinholeCamera.projection_matrix` of the pose), and the point is the
homogeneous least-squares solution of the stacked cross-product constraints ``x_i x (P_i X) = 0``
(Hartley and Zisserman, *Multiple View Geometry in Computer Vision*, 2nd ed., 2004, 12.2, "Linear
triangulation methods", the homogeneous method).

Each projection matrix is scaled to unit Frobenius norm and each row of the design matrix to unit
length before the SVD, so that the solution does not depend on how the views' matrices happen to
be scaled (the equilibration H&Z 4.4 recommends for the DLT).

Degenerate geometry is refused with :class:`~seeknav.slam.errors.DegenerateGeometry` rather than
answered with a point of no meaning: fewer than two views, rays that are nearly parallel (too small
a baseline for the range: the parallax below ``min_parallax``), a solution at infinity, or a point
behind one of the cameras.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput
from seeknav.slam.errors import DegenerateGeometry

__all__ = ["Triangulation", "triangulate_dlt", "camera_centre"]


@dataclass(frozen=True, slots=True, eq=False)
class Triangulation:
    """A triangulated point.

    Attributes
    ----------
    point
        ``(3,)`` the point in the world frame of the projection matrices, metres.
    reprojection_errors
        ``(V,)`` distance in pixels between each view's pixel and the point's projection.
    parallax
        The largest angle between two views' rays, radians.
    singular_values
        ``(4,)`` singular values of the normalized design matrix; the ratio of the last two tells
        how well the point is determined (near 1: not at all).
    """

    point: NDArray[np.float64]
    reprojection_errors: NDArray[np.float64]
    parallax: float
    singular_values: NDArray[np.float64]


def camera_centre(projection: ArrayLike) -> NDArray[np.float64]:
    """The ``(3,)`` centre of a finite camera ``P = [M | p4]``: ``C = -M^-1 p4`` (H&Z 6.2.4)."""
    P = np.asarray(projection, dtype=float)
    return -np.linalg.solve(P[:, :3], P[:, 3])


def triangulate_dlt(
    projections: Sequence[ArrayLike] | NDArray[np.float64],
    pixels: ArrayLike,
    *,
    min_parallax: float = math.radians(1.0),
) -> Triangulation:
    """Triangulate one point from its pixels in ``V >= 2`` views by the linear (DLT) method.

    Parameters
    ----------
    projections
        ``V`` projection matrices, each ``(3, 4)``, mapping homogeneous world points to pixels.
        They must be finite cameras (``det P[:, :3] != 0``).
    pixels
        ``(V, 2)`` pixel ``(u, v)`` of the point in each view.
    min_parallax
        Smallest acceptable angle between two views' rays, radians; below it the depth is not
        determined by the baseline.

    Returns
    -------
    Triangulation

    Raises
    ------
    BadInput
        For arrays of the wrong shape or with non-finite values.
    DegenerateGeometry
        ``too_few_views``, ``parallel_rays``, ``point_at_infinity`` or ``behind_camera``.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    >>> P1 = K @ np.hstack((np.eye(3), np.zeros((3, 1))))
    >>> P2 = K @ np.hstack((np.eye(3), [[-0.5], [0], [0]]))    # centre at x = 0.5
    >>> X = np.array([0.2, -0.1, 3.0, 1.0])
    >>> uv = np.array([(P @ X)[:2] / (P @ X)[2] for P in (P1, P2)])
    >>> triangulate_dlt([P1, P2], uv).point.round(9)
    array([ 0.2, -0.1,  3. ])
    """
    Ps = np.asarray(projections, dtype=float)
    if Ps.ndim != 3 or Ps.shape[1:] != (3, 4):
        raise BadInput(f"projections must be (V, 3, 4), got shape {Ps.shape}", field="projections")
    uv = np.asarray(pixels, dtype=float)
    if uv.shape != (Ps.shape[0], 2):
        raise BadInput(f"pixels must be ({Ps.shape[0]}, 2) for {Ps.shape[0]} views, got {uv.shape}", field="pixels")
    if not (np.all(np.isfinite(Ps)) and np.all(np.isfinite(uv))):
        raise BadInput("projections and pixels must be finite", field="pixels")
    n = Ps.shape[0]
    if n < 2:
        raise DegenerateGeometry("too_few_views", f"need two or more views, got {n}")

    Ps = Ps / np.linalg.norm(Ps, axis=(1, 2), keepdims=True)
    M = Ps[:, :, :3]
    det = np.linalg.det(M)
    if np.any(np.abs(det) < 1e-12):
        raise BadInput("every projection matrix must be a finite camera (det P[:, :3] != 0)", field="projections")
    # rays: the direction sign(det M) M^-1 x points in front of the camera (H&Z 6.2.3)
    xh = np.column_stack((uv, np.ones(n)))
    rays = np.sign(det)[:, None] * np.linalg.solve(M, xh[:, :, None])[:, :, 0]
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    parallax = max(math.acos(float(np.clip(rays[i] @ rays[j], -1.0, 1.0))) for i, j in combinations(range(n), 2))
    if parallax < min_parallax:
        raise DegenerateGeometry(
            "parallel_rays", f"the views' rays meet at {math.degrees(parallax):.3g} deg, less than "
            f"{math.degrees(min_parallax):.3g} deg: the baseline is too short for the range")

    A = np.empty((2 * n, 4))
    A[0::2] = uv[:, 0:1] * Ps[:, 2, :] - Ps[:, 0, :]
    A[1::2] = uv[:, 1:2] * Ps[:, 2, :] - Ps[:, 1, :]
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    _, sv, Vt = np.linalg.svd(A)
    X = Vt[-1]
    if abs(X[3]) < 1e-12 * np.linalg.norm(X[:3]):
        raise DegenerateGeometry("point_at_infinity", "the least-squares point lies at infinity")
    point = X[:3] / X[3]
    proj = Ps @ np.append(point, 1.0)
    # depth sign (H&Z 6.2.3, eq. 6.15, with T = 1): sign(det M) * w
    if np.any(np.sign(det) * proj[:, 2] <= 0):
        raise DegenerateGeometry("behind_camera", "the triangulated point is behind at least one camera")
    reproj = np.linalg.norm(proj[:, :2] / proj[:, 2:3] - uv, axis=1)
    return Triangulation(point=point, reprojection_errors=reproj, parallax=parallax, singular_values=sv)
