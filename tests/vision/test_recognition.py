from __future__ import annotations

import cv2
import numpy as np
import pytest

from seeknav.vision import ColorContourRecognizer, FeatureRecognizer, grade_outline, outline_coverage
from seeknav.vision import train_object_model

# corners of the box in box_in_scene.png, picked by hand (as in benchmarks/homography.py)
BOX_TRUE_OUTLINE = np.array([[118.0, 161.0], [284.0, 175.0], [267.0, 297.0], [88.0, 273.0]])


def test_box_found_in_scene_with_a_good_outline(box_images):
    box, scene = box_images
    model = train_object_model([box], method="harris-sift", rng=np.random.default_rng(0))
    det = FeatureRecognizer(model).detect(scene, rng=np.random.default_rng(0))
    assert det.found and det.score >= 20 and det.inliers >= 20
    assert grade_outline(outline_coverage(det.outline, BOX_TRUE_OUTLINE)) == "good"
    js = det.to_json()
    assert set(js) == {"found", "score", "inliers", "outline", "homography", "confident", "confidence"}
    assert len(js["outline"]) == 4 and js["confident"] and det.confident
    conf = js["confidence"]
    assert conf["inlier_ratio"] > 0.8 and conf["log10_nfa"] < -20 and 1.0 <= conf["anisotropy"] < 2.0
    assert 0.4 < conf["scale"] < 0.8  # the box is about 0.6 of its training size in the scene


def test_no_object_in_a_flat_or_unrelated_scene(box_images, graf_crop):
    box, _ = box_images
    rec = FeatureRecognizer(train_object_model([box], method="harris-sift", rng=np.random.default_rng(0)))
    flat = rec.detect(np.full((200, 200), 90, np.uint8), rng=np.random.default_rng(0))
    assert not flat.found and flat.outline is None and flat.score == 0
    other = rec.detect(graf_crop, rng=np.random.default_rng(0))
    assert not other.found and other.score < 5


def test_several_views_cluster_recurring_features(box_images):
    box, _ = box_images
    h, w = box.shape
    H = np.array([[0.85, 0.1, 30.0], [-0.05, 0.9, 20.0], [1e-4, 0.0, 1.0]])
    view2 = cv2.warpPerspective(box, H, (w + 60, h + 40), borderValue=128)
    rng = np.random.default_rng(0)
    one = train_object_model([box], method="harris-sift", rng=rng)
    two = train_object_model([box, view2], method="harris-sift", rng=rng)
    assert one.n_views == 1 and two.n_views == 2
    assert (two.support >= 2).sum() >= 30          # recurring features were clustered
    assert len(two.features) > len(one.features)   # and the second view added its own
    kept = train_object_model([box, view2], method="harris-sift", rng=rng, min_support=2)
    assert np.all(kept.support >= 2) and len(kept.features) == (two.support >= 2).sum()


def test_color_contour_baseline_on_a_coloured_target():
    rng = np.random.default_rng(0)
    scene = rng.integers(60, 120, (240, 320, 3)).astype(np.uint8)   # grey-ish clutter
    cv2.rectangle(scene, (200, 30), (260, 90), (200, 60, 40), -1)   # a blue distractor
    target = np.array([[60, 100], [160, 80], [175, 170], [75, 190]], np.int32)
    cv2.fillPoly(scene, [target], (30, 30, 210))                      # the red object
    patch = np.zeros((40, 40, 3), np.uint8)
    patch[:] = (35, 25, 200)
    rec = ColorContourRecognizer.train([patch])
    det = rec.detect(scene)
    assert det.found and det.outline is not None
    cov = outline_coverage(det.outline, target.astype(float))
    assert cov > 0.75
    empty = rng.integers(60, 120, (240, 320, 3)).astype(np.uint8)
    assert not rec.detect(empty).found


def _turned_box(box, squeeze):
    """The box turned about its vertical axis (narrower, in perspective) on a grey 640x480 wall."""
    from seeknav.vision.homography import rectangle

    h, w = box.shape
    x1 = 200 + w * squeeze * 1.6
    dst = np.float32([[200, 120], [x1, 150], [x1, 330], [200, 360]])
    H = cv2.getPerspectiveTransform(rectangle(w, h).astype(np.float32), dst)
    return cv2.warpPerspective(box, H, (640, 480), borderValue=110), dst


def test_synthesized_views_recognize_an_oblique_box_the_frontal_model_misses(box_images):
    from seeknav.vision.affine_views import DEFAULT_TILTS
    from seeknav.vision.recognition import make_recognizer

    box, _ = box_images
    scene, true = _turned_box(box, 0.25)  # about 65 degrees off the box's normal
    frontal = make_recognizer("harris-sift", [box], rng=np.random.default_rng(0))
    views = make_recognizer("harris-sift", [box], rng=np.random.default_rng(0), tilts=DEFAULT_TILTS)
    miss = frontal.detect(scene, rng=np.random.default_rng(0))
    hit = views.detect(scene, rng=np.random.default_rng(0))
    assert not miss.confident and miss.inliers < 8
    assert hit.found and hit.confident and hit.inliers >= 50
    assert grade_outline(outline_coverage(hit.outline, true)) == "good"
    assert 2.0 < hit.confidence.anisotropy < 3.0  # the oblique view shows in the conditioning


def test_confidence_counts_few_consistent_matches_and_refuses_a_fluke_or_a_mirror():
    from seeknav.vision.homography import rectangle
    from seeknav.vision.recognition import detection_confidence

    outline = rectangle(300, 200)
    oblique = np.array([[0.45, 0.0, 200.0], [-0.1, 0.9, 120.0], [-0.0008, 0.0, 1.0]])
    far = detection_confidence(oblique, correspondences=9, inliers=8, model_outline=outline, scene_size=(640, 480))
    assert far.confident and far.inlier_ratio == pytest.approx(8 / 9) and far.anisotropy > 1.2
    fluke = detection_confidence(np.eye(3), correspondences=6, inliers=4, model_outline=outline,
                                 scene_size=(640, 480))
    assert not fluke.confident and fluke.log10_nfa > 0
    # more inliers among the same matches are always more convincing
    assert (detection_confidence(oblique, correspondences=30, inliers=20, model_outline=outline,
                                 scene_size=(640, 480)).log10_nfa
            < detection_confidence(oblique, correspondences=30, inliers=10, model_outline=outline,
                                   scene_size=(640, 480)).log10_nfa)
    mirror = np.diag([-1.0, 1.0, 1.0]) @ np.eye(3) + np.array([[0, 0, 400.0], [0, 0, 0], [0, 0, 0]])
    flipped = detection_confidence(mirror, correspondences=40, inliers=40, model_outline=outline,
                                   scene_size=(640, 480))
    assert flipped.anisotropy == float("inf") and not flipped.confident


def test_a_model_with_views_needs_confidence_so_unrelated_scenes_stay_unrecognized(box_images, graf_crop,
                                                                                    boat_crop):
    from seeknav.vision.affine_views import DEFAULT_TILTS
    from seeknav.vision.recognition import make_recognizer

    box, scene = box_images
    rec = make_recognizer("harris-sift", [box], rng=np.random.default_rng(0), tilts=DEFAULT_TILTS)
    assert rec.require_confidence
    for other in (graf_crop, boat_crop, np.full((240, 320), 90, np.uint8)):
        det = rec.detect(other, rng=np.random.default_rng(0))
        assert not det.found and not det.confident
    hit = rec.detect(scene, rng=np.random.default_rng(0))
    assert hit.found and hit.confident and grade_outline(outline_coverage(hit.outline, BOX_TRUE_OUTLINE)) == "good"


def _projected(image: np.ndarray, H: np.ndarray, *, gain: float = 1.0, offset: float = 0.0,
               noise: float = 0.0) -> np.ndarray:
    """``image`` projected by ``H`` into a 640 x 480 grey scene, under other lighting, with noise."""
    scene = cv2.warpPerspective(image.astype(np.float32), H, (640, 480), borderValue=100.0)
    scene = gain * scene + offset + np.random.default_rng(5).normal(0.0, noise, scene.shape)
    return np.clip(scene, 0, 255).astype(np.uint8)


def test_a_look_alike_that_shares_half_of_the_object_does_not_look_like_it(boat_crop, graf_crop):
    from seeknav.vision.recognition import appearance_agreement

    h, w = boat_crop.shape
    look_alike = boat_crop.copy()
    look_alike[:, w // 2:] = graf_crop[:h, w // 2:w]  # the same left half, another right half
    H = np.array([[0.9, 0.12, 120.0], [-0.06, 0.95, 60.0], [2e-4, 1e-4, 1.0]])
    model = train_object_model([boat_crop], method="harris-sift", rng=np.random.default_rng(0))
    fake = _projected(look_alike, H, gain=0.8, offset=20.0, noise=3.0)
    det = FeatureRecognizer(model).detect(fake, rng=np.random.default_rng(0))
    assert det.found and det.inliers >= 20  # the matches on the shared half make a detection
    assert appearance_agreement(boat_crop, fake, det.homography) < 0.7
    real = _projected(boat_crop, H, gain=0.8, offset=20.0, noise=3.0)
    det = FeatureRecognizer(model).detect(real, rng=np.random.default_rng(0))
    assert appearance_agreement(boat_crop, real, det.homography) > 0.95  # lighting and noise aside


def test_appearance_agreement_compares_a_far_view_at_its_own_resolution(boat_crop):
    from seeknav.vision.recognition import appearance_agreement

    H = np.array([[0.25, 0.0, 300.0], [0.0, 0.25, 200.0], [0.0, 0.0, 1.0]])  # a quarter of the size
    small = cv2.resize(boat_crop, None, fx=0.25, fy=0.25, interpolation=cv2.INTER_AREA)
    scene = np.full((480, 640), 100, np.uint8)
    scene[200:200 + small.shape[0], 300:300 + small.shape[1]] = small
    assert appearance_agreement(boat_crop, scene, H) > 0.9
    flipped = scene.copy()
    flipped[200:200 + small.shape[0], 300:300 + small.shape[1]] = small[::-1, ::-1]
    assert appearance_agreement(boat_crop, flipped, H) < 0.5


def test_appearance_agreement_cannot_tell_without_enough_of_the_object_in_view(boat_crop):
    from seeknav.vision.recognition import appearance_agreement

    outside = np.array([[1.0, 0.0, 700.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # right of the frame
    assert np.isnan(appearance_agreement(boat_crop, np.full((480, 640), 90, np.uint8), outside))
    flat = np.array([[1.0, 0.0, 10.0], [0.0, 1.0, 10.0], [0.0, 0.0, 1.0]])
    assert np.isnan(appearance_agreement(boat_crop, np.full((480, 640), 90, np.uint8), flat))
