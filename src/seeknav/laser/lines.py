"""Line features of a 2D scan: iterative segmentation, split-and-merge, polar least-squares fits.

The pipeline of the humanoid paper's map building, step by step:

1. :func:`segment_by_distance` breaks the scan (points in scan order) wherever two
   consecutive points are more than ``delta`` (0.20 m) apart; segments of fewer than
   ``min_points`` (5) points are dropped as noise.
2. :func:`split_and_merge` splits a segment at its point farthest from the line through its
   end points while that point is more than ``split_threshold`` away (iterative end-point
   fit), so a corner gives two lines, then merges neighbours whose joint fit is still within
   the threshold.
3. :func:`fit_line` fits each piece in polar (Hessian normal) form ``x cos(alpha) +
   y sin(alpha) = r`` by total least squares (the perpendicular distances are minimized),
   with the covariance of ``(r, alpha)`` and the end points projected onto the line.

:func:`extract_lines` runs all three on a :class:`~seeknav.sensors.laser.LaserScan`.

References
----------
.. [1] K. O. Arras, R. Y. Siegwart, "Feature extraction and scene interpretation for
   map-based navigation and map building", SPIE Mobile Robotics XII, 1997 (polar line fit
   and its covariance).
.. [2] T. Pavlidis, S. L. Horowitz, "Segmentation of plane curves", IEEE Trans. Computers
   23(8), 1974 (split-and-merge).
.. [3] V. Nguyen, A. Martinelli, N. Tomatis, R. Siegwart, "A comparison of line extraction
   algorithms using 2D laser rangefinder for indoor mobile robotics", IROS 2005.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2, wrap_angle
from seeknav.sensors.laser import LaserScan

__all__ = [
    "LineSegment",
    "fit_line",
    "segment_by_distance",
    "split_and_merge",
    "extract_lines",
]


@dataclass(frozen=True, slots=True, eq=False)
class LineSegment:
    """A line in polar form with its uncertainty and the extent that was seen of it.

    The line is ``{p : p . (cos alpha, sin alpha) = r}`` with ``r >= 0``, in the frame the
    points were given in (``laser`` for a scan, ``map`` after :meth:`transformed`).

    Attributes
    ----------
    r
        Distance of the line from the frame's origin, metres (``>= 0``).
    alpha
        Direction of the line's normal, radians in ``[-pi, pi)``.
    covariance
        ``(2, 2)`` covariance of ``(r, alpha)`` (m^2, m rad, rad^2).
    start, end
        ``(2,)`` end points on the line (the first and last points projected), metres.
    n_points
        Points the fit used.
    rms
        Root mean square perpendicular distance of those points, metres.
    """

    r: float
    alpha: float
    covariance: NDArray[np.float64]
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    n_points: int
    rms: float

    @property
    def normal(self) -> NDArray[np.float64]:
        """The unit normal ``(cos alpha, sin alpha)``."""
        return np.array([math.cos(self.alpha), math.sin(self.alpha)])

    @property
    def direction(self) -> NDArray[np.float64]:
        """The unit direction ``(-sin alpha, cos alpha)`` along the line."""
        return np.array([-math.sin(self.alpha), math.cos(self.alpha)])

    @property
    def length(self) -> float:
        """Distance between the end points, metres."""
        return float(np.hypot(*(self.end - self.start)))

    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed perpendicular distances of ``(N, 2)`` points to the (infinite) line, metres."""
        return np.asarray(points, dtype=float) @ self.normal - self.r

    def transformed(self, parent_T_child: Pose2, *, pose_covariance: ArrayLike | None = None) -> "LineSegment":
        """The line in the parent frame, e.g. ``map_T_laser`` moves a scan's line into ``map``.

        ``alpha' = alpha + theta``, ``r' = r + t . n(alpha')``; the covariance is propagated
        to first order, adding the ``(3, 3)`` ``pose_covariance`` of ``(x, y, theta)`` when given.
        """
        t = parent_T_child
        a = self.alpha + t.theta
        ca, sa = math.cos(a), math.sin(a)
        r = self.r + t.x * ca + t.y * sa
        dr_da = -t.x * sa + t.y * ca
        J = np.array([[1.0, dr_da], [0.0, 1.0]])
        cov = J @ self.covariance @ J.T
        if pose_covariance is not None:
            Jp = np.array([[ca, sa, dr_da], [0.0, 0.0, 1.0]])
            cov = cov + Jp @ np.asarray(pose_covariance, dtype=float) @ Jp.T
        start = t.transform_points(self.start)
        end = t.transform_points(self.end)
        if r < 0:
            r, a = -r, a + math.pi
            F = np.diag([-1.0, 1.0])
            cov = F @ cov @ F
        return LineSegment(r=float(r), alpha=float(wrap_angle(a)), covariance=cov, start=start, end=end,
                           n_points=self.n_points, rms=self.rms)

    def as_dict(self) -> dict[str, object]:
        """Plain values (for JSON)."""
        return {
            "r": self.r, "alpha": self.alpha, "covariance": self.covariance.tolist(),
            "start": self.start.tolist(), "end": self.end.tolist(), "n_points": self.n_points, "rms": self.rms,
        }


def _check_points(points: ArrayLike, what: str = "points") -> NDArray[np.float64]:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{what} must have shape (N, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{what} must be finite")
    return pts


def fit_line(points: ArrayLike, *, sigma: float | None = None, sigma_floor: float = 0.001) -> LineSegment:
    """Least-squares line through ``(N, 2)`` points in polar form ``(r, alpha)``.

    Minimizes the sum of squared perpendicular distances (total least squares):
    ``alpha = atan2(-2 S_xy, S_yy - S_xx) / 2`` from the centred second moments, and
    ``r = xbar cos(alpha) + ybar sin(alpha)`` (flipped so that ``r >= 0``) [Arras 1997].
    With isotropic point noise ``sigma`` the covariance is, with ``t`` the line direction and
    ``S_tt = sum(((p_i - pbar) . t)^2)``::

        var(alpha) = sigma^2 / S_tt
        cov(r, alpha) = (pbar . t) var(alpha)
        var(r) = sigma^2 / N + (pbar . t)^2 var(alpha)

    Parameters
    ----------
    points
        ``(N, 2)`` points, ``N >= 2``, in scan order (the first and last give the end points).
    sigma
        Point noise standard deviation, metres; ``None`` estimates it from the residuals
        (``sum(d^2) / (N - 2)``, at least ``sigma_floor``).
    sigma_floor
        Lower bound of the estimated noise, metres.

    Returns
    -------
    LineSegment

    Examples
    --------
    >>> line = fit_line([[1.0, -1.0], [1.0, 0.0], [1.0, 1.0]])
    >>> round(line.r, 6), round(line.alpha, 6), line.start.round(6).tolist()
    (1.0, 0.0, [1.0, -1.0])
    """
    pts = _check_points(points)
    n = pts.shape[0]
    if n < 2:
        raise ValueError(f"a line needs at least 2 points, got {n}")
    centroid = pts.mean(axis=0)
    q = pts - centroid
    sxx = float(q[:, 0] @ q[:, 0])
    syy = float(q[:, 1] @ q[:, 1])
    sxy = float(q[:, 0] @ q[:, 1])
    alpha = 0.5 * math.atan2(-2.0 * sxy, syy - sxx)
    normal = np.array([math.cos(alpha), math.sin(alpha)])
    r = float(centroid @ normal)
    if r < 0:
        r, alpha = -r, alpha + math.pi
        normal = -normal
    alpha = float(wrap_angle(alpha))
    direction = np.array([-normal[1], normal[0]])
    d = pts @ normal - r
    rms = float(math.sqrt(float(d @ d) / n))
    if sigma is None:
        s2 = float(d @ d) / (n - 2) if n > 2 else 0.0
        s2 = max(s2, sigma_floor**2)
    else:
        s2 = float(sigma) ** 2
    along = q @ direction
    stt = float(along @ along)
    var_a = s2 / stt if stt > 0 else math.inf
    ct = float(centroid @ direction)
    cov = np.array([[s2 / n + ct * ct * var_a, ct * var_a], [ct * var_a, var_a]])
    start = pts[0] - (pts[0] @ normal - r) * normal
    end = pts[-1] - (pts[-1] @ normal - r) * normal
    return LineSegment(r=r, alpha=alpha, covariance=cov, start=start, end=end, n_points=n, rms=rms)


def segment_by_distance(points: ArrayLike, *, delta: float = 0.20, min_points: int = 5) -> list[NDArray[np.intp]]:
    """Break scan-ordered ``(N, 2)`` points where consecutive points are more than ``delta`` apart.

    Parameters
    ----------
    points
        Points in scan (beam) order, metres.
    delta
        Break distance, metres (0.20 m in the humanoid paper).
    min_points
        Segments with fewer points are dropped as noise.

    Returns
    -------
    list of ndarray
        The index arrays (into ``points``) of the kept segments, in scan order.

    Examples
    --------
    >>> pts = [[0, 0], [0.1, 0], [0.2, 0], [0.3, 0], [0.4, 0], [2, 0], [2.1, 0]]
    >>> [s.tolist() for s in segment_by_distance(pts, delta=0.2, min_points=5)]
    [[0, 1, 2, 3, 4]]
    """
    pts = _check_points(points)
    if not delta > 0:
        raise ValueError(f"delta must be > 0, got {delta}")
    if min_points < 2:
        raise ValueError(f"min_points must be >= 2, got {min_points}")
    if pts.shape[0] == 0:
        return []
    gaps = np.hypot(*np.diff(pts, axis=0).T) > delta
    breaks = np.flatnonzero(gaps) + 1
    bounds = np.concatenate(([0], breaks, [pts.shape[0]]))
    return [np.arange(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b - a >= min_points]


def _farthest_from_chord(pts: NDArray[np.float64]) -> tuple[int, float]:
    a, b = pts[0], pts[-1]
    ab = b - a
    length = math.hypot(ab[0], ab[1])
    if length < 1e-12:
        d = np.hypot(*(pts - a).T)
    else:
        d = np.abs(ab[0] * (pts[:, 1] - a[1]) - ab[1] * (pts[:, 0] - a[0])) / length
    k = int(np.argmax(d))
    return k, float(d[k])


def split_and_merge(
    points: ArrayLike,
    indices: NDArray[np.intp] | None = None,
    *,
    split_threshold: float = 0.05,
    min_points: int = 5,
    merge: bool = True,
) -> list[NDArray[np.intp]]:
    """Split a segment into straight pieces (iterative end-point fit), then merge collinear ones.

    Parameters
    ----------
    points
        ``(N, 2)`` points in scan order, metres.
    indices
        The segment to split (indices into ``points``); all points by default.
    split_threshold
        A piece is split at its point farthest from the chord of its end points while that
        distance exceeds this, metres; neighbours are merged when the line fitted to both
        keeps every point within it.
    min_points
        Pieces are not split into parts smaller than this.
    merge
        Run the merge step.

    Returns
    -------
    list of ndarray
        Index arrays of the pieces, in scan order.
    """
    pts_all = _check_points(points)
    idx = np.arange(pts_all.shape[0]) if indices is None else np.asarray(indices, dtype=np.intp)
    if idx.size < 2:
        return [idx] if idx.size else []
    pieces: list[NDArray[np.intp]] = []
    stack = [idx]
    while stack:
        piece = stack.pop()
        k, dist = _farthest_from_chord(pts_all[piece])
        # the split point belongs to both sides' ends; the later piece starts after it
        if dist > split_threshold and k + 1 >= min_points and piece.size - k - 1 >= min_points:
            stack.append(piece[k:])
            stack.append(piece[: k + 1])
        else:
            pieces.append(piece)
    # the stack gives left-first order; make the pieces disjoint (the corner point goes left)
    out: list[NDArray[np.intp]] = []
    for piece in pieces:
        if out and piece[0] == out[-1][-1]:
            piece = piece[1:]
        if piece.size:
            out.append(piece)
    if not merge or len(out) < 2:
        return out
    merged = [out[0]]
    for piece in out[1:]:
        joint = np.concatenate((merged[-1], piece))
        line = fit_line(pts_all[joint])
        if np.max(np.abs(line.distance(pts_all[joint]))) <= split_threshold:
            merged[-1] = joint
        else:
            merged.append(piece)
    return merged


def extract_lines(
    scan: LaserScan,
    *,
    delta: float = 0.20,
    min_points: int = 5,
    split_threshold: float = 0.05,
    min_length: float = 0.0,
    sigma: float | None = None,
) -> list[LineSegment]:
    """The line features of a scan, in the ``laser`` frame (segment, split-and-merge, fit).

    Parameters
    ----------
    scan
        The scan; invalid readings (NaN, inf, 0, out of range) are left out before segmenting.
    delta, min_points
        See :func:`segment_by_distance`.
    split_threshold
        See :func:`split_and_merge`.
    min_length
        Lines shorter than this (metres) are dropped.
    sigma
        Point noise for the covariance (see :func:`fit_line`).

    Returns
    -------
    list of LineSegment
        In scan order.
    """
    pts = scan.points()
    lines: list[LineSegment] = []
    for seg in segment_by_distance(pts, delta=delta, min_points=min_points):
        for piece in split_and_merge(pts, seg, split_threshold=split_threshold, min_points=min_points):
            if piece.size < max(min_points, 2):
                continue
            line = fit_line(pts[piece], sigma=sigma)
            if line.length >= min_length:
                lines.append(line)
    return lines
