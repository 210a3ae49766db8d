"""Laser ray casting against wall segments.

:func:`cast_rays` returns, for a fan of rays from one origin, the distance to the nearest
segment along each ray. It works segment by segment rather than ray by ray: each segment
covers an interval of bearings seen from the origin, and only the rays inside that interval
are intersected with it. With ``N`` rays and ``M`` segments the cost is ``O(M + N * d)``
where ``d`` is the depth complexity (how many segments a ray crosses), instead of
``O(N * M)`` for the brute-force test. The kernel is compiled with numba.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["cast_rays", "cast_rays_reference"]

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def _cast_kernel(
    ox: float,
    oy: float,
    heading: float,
    angle_min: float,
    angle_increment: float,
    n_rays: int,
    segments: NDArray[np.float64],
    out_range: NDArray[np.float64],
    out_index: NDArray[np.int64],
) -> None:
    for k in range(n_rays):
        out_range[k] = np.inf
        out_index[k] = -1
    first = heading + angle_min
    cos_a = np.empty(n_rays)
    sin_a = np.empty(n_rays)
    for k in range(n_rays):
        cos_a[k] = math.cos(first + k * angle_increment)
        sin_a[k] = math.sin(first + k * angle_increment)
    for m in range(segments.shape[0]):
        x0 = segments[m, 0] - ox
        y0 = segments[m, 1] - oy
        x1 = segments[m, 2] - ox
        y1 = segments[m, 3] - oy
        ex = x1 - x0
        ey = y1 - y0
        cross0 = x0 * ey - y0 * ex  # twice the signed area of (origin, p0, p1)
        if abs(cross0) < 1e-15:
            continue  # the segment is edge-on (its line passes through the origin)
        a0 = math.atan2(y0, x0)
        a1 = math.atan2(y1, x1)
        span = a1 - a0
        span = (span + math.pi) % _TWO_PI - math.pi
        lo = a0
        if span < 0.0:
            lo = a1
            span = -span
        rel = (lo - first) % _TWO_PI
        # The bearings [lo, lo + span] hit beams k with k * inc in [rel + j * 2 pi, rel + span + j * 2 pi]
        # for any whole turn j: j = -1 catches an interval that wraps past the fan's start, j >= 1
        # a fan wider than a full turn.
        last = (n_rays - 1) * angle_increment
        j = -1
        while rel + j * _TWO_PI <= last + 1e-12:
            base = rel + j * _TWO_PI
            j += 1
            k_start = max(0, int(math.ceil(base / angle_increment - 1e-9)))
            k_end = min(n_rays - 1, int(math.floor((base + span) / angle_increment + 1e-9)))
            for k in range(k_start, k_end + 1):
                dx = cos_a[k]
                dy = sin_a[k]
                denom = dx * ey - dy * ex
                if abs(denom) < 1e-15:
                    continue
                t = cross0 / denom
                if t > 0.0 and t < out_range[k]:
                    # check the hit lies on the segment (guards the interval rounding at the ends)
                    s = (dy * x0 - dx * y0) / denom
                    if -1e-9 <= s <= 1.0 + 1e-9:
                        out_range[k] = t
                        out_index[k] = m


def cast_rays(
    origin: tuple[float, float] | NDArray[np.float64],
    heading: float,
    *,
    angle_min: float,
    angle_increment: float,
    n_rays: int,
    segments: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Distance to the nearest segment along each ray of a fan.

    Parameters
    ----------
    origin
        ``(2,)`` origin of the rays in the world frame, metres.
    heading
        Direction of the fan's zero angle in the world frame, radians (the sensor's heading).
    angle_min, angle_increment, n_rays
        Ray ``k`` points along ``heading + angle_min + k * angle_increment``.
    segments
        ``(M, 4)`` segments ``x0, y0, x1, y1`` in the world frame, metres.

    Returns
    -------
    ranges : ndarray, shape (n_rays,)
        Distance from the origin to the first hit, metres; ``inf`` where nothing is hit.
    index : ndarray, shape (n_rays,)
        Index of the segment hit by each ray, -1 where none.

    Examples
    --------
    >>> seg = np.array([[2.0, -5.0, 2.0, 5.0]])
    >>> r, i = cast_rays((0.0, 0.0), 0.0, angle_min=0.0, angle_increment=0.1, n_rays=1, segments=seg)
    >>> float(r[0]), int(i[0])
    (2.0, 0)
    """
    if not angle_increment > 0:
        raise ValueError(f"angle_increment must be > 0, got {angle_increment}")
    segs = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
    out_range = np.empty(n_rays, dtype=np.float64)
    out_index = np.empty(n_rays, dtype=np.int64)
    _cast_kernel(
        float(origin[0]),
        float(origin[1]),
        float(heading),
        float(angle_min),
        float(angle_increment),
        int(n_rays),
        segs,
        out_range,
        out_index,
    )
    return out_range, out_index


def cast_rays_reference(
    origin: tuple[float, float] | NDArray[np.float64],
    heading: float,
    *,
    angle_min: float,
    angle_increment: float,
    n_rays: int,
    segments: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The straightforward per-ray loop that :func:`cast_rays` replaces (tests and benchmarks)."""
    segs = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    ranges = np.full(n_rays, np.inf)
    index = np.full(n_rays, -1, dtype=np.int64)
    ox, oy = float(origin[0]), float(origin[1])
    for k in range(n_rays):
        a = heading + angle_min + k * angle_increment
        dx, dy = math.cos(a), math.sin(a)
        for m in range(segs.shape[0]):
            x0, y0 = segs[m, 0] - ox, segs[m, 1] - oy
            ex, ey = segs[m, 2] - segs[m, 0], segs[m, 3] - segs[m, 1]
            denom = dx * ey - dy * ex
            if abs(denom) < 1e-15:
                continue
            t = (x0 * ey - y0 * ex) / denom
            s = (dy * x0 - dx * y0) / denom
            if t > 0.0 and -1e-9 <= s <= 1.0 + 1e-9 and t < ranges[k]:
                ranges[k] = t
                index[k] = m
    return ranges, index
