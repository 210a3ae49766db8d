"""Object models and recognition: train from views, detect in a scene, outline the object.

A feature :class:`ObjectModel` holds the features of an object in the coordinates of its first
(reference) training image, its outline there, and how many views each feature was seen in.
With several training images, each further view is matched to the reference (two-way ratio
test), a homography is fitted, and the view's features are *clustered* with the reference
features they match (a cluster's descriptor is the normalized mean of its members); the view's
unmatched features inside the object's outline join as new clusters, mapped into reference
coordinates. So the model holds what recurs across views and what only some views show.

Detection: scene features are matched to the model (two-way ratio test: the *score*); at
``score >= min_score`` the object is recognized (the humanoid paper's N = 5); a robust
homography then gives the outline in the scene (:func:`seeknav.vision.pair.fit_pair`).

With ``tilts`` the model also holds the features of simulated oblique views of the reference
image (affine view synthesis, :mod:`seeknav.vision.affine_views`), so a poster seen at 45-60
degrees off its normal still matches; the ratio test is then FGINN (several descriptors of one
place do not veto each other).

How sure a detection is (:func:`detection_confidence`): the score alone does not say, since it
grows with range, texture and viewpoint. A detection also carries the inlier ratio, the
homography's conditioning (the anisotropy of its local affine map: about ``1 / cos`` of the
viewing angle, large for a degenerate fit) and the a-contrario number of false alarms of its
inliers (Moisan and Stival 2004): the expected number of sets of that many matches agreeing
with some homography by chance in a scene of random matches. ``confident`` is the recommended
gate: few but mutually consistent matches of a far, oblique object count; five matches that
pass the score with four of them on a homography do not.

The colour-contour baseline (:class:`ColorContourRecognizer`, the humanoid paper's earlier
method) sits behind the same :class:`Recognizer` interface.

References
----------
D. G. Lowe, "Distinctive image features from scale-invariant keypoints", IJCV 60(2), 2004,
section 7 (object recognition by clustered matches and a geometric fit).
L. Moisan and B. Stival, "A probabilistic criterion to detect rigid point matches between two
images and estimate the fundamental matrix", IJCV 57(3), 2004 (the number of false alarms).
J.-M. Morel and G. Yu, "ASIFT", SIAM J. Imaging Sciences 2(2), 2009 (affine view synthesis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.affine_views import synthesized_features
from seeknav.vision.features import Features, create_method, normalize_rows
from seeknav.vision.homography import (
    is_convex_quad,
    outline_from_homography,
    polygon_area,
    project_points,
    rectangle,
)
from seeknav.vision.image import check_gray
from seeknav.vision.matching import DEFAULT_MIN_SCORE, DEFAULT_RATIO, Matches
from seeknav.vision.pair import SYNTHESIS_SEPARATION, MatchOptions, fit_pair

__all__ = [
    "Detection",
    "Confidence",
    "detection_confidence",
    "homography_anisotropy",
    "appearance_agreement",
    "Recognizer",
    "ObjectModel",
    "train_object_model",
    "FeatureRecognizer",
    "ColorModel",
    "ColorContourRecognizer",
    "make_recognizer",
    "RECOGNIZER_METHODS",
]


@dataclass(frozen=True, eq=False)
class Detection:
    """The result of looking for an object in a scene.

    Attributes
    ----------
    found : bool
        Recognized (``score >= min_score`` for feature models).
    score : int
        Two-way matches (feature models) or the contour's area in pixels (colour baseline).
    inliers : int
        Matches agreeing with the homography (0 without one).
    outline : ndarray, shape (4, 2), or None
        The object's outline in the scene, pixels; ``None`` when it could not be located.
    homography : ndarray, shape (3, 3), or None
        Maps model (reference image) pixels into scene pixels.
    matches : Matches
        The model-to-scene matches (empty for the colour baseline).
    confidence : Confidence or None
        How sure the geometric fit is (feature models with a homography; ``None`` otherwise).
    """

    found: bool
    score: int
    inliers: int = 0
    outline: NDArray[np.float64] | None = None
    homography: NDArray[np.float64] | None = None
    matches: Matches = field(default_factory=Matches.empty)
    confidence: "Confidence | None" = None

    @property
    def confident(self) -> bool:
        """Found, and its homography is meaningful (see :func:`detection_confidence`)."""
        return bool(self.found and self.confidence is not None and self.confidence.confident)

    def to_json(self) -> dict[str, Any]:
        """A JSON-friendly dict: ``found, score, inliers, outline, homography``, then
        ``confident`` and ``confidence`` (a dict of :class:`Confidence`'s fields, or null)."""
        return {
            "found": bool(self.found),
            "score": int(self.score),
            "inliers": int(self.inliers),
            "outline": None if self.outline is None else np.round(self.outline, 3).tolist(),
            "homography": None if self.homography is None else self.homography.tolist(),
            "confident": self.confident,
            "confidence": None if self.confidence is None else self.confidence.to_json(),
        }


@dataclass(frozen=True)
class Confidence:
    """How sure a homography-backed detection is.

    Attributes
    ----------
    inlier_ratio : float
        Inliers over the correspondences the homography was fitted on, in ``[0, 1]``.
    anisotropy : float
        Ratio of the singular values of the homography's local affine map at the object's centre
        (``>= 1``; about ``1 / cos(angle)`` for a plane seen ``angle`` off its normal); ``inf``
        when the map is singular or flips the object over.
    scale : float
        Square root of the outline's area in the scene over its area in the model: how large the
        object appears relative to its training view.
    log10_nfa : float
        Decimal log of the a-contrario number of false alarms of the inliers (negative:
        unlikely to be chance).
    confident : bool
        ``log10_nfa < max_log10_nfa``, ``anisotropy <= max_anisotropy`` (the defaults of
        :func:`detection_confidence`) and the outline maps to a convex quadrilateral.
    """

    inlier_ratio: float
    anisotropy: float
    scale: float
    log10_nfa: float
    confident: bool

    def to_json(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return round(float(v), 4) if math.isfinite(v) else None

        return {"inlier_ratio": num(self.inlier_ratio), "anisotropy": num(self.anisotropy),
                "scale": num(self.scale), "log10_nfa": num(self.log10_nfa), "confident": bool(self.confident)}


def homography_anisotropy(H: np.ndarray, point: np.ndarray) -> float:
    """Singular-value ratio of the Jacobian of ``H`` at ``point`` (model pixels), ``inf`` when it is
    singular or reverses orientation (a mirrored object is no view of a plane)."""
    Hm = np.asarray(H, dtype=np.float64)
    x, y = float(point[0]), float(point[1])
    w = Hm[2, 0] * x + Hm[2, 1] * y + Hm[2, 2]
    if abs(w) < 1e-12:
        return math.inf
    u = (Hm[0, 0] * x + Hm[0, 1] * y + Hm[0, 2]) / w
    v = (Hm[1, 0] * x + Hm[1, 1] * y + Hm[1, 2]) / w
    J = np.array([[Hm[0, 0] - u * Hm[2, 0], Hm[0, 1] - u * Hm[2, 1]],
                  [Hm[1, 0] - v * Hm[2, 0], Hm[1, 1] - v * Hm[2, 1]]]) / w
    if np.linalg.det(J) <= 0:
        return math.inf
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[0] / s[1]) if s[1] > 1e-12 else math.inf


def _log10_nfa(n: int, k: int, threshold: float, area: float) -> float:
    """log10 of ``(n - 4) C(n, k) C(k, 4) p^(k - 4)``, ``p = pi threshold^2 / area``: the expected
    number of k-subsets of n random matches that one homography (from 4 of them) explains."""
    if k < 4 or n < k:
        return math.inf
    p = min(1.0, math.pi * threshold * threshold / max(area, 1.0))
    lc = lambda a, b: (math.lgamma(a + 1) - math.lgamma(b + 1) - math.lgamma(a - b + 1))  # noqa: E731
    return (math.log(max(n - 4, 1)) + lc(n, k) + lc(k, 4) + (k - 4) * math.log(p)) / math.log(10.0)


def detection_confidence(H: np.ndarray, *, correspondences: int, inliers: int, model_outline: np.ndarray,
                         scene_size: tuple[int, int], threshold: float = 3.0, max_log10_nfa: float = -1.0,
                         max_anisotropy: float = 6.0) -> Confidence:
    """The confidence of a detection whose homography ``H`` maps the model into the scene.

    Parameters
    ----------
    H
        3x3, model pixels to scene pixels.
    correspondences, inliers
        Matches the homography was fitted on, and how many of them agree with it.
    model_outline
        ``(4, 2)`` the object in the model image (its centre is where the conditioning is taken).
    scene_size
        ``(width, height)`` of the scene, pixels (the area random matches fall in).
    threshold
        The inlier threshold, pixels.
    max_log10_nfa, max_anisotropy
        The gate of ``confident``: at most one chance configuration in ten, and a view less
        oblique than about 80 degrees; the outline must also map to a convex quadrilateral.

    Returns
    -------
    Confidence

    Examples
    --------
    >>> c = detection_confidence(np.eye(3), correspondences=40, inliers=36,
    ...                          model_outline=rectangle(100, 100), scene_size=(640, 480))
    >>> c.confident, c.anisotropy, round(c.inlier_ratio, 2)
    (True, 1.0, 0.9)
    >>> detection_confidence(np.eye(3), correspondences=5, inliers=4, model_outline=rectangle(100, 100),
    ...                      scene_size=(640, 480)).confident
    False
    """
    outline = np.asarray(model_outline, np.float64)
    aniso = homography_anisotropy(H, outline.mean(axis=0))
    scene_outline = project_points(H, outline)
    a_model = polygon_area(outline)
    scale = (math.sqrt(polygon_area(scene_outline) / a_model)
             if np.isfinite(scene_outline).all() and a_model > 0 else math.nan)
    nfa = _log10_nfa(int(correspondences), int(inliers), float(threshold), float(scene_size[0] * scene_size[1]))
    ratio = inliers / correspondences if correspondences else 0.0
    return Confidence(float(ratio), aniso, float(scale), float(nfa),
                      bool(nfa < max_log10_nfa and aniso <= max_anisotropy and is_convex_quad(scene_outline)))


def appearance_agreement(reference: np.ndarray, scene: np.ndarray, H: np.ndarray, *, erode_px: int = 2,
                         min_pixels: int = 200) -> float:
    """How much the scene looks like the reference image where a homography puts it.

    The reference (the training image, model pixels) is projected into the scene by ``H``,
    smoothed first to the scene's resolution where it appears smaller there (so a far view is
    compared at the detail it can show), and compared with the scene by zero-mean normalized
    cross-correlation over the projected outline's pixels inside the frame (``erode_px`` in
    from its edge). Unlike the match count or the inliers, this looks at the whole visible
    object: a look-alike that shares a title, a frame or a pictogram with the object gives a
    homography with many inliers there, but its other parts do not correlate. It is invariant
    to the lighting's gain and offset.

    Parameters
    ----------
    reference
        ``(rows, cols)`` grey image of the object (model pixels).
    scene
        ``(rows, cols)`` grey image of the scene.
    H
        3x3 homography, model pixels to scene pixels.
    erode_px
        Pixels left out along the projected outline's edge (the board's border, interpolation).
    min_pixels
        Fewer compared pixels than this: NaN (too little of the object in view to tell).

    Returns
    -------
    float
        The correlation in ``[-1, 1]`` (1: the scene shows the reference there); NaN when too
        little of the outline is in the frame or either side is flat.

    Examples
    --------
    >>> ref = np.random.default_rng(0).integers(0, 256, (60, 80)).astype(np.uint8)
    >>> scene = np.zeros((120, 160), np.uint8); scene[20:80, 30:110] = ref
    >>> H = np.array([[1.0, 0, 30], [0, 1, 20], [0, 0, 1]])
    >>> round(appearance_agreement(ref, scene, H), 3)
    1.0
    """
    ref = check_gray(reference, name="reference").astype(np.float32)
    img = check_gray(scene, name="scene")
    Hm = np.asarray(H, np.float64)
    rows, cols = ref.shape
    outline = project_points(Hm, rectangle(cols, rows))
    if not np.isfinite(outline).all():
        return math.nan
    scale = math.sqrt(polygon_area(outline) / (rows * cols))
    if 0 < scale < 1:  # the reference's detail finer than the scene's pixels: smooth it first
        ref = cv2.GaussianBlur(ref, (0, 0), 0.5 / scale)
    size = (img.shape[1], img.shape[0])
    projected = cv2.warpPerspective(ref, Hm, size, flags=cv2.INTER_LINEAR)
    mask = cv2.warpPerspective(np.ones((rows, cols), np.uint8), Hm, size, flags=cv2.INTER_NEAREST)
    if erode_px > 0:
        mask = cv2.erode(mask, np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8), borderValue=0)
    inside = mask.astype(bool)
    if np.count_nonzero(inside) < min_pixels:
        return math.nan
    a = projected[inside].astype(np.float64)
    b = img[inside].astype(np.float64)
    a -= a.mean()
    b -= b.mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / den if den > 0 else math.nan


class Recognizer(Protocol):
    """Anything that looks for one trained object in a scene image."""

    def detect(self, scene: np.ndarray, *, rng: np.random.Generator) -> Detection:  # pragma: no cover
        ...


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """Features of an object in its reference image's pixel coordinates.

    Attributes
    ----------
    method : str
        Feature method name (see :func:`seeknav.vision.features.method_names`).
    options : dict
        The method's options, to extract scene features the same way.
    features : Features
        One row per feature cluster.
    support : ndarray of int64, shape (N,)
        Number of training views each feature was seen in.
    size : (int, int)
        Reference image ``(width, height)``, pixels.
    outline : ndarray, shape (4, 2)
        The object's outline in the reference image (its border by default).
    n_views : int
        Training images used (views whose homography failed are not counted).
    name : str
        A label for reports.
    """

    method: str
    options: dict[str, Any]
    features: Features
    support: NDArray[np.int64]
    size: tuple[int, int]
    outline: NDArray[np.float64]
    n_views: int = 1
    name: str = ""

    def __post_init__(self) -> None:
        sup = np.asarray(self.support, dtype=np.int64).reshape(-1)
        if sup.shape != (len(self.features),):
            raise BadInput(f"has {sup.shape[0]} values for {len(self.features)} features", field="support")
        object.__setattr__(self, "support", sup)
        out = np.asarray(self.outline, dtype=np.float64)
        if out.shape != (4, 2) or not np.isfinite(out).all():
            raise BadInput(f"must be 4 finite [x, y] corners, got shape {out.shape}", field="outline")
        object.__setattr__(self, "outline", out)
        w, h = (int(v) for v in self.size)
        if w <= 0 or h <= 0:
            raise BadInput(f"must be positive, got {self.size}", field="size")
        object.__setattr__(self, "size", (w, h))

    def extractor(self):
        """The feature method this model was trained with."""
        return create_method(self.method, **self.options)


def _mean_descriptor(rows: list[np.ndarray], binary: bool) -> np.ndarray:
    stack = np.vstack(rows)
    if binary:  # bitwise majority
        bits = np.unpackbits(stack, axis=1).mean(axis=0) >= 0.5
        return np.packbits(bits.astype(np.uint8))
    return normalize_rows(stack.mean(axis=0, keepdims=True))[0]


def train_object_model(images: Sequence[np.ndarray], *, method: str = "harris-sift",
                       options: dict[str, Any] | None = None, outline: np.ndarray | None = None,
                       rng: np.random.Generator, ratio: float = DEFAULT_RATIO,
                       min_view_inliers: int = DEFAULT_MIN_SCORE, min_support: int = 1,
                       name: str = "", tilts: Sequence[float] = ()) -> ObjectModel:
    """Build an object model from one or several grey images of the object.

    Parameters
    ----------
    images
        ``(rows, cols)`` grey images; the first is the reference view (model coordinates).
    method, options
        Feature method and its options.
    outline
        ``(4, 2)`` object corners in the reference image (default: the whole image).
    rng
        Seeds the homographies between views.
    ratio
        Ratio test of the view-to-reference matching.
    min_view_inliers
        A further view joins the model when its homography to the reference has this many
        inliers; other views are left out.
    min_support
        Keep only clusters seen in at least this many views (1 keeps everything).
    name
        A label.
    tilts
        Also describe simulated oblique views of the reference image at these tilts
        (:func:`~seeknav.vision.affine_views.synthesized_features`; e.g.
        :data:`~seeknav.vision.affine_views.DEFAULT_TILTS`); empty: the reference view only.

    Returns
    -------
    ObjectModel
    """
    if len(images) == 0:
        raise BadInput("no training images", field="images")
    extractor = create_method(method, **(options or {}))
    ref_img = check_gray(images[0], name="training image 1")
    h, w = ref_img.shape
    ref_outline = rectangle(w, h) if outline is None else np.asarray(outline, dtype=np.float64)
    ref = synthesized_features(extractor, ref_img, tilts=tilts) if len(tilts) else extractor(ref_img)
    clusters: list[list[np.ndarray]] = [[d] for d in ref.descriptors]
    pts = [ref.points]
    scales = [ref.scales]
    sigmas = [ref.sigmas()]
    oris = [ref.orientations]
    resps = [ref.responses]
    extra_desc: list[np.ndarray] = []
    n_views = 1
    for k, img in enumerate(images[1:], start=2):
        view = extractor(check_gray(img, name=f"training image {k}"))
        fit = fit_pair(ref, view, rng=rng, options=MatchOptions(ratio=ratio))
        m, hom = fit.matches, fit.homography
        if len(m) < max(4, min_view_inliers) or not hom.found or hom.n_inliers < min_view_inliers:
            continue
        n_views += 1
        inl = hom.inliers
        for qi, ti in zip(m.query[inl], m.train[inl]):
            clusters[qi].append(view.descriptors[ti])
        # the view's other features inside the object join the model in reference coordinates
        matched = np.zeros(len(view), bool)
        matched[m.train] = True
        view_outline = outline_from_homography(hom.H, ref_outline)
        if not is_convex_quad(view_outline):
            continue
        inside = np.array([cv2.pointPolygonTest(view_outline.astype(np.float32), (float(x), float(y)), False) > 0
                           for x, y in view.points]) if len(view) else np.zeros(0, bool)
        new = np.nonzero(~matched & inside)[0]
        if len(new):
            H_inv = np.linalg.inv(hom.H)
            p_ref = project_points(H_inv, view.points[new])
            zoom = np.sqrt(polygon_area(ref_outline) / max(polygon_area(view_outline), 1e-9))
            ok = np.isfinite(p_ref).all(axis=1)
            new, p_ref = new[ok], p_ref[ok]
            pts.append(p_ref)
            scales.append(view.scales[new] * zoom)
            sigmas.append(view.sigmas()[new])
            oris.append(view.orientations[new])
            resps.append(view.responses[new])
            extra_desc.extend(view.descriptors[new])
    desc = [_mean_descriptor(c, ref.binary) for c in clusters] + list(extra_desc)
    support = np.array([len(c) for c in clusters] + [1] * len(extra_desc), dtype=np.int64)
    dim = ref.dimension if len(ref) else extractor.dimension
    feats = Features(np.vstack(pts), np.concatenate(scales), np.concatenate(oris), np.concatenate(resps),
                     np.vstack(desc) if desc else np.zeros((0, dim)), method, ref.binary,
                     None if ref.position_sigmas is None else np.concatenate(sigmas))
    keep = support >= int(min_support)
    return ObjectModel(method, extractor.options(), feats.subset(keep), support[keep], (w, h), ref_outline,
                       n_views, name)


class FeatureRecognizer:
    """Recognize an :class:`ObjectModel` in scenes: matches, score, homography, outline.

    Parameters
    ----------
    model
        The trained object.
    ratio
        Lowe's ratio.
    min_score
        Recognized at this many two-way matches (the paper's N).
    threshold
        Homography inlier threshold, pixels.
    match_options
        The rest of the matching and fitting (:class:`~seeknav.vision.pair.MatchOptions`; its
        ``ratio`` and ``threshold`` are the two above).
    require_confidence
        Recognized only when the detection is also ``confident``. A model with synthesized views
        needs it: its many descriptors give unrelated scenes a score of 5-25 by chance, while
        the confidence of such scenes stays low.
    """

    def __init__(self, model: ObjectModel, *, ratio: float = DEFAULT_RATIO, min_score: int = DEFAULT_MIN_SCORE,
                 threshold: float = 3.0, match_options: MatchOptions | None = None,
                 require_confidence: bool = False) -> None:
        self.model = model
        self.require_confidence = bool(require_confidence)
        self.ratio = float(ratio)
        self.min_score = int(min_score)
        self.threshold = float(threshold)
        base = match_options or MatchOptions()
        self.match_options = MatchOptions(**{**vars(base), "ratio": self.ratio, "threshold": self.threshold})
        self.extractor = model.extractor()

    def detect_features(self, scene: Features, *, rng: np.random.Generator, scene_size: tuple[int, int] | None = None
                        ) -> Detection:
        """Detect the object among already extracted scene features.

        ``scene_size`` (``(width, height)``, pixels) is the area the confidence's chance model
        spreads random matches over; default the bounding box of the scene's features.
        """
        fit = fit_pair(self.model.features, scene, rng=rng, options=self.match_options)
        m, hom = fit.matches, fit.homography
        score = len(m)
        found = score >= self.min_score
        if not hom.found:
            return Detection(found and not self.require_confidence, score, 0, None, None, m)
        if scene_size is None:
            span = scene.points.max(axis=0) - scene.points.min(axis=0) + 1.0 if len(scene) else np.ones(2)
            scene_size = (int(span[0]), int(span[1]))
        conf = detection_confidence(hom.H, correspondences=len(fit.used), inliers=hom.n_inliers,
                                    model_outline=self.model.outline, scene_size=scene_size,
                                    threshold=self.threshold)
        found = found and (conf.confident or not self.require_confidence)
        outline = outline_from_homography(hom.H, self.model.outline)
        if not is_convex_quad(outline):
            return Detection(found, score, hom.n_inliers, None, hom.H, m, conf)
        return Detection(found, score, hom.n_inliers, outline, hom.H, m, conf)

    def detect(self, scene: np.ndarray, *, rng: np.random.Generator) -> Detection:
        """Detect the object in a grey scene image (``(rows, cols)`` uint8 or float32)."""
        img = check_gray(scene, name="scene")
        return self.detect_features(self.extractor(img), rng=rng, scene_size=(img.shape[1], img.shape[0]))


@dataclass(frozen=True, eq=False)
class ColorModel:
    """The colour-contour baseline's model: a hue band (or a grey band) and the object's aspect.

    Attributes
    ----------
    hue : (float, float)
        OpenCV hue range (0..180, may wrap: ``lo > hi``); ``None`` for a grey band.
    min_saturation, min_value : float
        Lower bounds of saturation and value (0..255).
    gray : (float, float) or None
        Grey-level band used when the object has no clear colour.
    """

    hue: tuple[float, float] | None
    min_saturation: float
    min_value: float
    gray: tuple[float, float] | None = None


class ColorContourRecognizer:
    """The humanoid paper's earlier recognizer: threshold on colour (or intensity), take the contour.

    Training learns the object's dominant hue (from saturated pixels) or, for a grey object, its
    grey band. Detection thresholds the scene, cleans the mask with an opening and a closing,
    and takes the largest contour; its minimum-area rectangle is the outline.

    Parameters
    ----------
    model
        From :meth:`train`.
    min_area
        Smallest accepted contour, as a fraction of the scene's area.
    """

    def __init__(self, model: ColorModel, *, min_area: float = 0.002) -> None:
        self.model = model
        self.min_area = float(min_area)

    @staticmethod
    def _bgr(image: np.ndarray, name: str) -> np.ndarray:
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
            raise BadInput("expected a uint8 image", field=name)
        if image.ndim == 2:
            check_gray(image, name=name)
            return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if image.ndim != 3 or image.shape[2] != 3 or min(image.shape[:2]) < 16:
            raise BadInput(f"expected a BGR image (rows, cols, 3) of at least 16x16, got {image.shape}", field=name)
        return image

    @classmethod
    def train(cls, images: Sequence[np.ndarray], *, min_saturation: float = 80.0, min_area: float = 0.002,
              hue_tolerance: float = 10.0) -> "ColorContourRecognizer":
        """Learn the object's colour from BGR (or grey) ``uint8`` images that show mostly the object."""
        if len(images) == 0:
            raise BadInput("no training images", field="images")
        hsv = np.vstack([cv2.cvtColor(cls._bgr(im, f"training image {k + 1}"), cv2.COLOR_BGR2HSV).reshape(-1, 3)
                         for k, im in enumerate(images)])
        sat = hsv[:, 1] >= min_saturation
        if sat.mean() > 0.3:
            hist = np.bincount(hsv[sat, 0], minlength=180).astype(float)
            hist = np.convolve(np.concatenate([hist[-5:], hist, hist[:5]]), np.ones(11) / 11, "valid")
            peak = float(np.argmax(hist))
            lo, hi = (peak - hue_tolerance) % 180, (peak + hue_tolerance) % 180
            min_val = float(np.percentile(hsv[sat, 2], 5)) * 0.5
            return cls(ColorModel((lo, hi), float(min_saturation), min_val), min_area=min_area)
        v = hsv[:, 2].astype(float)
        lo, hi = np.percentile(v, [5, 95])
        return cls(ColorModel(None, 0.0, 0.0, (float(lo), float(hi))), min_area=min_area)

    def mask(self, scene: np.ndarray) -> NDArray[np.uint8]:
        """The thresholded, cleaned mask (255 = object colour) of a scene."""
        bgr = self._bgr(scene, "scene")
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        m = self.model
        if m.hue is not None:
            lo, hi = m.hue
            h = hsv[:, :, 0].astype(np.float32)
            in_hue = (h >= lo) & (h <= hi) if lo <= hi else (h >= lo) | (h <= hi)
            mask = in_hue & (hsv[:, :, 1] >= m.min_saturation) & (hsv[:, :, 2] >= m.min_value)
        else:
            lo, hi = m.gray
            mask = (hsv[:, :, 2] >= lo) & (hsv[:, :, 2] <= hi)
        mask = mask.astype(np.uint8) * 255
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
        return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)

    def detect(self, scene: np.ndarray, *, rng: np.random.Generator | None = None) -> Detection:
        """Find the largest contour of the object's colour; its minimum-area rectangle is the outline."""
        mask = self.mask(scene)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if not contours:
            return Detection(False, 0)
        best = max(contours, key=cv2.contourArea)
        area = float(cv2.contourArea(best))
        if area < self.min_area * mask.size:
            return Detection(False, int(area))
        box = cv2.boxPoints(cv2.minAreaRect(best)).astype(np.float64)
        # clockwise from the top-left-most corner, like rectangle()
        start = int(np.argmin(box.sum(axis=1)))
        box = np.roll(box, -start, axis=0)
        e1, e2 = box[1] - box[0], box[2] - box[1]
        if e1[0] * e2[1] - e1[1] * e2[0] < 0:
            box = box[[0, 3, 2, 1]]
        return Detection(True, int(area), 0, box, None)


#: Recognizer method names: every feature method plus the colour baseline.
RECOGNIZER_METHODS = ("color-contour",)


def make_recognizer(method: str, images: Sequence[np.ndarray], *, rng: np.random.Generator,
                    options: dict[str, Any] | None = None, ratio: float = DEFAULT_RATIO,
                    min_score: int = DEFAULT_MIN_SCORE, outline: np.ndarray | None = None,
                    tilts: Sequence[float] = (), name: str = "") -> Recognizer:
    """Train a recognizer by name: a feature method (``harris-sift``, ``sift``, ...) or ``color-contour``.

    Feature methods take grey images; the colour baseline takes BGR images. ``tilts``: the model
    also holds simulated oblique views (see :func:`train_object_model`), matched with FGINN, and
    a detection counts as recognized only when it is also confident (``require_confidence``).
    ``name`` labels the model.
    """
    if method == "color-contour":
        return ColorContourRecognizer.train(images, **(options or {}))
    model = train_object_model(images, method=method, options=options, rng=rng, ratio=ratio, outline=outline,
                               tilts=tilts, name=name)
    match = MatchOptions(separation=SYNTHESIS_SEPARATION) if len(tilts) else None
    return FeatureRecognizer(model, ratio=ratio, min_score=min_score, match_options=match,
                             require_confidence=bool(len(tilts)))
