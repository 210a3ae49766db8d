"""Two feature sets to a homography: match, fit robustly, optionally match again guided by the fit.

The one pipeline behind ``seeknav match``, the object recognizer and the homography benchmark:

1. two-way ratio-test matches (:func:`~seeknav.vision.matching.match_features`), FGINN when
   ``separation`` is set;
2. a MAGSAC++ homography on them (:func:`~seeknav.vision.homography.estimate_homography`),
   refined with each correspondence weighted by the inverse of B's keypoint scale times its
   features' ``position_sigmas`` (a keypoint of a synthesized oblique view counts less than one
   found in the image itself);
3. with ``guided_radius``, matches again among the pairs that homography puts within the radius
   (:func:`~seeknav.vision.matching.guided_matches`) and fits again, keeping the second fit
   when it has more inliers.

References
----------
R. Hartley and A. Zisserman, *Multiple View Geometry in Computer Vision*, 2nd ed., 2004,
section 4.8 (robust estimation, then guided matching).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seeknav.errors import BadInput
from seeknav.vision.features import Features
from seeknav.vision.homography import HomographyResult, estimate_homography
from seeknav.vision.matching import DEFAULT_RATIO, Matches, guided_matches, match_features

__all__ = ["MatchOptions", "PairFit", "fit_pair", "SYNTHESIS_SEPARATION"]

#: FGINN separation (pixels) for features with synthesized views: their copies of one place lie
#: within about a pixel of each other once mapped back.
SYNTHESIS_SEPARATION = 5.0


@dataclass(frozen=True)
class MatchOptions:
    """How two feature sets are matched and fitted.

    Attributes
    ----------
    ratio
        Lowe's ratio of the first matching pass.
    separation
        FGINN: the ratio test's second nearest lies farther than this from the nearest (pixels);
        ``None``: the plain second nearest. Use it (5 px) with synthesized views
        (:data:`SYNTHESIS_SEPARATION`).
    guided_radius
        Search radius of the guided pass, pixels of B; ``None``: no guided pass.
    guided_ratio
        Lowe's ratio of the guided pass.
    threshold
        Homography inlier threshold, pixels.
    estimator
        ``"magsac"``, ``"usac"`` or ``"ransac"`` (see :func:`estimate_homography`).
    """

    ratio: float = DEFAULT_RATIO
    separation: float | None = None
    guided_radius: float | None = None
    guided_ratio: float = 0.9
    threshold: float = 3.0
    estimator: str = "magsac"

    def __post_init__(self) -> None:
        if self.separation is not None and not self.separation > 0:
            raise BadInput(f"must be > 0, got {self.separation}", field="separation")
        if self.guided_radius is not None and not self.guided_radius > 0:
            raise BadInput(f"must be > 0, got {self.guided_radius}", field="guided_radius")
        if not self.threshold > 0:
            raise BadInput(f"must be > 0, got {self.threshold}", field="threshold")


@dataclass(frozen=True, eq=False)
class PairFit:
    """The result of :func:`fit_pair`.

    Attributes
    ----------
    matches : Matches
        The first pass's two-way matches (their number is the recognition *score*).
    used : Matches
        The correspondences the homography was fitted on (``matches``, or the guided ones).
    homography : HomographyResult
        Its ``inliers`` index ``used``.
    """

    matches: Matches
    used: Matches
    homography: HomographyResult

    def inlier_points(self, a: Features, b: Features) -> tuple[np.ndarray, np.ndarray]:
        """The inlier correspondences, ``(K, 2)`` in A and in B."""
        pa, pb = self.used.points(a, b)
        return pa[self.homography.inliers], pb[self.homography.inliers]


def fit_pair(a: Features, b: Features, *, rng: np.random.Generator,
             options: MatchOptions | None = None) -> PairFit:
    """Match A to B and fit the homography mapping A's pixels into B's.

    Parameters
    ----------
    a, b
        Features of the two images (the same method).
    rng
        Seeds the robust fits.
    options
        See :class:`MatchOptions` (its defaults when ``None``).

    Returns
    -------
    PairFit
    """
    o = options or MatchOptions()
    m = match_features(a, b, ratio=o.ratio, separation=o.separation)
    hom = _fit(m, a, b, rng, o)
    if o.guided_radius is None or not hom.found:
        return PairFit(m, m, hom)
    g = guided_matches(a, b, hom.H, radius=o.guided_radius, ratio=o.guided_ratio)
    hom2 = _fit(g, a, b, rng, o)
    if hom2.found and hom2.n_inliers > hom.n_inliers:
        return PairFit(m, g, hom2)
    return PairFit(m, m, hom)


def _fit(m: Matches, a: Features, b: Features, rng: np.random.Generator, o: MatchOptions) -> HomographyResult:
    if len(m) < 4:
        return HomographyResult(None, np.zeros(len(m), bool))
    pa, pb = m.points(a, b)
    # a correspondence's error in B grows with B's keypoint scale (A's, mapped by the local zoom,
    # is as large) and with either keypoint's relative uncertainty (a synthesized view's)
    sigmas = b.scales[m.train] * a.sigmas()[m.query] * b.sigmas()[m.train]
    return estimate_homography(pa, pb, rng=rng, threshold=o.threshold, estimator=o.estimator, sigmas=sigmas)
