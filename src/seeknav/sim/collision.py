"""Distances from points to wall segments, for the robot body's collisions."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["distance_to_segments", "point_segment_distances"]


def point_segment_distances(point: ArrayLike, segments: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(M,)`` distances from a ``(2,)`` point to each of ``(M, 4)`` segments, metres."""
    p = np.asarray(point, dtype=float).reshape(2)
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    a = segs[:, :2]
    e = segs[:, 2:] - a
    length2 = np.einsum("ij,ij->i", e, e)
    t = np.einsum("ij,ij->i", p - a, e) / np.where(length2 > 0, length2, 1.0)
    closest = a + np.clip(t, 0.0, 1.0)[:, None] * e
    return np.linalg.norm(closest - p, axis=1)


def distance_to_segments(point: ArrayLike, segments: NDArray[np.float64]) -> float:
    """Distance from a ``(2,)`` point to the nearest of ``(M, 4)`` segments (``inf`` when none)."""
    if np.asarray(segments).size == 0:
        return float("inf")
    return float(point_segment_distances(point, segments).min())
