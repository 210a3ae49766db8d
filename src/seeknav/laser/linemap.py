"""A map of line features built from scans: lines into the world frame, association, merging.

:class:`LineMap` follows the humanoid paper's map building: each scan's lines
(:func:`~seeknav.laser.lines.extract_lines`) are moved into the ``map`` frame by the robot's
pose (:meth:`LineSegment.transformed`), each is associated with the map line it matches
(a Mahalanobis distance on ``(r, alpha)`` under a chi-square gate, *and* an overlap of the
two segments along the line, or a gap shorter than ``max_gap``), and merged with it: the
``(r, alpha)`` estimates are fused by their information (inverse covariance) and the merged
segment spans the extreme end points of both, projected onto the fused line. An unmatched
line becomes a new map line.

References
----------
.. [1] K. O. Arras, R. Y. Siegwart, "Feature extraction and scene interpretation for
   map-based navigation and map building", SPIE Mobile Robotics XII, 1997.
.. [2] J. A. Castellanos, J. D. Tardos, "Mobile robot localization and map building:
   a multisensor fusion approach", Kluwer, 1999 (segment maps, Mahalanobis association).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.geometry import Pose2, wrap_angle
from seeknav.laser.lines import LineSegment

__all__ = ["LineMap", "MapLine", "LineMapOptions", "mahalanobis_lines", "segment_overlap"]


@dataclass(frozen=True, slots=True)
class LineMapOptions:
    """Parameters of :class:`LineMap`.

    Parameters
    ----------
    gate
        Chi-square gate on the squared Mahalanobis distance of ``(r, alpha)`` (2 degrees of
        freedom; 9.21 is the 99 % quantile).
    max_gap
        Two segments of matching lines are merged if they overlap along the line or the gap
        between them is below this, metres.
    min_r_std, min_alpha_std
        Floors of the standard deviations used for gating and fusion, metres and radians (the
        map keeps a little uncertainty however often a line is seen, and the pose of each
        scan is uncertain).
    """

    gate: float = 9.21
    max_gap: float = 0.3
    min_r_std: float = 0.03
    min_alpha_std: float = math.radians(1.5)


@dataclass(frozen=True, slots=True, eq=False)
class MapLine:
    """A line of the map: its current estimate and how often it was seen."""

    line: LineSegment
    observations: int


def mahalanobis_lines(a: LineSegment, b: LineSegment, *, floor: ArrayLike | None = None) -> float:
    """Squared Mahalanobis distance between two lines' ``(r, alpha)`` (the same frame).

    ``alpha`` is compared wrapped; a line and its opposite parametrization (``-r``,
    ``alpha + pi``) are the same line, so both are tried and the smaller distance is kept.
    ``floor`` (2,) adds a diagonal of variances to the summed covariance.
    """
    extra = np.zeros((2, 2)) if floor is None else np.diag(np.asarray(floor, dtype=float))
    best = math.inf
    for sign, shift in ((1.0, 0.0), (-1.0, math.pi)):
        dr = a.r - sign * b.r
        da = float(wrap_angle(a.alpha - (b.alpha + shift)))
        v = np.array([dr, da])
        F = np.diag([sign, 1.0])
        Sv = a.covariance + F @ b.covariance @ F + extra
        try:
            d2 = float(v @ np.linalg.solve(Sv, v))
        except np.linalg.LinAlgError:
            d2 = math.inf
        best = min(best, d2)
    return best


def segment_overlap(a: LineSegment, b: LineSegment) -> float:
    """Overlap along ``a``'s direction of the two segments' projections, metres (negative: gap)."""
    t = a.direction
    a0, a1 = sorted((float(a.start @ t), float(a.end @ t)))
    b0, b1 = sorted((float(b.start @ t), float(b.end @ t)))
    return min(a1, b1) - max(a0, b0)


def _fuse(a: LineSegment, b: LineSegment, floor: NDArray[np.float64]) -> LineSegment:
    """Information-weighted fusion of two matched lines; the end points span both segments."""
    # bring b to a's parametrization (it may be the opposite one)
    br, balpha, bcov = b.r, b.alpha, b.covariance
    if abs(float(wrap_angle(a.alpha - balpha))) > math.pi / 2:
        br, balpha = -br, balpha + math.pi
        F = np.diag([-1.0, 1.0])
        bcov = F @ bcov @ F
    ca = a.covariance + np.diag(floor)
    cb = bcov + np.diag(floor)
    ia, ib = np.linalg.inv(ca), np.linalg.inv(cb)
    cov = np.linalg.inv(ia + ib)
    xb = np.array([br, a.alpha + float(wrap_angle(balpha - a.alpha))])
    x = cov @ (ia @ np.array([a.r, a.alpha]) + ib @ xb)
    r, alpha = float(x[0]), float(x[1])
    if r < 0:
        r, alpha = -r, alpha + math.pi
        F = np.diag([-1.0, 1.0])
        cov = F @ cov @ F
    n = np.array([math.cos(alpha), math.sin(alpha)])
    t = np.array([-n[1], n[0]])
    ends = np.array([a.start, a.end, b.start, b.end])
    along = ends @ t
    lo, hi = ends[int(np.argmin(along))], ends[int(np.argmax(along))]
    start = lo - (lo @ n - r) * n
    end = hi - (hi @ n - r) * n
    # keep a's orientation of start -> end
    if float((a.end - a.start) @ t) < 0:
        start, end = end, start
    total = a.n_points + b.n_points
    rms = math.sqrt((a.rms**2 * a.n_points + b.rms**2 * b.n_points) / total)
    return LineSegment(r=r, alpha=float(wrap_angle(alpha)), covariance=cov, start=start, end=end,
                       n_points=total, rms=rms)


class LineMap:
    """Lines in the ``map`` frame, grown scan by scan.

    Lifecycle: create, then :meth:`integrate` the lines of each scan with the pose of its
    laser (``map_T_laser``); read :attr:`lines` at any time.

    Parameters
    ----------
    options
        :class:`LineMapOptions`.

    Examples
    --------
    >>> from seeknav.laser.lines import fit_line
    >>> wall = fit_line([[2.0, y] for y in np.linspace(-1, 1, 20)], sigma=0.01)
    >>> m = LineMap()
    >>> _ = m.integrate([wall], Pose2.identity())
    >>> _ = m.integrate([wall], Pose2(0.0, 0.5, 0.0))  # seen again from 0.5 m to the left
    >>> len(m), m.lines[0].observations, round(m.lines[0].line.length, 3)
    (1, 2, 2.5)
    """

    def __init__(self, *, options: LineMapOptions = LineMapOptions()) -> None:
        self.options = options
        self._lines: list[MapLine] = []
        self._floor = np.array([options.min_r_std**2, options.min_alpha_std**2])
        # the map lines as arrays, for a vectorized association: r, alpha, cov (K, 2, 2),
        # and each segment's extent along its own direction
        self._r = np.empty(0)
        self._alpha = np.empty(0)
        self._cov = np.empty((0, 2, 2))
        self._ends = np.empty((0, 2, 2))

    def __len__(self) -> int:
        return len(self._lines)

    @property
    def lines(self) -> list[MapLine]:
        """The map lines (a copy of the list)."""
        return list(self._lines)

    def segments(self) -> list[LineSegment]:
        """The map lines' current estimates."""
        return [m.line for m in self._lines]

    def _store(self, i: int, line: LineSegment) -> None:
        if i == len(self._r):
            self._r = np.append(self._r, line.r)
            self._alpha = np.append(self._alpha, line.alpha)
            self._cov = np.concatenate((self._cov, line.covariance[None]), axis=0)
            self._ends = np.concatenate((self._ends, np.stack((line.start, line.end))[None]), axis=0)
        else:
            self._r[i] = line.r
            self._alpha[i] = line.alpha
            self._cov[i] = line.covariance
            self._ends[i] = (line.start, line.end)

    def associate(self, line: LineSegment) -> int | None:
        """Index of the map line that ``line`` (``map`` frame) matches best, or ``None``.

        A candidate must pass the chi-square gate on the Mahalanobis distance of
        ``(r, alpha)`` (see :func:`mahalanobis_lines`; the summed covariance plus twice the
        floors) and overlap the line along its direction (or leave a gap below ``max_gap``).
        """
        if not len(self._r):
            return None
        # overlap along each map line's direction
        t = np.column_stack((-np.sin(self._alpha), np.cos(self._alpha)))
        m0 = np.einsum("kj,kj->k", self._ends[:, 0], t)
        m1 = np.einsum("kj,kj->k", self._ends[:, 1], t)
        n0, n1 = t @ line.start, t @ line.end
        overlap = np.minimum(np.maximum(m0, m1), np.maximum(n0, n1)) - np.maximum(np.minimum(m0, m1),
                                                                                   np.minimum(n0, n1))
        best_d2 = np.full(len(self._r), np.inf)
        extra = 2.0 * self._floor
        for sign, shift in ((1.0, 0.0), (-1.0, math.pi)):
            dr = self._r - sign * line.r
            da = np.asarray(wrap_angle(self._alpha - (line.alpha + shift)))
            s00 = self._cov[:, 0, 0] + line.covariance[0, 0] + extra[0]
            s11 = self._cov[:, 1, 1] + line.covariance[1, 1] + extra[1]
            s01 = self._cov[:, 0, 1] + sign * line.covariance[0, 1]
            det = s00 * s11 - s01 * s01
            with np.errstate(divide="ignore", invalid="ignore"):
                d2 = (s11 * dr * dr - 2.0 * s01 * dr * da + s00 * da * da) / det
            d2 = np.where(det > 0, d2, np.inf)
            best_d2 = np.minimum(best_d2, d2)
        ok = (overlap >= -self.options.max_gap) & (best_d2 <= self.options.gate)
        if not ok.any():
            return None
        return int(np.argmin(np.where(ok, best_d2, np.inf)))

    def integrate(
        self, lines: list[LineSegment], map_T_laser: Pose2, *, pose_covariance: ArrayLike | None = None
    ) -> list[int]:
        """Add the lines of one scan (``laser`` frame) seen from ``map_T_laser``.

        Returns
        -------
        list of int
            For each input line, the index of the map line it was merged into or created as.
        """
        out: list[int] = []
        for line in lines:
            world = line.transformed(map_T_laser, pose_covariance=pose_covariance)
            i = self.associate(world)
            if i is None:
                self._lines.append(MapLine(world, 1))
                i = len(self._lines) - 1
            else:
                m = self._lines[i]
                self._lines[i] = MapLine(_fuse(m.line, world, self._floor), m.observations + 1)
            self._store(i, self._lines[i].line)
            out.append(i)
        return out
