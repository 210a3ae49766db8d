"""Robust homographies from matches, object outlines and their grading.

A homography ``H`` maps pixels of image A into image B: ``[x_b, y_b, 1]^T ~ H [x_a, y_a, 1]^T``.
It is estimated by OpenCV's USAC (MAGSAC++ by default) from matched points; its random sampling
is seeded from the ``numpy.random.Generator`` passed in (``cv2.setRNGSeed``), so the same
generator state gives the same result.

Outline grading follows the wheeled robot study: an estimated outline is *good* when it covers
more than 75 % of the true object, *okay* at 75 % or less, *bad* at 25 % or less. So that an
outline far larger than the object does not count as covering it, the coverage used is the
overlap area divided by the larger of the two areas (``min(recall, precision)``).

References
----------
R. Hartley and A. Zisserman, *Multiple View Geometry in Computer Vision*, 2nd ed., 2004, ch. 4.
D. Barath et al., "MAGSAC++, a fast, reliable and accurate robust estimator", CVPR 2020.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.errors import BadInput

__all__ = [
    "HomographyResult",
    "estimate_homography",
    "refine_homography",
    "project_points",
    "rectangle",
    "outline_from_homography",
    "mean_corner_error",
    "polygon_area",
    "is_convex_quad",
    "outline_coverage",
    "grade_outline",
    "GOOD_COVERAGE",
    "BAD_COVERAGE",
]

GOOD_COVERAGE = 0.75
BAD_COVERAGE = 0.25

_ESTIMATORS = {"magsac": cv2.USAC_MAGSAC, "usac": cv2.USAC_DEFAULT, "ransac": cv2.RANSAC}


@dataclass(frozen=True, slots=True)
class HomographyResult:
    """A robust homography, or the lack of one.

    Attributes
    ----------
    H : ndarray, shape (3, 3), or None
        Maps A pixels into B pixels, normalized so ``H[2, 2] == 1``; ``None`` when none was found.
    inliers : ndarray of bool, shape (M,)
        Which of the M input correspondences agree with ``H`` (all False without one).
    """

    H: NDArray[np.float64] | None
    inliers: NDArray[np.bool_]

    @property
    def found(self) -> bool:
        return self.H is not None

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def _points(p: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise BadInput(f"must have shape (N, 2), got {arr.shape}", field=name)
    return arr


def _normalizer(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hartley's normalization: centroid to the origin, mean distance sqrt(2)."""
    c = p.mean(axis=0)
    d = np.mean(np.linalg.norm(p - c, axis=1))
    f = np.sqrt(2.0) / d if d > 0 else 1.0
    return np.array([[f, 0.0, -f * c[0]], [0.0, f, -f * c[1]], [0.0, 0.0, 1.0]])


def refine_homography(H: ArrayLike, points_a: ArrayLike, points_b: ArrayLike, *,
                      sigmas: ArrayLike | None = None, iterations: int = 20) -> NDArray[np.float64]:
    r"""Levenberg-Marquardt refinement of ``H`` minimizing the weighted transfer error in B.

    Minimizes :math:`\sum_i \|\pi(H a_i) - b_i\|^2 / \sigma_i^2` (the maximum-likelihood
    estimate when B's positions have independent isotropic noise of std ``sigma_i``; Hartley &
    Zisserman 2004, section 4.2.3), starting from ``H``, in Hartley-normalized coordinates.

    Parameters
    ----------
    H
        3x3 start, mapping A into B.
    points_a, points_b
        ``(M, 2)`` inlier correspondences, ``M >= 4``.
    sigmas
        ``(M,)`` positional std of each correspondence (any common unit; only ratios matter),
        for example the keypoint scales. ``None``: all equal.

    Returns
    -------
    ndarray, shape (3, 3)
        Normalized so ``H[2, 2] == 1``; the start when refinement cannot improve it.
    """
    a = _points(points_a, "points_a")
    b = _points(points_b, "points_b")
    H0 = np.asarray(H, dtype=np.float64)
    if len(a) < 4:
        return H0 / H0[2, 2]
    w = np.ones(len(a)) if sigmas is None else 1.0 / np.maximum(np.asarray(sigmas, np.float64), 1e-9)
    Ta, Tb = _normalizer(a), _normalizer(b)
    an = a @ Ta[:2, :2].T + Ta[:2, 2]
    bn = b @ Tb[:2, :2].T + Tb[:2, 2]
    Hn = Tb @ H0 @ np.linalg.inv(Ta)
    if abs(Hn[2, 2]) < 1e-12:
        return H0 / H0[2, 2]
    h = (Hn / Hn[2, 2]).ravel()[:8].copy()
    x, y = an[:, 0], an[:, 1]

    def residual(hv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        den = hv[6] * x + hv[7] * y + 1.0
        u = (hv[0] * x + hv[1] * y + hv[2]) / den
        v = (hv[3] * x + hv[4] * y + hv[5]) / den
        r = np.concatenate([(u - bn[:, 0]) * w, (v - bn[:, 1]) * w])
        return r, u, v, den

    r, u, v, den = residual(h)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(int(iterations)):
        J = np.zeros((2 * len(x), 8))
        iw = w / den
        J[: len(x), 0], J[: len(x), 1], J[: len(x), 2] = x * iw, y * iw, iw
        J[: len(x), 6], J[: len(x), 7] = -u * x * iw, -u * y * iw
        J[len(x):, 3], J[len(x):, 4], J[len(x):, 5] = x * iw, y * iw, iw
        J[len(x):, 6], J[len(x):, 7] = -v * x * iw, -v * y * iw
        A = J.T @ J
        g = J.T @ r
        improved = False
        for _ in range(10):
            try:
                step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -g)
            except np.linalg.LinAlgError:
                break
            r2, u2, v2, den2 = residual(h + step)
            c2 = float(r2 @ r2)
            if np.isfinite(c2) and c2 < cost and np.all(den2 > 0) == np.all(den > 0):
                h, r, u, v, den = h + step, r2, u2, v2, den2
                converged = cost - c2 < 1e-12 * max(cost, 1e-300)
                cost = c2
                lam = max(lam / 10.0, 1e-12)
                improved = True
                break
            lam *= 10.0
        if not improved or converged:
            break
    Hr = np.linalg.inv(Tb) @ np.append(h, 1.0).reshape(3, 3) @ Ta
    if not np.isfinite(Hr).all() or abs(Hr[2, 2]) < 1e-12:
        return H0 / H0[2, 2]
    return Hr / Hr[2, 2]


def estimate_homography(points_a: ArrayLike, points_b: ArrayLike, *, rng: np.random.Generator,
                        threshold: float = 3.0, estimator: str = "magsac", confidence: float = 0.999,
                        max_iters: int = 10000, min_inliers: int = 4, refine: bool = True,
                        sigmas: ArrayLike | None = None) -> HomographyResult:
    """Robust homography mapping ``points_a`` onto ``points_b``.

    Parameters
    ----------
    points_a, points_b
        ``(M, 2)`` matched pixel positions in A and B.
    rng
        Seeds OpenCV's sampler (one draw).
    threshold
        Reprojection threshold, pixels (MAGSAC++ treats it as the largest noise scale).
    estimator
        ``"magsac"`` (``cv2.USAC_MAGSAC``), ``"usac"`` (``cv2.USAC_DEFAULT``) or ``"ransac"``.
    confidence, max_iters
        Stopping rule of the sampler.
    min_inliers
        Fewer inliers than this (at least 4) count as no homography.
    refine
        Refine the sampler's homography on its inliers by :func:`refine_homography`, then take
        the inliers again (transfer error in B below ``threshold``).
    sigmas
        ``(M,)`` positional std of each correspondence for the refinement (keypoint scales).

    Returns
    -------
    HomographyResult
    """
    a = _points(points_a, "points_a")
    b = _points(points_b, "points_b")
    if len(a) != len(b):
        raise BadInput(f"{len(a)} points in A but {len(b)} in B", field="points")
    if estimator not in _ESTIMATORS:
        raise BadInput(f"unknown estimator {estimator!r}; choose from {', '.join(_ESTIMATORS)}", field="estimator")
    none = HomographyResult(None, np.zeros(len(a), bool))
    if len(a) < max(4, min_inliers):
        return none
    cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
    H, mask = cv2.findHomography(a.reshape(-1, 1, 2), b.reshape(-1, 1, 2), _ESTIMATORS[estimator],
                                 ransacReprojThreshold=float(threshold), maxIters=int(max_iters),
                                 confidence=float(confidence))
    if H is None or mask is None or not np.isfinite(H).all() or abs(H[2, 2]) < 1e-12:
        return none
    inliers = mask.reshape(-1).astype(bool)
    if inliers.sum() < max(4, min_inliers):
        return none
    H = H / H[2, 2]
    if refine:
        sig = None if sigmas is None else np.asarray(sigmas, np.float64).reshape(-1)
        if sig is not None and sig.shape != (len(a),):
            raise BadInput(f"needs {len(a)} values, got {sig.shape}", field="sigmas")
        Hr = refine_homography(H, a[inliers], b[inliers], sigmas=None if sig is None else sig[inliers])
        err = np.linalg.norm(project_points(Hr, a) - b, axis=1)
        new_inliers = np.isfinite(err) & (err < threshold)
        if new_inliers.sum() >= max(4, min_inliers):
            H, inliers = Hr, new_inliers
    return HomographyResult(H, inliers)


def project_points(H: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Apply a 3x3 homography to ``(N, 2)`` points (NaN where a point maps to infinity)."""
    Hm = np.asarray(H, dtype=np.float64)
    p = _points(points, "points")
    ph = p @ Hm[:, :2].T + Hm[:, 2]
    w = ph[:, 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = ph[:, :2] / w
    out[np.abs(w[:, 0]) < 1e-12] = np.nan
    return out


def rectangle(width: float, height: float) -> NDArray[np.float64]:
    """The four corners of a ``width`` x ``height`` image, ``(4, 2)``, clockwise from top-left.

    Pixel centres run from 0 to ``width - 1``; the corners are the outer pixel edges.
    """
    return np.array([[-0.5, -0.5], [width - 0.5, -0.5], [width - 0.5, height - 0.5], [-0.5, height - 0.5]])


def outline_from_homography(H: ArrayLike, outline: ArrayLike) -> NDArray[np.float64]:
    """The object's outline (``(K, 2)``, in the model image) mapped into the scene by ``H``."""
    return project_points(H, outline)


def mean_corner_error(H_est: ArrayLike, H_true: ArrayLike, width: float, height: float) -> float:
    """Mean distance (pixels) between the four image corners mapped by the two homographies.

    The HPatches measure: a pair counts as correct at a mean error of 3 px or less.
    """
    c = np.array([[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]])
    e = project_points(H_est, c) - project_points(H_true, c)
    err = np.linalg.norm(e, axis=1)
    return float(np.mean(err)) if np.isfinite(err).all() else float("inf")


def polygon_area(polygon: ArrayLike) -> float:
    """Unsigned area of a simple polygon ``(K, 2)`` by the shoelace formula."""
    p = _points(polygon, "polygon")
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def is_convex_quad(quad: ArrayLike) -> bool:
    """Whether four points form a convex, non-degenerate, non-self-intersecting quadrilateral."""
    q = np.asarray(quad, dtype=np.float64)
    if q.shape != (4, 2) or not np.isfinite(q).all():
        return False
    e = np.roll(q, -1, axis=0) - q
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    return bool(np.all(cross > 1e-9) or np.all(cross < -1e-9))


def _convex_overlap(p: NDArray[np.float64], q: NDArray[np.float64]) -> float:
    area, _ = cv2.intersectConvexConvex(p.astype(np.float32), q.astype(np.float32))
    return float(max(area, 0.0))


def outline_coverage(estimated: ArrayLike | None, true: ArrayLike) -> float:
    """How much of the true outline the estimated one covers, in ``[0, 1]``.

    ``overlap / max(area_true, area_estimated)``; 0 for a missing, non-convex or degenerate
    estimate. Both are convex polygons ``(K, 2)`` (the true one is usually a quadrilateral).
    """
    t = _points(true, "true outline")
    at = polygon_area(t)
    if at <= 0:
        raise BadInput("the true outline has no area", field="true outline")
    if estimated is None:
        return 0.0
    e = np.asarray(estimated, dtype=np.float64)
    if e.shape != (4, 2) or not is_convex_quad(e):
        return 0.0
    ae = polygon_area(e)
    return min(1.0, _convex_overlap(e, t) / max(at, ae))


def grade_outline(coverage: float) -> str:
    """``"good"`` above 75 % coverage, ``"bad"`` at 25 % or less, ``"okay"`` between."""
    if coverage > GOOD_COVERAGE:
        return "good"
    if coverage <= BAD_COVERAGE:
        return "bad"
    return "okay"
