"""Pose-graph laser SLAM: scan-to-submap matching, loop closure within the pose uncertainty, and
a robust GTSAM back end.

:class:`GraphSlam` implements :class:`~seeknav.slam.scan_slam.ScanSlam`. For every scan:

1. **Front end.** The odometry increment predicts ``map_T_base``. The scan's points (decimated)
   are aligned to a *local submap*, the points of the last ``submap_keyframes`` keyframes in
   the map frame, each with the normal of its surface, by Gauss-Newton on point-to-line
   residuals (Censi 2008) with a Cauchy kernel, regularized by the odometry as a prior so
   that a corridor's free direction comes from the wheels. When that fit is poor (too few
   points near a surface), a multi-resolution correlative search (Olson 2009; branch and
   bound as in Hess et al. 2016) over a window around the prediction seeds the refinement;
   when even that fails the odometry prediction is used and counted.
2. **Keyframes.** A scan becomes a keyframe when the robot has moved ``keyframe_distance`` or
   turned ``keyframe_angle`` since the last one. A keyframe is a node of the pose graph; its
   front-end pose relative to the previous keyframe is an edge whose information is the
   Hessian of the fit (Bengtsson & Baerveldt 2003), floored so it is not over-confident. A
   keyframe keeps only its decimated points with normals and its ranges as float32 (no grid).
   Other scans are attached to the latest keyframe by their front-end relative pose.
3. **Loop closure.** Keyframes older than the local submap whose estimated position lies
   within a radius (the pose uncertainty of the front end, which grows with the distance
   travelled since the last accepted closure, plus the typical range of the scans) are
   candidates. Each candidate has its own search window: the uncertainty that separates it
   from the newest keyframe in the graph, which grows with the travel since a closure that
   ties the trajectory to the candidate's part of the map (a closure inside a room does not
   narrow the window for places left long ago). The newest keyframes (a query cloud) are
   matched against the candidate's neighbourhood by an exact branch-and-bound correlative
   search (Hess et al. 2016, section V; the bound of a block that reaches past the field's
   border is that of the border's block) on a likelihood field of the candidate's points and
   of the surfaces between them, first in a fresh closure's window around the estimate and
   over the candidate's whole window when that fails, refined by point-to-line Gauss-Newton,
   and accepted only when the match is strict: a high correlative score, a large fraction of
   query points on the candidate's surfaces, a small covariance in every direction, and a
   refinement that stays where the search put it. Score and fraction count against the
   query points that the candidate's scans could have seen (on a beam with a return, not
   behind it), so that a partial overlap (a large hall entered from elsewhere, a short-range
   scanner's revisit) is judged by what overlaps. The edge of an accepted closure is
   weakened along the translations that fit (nearly) as well as its match (a corridor, a
   repeated structure), so that it ties only what it determines. A weak verified closure
   that would move the map waits for a second, independent match (a later query matched
   where it says the robot is, or another closure that implies the same correction) and is
   dropped without one: a single weak match in a large window may be an alias (the pairwise-consistency idea of E. Olson's single-cluster
   graph partitioning, "Recognizing places using spectrally clustered local matches", Robotics
   and Autonomous Systems 57(12), 2009).
4. **Back end.** Each accepted closure adds an edge and the graph is optimized with
   :func:`seeknav.slam.posegraph.optimize` (GTSAM Levenberg-Marquardt) with a robust kernel on
   the loop edges: graduated non-convexity by default, or dynamic covariance scaling, so one
   false loop closure that passes verification cannot bend the map (Grisetti et al. 2010,
   Olson & Agarwal 2013). With GNC, closures that agree with the estimate are optimized by
   least squares from it (without the edges GNC rejected before); one that disagrees is too,
   and stands if afterwards no edge is pushed beyond GNC's inlier bound, otherwise GNC
   decides. GNC thus runs only where it can change the answer (a tenth of the optimizations
   on Intel), and least squares from a good estimate costs a few iterations.

The ``map`` frame is the odometry frame at the first scan (``map_T_base`` of the first scan
is its ``odom_T_base``).

References
----------
.. [1] E. Olson, "Real-time correlative scan matching", ICRA 2009.
.. [2] W. Hess, D. Kohler, H. Rapp, D. Andor, "Real-time loop closure in 2D LIDAR SLAM",
   ICRA 2016 (Cartographer).
.. [3] G. Grisetti, R. Kümmerle, C. Stachniss, W. Burgard, "A tutorial on graph-based SLAM",
   IEEE Intelligent Transportation Systems Magazine 2(4), 2010.
.. [4] A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.
.. [5] O. Bengtsson, A.-J. Baerveldt, "Robot localization based on scan-matching: estimating
   the covariance matrix for the IDC algorithm", Robotics and Autonomous Systems 43(1), 2003.
.. [6] P. Agarwal, G. D. Tipaldi, L. Spinello, C. Stachniss, W. Burgard, "Robust map
   optimization using dynamic covariance scaling", ICRA 2013.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from seeknav.geometry import Pose2, wrap_angle
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import OccupancyGrid
from seeknav.slam.posegraph import PoseGraph, edge_chi2, optimize

__all__ = ["GraphSlamOptions", "GraphSlam", "LoopClosure", "MatchQuality"]

_FIELD_CACHE = 16  # candidate search grids kept (least recently used dropped)
_CHI2_3DOF_99 = 11.345  # the 99 % quantile of the chi-square distribution with 3 degrees of freedom


# --------------------------------------------------------------------------- options
@dataclass(frozen=True, slots=True)
class GraphSlamOptions:
    """Parameters of :class:`GraphSlam` (SI units, radians).

    Front end
    ---------
    point_spacing
        Scan points are decimated to this spacing along the scan before matching and storing.
    normal_radius, normal_beams
        Neighbours within this distance (along the scan) give a point's surface normal; far
        from the scanner, within ``normal_beams`` times the spacing of neighbouring beams there
        (range times angle increment) when that is larger.
    submap_keyframes
        The local submap holds the points of this many latest keyframes.
    max_correspondence_distance
        Query points farther than this from every submap point have no correspondence.
    sensor_sigma
        Standard deviation of a point's distance to its surface (range noise and surface
        roughness); the floor of the residual scale.
    inlier_distance
        A point-to-line residual below this counts as on a surface (fit and overlap).
    min_fit
        A front-end match with fewer than this fraction of the query points on a surface
        triggers the correlative search; below it after the search, odometry is used.
    search_xy, search_theta
        Half-widths of the front end's correlative search window around the prediction.
    odom_sigma_xy_per_m, odom_sigma_theta_per_m, odom_sigma_theta_per_rad, odom_sigma_floor
        The odometry model: translation standard deviation per metre travelled, heading
        standard deviation per metre and per radian turned, and floors ``(xy, theta)``. It is
        the prior of the front end (it decides only what the scan does not constrain).
    max_time_gap
        A gap between scan stamps longer than this (seconds) is counted in :attr:`GraphSlam.stats`
        (the odometry spans it, and its prior already grows with the motion it reports).
    edge_sigma_floor
        Floors ``(xy, theta)`` added to the standard deviations of front-end edges (a scan
        match's Hessian is over-confident: its residuals are correlated).
    keyframe_distance, keyframe_angle
        A scan becomes a keyframe after this much travel or turn since the last keyframe.

    Loop closure
    ------------
    loop_closure
        Search for loop closures at all.
    loop_min_travel
        A candidate must be at least this far back along the trajectory.
    loop_window_xy, loop_window_theta
        Search window half-widths right after a closure (the front end's uncertainty then).
    loop_window_growth_xy, loop_window_growth_theta
        Growth of the window per metre travelled since the last accepted closure.
    loop_max_window_xy, loop_max_window_theta
        Caps of the search window.
    loop_overlap_distance, loop_overlap_range_fraction
        Two keyframes this far apart (beyond the uncertainty) can still see the same place;
        or, when larger, this fraction of the median range of the latest keyframe's points (in
        open spaces scans overlap from farther apart).
    loop_max_candidates
        Candidates verified per keyframe at most (the nearest, on distinct parts of the
        trajectory).
    loop_search_distance
        Search again only after this much travel since the last search (metres).
    loop_query_keyframes, loop_candidate_halfwidth
        The query is the latest ``loop_query_keyframes`` keyframes; a candidate is matched
        with its ``loop_candidate_halfwidth`` neighbours on either side.
    loop_max_range
        Loop-closure matching uses the points within this distance of their keyframe (the
        search grids grow with the square of the candidate's extent; far points are sparse and
        carry the largest angular error).
    loop_resolution
        Finest cell of the correlative search, metres.
    loop_query_spacing
        Query points are decimated to this spacing for the search.
    loop_min_score
        Mean likelihood of the query points at the correlative optimum, at least; the mean is
        over the query points that the candidate's scans could have seen (on a beam with a
        return, not behind it), so a partial overlap is judged by what overlaps.
    loop_min_visible_fraction
        At least this fraction of the query points must be visible to the candidate's scans.
    loop_min_inlier_fraction, loop_min_inliers
        After refinement, at least this fraction of the visible query points on a surface, of
        at least this many visible query points (at the query spacing, metres of surface that
        the candidate could have seen: 20, 2 m). The need for inliers is relative to what the
        candidate's neighbourhood could see, not a number: a short-range scanner's query holds
        few points (the 4 m URG-04LX's, 70 to 130 on the Mines log), and a revisit from
        elsewhere sees a part of them (22 to 31 of 80 there, 12 to 17 of them on surfaces), so
        a fixed count would reject the partial revisits, and the search window, which grows
        until a closure is accepted, would grow until aliased places fit.
    loop_max_sigma_xy, loop_max_sigma_theta
        Largest standard deviations of the refined match (every direction), at most.
    loop_max_refine_shift, loop_max_refine_turn
        The refinement may move the correlative optimum by at most this much (metres,
        radians); farther, the optimum was not the refinement's basin.
    loop_edge_sigma_floor
        Floors ``(xy, theta)`` added to a loop edge's standard deviations (a loop closure
        matches against a neighbourhood of keyframes whose own relative poses carry the front
        end's errors: on the Radish logs accepted closures err by 3 to 9 cm, up to a degree).
    loop_ambiguity_radius, loop_ambiguity_points
        An accepted closure's edge is weakened along the translations within
        ``loop_ambiguity_radius`` metres of its match (and within the half-width of the window
        the match was found in) whose correlative score is at most ``loop_ambiguity_points``
        below the best there (the score sums the query points' likelihoods, so this is the
        evidence of that many points fully on a surface): their second moment about the match,
        beyond the peak of the match itself, is added to its covariance. A corridor or a
        repeated structure fits (nearly) equally well along itself, and a closure there then
        ties only the directions it determines instead of bending the map along the others.
        Looking farther (the candidate's whole window for a match found near the estimate)
        folded acapulco's map (global error 0.45 m to 3.9-4.4 m).
    loop_corroboration, loop_strong_score
        A verified closure that disagrees with the estimate (it would move the map) and whose
        score is below ``loop_strong_score`` becomes an edge only with a second, independent
        match within ``loop_corroboration`` metres of travel (0: at once): a later query
        matched where the closure says the robot is (in a fresh closure's small window), or
        another closure to the same stretch of the old trajectory that implies the same
        correction. A weak match in a large search window can be an alias (a corridor, a row
        of equal rooms); a strong one, or two that agree, rarely are.
    loop_consistency_xy, loop_consistency_theta
        Two closures agree when the places they give the newer keyframe differ by at most this
        (metres, radians), plus the window growth for the travel between them.

    Back end
    --------
    robust
        Robust kernel on the loop edges: ``"gnc"`` (graduated non-convexity) or ``"dcs"``
        (dynamic covariance scaling), or another kernel :func:`~seeknav.slam.posegraph.optimize`
        knows.
    kernel_width
        Width of a robust kernel (``dcs``'s Phi), on the whitened residual.
    max_iterations
        Levenberg-Marquardt iterations per optimization.
    optimize_every
        Accepted closures that agree with the current estimate (their chi-square below the
        99 % bound of 3 degrees of freedom) wait until this many keyframes have passed since
        the last optimization; one that disagrees triggers it at once.
    gnc_step
        ``robust="gnc"``: the growth of GNC's control parameter per outer iteration (see
        :func:`~seeknav.slam.posegraph.optimize`). Only an optimization that a disagreeing (or
        external) closure triggers runs GNC; one for agreeing closures only runs
        Levenberg-Marquardt from the current estimate without the edges the last GNC rejected
        (those closures already agree with the estimate, so they cannot bend it).

    Map
    ---
    grid_resolution
        Cell size of :meth:`GraphSlam.grid`, metres.
    max_clear_range
        No-return beams clear free space up to this range (and never beyond the scanner's
        ``range_max``); 0, the default, lets them clear nothing: a scanner's "no return"
        also codes failed readings (the URG-04LX reports 0 for both), which would erase walls.
    """

    point_spacing: float = 0.05
    normal_radius: float = 0.25
    normal_beams: float = 2.5
    submap_keyframes: int = 8
    max_correspondence_distance: float = 0.5
    sensor_sigma: float = 0.02
    inlier_distance: float = 0.06
    min_fit: float = 0.3
    search_xy: float = 0.5
    search_theta: float = math.radians(20.0)
    odom_sigma_xy_per_m: float = 0.1
    odom_sigma_theta_per_m: float = math.radians(3.0)
    odom_sigma_theta_per_rad: float = 0.1
    odom_sigma_floor: tuple[float, float] = (0.02, math.radians(1.0))
    max_time_gap: float = 5.0
    edge_sigma_floor: tuple[float, float] = (0.01, math.radians(0.25))
    keyframe_distance: float = 0.3
    keyframe_angle: float = math.radians(15.0)
    loop_closure: bool = True
    loop_min_travel: float = 5.0
    loop_window_xy: float = 0.5
    loop_window_theta: float = math.radians(5.0)
    loop_window_growth_xy: float = 0.05
    loop_window_growth_theta: float = math.radians(0.5)
    loop_max_window_xy: float = 4.0
    loop_max_window_theta: float = math.radians(30.0)
    loop_overlap_distance: float = 2.0
    loop_overlap_range_fraction: float = 1.0
    loop_max_candidates: int = 2
    loop_search_distance: float = 1.0
    loop_query_keyframes: int = 3
    loop_candidate_halfwidth: int = 5
    loop_max_range: float = 20.0
    loop_resolution: float = 0.05
    loop_query_spacing: float = 0.1
    loop_min_score: float = 0.45
    loop_min_visible_fraction: float = 0.25
    loop_min_inlier_fraction: float = 0.5
    loop_min_inliers: int = 20
    loop_max_sigma_xy: float = 0.03
    loop_max_sigma_theta: float = math.radians(1.0)
    loop_max_refine_shift: float = 0.3
    loop_max_refine_turn: float = math.radians(6.0)
    loop_edge_sigma_floor: tuple[float, float] = (0.05, math.radians(1.0))
    loop_ambiguity_radius: float = 1.0
    loop_ambiguity_points: float = 2.0
    loop_corroboration: float = 10.0
    loop_strong_score: float = 0.7
    loop_consistency_xy: float = 0.3
    loop_consistency_theta: float = math.radians(3.0)
    robust: Literal["none", "huber", "cauchy", "dcs", "geman-mcclure", "gnc"] = "gnc"
    kernel_width: float = 1.0
    max_iterations: int = 50
    optimize_every: int = 20
    gnc_step: float = 3.0
    grid_resolution: float = 0.05
    max_clear_range: float = 0.0

    def __post_init__(self) -> None:
        if self.max_clear_range < 0:
            raise ValueError(f"GraphSlamOptions.max_clear_range must be >= 0, got {self.max_clear_range}")
        positive = ("point_spacing", "normal_radius", "normal_beams", "max_correspondence_distance", "sensor_sigma",
                    "inlier_distance", "keyframe_distance", "keyframe_angle", "loop_max_range", "loop_resolution",
                    "loop_query_spacing", "grid_resolution", "max_time_gap")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"GraphSlamOptions.{name} must be > 0, got {getattr(self, name)}")
        if self.submap_keyframes < 1 or self.loop_query_keyframes < 1 or self.loop_max_candidates < 0:
            raise ValueError("GraphSlamOptions: submap_keyframes and loop_query_keyframes must be >= 1")
        if not (self.loop_corroboration >= 0 and self.loop_consistency_xy > 0 and self.loop_consistency_theta > 0):
            raise ValueError("GraphSlamOptions: loop_corroboration must be >= 0, the loop consistency bounds > 0")
        if not self.gnc_step > 1:
            raise ValueError(f"GraphSlamOptions.gnc_step must be > 1, got {self.gnc_step}")
        if not (self.loop_ambiguity_radius > 0 and self.loop_ambiguity_points >= 0):
            raise ValueError("GraphSlamOptions: loop_ambiguity_radius must be > 0, loop_ambiguity_points >= 0")
        if not all(0 < getattr(self, f) <= 1 for f in ("min_fit", "loop_min_inlier_fraction", "loop_min_visible_fraction")):
            raise ValueError("GraphSlamOptions: min_fit, loop_min_inlier_fraction and loop_min_visible_fraction must be in (0, 1]")


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, slots=True, eq=False)
class MatchQuality:
    """The outcome of one point-to-line alignment.

    Attributes
    ----------
    pose
        The aligned ``map_T_base`` (or ``ref_T_query``).
    covariance
        ``(3, 3)`` covariance of ``(x, y, theta)`` in the reference frame (without floors).
    fit
        Fraction of the query points within ``inlier_distance`` of a reference surface.
    inliers
        How many query points that is.
    rms
        Root mean square point-to-line distance of the inliers, metres.
    """

    pose: Pose2
    covariance: NDArray[np.float64]
    fit: float
    inliers: int
    rms: float


@dataclass(frozen=True, slots=True, eq=False)
class LoopClosure:
    """A loop-closure attempt between keyframes ``i`` (old) and ``j`` (new).

    ``accepted`` says whether it passed verification; ``reason`` why not (``"score"``,
    ``"overlap"``, ``"inliers"``, ``"covariance"``, ``"unstable"``, ``"too_few_points"``) or
    ``"accepted"``. A verified closure that agrees with the estimate, or matches strongly,
    becomes an edge at once; a weaker one that would move the map (its disagreement beyond the
    99 % bound) waits for the closures after it (see ``GraphSlamOptions.loop_corroboration``).
    :attr:`GraphSlam.closure_log` says what became of each: ``"added"``, ``"corroborated"`` or
    ``"uncorroborated"`` (dropped after waiting for a second match in vain).
    """

    i: int
    j: int
    i_T_j: Pose2 | None
    accepted: bool
    reason: str
    score: float = 0.0
    fit: float = 0.0
    information: NDArray[np.float64] | None = None


# --------------------------------------------------------------------------- numba kernels
@numba.njit(cache=True)
def _normals(px, py, radius, max_flatness):  # pragma: no cover - jit
    """Unit normals of ordered scan points from the neighbours within ``radius[i]`` of point
    ``i`` (PCA), and whether each is trustworthy (enough neighbours, a line-like
    neighbourhood)."""
    n = px.size
    nx = np.zeros(n)
    ny = np.zeros(n)
    ok = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        r2 = radius[i] * radius[i]
        sx = 0.0
        sy = 0.0
        cnt = 0
        lo = i
        while lo > 0 and (px[lo - 1] - px[i]) ** 2 + (py[lo - 1] - py[i]) ** 2 <= r2:
            lo -= 1
        hi = i
        while hi < n - 1 and (px[hi + 1] - px[i]) ** 2 + (py[hi + 1] - py[i]) ** 2 <= r2:
            hi += 1
        cnt = hi - lo + 1
        if cnt < 3:
            continue
        for k in range(lo, hi + 1):
            sx += px[k]
            sy += py[k]
        mx = sx / cnt
        my = sy / cnt
        cxx = 0.0
        cxy = 0.0
        cyy = 0.0
        for k in range(lo, hi + 1):
            dx = px[k] - mx
            dy = py[k] - my
            cxx += dx * dx
            cxy += dx * dy
            cyy += dy * dy
        tr = cxx + cyy
        if tr <= 1e-12:
            continue
        det = cxx * cyy - cxy * cxy
        disc = math.sqrt(max(0.25 * tr * tr - det, 0.0))
        lmax = 0.5 * tr + disc
        lmin = 0.5 * tr - disc
        # the normal is the eigenvector of the smallest eigenvalue
        if abs(cxy) > 1e-15:
            vx = lmin - cyy
            vy = cxy
        elif cxx < cyy:
            vx = 1.0
            vy = 0.0
        else:
            vx = 0.0
            vy = 1.0
        norm = math.sqrt(vx * vx + vy * vy)
        nx[i] = vx / norm
        ny[i] = vy / norm
        ok[i] = lmin <= max_flatness * lmax
    return nx, ny, ok


@numba.njit(cache=True)
def _decimate(px, py, spacing):  # pragma: no cover - jit
    """Keep ordered points at least ``spacing`` from the last kept one."""
    n = px.size
    keep = np.zeros(n, dtype=np.bool_)
    if n == 0:
        return keep
    keep[0] = True
    lx = px[0]
    ly = py[0]
    s2 = spacing * spacing
    for i in range(1, n):
        if (px[i] - lx) ** 2 + (py[i] - ly) ** 2 >= s2:
            keep[i] = True
            lx = px[i]
            ly = py[i]
    return keep


@numba.njit(cache=True)
def _p2l_system(qx0, qy0, x, y, th, idx, ref_p, ref_n, scale, sigma, inlier_distance):  # pragma: no cover - jit
    """Gauss-Newton normal equations of Cauchy-weighted point-to-line residuals.

    The query points ``(qx0, qy0)`` (their own frame) are moved by ``(x, y, th)``; ``idx[i]``
    is the reference point (row of ``ref_p`` / ``ref_n``) of query point ``i``, or out of
    range for none. With ``scale <= 0`` only the inliers (residual below
    ``inlier_distance``) count, unweighted. Returns ``(H, g, n_used, sse)``, ``H`` and ``g``
    divided by ``sigma^2``.
    """
    H = np.zeros((3, 3))
    g = np.zeros(3)
    cnt = 0
    sse = 0.0
    inv = 1.0 / (sigma * sigma)
    c2 = scale * scale
    c = math.cos(th)
    s = math.sin(th)
    m = ref_p.shape[0]
    for i in range(qx0.size):
        k = idx[i]
        if k >= m:
            continue
        rx = c * qx0[i] - s * qy0[i]
        ry = s * qx0[i] + c * qy0[i]
        nx = ref_n[k, 0]
        ny = ref_n[k, 1]
        r = nx * (rx + x - ref_p[k, 0]) + ny * (ry + y - ref_p[k, 1])
        if scale > 0:
            w = inv / (1.0 + r * r / c2)
        else:
            if abs(r) >= inlier_distance:
                continue
            w = inv
        cnt += 1
        sse += r * r
        j2 = -nx * ry + ny * rx
        jj = (nx, ny, j2)
        for u in range(3):
            g[u] += w * jj[u] * r
            for v in range(3):
                H[u, v] += w * jj[u] * jj[v]
    return H, g, cnt, sse


@numba.njit(cache=True)
def _splat_likelihood(rows, cols, n_rows, n_cols, res, sigma, radius):  # pragma: no cover - jit
    """``(n_rows, n_cols)`` float32: per cell ``exp(-d^2 / (2 sigma^2))``, ``d`` the distance
    (metres, cell centres) to the nearest of the occupied cells ``(rows, cols)`` within
    ``radius`` cells (0 beyond): the likelihood field of the occupied cells, computed from
    them alone in ``O(cells * radius^2)`` rather than by a distance transform of the grid."""
    out = np.zeros((n_rows, n_cols), dtype=np.float32)
    lut = np.empty((radius + 1, radius + 1), dtype=np.float32)
    k = -0.5 * (res / sigma) ** 2
    for a in range(radius + 1):
        for b in range(radius + 1):
            lut[a, b] = math.exp(k * (a * a + b * b)) if a * a + b * b <= radius * radius else 0.0
    for i in range(rows.size):
        r0 = rows[i]
        c0 = cols[i]
        for r in range(max(0, r0 - radius), min(n_rows, r0 + radius + 1)):
            dr = abs(r - r0)
            for c in range(max(0, c0 - radius), min(n_cols, c0 + radius + 1)):
                v = lut[dr, abs(c - c0)]
                if v > out[r, c]:
                    out[r, c] = v
    return out


@numba.njit(cache=True)
def _fill_surfaces(points, normals, step, max_gap, min_cos):  # pragma: no cover - jit
    """Points every ``step`` along the segments between consecutive rows of ``points`` that lie
    on one surface: closer than ``max_gap``, normals within ``acos(min_cos)`` of each other
    and of the segment's own normal. Far from the scanner a scan's points are sparse; the
    surfaces between them are what a correlative score must see."""
    n = points.shape[0]
    total = 0
    for i in range(n - 1):
        dx = points[i + 1, 0] - points[i, 0]
        dy = points[i + 1, 1] - points[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if step < d <= max_gap:
            total += int(d / step)
    out = np.empty((total, 2))
    m = 0
    for i in range(n - 1):
        dx = points[i + 1, 0] - points[i, 0]
        dy = points[i + 1, 1] - points[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if not step < d <= max_gap:
            continue
        k = int(d / step)
        na = normals[i]
        nb = normals[i + 1]
        if abs(na[0] * nb[0] + na[1] * nb[1]) < min_cos:
            continue
        # the segment's normal (-dy, dx) / d agrees with the points' normals
        if abs(-dy * na[0] + dx * na[1]) < min_cos * d or abs(-dy * nb[0] + dx * nb[1]) < min_cos * d:
            continue
        for t in range(1, k + 1):
            f = t / (k + 1.0)
            out[m, 0] = points[i, 0] + f * dx
            out[m, 1] = points[i, 1] + f * dy
            m += 1
    return out[:m]


@numba.njit(cache=True)
def _max_pyramid(base, n_levels):  # pragma: no cover - jit
    """``levels[h][r, c]``: the maximum of ``base`` over the ``2^h x 2^h`` cells starting at
    ``(r, c)`` (clipped at the border); the precomputation grids of Hess et al. 2016."""
    nr, nc = base.shape
    levels = np.zeros((n_levels, nr, nc), dtype=np.float32)
    levels[0] = base
    tmp = np.empty((nr, nc), dtype=np.float32)
    for h in range(1, n_levels):
        s = 1 << (h - 1)
        prev = levels[h - 1]
        for r in range(nr):
            for c in range(nc):
                v = prev[r, c]
                if r + s < nr and prev[r + s, c] > v:
                    v = prev[r + s, c]
                tmp[r, c] = v
        cur = levels[h]
        for r in range(nr):
            for c in range(nc):
                v = tmp[r, c]
                if c + s < nc and tmp[r, c + s] > v:
                    v = tmp[r, c + s]
                cur[r, c] = v
    return levels


@numba.njit(cache=True)
def _score_at(grid, cells, dx, dy):  # pragma: no cover - jit
    nr, nc = grid.shape
    s = 0.0
    for i in range(cells.shape[0]):
        r = cells[i, 1] + dy
        c = cells[i, 0] + dx
        if 0 <= r < nr and 0 <= c < nc:
            s += grid[r, c]
    return s


@numba.njit(cache=True)
def _equal_scores_moment(grid, cells, radius, basin, margin):  # pragma: no cover - jit
    """Second moment ``(3,)`` = ``(xx, xy, yy)``, in cells squared, of the translations within
    ``radius`` cells of zero whose score on ``grid`` is at most ``margin`` below the best one
    there, counting as zero those within ``basin`` cells (the optimum's own peak, which the
    match's Hessian describes) and averaged over all of them."""
    n = 2 * radius + 1
    scores = np.empty((n, n))
    best = 0.0
    for ix in range(n):
        for iy in range(n):
            v = _score_at(grid, cells, ix - radius, iy - radius)
            scores[ix, iy] = v
            if v > best:
                best = v
    out = np.zeros(3)
    if best <= 0.0:
        return out
    count = 0
    for ix in range(n):
        for iy in range(n):
            if scores[ix, iy] >= best - margin:
                count += 1
                dx = ix - radius
                dy = iy - radius
                if dx * dx + dy * dy > basin * basin:
                    out[0] += dx * dx
                    out[1] += dx * dy
                    out[2] += dy * dy
    return out / count


@numba.njit(cache=True)
def _bound_at(level, cells, dx, dy, size):  # pragma: no cover - jit
    """Upper bound of :func:`_score_at` on the finest grid over the translations
    ``[dx, dx + size) x [dy, dy + size)``, from ``level`` (the maxima over ``size x size``
    cells starting at each cell). A point whose block starts before the grid's low border but
    reaches into it is bounded by the block at the border (which holds every cell it can
    reach), not by zero."""
    nr, nc = level.shape
    s = 0.0
    for i in range(cells.shape[0]):
        r = cells[i, 1] + dy
        c = cells[i, 0] + dx
        if r < 0 and r + size > 0:
            r = 0
        if c < 0 and c + size > 0:
            c = 0
        if 0 <= r < nr and 0 <= c < nc:
            s += level[r, c]
    return s


@numba.njit(cache=True)
def _branch_and_bound(levels, cells, window, min_score):  # pragma: no cover - jit
    """Exact search of the best ``(rotation, dx, dy)`` (Hess et al. 2016, algorithm 3).

    ``levels[h]`` holds, per cell, the maximum of the finest grid over the ``2^h x 2^h`` cells
    starting there, so its score bounds every translation of the block from above.
    ``cells[a]`` are the query points rotated by rotation ``a`` in fine cells (x col, y row)
    at zero translation; translations cover ``[-window, window]`` cells. Returns
    ``(best_score, a, dx, dy)``; ``best_score`` stays ``min_score`` (and ``a`` is -1) when
    nothing reaches it.
    """
    n_levels = levels.shape[0]
    top = n_levels - 1
    step = 1 << top
    n_side = (2 * window) // step + 1
    n_rot = cells.shape[0]
    n_roots = n_rot * n_side * n_side
    root_score = np.empty(n_roots)
    root_a = np.empty(n_roots, dtype=np.int64)
    root_x = np.empty(n_roots, dtype=np.int64)
    root_y = np.empty(n_roots, dtype=np.int64)
    k = 0
    for a in range(n_rot):
        for ix in range(n_side):
            for iy in range(n_side):
                dx = -window + ix * step
                dy = -window + iy * step
                root_score[k] = _bound_at(levels[top], cells[a], dx, dy, step)
                root_a[k] = a
                root_x[k] = dx
                root_y[k] = dy
                k += 1
    order = np.argsort(-root_score)
    best = min_score
    ba = -1
    bx = 0
    by = 0
    cap = 4 * n_levels + 8
    st_s = np.empty(cap)
    st_a = np.empty(cap, dtype=np.int64)
    st_x = np.empty(cap, dtype=np.int64)
    st_y = np.empty(cap, dtype=np.int64)
    st_h = np.empty(cap, dtype=np.int64)
    for oi in range(n_roots):
        ri = order[oi]
        if root_score[ri] <= best:
            break
        sp = 0
        st_s[0] = root_score[ri]
        st_a[0] = root_a[ri]
        st_x[0] = root_x[ri]
        st_y[0] = root_y[ri]
        st_h[0] = top
        sp = 1
        while sp > 0:
            sp -= 1
            s = st_s[sp]
            if s <= best:
                continue
            a = st_a[sp]
            x0 = st_x[sp]
            y0 = st_y[sp]
            h = st_h[sp]
            if h == 0:
                best = s
                ba = a
                bx = x0
                by = y0
                continue
            half = 1 << (h - 1)
            cs = np.empty(4)
            cx = np.empty(4, dtype=np.int64)
            cy = np.empty(4, dtype=np.int64)
            m = 0
            for ox in range(2):
                for oy in range(2):
                    xx = x0 + ox * half
                    yy = y0 + oy * half
                    if xx > window or yy > window:
                        continue
                    cs[m] = _bound_at(levels[h - 1], cells[a], xx, yy, half)
                    cx[m] = xx
                    cy[m] = yy
                    m += 1
            # push the children in ascending score so the best is expanded first
            idx = np.argsort(cs[:m])
            for t in range(m):
                c = idx[t]
                if cs[c] > best:
                    st_s[sp] = cs[c]
                    st_a[sp] = a
                    st_x[sp] = cx[c]
                    st_y[sp] = cy[c]
                    st_h[sp] = h - 1
                    sp += 1
    return best, ba, bx, by


# --------------------------------------------------------------------------- helpers
def _as_xyt(p: Pose2) -> NDArray[np.float64]:
    return np.array([p.x, p.y, p.theta])


def _rotate_cov(cov: NDArray[np.float64], theta: float) -> NDArray[np.float64]:
    """A covariance of ``(x, y, theta)`` expressed in axes rotated by ``theta`` (world -> body)."""
    c, s = math.cos(theta), math.sin(theta)
    A = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return A @ cov @ A.T


def _information(cov: NDArray[np.float64], floor: tuple[float, float]) -> NDArray[np.float64]:
    cov = 0.5 * (cov + cov.T) + np.diag([floor[0] ** 2, floor[0] ** 2, floor[1] ** 2])
    info = np.linalg.inv(cov)
    return 0.5 * (info + info.T)


def _field_cells(query: NDArray[np.float64], thetas: NDArray[np.float64], x: float, y: float,
                 res: float) -> NDArray[np.int64]:
    """``(len(thetas), len(query), 2)`` cells (column, row) of a search field with cell ``res``
    that the query points fall in when rotated by each of ``thetas`` and moved by ``(x, y)``
    (the translation relative to the field's origin)."""
    c, s = np.cos(thetas)[:, None], np.sin(thetas)[:, None]
    cells = np.empty((len(thetas), len(query), 2), dtype=np.int64)
    cells[:, :, 0] = np.floor((c * query[:, 0] - s * query[:, 1] + x) / res)
    cells[:, :, 1] = np.floor((s * query[:, 0] + c * query[:, 1] + y) / res)
    return cells


def _voxel(points: NDArray[np.float64], spacing: float) -> NDArray[np.float64]:
    """One point (the first) per ``spacing`` square cell."""
    if len(points) == 0:
        return points
    keys = np.floor(points / spacing).astype(np.int64)
    keys -= keys.min(axis=0)
    _, first = np.unique(keys[:, 1] * (int(keys[:, 0].max()) + 1) + keys[:, 0], return_index=True)
    return points[np.sort(first)]


class _Cloud:
    """Reference points with normals and a KD-tree (one submap)."""

    __slots__ = ("points", "normals", "tree")

    def __init__(self, points: NDArray[np.float64], normals: NDArray[np.float64]) -> None:
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self.normals = np.ascontiguousarray(normals, dtype=np.float64)
        self.tree = cKDTree(self.points) if len(self.points) else None

    def __len__(self) -> int:
        return len(self.points)


@dataclass(slots=True, eq=False)
class _Keyframe:
    scan_index: int
    points: NDArray[np.float32]  # (M, 2) decimated, base frame
    normals: NDArray[np.float32]  # (M, 2) base frame
    normal_ok: NDArray[np.bool_]
    ranges: NDArray[np.float32]  # the full scan, for the grid
    scan_geometry: tuple[float, float, float, float]  # angle_min, increment, range_min, range_max
    path_length: float  # metres travelled to this keyframe


@dataclass(slots=True)
class _Stats:
    scans: int = 0
    keyframes: int = 0
    matched: int = 0
    matched_after_search: int = 0
    odometry_fallbacks: int = 0
    scans_without_points: int = 0
    scans_without_odometry: int = 0
    time_gaps: int = 0
    loop_attempts: int = 0
    loop_accepted: int = 0
    loop_rejected: dict[str, int] = field(default_factory=dict)
    loop_fates: dict[str, int] = field(default_factory=dict)
    external_constraints: int = 0
    optimizations: int = 0
    robust_optimizations: int = 0
    optimization_seconds: float = 0.0


# --------------------------------------------------------------------------- the SLAM
class GraphSlam:
    """Online pose-graph laser SLAM (see the module docstring for the method).

    Parameters
    ----------
    base_T_laser
        Where the laser sits on the robot.
    options
        :class:`GraphSlamOptions`.
    rng
        Accepted for the :class:`~seeknav.slam.scan_slam.ScanSlam` lifecycle; the method is
        deterministic and draws nothing.

    Examples
    --------
    >>> slam = GraphSlam(Pose2(), options=GraphSlamOptions(loop_closure=False))
    >>> from seeknav.sensors.laser import SICK_LMS200_1DEG
    >>> a = SICK_LMS200_1DEG.angles()
    >>> room = np.minimum(np.abs(3.0 / np.cos(a)), np.abs(2.0 / np.sin(a)))
    >>> slam.update(SICK_LMS200_1DEG.scan(room), Pose2()).is_close(Pose2())
    True
    >>> len(slam.trajectory()), slam.keyframe_count
    (1, 1)
    """

    def __init__(
        self,
        base_T_laser: Pose2 = Pose2(),
        *,
        options: GraphSlamOptions | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.base_T_laser = base_T_laser
        self.options = options or GraphSlamOptions()
        self.rng = rng
        self._graph = PoseGraph()
        self._keyframes: list[_Keyframe] = []
        self._scan_anchor: list[tuple[int, Pose2]] = []  # per scan: keyframe id, kf_T_base
        self._prev_odom: Pose2 | None = None
        self._prev_pose: Pose2 | None = None
        self._prev_stamp: float | None = None
        self._since_keyframe = (0.0, 0.0)
        self._path_length = 0.0
        self._closures: list[tuple[int, int]] = []  # (old, new) keyframes of the closures that became edges
        self._submap: _Cloud | None = None
        self._submap_field: tuple | None = None
        self._grid: OccupancyGrid | None = None
        self._grid_version = -1
        self._version = 0  # bumps when keyframe poses change
        self._opt_version = 0  # bumps when an optimization moves the keyframes
        self._pending = 0  # accepted closures not optimized yet
        self._pending_urgent = False  # one of them disagrees with the estimate (or is external)
        self._outlier_edges: frozenset[int] = frozenset()  # loop edges the last GNC rejected
        self._edges_at_optimization = 0  # edges in the graph at the last optimization
        self._last_optimized_keyframe = 0
        self._last_search_path = -math.inf
        self._field_cache: dict[int, tuple[int, _Cloud, tuple]] = {}
        self.loop_closures: list[LoopClosure] = []
        self.closure_log: list[tuple[int, int, str]] = []  # (i, j, fate) of every verified closure
        self._unconfirmed: list[LoopClosure] = []  # verified closures that would move the map, waiting
        self._stats = _Stats()

    # ------------------------------------------------------------------ public views
    @property
    def keyframe_count(self) -> int:
        return len(self._keyframes)

    @property
    def stats(self) -> dict:
        """Counts of what happened so far (scans, keyframes, matches, fallbacks, loop closures
        tried / accepted / rejected by reason, optimizations, and how many of them ran the
        robust kernel rather than least squares from the estimate)."""
        s = self._stats
        return {
            "scans": s.scans, "keyframes": s.keyframes, "matched": s.matched,
            "matched_after_search": s.matched_after_search, "odometry_fallbacks": s.odometry_fallbacks,
            "scans_without_points": s.scans_without_points, "scans_without_odometry": s.scans_without_odometry,
            "time_gaps": s.time_gaps, "loop_attempts": s.loop_attempts, "loop_accepted": s.loop_accepted,
            "loop_rejected": dict(s.loop_rejected), "loop_edges": dict(s.loop_fates),
            "loop_waiting": len(self._unconfirmed), "external_constraints": s.external_constraints,
            "optimizations": s.optimizations, "robust_optimizations": s.robust_optimizations,
            "optimization_seconds": round(s.optimization_seconds, 6),
        }

    def keyframe_poses(self) -> list[Pose2]:
        """``map_T_base`` of every keyframe, as currently estimated."""
        return [self._graph.nodes[k] for k in range(len(self._keyframes))]

    def keyframe_scan_indices(self) -> list[int]:
        """Which scan (0-based, in update order) each keyframe is."""
        return [kf.scan_index for kf in self._keyframes]

    def pose_graph(self) -> PoseGraph:
        """A copy of the pose graph (keyframe ids are consecutive from 0)."""
        return PoseGraph(nodes=dict(self._graph.nodes), edges=list(self._graph.edges))

    def trajectory(self) -> list[Pose2]:
        """``map_T_base`` of every scan so far, each attached to its keyframe."""
        self._flush()
        nodes = self._graph.nodes
        return [nodes[k] @ kf_T_base for k, kf_T_base in self._scan_anchor]

    def grid(self) -> OccupancyGrid:
        """The occupancy grid of the keyframes' scans at their current poses (cached)."""
        self._flush()
        if self._grid is not None and self._grid_version == self._version:
            return self._grid
        o = self.options
        grid = OccupancyGrid(resolution=o.grid_resolution, origin=(-1.0, -1.0), shape=(40, 40))
        for k, kf in enumerate(self._keyframes):
            amin, inc, rmin, rmax = kf.scan_geometry
            scan = LaserScan(ranges=kf.ranges.astype(np.float64), angle_min=amin, angle_increment=inc,
                             range_min=rmin, range_max=rmax)
            grid.integrate_scan(scan, self._graph.nodes[k] @ self.base_T_laser,
                               max_clear_range=min(o.max_clear_range, rmax))
        self._grid, self._grid_version = grid, self._version
        return grid

    # ------------------------------------------------------------------ the update
    def update(self, scan: LaserScan, odom_T_base: Pose2 | None) -> Pose2:
        """Add one scan with the odometry at its time; returns ``map_T_base`` now.

        ``odom_T_base`` may be ``None`` (no odometry yet): the prediction is then no motion,
        with the prior weakened and the correlative search always run.
        """
        o = self.options
        st = self._stats
        st.scans += 1
        index = len(self._scan_anchor)
        pts, normals, normal_ok = self._scan_points(scan)
        gap = (self._prev_stamp is not None and scan.stamp - self._prev_stamp > o.max_time_gap)
        self._prev_stamp = scan.stamp if math.isfinite(scan.stamp) else self._prev_stamp
        if gap:
            st.time_gaps += 1
        if odom_T_base is None:
            st.scans_without_odometry += 1
        if len(pts) < 10:
            st.scans_without_points += 1

        # -------- the first scan
        if not self._keyframes:
            pose = odom_T_base if odom_T_base is not None else Pose2()
            self._prev_odom, self._prev_pose = odom_T_base, pose
            self._add_keyframe(index, pose, scan, pts, normals, normal_ok, edge_info=None)
            self._scan_anchor.append((0, Pose2()))
            return pose

        # -------- prediction
        if odom_T_base is not None and self._prev_odom is not None:
            increment = self._prev_odom.between(odom_T_base)
            weak = False
        else:
            increment = Pose2()
            weak = True
        if odom_T_base is not None:
            self._prev_odom = odom_T_base
        predicted = self._prev_pose @ increment
        prior_cov = self._odometry_covariance(increment, self._prev_pose.theta, weak=weak)

        # -------- match against the local submap
        pose, cov, source = self._match_local(pts, predicted, prior_cov, force_search=weak)
        if source == "odometry":
            st.odometry_fallbacks += 1
        elif source == "search":
            st.matched_after_search += 1
            st.matched += 1
        else:
            st.matched += 1
        moved = self._prev_pose.between(pose)
        step = math.hypot(moved.x, moved.y)
        self._path_length += step
        dd, da = self._since_keyframe
        dd, da = dd + step, da + abs(moved.theta)
        self._prev_pose = pose
        last = len(self._keyframes) - 1
        submap_empty = self._submap is None or len(self._submap) < 10
        new_keyframe = (dd >= o.keyframe_distance or da >= o.keyframe_angle or submap_empty) and len(pts) >= 10
        if new_keyframe:
            kf_pose = self._graph.nodes[last]
            edge_cov = _rotate_cov(cov, pose.theta)
            self._add_keyframe(index, pose, scan, pts, normals, normal_ok,
                               edge_info=(kf_pose.between(pose), _information(edge_cov, o.edge_sigma_floor)))
            self._scan_anchor.append((last + 1, Pose2()))
            self._since_keyframe = (0.0, 0.0)
            if o.loop_closure:
                self._close_loops()
            return self._graph.nodes[last + 1]
        self._since_keyframe = (dd, da)
        self._scan_anchor.append((last, self._graph.nodes[last].between(pose)))
        return pose

    def add_loop_closure(self, i: int, j: int, i_T_j: Pose2, information: NDArray[np.float64], *,
                         optimize_now: bool = True) -> None:
        """Add an external constraint between keyframes ``i < j`` (e.g. from place recognition)
        as a robust loop edge, and optimize. It gets no verification: the robust kernel of
        the back end is what protects the map from a wrong one."""
        n = len(self._keyframes)
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(f"keyframes {i} and {j}: both must be in [0, {n}) and differ")
        if abs(i - j) == 1:
            raise ValueError("a loop closure must not join consecutive keyframes (those are front-end edges)")
        a, b = (i, j) if i < j else (j, i)
        meas = i_T_j if i < j else i_T_j.inverse()
        self._graph.add_edge(a, b, meas, np.asarray(information, dtype=float))
        self._stats.external_constraints += 1
        self._pending += 1
        self._pending_urgent = True
        if optimize_now:
            self.optimize()

    def _flush(self) -> None:
        if self._pending:
            self.optimize()

    def optimize(self) -> None:
        """Optimize the pose graph now (robust kernel of the options on the loop edges)."""
        urgent = self._pending_urgent or not self._pending
        self._pending = 0
        self._pending_urgent = False
        self._last_optimized_keyframe = len(self._keyframes) - 1
        if not self._graph.loop_edges():
            return
        o = self.options
        res = None
        if o.robust == "gnc":
            # least squares from the current estimate, without the edges the last GNC found to
            # be outliers; when a new closure disagreed, it stands only if afterwards every
            # edge is an inlier by GNC's own bound (then it is a minimum of GNC's truncated
            # cost too), otherwise GNC decides
            before = edge_chi2(self._graph) if urgent else None
            res = optimize(self._graph, robust="none", max_iterations=o.max_iterations,
                           skip_edges=self._outlier_edges)
            if urgent:
                # edges over the bound that the solution pushed there (a few of a thousand
                # inliers lie beyond a 99 % bound by chance: those say nothing), or new ones
                after = edge_chi2(self._graph, res.poses)
                pushed = (after > _CHI2_3DOF_99) & (before <= _CHI2_3DOF_99)
                pushed[self._edges_at_optimization:] = after[self._edges_at_optimization:] > _CHI2_3DOF_99
                pushed[list(self._outlier_edges)] = False
                if pushed.any():
                    self._stats.optimization_seconds += res.seconds
                    res = None
        if res is None:
            res = optimize(self._graph, robust=o.robust, kernel_width=o.kernel_width,
                           max_iterations=o.max_iterations, gnc_step=o.gnc_step)
            self._outlier_edges = frozenset(res.outliers)
            self._stats.robust_optimizations += 1
        self._edges_at_optimization = len(self._graph.edges)
        self._stats.optimizations += 1
        self._stats.optimization_seconds += res.seconds
        last = len(self._keyframes) - 1
        old_last = self._graph.nodes[last]
        self._graph.nodes.update(res.poses)
        # the current pose follows its keyframe
        k, kf_T_base = self._scan_anchor[-1]
        self._prev_pose = self._graph.nodes[k] @ kf_T_base
        del old_last
        self._opt_version += 1
        self._changed()

    # ------------------------------------------------------------------ internals
    def _changed(self) -> None:
        self._version += 1
        self._submap = None
        self._submap_field = None

    def _scan_points(self, scan: LaserScan):
        o = self.options
        p_laser = scan.points()
        if len(p_laser) == 0:
            empty = np.zeros((0, 2))
            return empty, empty, np.zeros(0, dtype=bool)
        p = self.base_T_laser.transform_points(p_laser)
        px, py = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
        # far from the scanner the beams spread apart: the neighbourhood grows with the range
        # so that it holds a few beams on either side (else far surfaces would get no normal)
        reach = np.hypot(p_laser[:, 0], p_laser[:, 1]) * abs(scan.angle_increment)
        radius = np.maximum(o.normal_radius, o.normal_beams * reach)
        nx, ny, ok = _normals(px, py, radius, 0.1)
        keep = _decimate(px, py, o.point_spacing)
        return p[keep], np.column_stack((nx, ny))[keep], ok[keep]

    def _odometry_covariance(self, increment: Pose2, heading: float, *, weak: bool) -> NDArray[np.float64]:
        o = self.options
        d = math.hypot(increment.x, increment.y)
        sxy = max(o.odom_sigma_xy_per_m * d, o.odom_sigma_floor[0])
        sth = max(o.odom_sigma_theta_per_m * d + o.odom_sigma_theta_per_rad * abs(increment.theta),
                  o.odom_sigma_floor[1])
        if weak:
            sxy, sth = 10.0 * sxy + o.search_xy, 10.0 * sth + o.search_theta
        return np.diag([sxy**2, sxy**2, sth**2])  # isotropic in xy: the same in any frame

    def _add_keyframe(self, index, pose, scan, pts, normals, normal_ok, *, edge_info) -> None:
        k = len(self._keyframes)
        self._keyframes.append(_Keyframe(
            scan_index=index, points=pts.astype(np.float32), normals=normals.astype(np.float32),
            normal_ok=normal_ok.copy(), ranges=scan.ranges.astype(np.float32),
            scan_geometry=(scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max),
            path_length=self._path_length,
        ))
        self._graph.add_node(k, pose)
        if edge_info is not None:
            meas, info = edge_info
            self._graph.add_edge(k - 1, k, meas, info)
        self._stats.keyframes += 1
        self._submap = None
        self._submap_field = None
        self._version += 1

    def _cloud(self, ids, frame: Pose2 | None = None, *, max_range: float = math.inf) -> _Cloud:
        """Normal-carrying points of keyframes ``ids`` (those within ``max_range`` of their
        keyframe) in the map frame (or in ``frame``)."""
        pts, nrm = [], []
        to_frame = None if frame is None else frame.inverse()
        for k in ids:
            kf = self._keyframes[k]
            sel = kf.normal_ok
            if math.isfinite(max_range):
                sel = sel & (np.hypot(kf.points[:, 0], kf.points[:, 1]) <= max_range)
            if not sel.any():
                continue
            pose = self._graph.nodes[k] if to_frame is None else to_frame @ self._graph.nodes[k]
            pts.append(pose.transform_points(kf.points[sel].astype(np.float64)))
            nrm.append(pose.rotate_vectors(kf.normals[sel].astype(np.float64)))
        if not pts:
            return _Cloud(np.zeros((0, 2)), np.zeros((0, 2)))
        return _Cloud(np.vstack(pts), np.vstack(nrm))

    def _local_submap(self) -> _Cloud:
        if self._submap is None:
            n = len(self._keyframes)
            self._submap = self._cloud(range(max(0, n - self.options.submap_keyframes), n))
        return self._submap

    # ------------------------------------------------------------------ point-to-line alignment
    def _refine(self, cloud: _Cloud, query: NDArray[np.float64], start: Pose2,
                prior: tuple[NDArray[np.float64], NDArray[np.float64]] | None, *,
                iterations: int = 30) -> MatchQuality | None:
        """Gauss-Newton on Cauchy-weighted point-to-line residuals from ``start`` (query
        points in their own frame, the cloud in the reference frame), with an optional
        Gaussian prior ``(mean xyt, information)`` on the pose."""
        o = self.options
        if cloud.tree is None or len(query) < 3:
            return None
        x = _as_xyt(start)
        q = np.ascontiguousarray(query, dtype=np.float64)
        qx0 = np.ascontiguousarray(q[:, 0])
        qy0 = np.ascontiguousarray(q[:, 1])
        scale = max(o.max_correspondence_distance / 2.0, 3.0 * o.sensor_sigma)
        final_scale = 3.0 * o.sensor_sigma
        prior_info = None if prior is None else prior[1]
        for _ in range(iterations):
            idx = self._associate(cloud, q, x)
            H, g, used, _ = _p2l_system(qx0, qy0, x[0], x[1], x[2], idx, cloud.points, cloud.normals,
                                        scale, o.sensor_sigma, o.inlier_distance)
            if used < 3:
                return None
            if prior is not None:
                e = x - prior[0]
                e[2] = wrap_angle(e[2])
                H = H + prior_info
                g = g + prior_info @ e
            try:
                dx = -np.linalg.solve(H + 1e-9 * np.eye(3), g)
            except np.linalg.LinAlgError:
                return None
            x = x + dx
            settled = abs(dx[0]) < 1e-4 and abs(dx[1]) < 1e-4 and abs(dx[2]) < 1e-4
            if settled and scale <= final_scale:
                break
            # anneal the kernel towards the sensor noise as the alignment settles
            scale = max(0.5 * scale, final_scale)
        # quality at the solution: the inliers, unweighted
        idx = self._associate(cloud, q, x)
        _, _, n_in, sse = _p2l_system(qx0, qy0, x[0], x[1], x[2], idx, cloud.points, cloud.normals,
                                      0.0, 1.0, o.inlier_distance)
        if n_in < 4:
            return MatchQuality(Pose2(*x), np.full((3, 3), np.inf), n_in / len(query), n_in, math.inf)
        rms = math.sqrt(sse / n_in)
        sigma = max(rms, o.sensor_sigma)
        H, _, _, _ = _p2l_system(qx0, qy0, x[0], x[1], x[2], idx, cloud.points, cloud.normals,
                                 0.0, sigma, o.inlier_distance)
        if prior is not None:
            H = H + prior_info
        vals, vecs = np.linalg.eigh(0.5 * (H + H.T))
        cov = (vecs / np.maximum(vals, 1e-12)) @ vecs.T
        return MatchQuality(Pose2(*x), cov, n_in / len(query), n_in, rms)

    def _associate(self, cloud: _Cloud, q: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.int64]:
        c, s = math.cos(x[2]), math.sin(x[2])
        moved = q @ np.array([[c, s], [-s, c]]) + x[:2]
        _, idx = cloud.tree.query(moved, distance_upper_bound=self.options.max_correspondence_distance)
        return idx

    # ------------------------------------------------------------------ correlative search
    def _search_field(self, cloud: _Cloud, margin: float):
        """The branch-and-bound grids of a cloud: likelihood field at ``loop_resolution`` of its
        points and of the surfaces between neighbouring ones (:func:`_fill_surfaces`), and its
        max-pooled levels (Hess et al. 2016, precomputation grids)."""
        o = self.options
        res = o.loop_resolution
        lo = cloud.points.min(axis=0) - margin
        hi = cloud.points.max(axis=0) + margin
        shape = (int(math.ceil((hi[1] - lo[1]) / res)) + 1, int(math.ceil((hi[0] - lo[0]) / res)) + 1)
        filled = _fill_surfaces(cloud.points, cloud.normals, 0.5 * res, o.max_correspondence_distance,
                                math.cos(math.radians(20.0)))
        pts = np.vstack((cloud.points, filled)) if len(filled) else cloud.points
        flat = np.unique(np.floor((pts[:, 1] - lo[1]) / res).astype(np.int64) * shape[1]
                         + np.floor((pts[:, 0] - lo[0]) / res).astype(np.int64))
        cells = np.column_stack((flat % shape[1], flat // shape[1]))
        sigma = 2.0 * o.sensor_sigma + 0.5 * res
        # beyond 4 sigma the likelihood is below 4e-4 of its peak: left at zero
        radius = max(1, int(math.ceil(min(0.5, 4.0 * sigma) / res)))
        base = _splat_likelihood(np.ascontiguousarray(cells[:, 1]), np.ascontiguousarray(cells[:, 0]),
                                 shape[0], shape[1], res, sigma, radius)
        return _max_pyramid(base, 7), (float(lo[0]), float(lo[1]))

    def _correlative(self, cloud: _Cloud, fieldgrids, query: NDArray[np.float64], guess: Pose2,
                     window_xy: float, window_theta: float, min_score: float) -> tuple[float, Pose2 | None]:
        """Branch-and-bound search of the pose of the query points (their own frame) in the
        cloud's frame within ``window_xy`` / ``window_theta`` of ``guess``; returns the mean
        likelihood of the best pose and the pose (``None`` when below ``min_score``)."""
        o = self.options
        res = o.loop_resolution
        levels, (ox, oy) = fieldgrids
        if len(query) == 0:
            return 0.0, None
        reach = float(np.percentile(np.hypot(query[:, 0], query[:, 1]), 95))
        dtheta = max(math.acos(max(-1.0, 1.0 - res * res / (2.0 * max(reach, res) ** 2))), math.radians(0.1))
        n_half = max(0, int(math.ceil(window_theta / dtheta)))
        thetas = guess.theta + dtheta * np.arange(-n_half, n_half + 1)
        window = max(1, int(math.ceil(window_xy / res)))
        cells = _field_cells(query, thetas, guess.x - ox, guess.y - oy, res)
        best, a, dx, dy = _branch_and_bound(levels, cells, window, min_score * len(query))
        if a < 0:
            return best / len(query), None
        return best / len(query), Pose2(guess.x + dx * res, guess.y + dy * res, thetas[a])

    # ------------------------------------------------------------------ front end
    def _match_local(self, pts, predicted: Pose2, prior_cov, *, force_search: bool):
        o = self.options
        cloud = self._local_submap()
        if len(pts) < 10 or len(cloud) < 10:
            return predicted, prior_cov, "odometry"
        prior = (_as_xyt(predicted), np.linalg.inv(prior_cov))
        fit = None if force_search else self._refine(cloud, pts, predicted, prior)
        if fit is not None and fit.fit >= o.min_fit:
            return fit.pose, fit.covariance, "match"
        # the correlative search around the prediction seeds the refinement
        if self._submap_field is None:
            self._submap_field = self._search_field(cloud, margin=0.5)
        xy = o.search_xy if not force_search else max(o.search_xy, 3.0 * math.sqrt(prior_cov[0, 0]))
        th = o.search_theta if not force_search else max(o.search_theta, min(math.pi, 3.0 * math.sqrt(prior_cov[2, 2])))
        query = _voxel(pts, o.loop_query_spacing)
        score, seed = self._correlative(cloud, self._submap_field, query, predicted, xy, th, 0.3)
        candidates = [fit] if fit is not None else []
        if seed is not None:
            weak_prior = (_as_xyt(seed), np.linalg.inv(prior_cov) * 1e-2)
            refined = self._refine(cloud, pts, seed, weak_prior)
            if refined is not None:
                candidates.append(refined)
        best = max(candidates, key=lambda m: m.fit, default=None)
        if best is not None and best.fit >= o.min_fit:
            return best.pose, best.covariance, "search"
        return predicted, prior_cov, "odometry"

    # ------------------------------------------------------------------ loop closure
    def _loop_windows(self, ids: NDArray[np.int64], path_j: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Search-window half-widths ``(xy, theta)`` for closing the loop to each keyframe of ``ids``.

        The window is the uncertainty of the newest keyframe relative to the candidate, which
        grows with the travel that separates them in the pose graph: along the trajectory, or
        through an accepted closure, where two stretches of front-end drift meet: the travel
        since the closure's new keyframe and the travel between its old keyframe and the
        candidate (the larger of the two counts; on a revisit both grow together). A closure
        within a room that the robot only just entered says nothing about how far it is from
        places it left long ago, so it does not shrink their windows; and a place the graph
        ties closely is searched in a small window, where a large one would let aliases in.
        """
        o = self.options
        kf = self._keyframes
        path_k = np.array([kf[i].path_length for i in ids], dtype=float)
        since = path_j - path_k
        if self._closures:
            old_path = np.array([kf[i].path_length for i, _ in self._closures], dtype=float)
            new_path = np.array([kf[j].path_length for _, j in self._closures], dtype=float)
            through = np.maximum((path_j - new_path)[None, :], np.abs(old_path[None, :] - path_k[:, None]))
            since = np.minimum(since, through.min(axis=1))
        return (np.minimum(o.loop_max_window_xy, o.loop_window_xy + o.loop_window_growth_xy * since),
                np.minimum(o.loop_max_window_theta, o.loop_window_theta + o.loop_window_growth_theta * since))

    def _selection_radius(self, path_j: float) -> float:
        """The front end's own uncertainty since its latest correction (any accepted closure):
        candidates are looked for within it (plus the overlap distance) even where the graph
        ties them more closely, since where the graph is wrong the candidate is too."""
        o = self.options
        since = path_j - (self._keyframes[self._closures[-1][1]].path_length if self._closures else 0.0)
        return min(o.loop_max_window_xy, o.loop_window_xy + o.loop_window_growth_xy * since)

    def _close_loops(self) -> None:
        o = self.options
        j = len(self._keyframes) - 1
        if o.loop_max_candidates == 0 or j < 2:
            return
        path_j = self._keyframes[j].path_length
        if path_j - self._last_search_path < o.loop_search_distance:
            self._maybe_optimize(j)
            return
        self._last_search_path = path_j
        # keyframes closer than the typical range of the scans see the same surfaces
        pts_j = self._keyframes[j].points
        typical = float(np.median(np.hypot(pts_j[:, 0], pts_j[:, 1]))) if len(pts_j) else 0.0
        overlap = max(o.loop_overlap_distance, o.loop_overlap_range_fraction * typical)
        cur = self._graph.nodes[j]
        first_recent = j - max(o.submap_keyframes, o.loop_query_keyframes)
        ids = [k for k in range(0, max(0, first_recent)) if path_j - self._keyframes[k].path_length >= o.loop_min_travel]
        if not ids:
            self._maybe_optimize(j)
            return
        pos = np.array([[self._graph.nodes[k].x, self._graph.nodes[k].y] for k in ids])
        d = np.hypot(pos[:, 0] - cur.x, pos[:, 1] - cur.y)
        near = np.flatnonzero(d <= o.loop_max_window_xy + overlap)
        ids, d = [ids[t] for t in near], d[near]
        windows_xy, windows_theta = self._loop_windows(np.asarray(ids, dtype=np.int64), path_j)
        selection = self._selection_radius(path_j)
        order = np.argsort(d, kind="stable")
        chosen: list[int] = []
        windows: dict[int, tuple[float, float]] = {}
        for t in order:
            if d[t] > max(windows_xy[t], selection) + overlap:
                continue
            k = ids[t]
            if all(abs(k - c) > 2 * o.loop_candidate_halfwidth + 1 for c in chosen):
                chosen.append(k)
                windows[k] = (float(windows_xy[t]), float(windows_theta[t]))
                if len(chosen) >= o.loop_max_candidates:
                    break
        if not chosen:
            self._maybe_optimize(j)
            return
        query = self._loop_query(j)
        self._expire_unconfirmed(path_j)
        urgent = self._corroborate(j, query, cur, path_j)
        for i in chosen:
            result = self._attempt(i, j, query, cur, *windows[i])
            if not result.accepted:
                continue
            r = result.i_T_j.between(self._graph.nodes[i].between(cur))
            e = np.array([r.x, r.y, r.theta])
            moves_map = float(e @ result.information @ e) > _CHI2_3DOF_99
            if not moves_map or result.score >= o.loop_strong_score or o.loop_corroboration == 0:
                # it agrees with the estimate (it cannot bend the map), or the match is strong
                self._add_closure(result, "added")
                urgent |= moves_map
                continue
            agree = [u for u in self._unconfirmed if self._same_stretch(u, result) and self._consistent(u, result)]
            if agree:
                for u in agree:
                    self._unconfirmed.remove(u)
                    self._add_closure(u, "corroborated")
                self._add_closure(result, "corroborated")
                urgent = True
            else:
                self._unconfirmed.append(result)
        if urgent:
            self._pending_urgent = True
            self.optimize()
        else:
            self._maybe_optimize(j)

    def _loop_query(self, j: int) -> NDArray[np.float64]:
        """The query of a loop-closure search from keyframe ``j``: the points of the latest
        ``loop_query_keyframes`` keyframes up to ``j`` (within ``loop_max_range``) in the frame
        of ``j``, decimated to ``loop_query_spacing``."""
        o = self.options
        cur = self._graph.nodes[j]
        parts = []
        for k in range(max(0, j - o.loop_query_keyframes + 1), j + 1):
            kf = self._keyframes[k]
            near = kf.points[np.hypot(kf.points[:, 0], kf.points[:, 1]) <= o.loop_max_range]
            parts.append(cur.between(self._graph.nodes[k]).transform_points(near.astype(np.float64)))
        return _voxel(np.vstack(parts) if parts else np.zeros((0, 2)), o.loop_query_spacing)

    def _attempt(self, i: int, j: int, query: NDArray[np.float64], map_T_j: Pose2,
                 window_xy: float, window_theta: float) -> LoopClosure:
        """:meth:`_verify` one candidate, recorded in :attr:`loop_closures` and the counts."""
        result = self._verify(i, j, query, map_T_j, window_xy, window_theta)
        self.loop_closures.append(result)
        self._stats.loop_attempts += 1
        if not result.accepted:
            self._reject(result.reason)
        return result

    def _reject(self, reason: str) -> None:
        self._stats.loop_rejected[reason] = self._stats.loop_rejected.get(reason, 0) + 1

    def _add_closure(self, result: LoopClosure, fate: str) -> None:
        """Make a verified closure an edge of the graph."""
        self._graph.add_edge(result.i, result.j, result.i_T_j, result.information)
        self._stats.loop_accepted += 1
        self._stats.loop_fates[fate] = self._stats.loop_fates.get(fate, 0) + 1
        self.closure_log.append((result.i, result.j, fate))
        self._pending += 1
        self._closures.append((result.i, result.j))

    def _expire_unconfirmed(self, path_j: float) -> None:
        """Drop the closures that waited ``loop_corroboration`` metres for a second match in vain."""
        keep = []
        for u in self._unconfirmed:
            if path_j - self._keyframes[u.j].path_length <= self.options.loop_corroboration:
                keep.append(u)
            else:
                self._reject("uncorroborated")
                self.closure_log.append((u.i, u.j, "uncorroborated"))
        self._unconfirmed = keep

    def _corroborate(self, j: int, query: NDArray[np.float64], map_T_j: Pose2, path_j: float) -> bool:
        """Look for the second match of each waiting closure: where it says the newest keyframe
        is (its correction carried along the front end), match the newest query against the old
        keyframe nearest to that place, in the window of a fresh closure. A true closure's
        place shows the same surfaces again; an alias's does not. Returns whether an edge was
        added."""
        o = self.options
        added = False
        for w in list(self._unconfirmed):
            if w.j == j:
                continue
            nodes = self._graph.nodes
            claimed = (nodes[w.i] @ w.i_T_j) @ nodes[w.j].between(map_T_j)  # map_T_j if w is true
            path_i = self._keyframes[w.i].path_length
            ids = [k for k in range(len(self._keyframes))
                   if abs(self._keyframes[k].path_length - path_i) <= o.loop_corroboration
                   and path_j - self._keyframes[k].path_length >= o.loop_min_travel]
            if not ids:
                continue
            pos = np.array([[nodes[k].x, nodes[k].y] for k in ids])
            i = ids[int(np.argmin(np.hypot(pos[:, 0] - claimed.x, pos[:, 1] - claimed.y)))]
            result = self._attempt(i, j, query, claimed, o.loop_window_xy, o.loop_window_theta)
            if not (result.accepted and self._consistent(w, result)):
                continue
            self._unconfirmed.remove(w)
            self._add_closure(w, "corroborated")
            self._add_closure(result, "corroborated")
            added = True
        return added

    def _same_stretch(self, a: LoopClosure, b: LoopClosure) -> bool:
        """Whether two closures tie to the same stretch of the old trajectory (within
        ``loop_corroboration`` metres of travel): only there does the current map place their
        old keyframes consistently enough to compare them."""
        kf = self._keyframes
        return abs(kf[a.i].path_length - kf[b.i].path_length) <= self.options.loop_corroboration

    def _consistent(self, a: LoopClosure, b: LoopClosure) -> bool:
        """Whether two verified closures imply the same place for the newer one's keyframe.

        ``a`` places its keyframe ``a.j`` on the old map (at ``map_T_i @ i_T_j``); the front end
        carries that to ``b.j``; ``b`` places ``b.j`` on the old map directly. Two independent
        matches of a true revisit agree up to the front end's drift between them; an aliased
        match (a corridor, a repeated room) and a true one, or two aliased ones, do not.
        """
        o = self.options
        nodes = self._graph.nodes
        via_a = (nodes[a.i] @ a.i_T_j) @ nodes[a.j].between(nodes[b.j])
        via_b = nodes[b.i] @ b.i_T_j
        d = via_a.between(via_b)
        travel = abs(self._keyframes[b.j].path_length - self._keyframes[a.j].path_length)
        return (math.hypot(d.x, d.y) <= o.loop_consistency_xy + o.loop_window_growth_xy * travel
                and abs(d.theta) <= o.loop_consistency_theta + o.loop_window_growth_theta * travel)

    def _maybe_optimize(self, j: int) -> None:
        if self._pending and j - self._last_optimized_keyframe >= self.options.optimize_every:
            self.optimize()

    def _visible(self, ids, map_T_frame: Pose2, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which ``points`` (in ``frame``) keyframes ``ids`` could have seen: along a beam
        with a return, not farther than that return (plus ``max_correspondence_distance``).
        A point behind a wall, beyond the range or outside the field of view of all of them
        says nothing about a match against their surfaces."""
        seen = np.zeros(len(points), dtype=bool)
        tol = self.options.max_correspondence_distance
        for k in ids:
            kf = self._keyframes[k]
            amin, inc, rmin, rmax = kf.scan_geometry
            frame_T_laser = map_T_frame.between(self._graph.nodes[k]) @ self.base_T_laser
            p = frame_T_laser.inverse().transform_points(points)
            rho = np.hypot(p[:, 0], p[:, 1])
            beam = np.rint((np.arctan2(p[:, 1], p[:, 0]) - amin) / inc).astype(np.int64)
            inside = (beam >= 0) & (beam < len(kf.ranges))
            r = np.full(len(points), np.nan, dtype=np.float32)
            r[inside] = kf.ranges[beam[inside]]
            with np.errstate(invalid="ignore"):
                hit = (r > rmin) & (r < rmax)
                seen |= hit & (rho <= r + tol)
        return seen

    def _verify(self, i: int, j: int, query: NDArray[np.float64], map_T_j: Pose2,
                window_xy: float, window_theta: float) -> LoopClosure:
        """Correlative search of keyframe ``j``'s query cloud against keyframe ``i``'s
        neighbourhood, point-to-line refinement, strict acceptance; adds the edge if accepted."""
        o = self.options
        n = len(self._keyframes)
        h = o.loop_candidate_halfwidth
        map_T_i = self._graph.nodes[i]
        # the neighbourhood of i in i's frame hardly changes when the graph is optimized:
        # its search grids are kept for the latest candidates
        cached = self._field_cache.pop(i, None)
        if cached is not None:
            cloud, fieldgrids = cached[1], cached[2]
        else:
            cloud = self._cloud(range(max(0, i - h), min(n, i + h + 1)), frame=map_T_i, max_range=o.loop_max_range)
            fieldgrids = self._search_field(cloud, margin=0.5) if len(cloud) >= o.loop_min_inliers else None
        self._field_cache[i] = (self._opt_version, cloud, fieldgrids)
        while len(self._field_cache) > _FIELD_CACHE:
            self._field_cache.pop(next(iter(self._field_cache)))
        if len(cloud) < o.loop_min_inliers or len(query) < o.loop_min_inliers:
            return LoopClosure(i, j, None, False, "too_few_points")
        guess = map_T_i.between(map_T_j)  # i_T_j from the current estimate
        ids = range(max(0, i - h), min(n, i + h + 1))
        # the place the estimate predicts first (the window of a fresh closure): there a
        # partial overlap's true place wins over an alias farther off that puts more of the
        # query, points the candidate never saw, on some surface; the whole window only when
        # that fails
        if window_xy > o.loop_window_xy:
            near = self._match_candidate(i, j, ids, cloud, fieldgrids, query, guess,
                                         o.loop_window_xy, min(window_theta, o.loop_window_theta))
            if near.accepted:
                return near
        return self._match_candidate(i, j, ids, cloud, fieldgrids, query, guess, window_xy, window_theta)

    def _match_candidate(self, i: int, j: int, ids, cloud: _Cloud, fieldgrids, query: NDArray[np.float64],
                         guess: Pose2, window_xy: float, window_theta: float) -> LoopClosure:
        """The correlative search of ``query`` against keyframe ``i``'s neighbourhood ``ids``
        (its ``cloud`` and search grids) within the window around ``guess``, and the strict
        acceptance of :meth:`_verify`."""
        o = self.options
        map_T_i = self._graph.nodes[i]
        # the scores count against the query points that the candidate's scans could have seen:
        # the B&B bound is the least total a passing match can have
        # (a higher bound first prunes far more; the optimum above it is the optimum overall)
        floor = o.loop_min_score * o.loop_min_visible_fraction
        raw, seed = self._correlative(cloud, fieldgrids, query, guess, window_xy, window_theta,
                                      max(floor, 0.5 * o.loop_min_score))
        if seed is None and floor < 0.5 * o.loop_min_score:
            raw, seed = self._correlative(cloud, fieldgrids, query, guess, window_xy, window_theta, floor)
        if seed is None:
            return LoopClosure(i, j, None, False, "score", score=raw)
        seen = self._visible(ids, map_T_i, seed.transform_points(query))
        visible = int(np.count_nonzero(seen))
        if visible < max(o.loop_min_inliers, o.loop_min_visible_fraction * len(query)):
            return LoopClosure(i, j, seed, False, "overlap", score=raw)
        score = raw * len(query) / visible
        if score < o.loop_min_score:
            return LoopClosure(i, j, seed, False, "score", score=score)
        # the refinement uses the visible points only: the others have no true counterpart
        # in the candidate's surfaces, only wrong ones within the correspondence distance
        fit = self._refine(cloud, query[seen], seed, None)
        if fit is None:
            return LoopClosure(i, j, None, False, "inliers", score=score)
        if fit.inliers < o.loop_min_inlier_fraction * visible:
            return LoopClosure(i, j, fit.pose, False, "inliers", score=score, fit=fit.fit)
        if fit.pose.distance_to(seed) > o.loop_max_refine_shift or abs(wrap_angle(fit.pose.theta - seed.theta)) > o.loop_max_refine_turn:
            return LoopClosure(i, j, fit.pose, False, "unstable", score=score, fit=fit.fit)
        cov = fit.covariance
        sxy = math.sqrt(max(np.linalg.eigvalsh(cov[:2, :2]).max(), 0.0))
        sth = math.sqrt(max(cov[2, 2], 0.0))
        if not (sxy <= o.loop_max_sigma_xy and sth <= o.loop_max_sigma_theta):
            return LoopClosure(i, j, fit.pose, False, "covariance", score=score, fit=fit.fit)
        # a match that equally good translations surround (a corridor, a repeated structure)
        # is weak along them: its edge is too, so that it cannot bend the map that way
        cov = cov.copy()
        cov[:2, :2] += self._ambiguity(fieldgrids, query[seen], fit.pose, min(window_xy, o.loop_ambiguity_radius))
        info = _information(_rotate_cov(cov, fit.pose.theta), o.loop_edge_sigma_floor)
        return LoopClosure(i, j, fit.pose, True, "accepted", score=score, fit=fit.fit, information=info)

    def _ambiguity(self, fieldgrids, query: NDArray[np.float64], pose: Pose2, radius: float) -> NDArray[np.float64]:
        """``(2, 2)`` spread (m², the cloud's frame) of the translations of ``query`` placed at
        ``pose`` that score nearly as well on the search field as ``pose`` itself
        (at most ``loop_ambiguity_points`` below the best within ``radius``), beyond the
        optimum's own peak: zero for a match that only one place fits, large along a corridor."""
        o = self.options
        res = o.loop_resolution
        levels, (ox, oy) = fieldgrids
        cells = _field_cells(query, np.array([pose.theta]), pose.x - ox, pose.y - oy, res)[0]
        basin = 2.0 * (2.0 * o.sensor_sigma + 0.5 * res) / res  # twice the likelihood field's width, cells
        m = _equal_scores_moment(levels[0], cells, max(1, int(round(radius / res))), basin,
                                 o.loop_ambiguity_points)
        return res * res * np.array([[m[0], m[1]], [m[1], m[2]]])
