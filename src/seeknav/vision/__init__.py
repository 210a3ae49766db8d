"""Recognition: detectors and descriptors chosen by name, matching, object models, outlines.

Feature methods (:func:`create_method`): ``harris-sift`` (the humanoid paper's Harris corners
with SIFT descriptors), ``sift``, ``orb``, ``akaze`` (OpenCV) and ``surf`` (a SURF-style
Fast-Hessian detector with the 64-D Haar descriptor). Matching by descriptor angle with Lowe's
ratio test and the two-way check (:func:`match_features`); robust homographies and outline
grading (:mod:`seeknav.vision.homography`); the one match-and-fit pipeline (:func:`fit_pair`);
affine view synthesis for oblique views (:mod:`seeknav.vision.affine_views`); object models,
the feature recognizer, its confidence and the colour-contour baseline
(:mod:`seeknav.vision.recognition`); the recognition trial (:mod:`seeknav.vision.trial`).

Everything here is pure: no files, no printing, no plotting (see :mod:`seeknav.io.keypoints`,
:mod:`seeknav.io.object_model` and :mod:`seeknav.viz.matches`).
"""

from seeknav.vision.affine_views import DEFAULT_TILTS, synthesized_features
from seeknav.vision.features import Features, FeatureMethod, create_method, method_names, register_method
from seeknav.vision.homography import (
    HomographyResult,
    estimate_homography,
    grade_outline,
    mean_corner_error,
    outline_coverage,
    project_points,
    rectangle,
)
from seeknav.vision.matching import (
    DEFAULT_MIN_SCORE,
    DEFAULT_RATIO,
    Matches,
    is_recognized,
    match_descriptors,
    match_features,
    ratio_matches,
)
from seeknav.vision.pair import MatchOptions, PairFit, fit_pair
from seeknav.vision.prefilter import PrefilterOptions, prefilter
from seeknav.vision.recognition import (
    ColorContourRecognizer,
    Confidence,
    Detection,
    FeatureRecognizer,
    ObjectModel,
    Recognizer,
    detection_confidence,
    make_recognizer,
    train_object_model,
)

__all__ = [
    "Features", "FeatureMethod", "create_method", "method_names", "register_method",
    "Matches", "match_features", "match_descriptors", "ratio_matches", "is_recognized",
    "DEFAULT_RATIO", "DEFAULT_MIN_SCORE",
    "HomographyResult", "estimate_homography", "project_points", "rectangle", "mean_corner_error",
    "outline_coverage", "grade_outline",
    "PrefilterOptions", "prefilter",
    "ObjectModel", "train_object_model", "FeatureRecognizer", "ColorContourRecognizer", "Detection",
    "Recognizer", "make_recognizer", "Confidence", "detection_confidence",
    "MatchOptions", "PairFit", "fit_pair", "DEFAULT_TILTS", "synthesized_features",
]
