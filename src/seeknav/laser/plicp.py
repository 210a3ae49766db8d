"""PLICP: point-to-line ICP scan matching with Censi's closed-form step (Censi 2008).

:func:`plicp` aligns a *current* scan to a *reference* scan and returns ``ref_T_cur``, the
pose of the current scan's laser frame in the reference scan's laser frame, so that
``ref_T_cur.transform_points(cur.points())`` falls on the reference scan's surfaces.

Each iteration

1. moves the current points into the reference frame with the estimate;
2. finds, for each point, the closest reference point ``j1`` and the closer of its two
   neighbours in the scan, ``j2`` (the segment ``j1 j2`` is the local surface; the reference
   points are first averaged with their neighbours on the same surface, since a line through
   two raw readings a centimetre apart takes their range noise as its tilt and biases the
   rotation). The search
   uses the reference scan's angular order, as csm does: it starts at the beam whose bearing
   is the point's bearing and walks outwards until ``(2 / pi) |p| dphi`` (at most
   ``|p| sin(dphi)``, a lower bound on the distance of any further beam's reading) exceeds
   the best distance found (exact nearest neighbour, a few beams per point);
3. trims outliers: correspondences farther than ``max_correspondence_dist`` are dropped,
   then those beyond ``adaptive_mult`` times the ``adaptive_order`` quantile of the
   point-to-line distances, keeping at most ``trim_fraction`` of them (csm's adaptive
   trimming);
4. solves ``min sum_i (n_i . (R q_i + t - p_i))^2`` over ``(t, R)`` *exactly*: with
   ``x = (t_x, t_y, cos th, sin th)`` the cost is quadratic, ``x^T M x + g^T x``, under
   ``x_3^2 + x_4^2 = 1``; a Lagrange multiplier turns it into a quartic in the multiplier,
   whose largest real root gives the global minimum (Censi 2008, section IV).

It stops when the step is below ``epsilon_xy`` / ``epsilon_theta``, or when the estimate
returns to where it was two iterations earlier (a limit cycle: the correspondences flip
between two sets, so no further iteration changes anything). The covariance is the
Hessian estimate ``sigma^2 (J^T J)^{-1}`` of the point-to-line residuals at the solution
(Bengtsson & Baerveldt 2003), ``sigma^2`` their variance: along a corridor, where the walls
do not constrain the motion, the variance of that direction is large.

:func:`match_scans` checks the PLICP fit from the initial guess against the reference scan's
free space (a current point in front of what the reference laser measured along its bearing
contradicts the alignment; points the reference could not see say nothing, so the check
adapts to the scans' overlap). Only an inconsistent fit triggers a coarse correlative search
(Olson 2009): a grid of rotations and translations around the guess is scored on a
likelihood lookup of the reference scan, and PLICP is refined from the best, well-separated
cells until one fit is consistent. These *hypotheses* run on a thinned current scan (about
200 points) to a loose convergence test. The fit kept is then *polished* on all the points:
PLICP from it once more, each point's line taken from the closer reference segment (so the
point-to-reference distance is continuous in the pose) and the hard trimming replaced by
Cauchy weights ``1 / (1 + (d / s)^2)`` (iteratively reweighted least squares, each step
still Censi's exact solution). Trimmed PLICP has many nearby fixed points (the kept set and
the lines jump as the estimate moves, so runs from different starts stop a degree or a few
centimetres apart on the same surfaces); the robust cost is continuous, so runs that reached
the same basin end at the same pose. A consistent first fit is finished by plain trimmed
PLICP on all the points and kept unless the polish moves it by more than 3 cm or 0.5 degrees
(it then stopped short of its basin's bottom, and the polished fit, judged again, replaces
it): the weighted polish is slightly biased (replayed over a simulated exploration at 10 Hz
it turned 0.01 to 0.05 degrees per scan too far on average, trimmed PLICP 0.0015), which
laser odometry at the sensor's rate would integrate. This widens the basin of convergence to
the 0.3 m / 15 degree errors of key-scan odometry at about the cost of two PLICP runs where
no search is needed.

Hot loops are compiled with numba (``cache=True``); the first call compiles them.

References
----------
.. [1] A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.
.. [2] O. Bengtsson, A.-J. Baerveldt, "Robot localization based on scan-matching:
   estimating the covariance matrix for the IDC algorithm", Robotics and Autonomous Systems
   43(1), 2003.
.. [3] E. Olson, "Real-time correlative scan matching", ICRA 2009.
.. [4] D. Hähnel, W. Burgard, D. Fox, S. Thrun, "An efficient FastSLAM algorithm for
   generating maps of large-scale cyclic environments from raw laser range measurements",
   IROS 2003.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numba
import numpy as np
from numpy.typing import NDArray

from seeknav.geometry import Pose2
from seeknav.laser.errors import ScanMatchFailed
from seeknav.sensors.laser import LaserScan

__all__ = ["ScanMatchResult", "PLICPOptions", "plicp", "match_scans"]

_STATUS = {0: "not_converged", 1: "converged", 2: "too_few_correspondences", 3: "singular"}


# --------------------------------------------------------------------------- options and result
@dataclass(frozen=True, slots=True)
class PLICPOptions:
    """Parameters of :func:`plicp` (csm's names where csm has them).

    Parameters
    ----------
    max_iterations
        Iterations at most.
    max_correspondence_dist
        Correspondences farther than this (metres, point to closest reference point) are
        dropped.
    trim_fraction
        At most this fraction of the correspondences (the closest) is kept.
    adaptive_order, adaptive_mult
        Correspondences beyond ``adaptive_mult`` times the ``adaptive_order`` quantile of the
        point-to-line distances are dropped (never those closer than half of
        ``close_tolerance``).
    epsilon_xy, epsilon_theta
        Convergence: a step below both (metres, radians) ends the iterations.
    min_points
        A scan with fewer valid readings than this is not matched.
    min_correspondence_fraction
        Fewer correspondences than this fraction of the current scan's valid points (and
        fewer than ``min_points``) is a failure.
    max_neighbor_gap, neighbor_gap_beams
        ``j1`` and ``j2`` make a segment only if they are closer than
        ``max(max_neighbor_gap, neighbor_gap_beams * r * angle_increment)`` metres.
    sigma_floor
        Lower bound of the residual standard deviation used in the covariance, metres.
    close_tolerance
        A current point whose point-to-line distance is below this (metres) counts in the
        result's ``close_fraction``, the consensus that ranks hypotheses.
    smoothing_beams, smoothing_max_jump
        Each reference point is averaged with the reference points within ``smoothing_beams``
        beams on either side that lie within ``smoothing_max_jump`` metres of it (0 beams: no
        smoothing). A line through two raw neighbouring readings takes their range noise as
        its orientation (1 cm of noise on beams 1 cm apart tilts it by tens of degrees), which
        biases the rotation: on simulated URG-04LX scans with 1 cm noise, turning 3.4 degrees
        per scan, PLICP fell short by 0.035 degrees per scan unsmoothed, by 0.003 smoothed.
        On a straight surface the average stays on it; an edge is not blurred.
    """

    max_iterations: int = 40
    max_correspondence_dist: float = 0.5
    trim_fraction: float = 0.95
    adaptive_order: float = 0.7
    adaptive_mult: float = 3.0
    epsilon_xy: float = 1e-4
    epsilon_theta: float = 1e-4
    min_points: int = 10
    min_correspondence_fraction: float = 0.2
    max_neighbor_gap: float = 0.3
    neighbor_gap_beams: float = 5.0
    sigma_floor: float = 0.005
    close_tolerance: float = 0.05
    smoothing_beams: int = 2
    smoothing_max_jump: float = 0.1

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.max_correspondence_dist > 0:
            raise ValueError(f"max_correspondence_dist must be > 0, got {self.max_correspondence_dist}")
        if not 0 < self.trim_fraction <= 1:
            raise ValueError(f"trim_fraction must be in (0, 1], got {self.trim_fraction}")
        if not 0 < self.adaptive_order <= 1 or not self.adaptive_mult > 0:
            raise ValueError("adaptive_order must be in (0, 1] and adaptive_mult > 0")
        if self.min_points < 3:
            raise ValueError(f"min_points must be >= 3, got {self.min_points}")
        if self.smoothing_beams < 0 or not self.smoothing_max_jump > 0:
            raise ValueError("smoothing_beams must be >= 0 and smoothing_max_jump > 0")


DEFAULT_OPTIONS = PLICPOptions()


@dataclass(frozen=True, slots=True, eq=False)
class ScanMatchResult:
    """What a scan match found, and whether it can be trusted.

    Attributes
    ----------
    ref_T_cur
        Pose of the current scan's laser frame in the reference scan's laser frame.
    covariance
        ``(3, 3)`` covariance of ``(x, y, theta)`` of ``ref_T_cur`` (m^2, m rad, rad^2).
        Infinite entries where the scans do not constrain a direction (fewer than 3 inliers).
    converged
        True when the match converged with enough correspondences; False otherwise, with
        ``reason`` saying why.
    reason
        ``"converged"``, ``"too_few_points"``, ``"too_few_correspondences"``,
        ``"not_converged"`` (the iterations ran out), ``"singular"`` (no unique step) or
        ``"poor_fit"`` (:func:`match_scans` found no hypothesis that fits).
    iterations
        PLICP iterations run (summed over hypotheses and polishing runs in :func:`match_scans`).
    n_inliers
        Correspondences kept at the solution.
    inlier_fraction
        ``n_inliers`` over the current scan's valid points.
    rms_error
        Root mean square point-to-line distance of the inliers, metres.
    initial_guess
        The ``ref_T_cur`` the match started from.
    close_fraction
        Fraction of the current scan's valid points within ``close_tolerance`` of a
        reference segment at the solution (the consensus).
    hypotheses
        How many starting points were tried (1 for :func:`plicp`).
    """

    ref_T_cur: Pose2
    covariance: NDArray[np.float64]
    converged: bool
    reason: str
    iterations: int
    n_inliers: int
    inlier_fraction: float
    rms_error: float
    initial_guess: Pose2
    close_fraction: float = 0.0
    hypotheses: int = field(default=1)

    def raise_if_failed(self) -> "ScanMatchResult":
        """Return ``self``; raise :class:`~seeknav.laser.errors.ScanMatchFailed` if it failed."""
        if not self.converged:
            raise ScanMatchFailed(self.reason, f"{self.n_inliers} inliers, rms {self.rms_error:.3f} m "
                                  f"after {self.iterations} iterations", result=self)
        return self

    def weak_direction(self) -> NDArray[np.float64]:
        """The unit ``(x, y)`` direction of the largest translation variance (corridor axis)."""
        vals, vecs = np.linalg.eigh(np.nan_to_num(self.covariance[:2, :2], posinf=1e300))
        return vecs[:, int(np.argmax(vals))]


# --------------------------------------------------------------------------- numba kernels
@numba.njit(cache=True)
def _nearest(px, py, ref_x, ref_y, ref_valid, angle_min, inc, max_d2):  # pragma: no cover - jit
    """Closest valid reference reading to ``(px, py)`` within ``sqrt(max_d2)``: ``(index, d^2)``.

    Walks the beams outwards from the point's bearing; a reading at bearing difference
    ``dphi <= pi / 2`` is at least ``|p| sin(dphi) >= (2 / pi) |p| dphi`` away (and one beyond
    ``pi / 2`` at least ``|p|``), so a side stops at the first beam for which that bound
    exceeds the best distance found: exact, not approximate, and free of transcendental
    functions in the walk (the bound is linear in the beam index).
    """
    n = ref_x.size
    rho2 = px * px + py * py
    kf = (math.atan2(py, px) - angle_min) / inc
    # (2 / pi) |p| |inc| per beam of bearing difference
    c = 0.6366197723675814 * math.sqrt(rho2) * abs(inc)
    k0 = int(round(kf))
    if k0 < 0:
        k0 = 0
    elif k0 > n - 1:
        k0 = n - 1
    best = max_d2
    bj = -1
    k = k0
    while k < n:
        t = (k - kf) * c
        if t > 0 and t * t > best and rho2 > best:
            break
        if ref_valid[k]:
            dx = ref_x[k] - px
            dy = ref_y[k] - py
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                bj = k
        k += 1
    k = k0 - 1
    while k >= 0:
        t = (kf - k) * c
        if t > 0 and t * t > best and rho2 > best:
            break
        if ref_valid[k]:
            dx = ref_x[k] - px
            dy = ref_y[k] - py
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                bj = k
        k -= 1
    return bj, best


@numba.njit(cache=True)
def _correspond(tx, ty, th, cur_x, cur_y, ref_x, ref_y, ref_r, ref_valid, angle_min, inc, max_d2,
                gap_min, gap_beams, segments, px_out, py_out, nx_out, ny_out, e_out,
                d_out):  # pragma: no cover - jit
    """Fill the correspondence buffers for the estimate ``(tx, ty, th)``; return their count.

    Each point's line runs through its closest reference reading ``j1`` and one neighbour
    ``j2``: the closer neighbour (csm's rule), or with ``segments`` the neighbour whose segment
    ``j1 j2`` is closer to the point, ``d`` then being the distance to that segment rather than
    to its line (the distance to the reference polyline, continuous in the pose).
    """
    c = math.cos(th)
    s = math.sin(th)
    n = ref_x.size
    count = 0
    ainc = abs(inc)
    for i in range(cur_x.size):
        px = c * cur_x[i] - s * cur_y[i] + tx
        py = s * cur_x[i] + c * cur_y[i] + ty
        j, d2 = _nearest(px, py, ref_x, ref_y, ref_valid, angle_min, inc, max_d2)
        if j < 0:
            continue
        gap = max(gap_min, gap_beams * ref_r[j] * ainc)
        j2 = -1
        best2 = np.inf
        for cand in (j - 1, j + 1):
            if 0 <= cand < n and ref_valid[cand]:
                if segments:
                    ex = ref_x[cand] - ref_x[j]
                    ey = ref_y[cand] - ref_y[j]
                    sl2 = ex * ex + ey * ey
                    if sl2 <= 1e-24 or sl2 > gap * gap:
                        continue
                    u = ((px - ref_x[j]) * ex + (py - ref_y[j]) * ey) / sl2
                    u = min(max(u, 0.0), 1.0)
                    dx = ref_x[j] + u * ex - px
                    dy = ref_y[j] + u * ey - py
                else:
                    dx = ref_x[cand] - px
                    dy = ref_y[cand] - py
                dd = dx * dx + dy * dy
                if dd < best2:
                    best2 = dd
                    j2 = cand
        if j2 < 0:
            continue
        ex = ref_x[j2] - ref_x[j]
        ey = ref_y[j2] - ref_y[j]
        seg = math.sqrt(ex * ex + ey * ey)
        if seg <= 1e-12 or seg > gap:
            continue
        nx = -ey / seg
        ny = ex / seg
        e = nx * (px - ref_x[j]) + ny * (py - ref_y[j])
        px_out[count] = px
        py_out[count] = py
        nx_out[count] = nx
        ny_out[count] = ny
        e_out[count] = e
        d_out[count] = math.sqrt(best2) if segments else abs(e)
        count += 1
    return count


@numba.njit(cache=True)
def _trim_threshold(d, count, trim_fraction, adaptive_order, adaptive_mult, floor):  # pragma: no cover - jit
    srt = np.sort(d[:count])
    k = int(adaptive_order * (count - 1))
    thr = adaptive_mult * srt[k]
    kt = int(trim_fraction * count) - 1
    if kt < 0:
        kt = 0
    if srt[kt] < thr:
        thr = srt[kt]
    # distances below the floor are never outliers (noise-free data would otherwise be trimmed)
    return max(thr, floor)


@numba.njit(cache=True)
def _censi_step(px, py, nx, ny, e, d, count, thr, reg, scale):  # pragma: no cover - jit
    """The exact minimizer of the point-to-line cost (Censi 2008) for points already moved.

    Correspondences with ``d > thr`` are left out. With ``scale > 0`` each remaining one is
    weighted by the Cauchy weight ``1 / (1 + (d / scale)^2)`` (one iteratively reweighted
    least-squares step of the robust cost); otherwise all weigh 1. Returns
    ``(ok, dtx, dty, dth, kept)``: the correction to apply before the estimate.
    """
    M = np.zeros((4, 4))
    g = np.zeros(4)
    kept = 0
    for i in range(count):
        if d[i] > thr:
            continue
        kept += 1
        w = 1.0
        if scale > 0:
            w = 1.0 / (1.0 + (d[i] / scale) ** 2)
        # C = n n^T; M_i = [[1, 0, qx, -qy], [0, 1, qy, qx]]; the line point is p - e n.
        a, b = nx[i], ny[i]
        qx, qy = px[i], py[i]
        lx = qx - e[i] * a
        ly = qy - e[i] * b
        # row vector of n^T M_i
        r0 = a
        r1 = b
        r2 = a * qx + b * qy
        r3 = -a * qy + b * qx
        rr = (r0, r1, r2, r3)
        nl = a * lx + b * ly
        for u in range(4):
            g[u] += -2.0 * w * rr[u] * nl
            for v in range(4):
                M[u, v] += w * rr[u] * rr[v]
    if kept < 3:
        return False, 0.0, 0.0, 0.0, kept
    M[0, 0] += reg
    M[1, 1] += reg
    A00, A01, A11 = M[0, 0], M[0, 1], M[1, 1]
    detA = A00 * A11 - A01 * A01
    if not detA > 1e-18:
        return False, 0.0, 0.0, 0.0, kept
    i00 = A11 / detA
    i01 = -A01 / detA
    i11 = A00 / detA
    # B = M[0:2, 2:4], D = M[2:4, 2:4]
    B00, B01, B10, B11 = M[0, 2], M[0, 3], M[1, 2], M[1, 3]
    # AiB = A^{-1} B
    AiB00 = i00 * B00 + i01 * B10
    AiB01 = i00 * B01 + i01 * B11
    AiB10 = i01 * B00 + i11 * B10
    AiB11 = i01 * B01 + i11 * B11
    S00 = M[2, 2] - (B00 * AiB00 + B10 * AiB10)
    S01 = M[2, 3] - (B00 * AiB01 + B10 * AiB11)
    S11 = M[3, 3] - (B01 * AiB01 + B11 * AiB11)
    Aig0 = i00 * g[0] + i01 * g[1]
    Aig1 = i01 * g[0] + i11 * g[1]
    h1 = g[2] - (B00 * Aig0 + B10 * Aig1)
    h2 = g[3] - (B01 * Aig0 + B11 * Aig1)
    p1 = S00 + S11
    p0 = S00 * S11 - S01 * S01
    k1 = S11 * h1 - S01 * h2
    k2 = S00 * h2 - S01 * h1
    hh = h1 * h1 + h2 * h2
    kh = k1 * h1 + k2 * h2
    kk = k1 * k1 + k2 * k2
    # 4 det(S + lam I)^2 = |adj(S + lam I) h|^2, a quartic in lam (Censi 2008, eq. 22). Its
    # largest real root is the one root above -sigma_min(S), and no larger than
    # -sigma_min + |h| / 2: a safeguarded Newton iteration on that bracket finds it.
    c4 = 4.0
    c3 = 8.0 * p1
    c2 = 4.0 * (p1 * p1 + 2.0 * p0) - hh
    c1 = 8.0 * p1 * p0 - 2.0 * kh
    c0 = 4.0 * p0 * p0 - kk
    sig_min = 0.5 * p1 - math.sqrt(0.25 * (S00 - S11) ** 2 + S01 * S01)
    lo = -sig_min
    hi = -sig_min + 0.5 * math.sqrt(hh) + 1e-12 * (1.0 + abs(sig_min))
    lam = hi
    for _ in range(100):
        q = (((c4 * lam + c3) * lam + c2) * lam + c1) * lam + c0
        if q > 0:
            hi = lam
        else:
            lo = lam
        dq = ((4.0 * c4 * lam + 3.0 * c3) * lam + 2.0 * c2) * lam + c1
        nxt = lam - q / dq if dq != 0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - lam) <= 1e-12 * (1.0 + abs(lam)):
            lam = nxt
            break
        lam = nxt
    det_l = (S00 + lam) * (S11 + lam) - S01 * S01
    y0 = -(k1 + lam * h1)
    y1 = -(k2 + lam * h2)
    if det_l < 0:
        y0 = -y0
        y1 = -y1
    norm = math.sqrt(y0 * y0 + y1 * y1)
    if not norm > 0 or not math.isfinite(norm):
        return False, 0.0, 0.0, 0.0, kept
    cth = y0 / norm
    sth = y1 / norm
    # t = -A^{-1} (B y + g1 / 2)
    by0 = B00 * cth + B01 * sth + 0.5 * g[0]
    by1 = B10 * cth + B11 * sth + 0.5 * g[1]
    dtx = -(i00 * by0 + i01 * by1)
    dty = -(i01 * by0 + i11 * by1)
    return True, dtx, dty, math.atan2(sth, cth), kept


@numba.njit(cache=True)
def _plicp_kernel(ref_x, ref_y, ref_r, ref_valid, angle_min, inc, cur_x, cur_y, tx, ty, th,
                  max_iter, max_dist, trim_fraction, adaptive_order, adaptive_mult, eps_xy, eps_th,
                  min_corr, gap_min, gap_beams, close_tol, robust):  # pragma: no cover - jit
    m = cur_x.size
    px = np.empty(m)
    py = np.empty(m)
    nx = np.empty(m)
    ny = np.empty(m)
    e = np.empty(m)
    d = np.empty(m)
    max_d2 = max_dist * max_dist
    status = 0
    it = 0
    recompute = False
    segments = robust > 0
    # the estimates one and two iterations back: a return to the latter is a limit cycle
    # (the correspondences flip between two sets), a fixed point of the iteration pair
    p1x, p1y, p1t = tx, ty, th
    p2x, p2y, p2t = np.inf, np.inf, np.inf
    while it < max_iter:
        it += 1
        count = _correspond(tx, ty, th, cur_x, cur_y, ref_x, ref_y, ref_r, ref_valid, angle_min, inc,
                            max_d2, gap_min, gap_beams, segments, px, py, nx, ny, e, d)
        if count < min_corr:
            status = 2
            break
        if robust > 0:
            thr = np.inf
        else:
            thr = _trim_threshold(d, count, trim_fraction, adaptive_order, adaptive_mult, 0.5 * close_tol)
        ok, dtx, dty, dth, kept = _censi_step(px, py, nx, ny, e, d, count, thr, 1e-6 * count, robust)
        if not ok:
            status = 3
            break
        c = math.cos(dth)
        s = math.sin(dth)
        ntx = c * tx - s * ty + dtx
        nty = s * tx + c * ty + dty
        tx = ntx
        ty = nty
        th = th + dth
        if abs(dtx) < eps_xy and abs(dty) < eps_xy and abs(dth) < eps_th:
            status = 1
            break
        if abs(tx - p2x) < eps_xy and abs(ty - p2y) < eps_xy and abs(th - p2t) < eps_th:
            status = 1
            recompute = True
            break
        p2x, p2y, p2t = p1x, p1y, p1t
        p1x, p1y, p1t = tx, ty, th
    # quality and Hessian at the solution (a converged step moved the points by < epsilon:
    # its correspondences serve)
    H = np.zeros((3, 3))
    sse = 0.0
    kept = 0
    if status != 1 or recompute:
        count = _correspond(tx, ty, th, cur_x, cur_y, ref_x, ref_y, ref_r, ref_valid, angle_min, inc,
                            max_d2, gap_min, gap_beams, segments, px, py, nx, ny, e, d)
    n_close = 0
    if count >= 3:
        thr = _trim_threshold(d, count, trim_fraction, adaptive_order, adaptive_mult, 0.5 * close_tol)
        for i in range(count):
            if d[i] <= close_tol:
                n_close += 1
            if d[i] > thr:
                continue
            kept += 1
            j0 = nx[i]
            j1 = ny[i]
            j2 = nx[i] * (-(py[i] - ty)) + ny[i] * (px[i] - tx)
            jj = (j0, j1, j2)
            for u in range(3):
                for v in range(3):
                    H[u, v] += jj[u] * jj[v]
            sse += e[i] * e[i]
    return tx, ty, th, status, it, kept, sse, H, n_close


# --------------------------------------------------------------------------- python API
@numba.njit(cache=True)
def _smooth_points(x, y, valid, half, max_jump):  # pragma: no cover - jit
    """Each valid point averaged with the valid points within ``half`` beams on either side that
    lie within ``max_jump`` of it (one surface; an edge is not blurred). On a straight surface
    the average stays on it; the range noise of the two points that make a PLICP line shrinks."""
    ox = x.copy()
    oy = y.copy()
    n = x.size
    lim = max_jump * max_jump
    for j in range(n):
        if not valid[j]:
            continue
        sx = x[j]
        sy = y[j]
        count = 1
        for k in range(max(0, j - half), min(n, j + half + 1)):
            if k != j and valid[k]:
                dx = x[k] - x[j]
                dy = y[k] - y[j]
                if dx * dx + dy * dy < lim:
                    sx += x[k]
                    sy += y[k]
                    count += 1
        ox[j] = sx / count
        oy[j] = sy / count
    return ox, oy


def _arrays(scan: LaserScan, o: PLICPOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The reference scan's points (smoothed as ``o`` says), ranges (0 where invalid) and mask."""
    pts, mask = scan.points_with_mask()
    r = np.where(mask, scan.ranges, 0.0)
    x, y = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    if o.smoothing_beams > 0:
        x, y = _smooth_points(x, y, np.ascontiguousarray(mask), o.smoothing_beams, o.smoothing_max_jump)
    return x, y, r, mask


def _covariance(H: np.ndarray, sse: float, kept: int, sigma_floor: float) -> np.ndarray:
    if kept < 4:
        return np.full((3, 3), np.inf)
    sigma2 = max(sse / (kept - 3), sigma_floor**2)
    vals, vecs = np.linalg.eigh(H)
    floor = 1e-12 * max(float(vals.max()), 1.0)
    inv_vals = 1.0 / np.maximum(vals, floor)
    return sigma2 * (vecs * inv_vals) @ vecs.T


def _failed(reason: str, guess: Pose2, iterations: int = 0) -> ScanMatchResult:
    return ScanMatchResult(
        ref_T_cur=guess, covariance=np.full((3, 3), np.inf), converged=False, reason=reason,
        iterations=iterations, n_inliers=0, inlier_fraction=0.0, rms_error=math.inf, initial_guess=guess,
    )


class _Prepared:
    """The arrays of a reference / current scan pair that every PLICP run on them shares."""

    __slots__ = ("ref", "cur_x", "cur_y", "n_ref", "n_cur", "angle_min", "inc")

    def __init__(self, ref: LaserScan, cur: LaserScan, options: PLICPOptions) -> None:
        self.ref = _arrays(ref, options)
        cur_pts = cur.points()
        self.cur_x = np.ascontiguousarray(cur_pts[:, 0])
        self.cur_y = np.ascontiguousarray(cur_pts[:, 1])
        self.n_ref = int(self.ref[3].sum())
        self.n_cur = int(cur_pts.shape[0])
        self.angle_min = float(ref.angle_min)
        self.inc = float(ref.angle_increment)

    def thinned(self, step: int) -> _Prepared:
        """The same pair with every ``step``-th current point only (``self`` for ``step <= 1``)."""
        if step <= 1:
            return self
        out = object.__new__(_Prepared)
        out.ref, out.n_ref, out.angle_min, out.inc = self.ref, self.n_ref, self.angle_min, self.inc
        out.cur_x = np.ascontiguousarray(self.cur_x[::step])
        out.cur_y = np.ascontiguousarray(self.cur_y[::step])
        out.n_cur = int(out.cur_x.size)
        return out


def _run(prep: _Prepared, guess: Pose2, o: PLICPOptions, robust: float = 0.0) -> ScanMatchResult:
    ref_x, ref_y, ref_r, ref_valid = prep.ref
    min_corr = max(o.min_points, int(math.ceil(o.min_correspondence_fraction * prep.n_cur)))
    tx, ty, th, status, it, kept, sse, H, n_close = _plicp_kernel(
        ref_x, ref_y, ref_r, ref_valid, prep.angle_min, prep.inc, prep.cur_x, prep.cur_y,
        guess.x, guess.y, guess.theta, o.max_iterations, o.max_correspondence_dist, o.trim_fraction,
        o.adaptive_order, o.adaptive_mult, o.epsilon_xy, o.epsilon_theta, min_corr,
        o.max_neighbor_gap, o.neighbor_gap_beams, o.close_tolerance, robust,
    )
    reason = _STATUS[int(status)]
    if status == 1 and kept < min_corr:
        reason = "too_few_correspondences"
    return ScanMatchResult(
        ref_T_cur=Pose2(tx, ty, th),
        covariance=_covariance(H, sse, kept, o.sigma_floor),
        converged=reason == "converged",
        reason=reason,
        iterations=int(it),
        n_inliers=int(kept),
        inlier_fraction=kept / max(prep.n_cur, 1),
        rms_error=math.sqrt(sse / kept) if kept else math.inf,
        initial_guess=guess,
        close_fraction=n_close / max(prep.n_cur, 1),
    )


def plicp(
    ref: LaserScan,
    cur: LaserScan,
    *,
    initial_guess: Pose2 | None = None,
    options: PLICPOptions = DEFAULT_OPTIONS,
) -> ScanMatchResult:
    """Align ``cur`` to ``ref`` by point-to-line ICP (Censi 2008), from ``initial_guess``.

    Parameters
    ----------
    ref, cur
        The reference and current scans, each in its own ``laser`` frame. Invalid readings
        (NaN, inf, 0, out of range; see :meth:`LaserScan.valid_mask`) are ignored.
    initial_guess
        ``ref_T_cur`` to start from (identity by default), e.g. from wheel odometry.
    options
        :class:`PLICPOptions`.

    Returns
    -------
    ScanMatchResult
        ``ref_T_cur`` and its ``(3, 3)`` covariance; ``converged`` is False (with a
        ``reason``) when either scan has fewer than ``options.min_points`` valid readings,
        correspondences run short, or the iterations run out.

    References
    ----------
    A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.

    Examples
    --------
    >>> from seeknav.sensors.laser import HOKUYO_URG04LX
    >>> a = np.linspace(-2.0, 2.0, 682)
    >>> room = np.minimum(np.abs(2.0 / np.cos(a)), np.abs(1.5 / np.sin(a)))  # a 4 m x 3 m box
    >>> ref = HOKUYO_URG04LX.scan(room)
    >>> res = plicp(ref, ref, initial_guess=Pose2(0.05, -0.03, 0.02))
    >>> res.converged, res.ref_T_cur.is_close(Pose2.identity(), atol=1e-4)
    (True, True)
    """
    guess = Pose2.identity() if initial_guess is None else initial_guess
    prep = _Prepared(ref, cur, options)
    if prep.n_ref < options.min_points or prep.n_cur < options.min_points:
        return _failed("too_few_points", guess)
    return _run(prep, guess, options)


# --------------------------------------------------------------------------- consistency
@numba.njit(cache=True)
def _visibility(tx, ty, th, cur_x, cur_y, ref_r, ref_valid, angle_min, inc, tol):  # pragma: no cover - jit
    """Classify the current points, moved by ``(tx, ty, th)``, against the reference's free space.

    A point inside the reference's field of view whose beam (and its two neighbours) measured
    a valid range is *visible* when its own range lies within ``tol`` of the interval spanned
    by those ranges, *occluded* when it lies beyond, and a *violation* when it lies more than
    ``tol`` in front of all of them: the reference laser saw through it (the free-space test of
    Hähnel et al. 2003 and csm's visibility test). Returns ``(n_visible, n_violations)``.
    """
    c = math.cos(th)
    s = math.sin(th)
    n = ref_r.size
    n_vis = 0
    n_viol = 0
    for i in range(cur_x.size):
        px = c * cur_x[i] - s * cur_y[i] + tx
        py = s * cur_x[i] + c * cur_y[i] + ty
        rho = math.sqrt(px * px + py * py)
        k = int(round((math.atan2(py, px) - angle_min) / inc))
        if k < 0 or k > n - 1:
            continue
        lo = np.inf
        hi = -np.inf
        for kk in range(max(k - 1, 0), min(k + 2, n)):
            if ref_valid[kk]:
                lo = min(lo, ref_r[kk])
                hi = max(hi, ref_r[kk])
        if hi < 0:
            continue
        if rho < lo - tol:
            n_viol += 1
        elif rho <= hi + tol:
            n_vis += 1
    return n_vis, n_viol


# --------------------------------------------------------------------------- coarse search
@numba.njit(cache=True)
def _score_grid(field, origin_x, origin_y, res, cur_x, cur_y, gx, gy, gth, step):  # pragma: no cover - jit
    """Score of every (theta, x, y) cell: sum over points of the lookup field (higher = better).

    ``gx`` and ``gy`` are uniform with step ``res``, the field's own, so a point's cell under
    translation ``(gx[b], gy[k])`` is its cell under ``(gx[0], gy[0])`` shifted by ``(b, k)``:
    one rounding per point and rotation, then a block of additions.
    """
    nr, nc = field.shape
    nb = gx.size
    nk = gy.size
    out = np.zeros((gth.size, nb, nk))
    for a in range(gth.size):
        c = math.cos(gth[a])
        s = math.sin(gth[a])
        acc = out[a]
        for i in range(0, cur_x.size, step):
            rx = c * cur_x[i] - s * cur_y[i]
            ry = s * cur_x[i] + c * cur_y[i]
            c0 = int(np.floor((rx + gx[0] - origin_x) / res))
            r0 = int(np.floor((ry + gy[0] - origin_y) / res))
            if c0 >= 0 and c0 + nb <= nc and r0 >= 0 and r0 + nk <= nr:
                for b in range(nb):
                    for k in range(nk):
                        acc[b, k] += field[r0 + k, c0 + b]
            else:
                for b in range(nb):
                    col = c0 + b
                    if col < 0 or col >= nc:
                        continue
                    for k in range(nk):
                        row = r0 + k
                        if 0 <= row < nr:
                            acc[b, k] += field[row, col]
    return out


@numba.njit(cache=True)
def _lookup_field(ref_x, ref_y, ref_valid, origin_x, origin_y, res, nr, nc, radius_cells):  # pragma: no cover
    """A max-filtered Gaussian-ish likelihood around the reference points (Olson 2009)."""
    field = np.zeros((nr, nc))
    sigma2 = (0.5 * radius_cells) ** 2 + 1e-9
    w = 2 * radius_cells + 1
    kernel = np.empty((w, w))
    for dr in range(-radius_cells, radius_cells + 1):
        for dc in range(-radius_cells, radius_cells + 1):
            kernel[dr + radius_cells, dc + radius_cells] = math.exp(-0.5 * (dr * dr + dc * dc) / sigma2)
    for i in range(ref_x.size):
        if not ref_valid[i]:
            continue
        c0 = int((ref_x[i] - origin_x) / res)
        r0 = int((ref_y[i] - origin_y) / res)
        for dr in range(-radius_cells, radius_cells + 1):
            r = r0 + dr
            if r < 0 or r >= nr:
                continue
            for dc in range(-radius_cells, radius_cells + 1):
                c = c0 + dc
                if c < 0 or c >= nc:
                    continue
                v = kernel[dr + radius_cells, dc + radius_cells]
                if v > field[r, c]:
                    field[r, c] = v
    return field


@numba.njit(cache=True)
def _pick_seeds(scores, count, sep_cells, sep_angles):  # pragma: no cover - jit
    """The ``count`` best cells of ``scores[theta, x, y]`` that are mutually separated.

    Greedy non-maximum suppression: cells in descending score order, each kept unless a kept
    cell lies within ``sep_cells`` grid steps in both x and y and ``sep_angles`` steps in
    theta (one pass over the grid per cell kept). Returns ``(k, 3)`` integer cell indices,
    best first.
    """
    na, nb, nk = scores.shape
    out = np.empty((count, 3), dtype=np.int64)
    m = 0
    while m < count:
        best = -np.inf
        ba = -1
        bb = -1
        bk = -1
        for a in range(na):
            for b in range(nb):
                for k in range(nk):
                    v = scores[a, b, k]
                    if not v > best:
                        continue
                    keep = True
                    for j in range(m):
                        if (abs(out[j, 0] - a) <= sep_angles and abs(out[j, 1] - b) <= sep_cells
                                and abs(out[j, 2] - k) <= sep_cells):
                            keep = False
                            break
                    if keep:
                        best = v
                        ba = a
                        bb = b
                        bk = k
        if ba < 0:
            break
        out[m, 0] = ba
        out[m, 1] = bb
        out[m, 2] = bk
        m += 1
    return out[:m]


@dataclass(frozen=True, slots=True)
class _Verdict:
    """A PLICP result with its free-space check (see :func:`_visibility`)."""

    result: ScanMatchResult
    violations: float  # violations over (visible + violations)
    support: float  # (close points - violations) over the current scan's valid points


def _verdict(prep: _Prepared, res: ScanMatchResult, tol: float) -> _Verdict:
    T = res.ref_T_cur
    n_vis, n_viol = _visibility(T.x, T.y, T.theta, prep.cur_x, prep.cur_y, prep.ref[2], prep.ref[3],
                                prep.angle_min, prep.inc, tol)
    ratio = n_viol / max(n_vis + n_viol, 1)
    support = res.close_fraction - n_viol / max(prep.n_cur, 1) if res.converged else -math.inf
    return _Verdict(res, ratio, support)


def _good(res: ScanMatchResult, *, min_close_fraction: float, max_rms: float) -> bool:
    return res.converged and res.close_fraction >= min_close_fraction and res.rms_error <= max_rms


def match_scans(
    ref: LaserScan,
    cur: LaserScan,
    *,
    initial_guess: Pose2 | None = None,
    options: PLICPOptions = DEFAULT_OPTIONS,
    search_xy: float = 0.4,
    search_theta: float = math.radians(20.0),
    search_resolution: float = 0.075,
    search_theta_step: float = math.radians(2.0),
    hypotheses: int = 4,
    accept_violation_fraction: float = 0.03,
    accept_close_fraction: float = 0.85,
    min_close_fraction: float = 0.3,
    max_rms: float = 0.05,
    polish_scales: tuple[float, ...] = (0.12,),
    polish_max_dist: float = 0.25,
    hypothesis_epsilon: float = 1e-3,
    hypothesis_points: int = 200,
    polish_jump_xy: float = 0.03,
    polish_jump_theta: float = math.radians(0.5),
) -> ScanMatchResult:
    """PLICP from ``initial_guess``, with a coarse correlative search when the fit is inconsistent.

    PLICP is run from the guess first. Its result is checked against the reference scan's
    free space rather than against a fixed overlap: a current point (moved by the result)
    that lies more than ``options.close_tolerance`` in front of what the reference laser
    measured along that bearing contradicts the alignment, since the reference beam passed
    through it (Hähnel et al. 2003; csm's visibility test); points the reference could not see
    (outside its field of view, occluded) say nothing. So the test measures the fit against
    the scans' actual overlap, however small: a fit is *consistent* when it converged and at
    most ``accept_violation_fraction`` of the points the reference could see contradict it
    (range noise, moving people and grazing surfaces account for a few per cent), or when at
    least ``accept_close_fraction`` of the points lie on reference segments.

    The runs that look for the basin (*hypotheses*) use every ``k``-th current point,
    ``k = ceil(n / hypothesis_points)``, and stop at a step below ``hypothesis_epsilon`` (or
    the options' epsilons, if larger); the fit kept is then *polished* on all the points:
    PLICP from it for each scale ``s`` of ``polish_scales`` in turn, with correspondences gated
    at ``polish_max_dist``, their lines chosen as the closer reference *segment* and their
    weights the Cauchy weight ``1 / (1 + (d / s)^2)`` of the distance ``d`` to that segment
    instead of a trimming (a scale of 0 runs plain trimmed PLICP with ``options``), to the
    options' epsilons. The trimmed cost has many nearby fixed points (the kept set and the
    lines jump as the estimate moves, so runs from different starts stop a degree or a few
    centimetres apart on the same surfaces); this one is continuous in the pose, so starts that
    reached the same basin end at the same pose. A polishing run that does not converge leaves
    the fit as it was.

    A consistent first fit is refined by plain trimmed PLICP on all the points (``options``);
    if that is still consistent it is the result, unless polishing moves it by more than
    ``polish_jump_xy`` or ``polish_jump_theta``: then the polished fit, if consistent, is the
    result (the trimmed one stopped at a nearby fixed point, off its basin's bottom), and
    otherwise the search runs. The trimmed fit is preferred because the polish is slightly
    biased (see the module docstring), which laser odometry would integrate. Otherwise a grid of ``ref_T_cur`` within ``search_xy`` metres and ``search_theta``
    radians of the guess is scored on a likelihood lookup of the reference scan (Olson 2009),
    and hypotheses are run from the ``hypotheses`` best-scoring, well-separated cells, best
    first, stopping at the first consistent fit; without one, the fit with the largest support
    (points close to a reference segment minus contradicting points) wins. That fit is
    polished. The result
    counts as converged when its consensus (``close_fraction``) is at least
    ``min_close_fraction`` and its rms error at most ``max_rms``.

    Parameters
    ----------
    ref, cur
        Reference and current scans (``laser`` frames).
    initial_guess
        ``ref_T_cur`` to start from (identity by default).
    options
        :class:`PLICPOptions` for every PLICP run.
    search_xy, search_theta
        Half-widths of the coarse search window, metres and radians.
    search_resolution, search_theta_step
        Grid steps of the coarse search, metres and radians.
    hypotheses
        How many coarse cells are refined by PLICP at most.
    accept_violation_fraction
        Largest fraction of the visible current points in the reference's free space at which
        a converged PLICP fit is taken without (further) search.
    accept_close_fraction
        A converged fit with at least this consensus is taken without search whatever its
        free-space check says.
    min_close_fraction, max_rms
        Consensus and rms error below which the best fit is a failure (``"poor_fit"``).
    polish_scales
        Cauchy scales (metres) of the polishing runs, in order; ``()`` skips polishing.
    polish_max_dist
        Correspondence gate of the polishing runs, metres (at most
        ``options.max_correspondence_dist``).
    hypothesis_epsilon
        Convergence test of the hypotheses (metres and radians).
    hypothesis_points
        The hypotheses use about this many current points at most (every ``k``-th). Without
        polishing a searched result is a hypothesis, so its statistics count those points only.
    polish_jump_xy, polish_jump_theta
        How far the polish may move an accepted first fit before the polished fit replaces it
        (metres, radians).

    Returns
    -------
    ScanMatchResult
        The best fit; ``converged`` is False with ``reason="poor_fit"`` when no hypothesis fits
        well, or with the first run's reason when the scans have too few points.

    References
    ----------
    A. Censi, "An ICP variant using a point-to-line metric", ICRA 2008.
    E. Olson, "Real-time correlative scan matching", ICRA 2009.
    D. Hähnel, W. Burgard, D. Fox, S. Thrun, "An efficient FastSLAM algorithm for generating
    maps of large-scale cyclic environments from raw laser range measurements", IROS 2003.
    """
    guess = Pose2.identity() if initial_guess is None else initial_guess
    prep = _Prepared(ref, cur, options)
    if prep.n_ref < options.min_points or prep.n_cur < options.min_points:
        return _failed("too_few_points", guess)
    tol = options.close_tolerance

    def consistent(v: _Verdict) -> bool:
        if not _good(v.result, min_close_fraction=min_close_fraction, max_rms=max_rms):
            return False
        return v.violations <= accept_violation_fraction or v.result.close_fraction >= accept_close_fraction

    hyp_options = replace(options, epsilon_xy=max(options.epsilon_xy, hypothesis_epsilon),
                          epsilon_theta=max(options.epsilon_theta, hypothesis_epsilon))
    thin = prep.thinned(-(-prep.n_cur // max(hypothesis_points, 1)))
    polish_options = _polish_options(options, polish_max_dist)
    probe_options = replace(polish_options, max_iterations=min(polish_options.max_iterations, 6))
    iterations = 0

    def polish(res: ScanMatchResult) -> ScanMatchResult:
        nonlocal iterations
        if not res.converged:
            return res
        for scale in polish_scales:
            polished = _run(prep, res.ref_T_cur, polish_options if scale > 0 else options, scale)
            iterations += polished.iterations
            if not polished.converged:
                break
            res = polished
        return res

    first = _run(thin, guess, hyp_options)
    iterations += first.iterations
    best = _verdict(thin, first, tol)
    tried = 1
    accepted = None
    if consistent(best):
        # a consistent first fit is finished on all the points by plain trimmed PLICP, not by
        # the weighted polish: replayed over a simulated exploration (5123 scans at 10 Hz) the
        # polish turned 0.01 to 0.05 degrees per scan too far on average, trimmed PLICP 0.0015
        full = _verdict(prep, _run(prep, first.ref_T_cur, options), tol)
        iterations += full.result.iterations
        if consistent(full):
            accepted = full
            if polish_scales:
                # ... unless the polish leaves it: then the trimmed fit stopped short of the
                # basin's bottom (a degree or centimetres off on the same surfaces), and the
                # polished fit, judged again, replaces it. The probe runs on the thinned points
                # for a few iterations: the jumps it looks for are far larger than thinning's
                # effect, and it only asks whether the polish goes far.
                probe = _run(thin, full.result.ref_T_cur, probe_options, polish_scales[0])
                iterations += probe.iterations
                moved = full.result.ref_T_cur.between(probe.ref_T_cur)
                if math.hypot(moved.x, moved.y) > polish_jump_xy or abs(moved.theta) > polish_jump_theta:
                    pv = _verdict(prep, polish(full.result), tol)
                    accepted = pv if consistent(pv) else None
                    best = pv
    if accepted is None:
        first_verdict = best
        for seed in _coarse_seeds(prep, guess, search_xy=search_xy, search_theta=search_theta,
                                  resolution=search_resolution, theta_step=search_theta_step,
                                  count=hypotheses):
            v = _verdict(thin, _run(thin, seed, hyp_options), tol)
            iterations += v.result.iterations
            tried += 1
            if v.support > best.support or (consistent(v) and not consistent(best)):
                best = v
            if consistent(best) and (best is not first_verdict or tried > 2):
                break
        if polish_scales:
            best = _verdict(prep, polish(best.result), tol)
    else:
        best = accepted
    res = best.result
    ok = _good(res, min_close_fraction=min_close_fraction, max_rms=max_rms)
    return ScanMatchResult(
        ref_T_cur=res.ref_T_cur, covariance=res.covariance, converged=ok,
        reason="converged" if ok else ("poor_fit" if res.converged else res.reason),
        iterations=iterations, n_inliers=res.n_inliers, inlier_fraction=res.inlier_fraction,
        rms_error=res.rms_error, initial_guess=guess, close_fraction=res.close_fraction, hypotheses=tried,
    )


def _polish_options(o: PLICPOptions, max_dist: float) -> PLICPOptions:
    """The options of the robust polishing runs: ``o`` with the correspondence gate tightened."""
    return replace(o, max_correspondence_dist=min(max_dist, o.max_correspondence_dist))


def _coarse_seeds(prep: _Prepared, guess: Pose2, *, search_xy: float, search_theta: float,
                  resolution: float, theta_step: float, count: int) -> list[Pose2]:
    """The ``count`` best, well-separated cells of the correlative grid around ``guess``."""
    ref_x, ref_y, _, ref_valid = prep.ref
    vx, vy = ref_x[ref_valid], ref_y[ref_valid]
    margin = search_xy + 4 * resolution
    ox, oy = float(vx.min()) - margin, float(vy.min()) - margin
    nc = int((vx.max() - ox + margin) / resolution) + 1
    nr = int((vy.max() - oy + margin) / resolution) + 1
    if nr * nc > 4_000_000:  # a huge scan extent: coarsen the grid
        resolution *= math.sqrt(nr * nc / 4_000_000)
        nc = int((vx.max() - ox + margin) / resolution) + 1
        nr = int((vy.max() - oy + margin) / resolution) + 1
    field = _lookup_field(ref_x, ref_y, ref_valid, ox, oy, resolution, nr, nc, 2)
    gth = guess.theta + np.arange(-search_theta, search_theta + 1e-12, theta_step)
    steps = np.arange(-search_xy, search_xy + 1e-12, resolution)
    gx = guess.x + steps
    gy = guess.y + steps
    step = max(1, prep.n_cur // 90)
    scores = _score_grid(field, ox, oy, resolution, prep.cur_x, prep.cur_y, gx, gy, gth, step)
    cells = _pick_seeds(scores, count, 2, 3)
    return [Pose2(float(gx[b]), float(gy[k]), float(gth[a])) for a, b, k in cells]
