from __future__ import annotations

import cv2
import numpy as np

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
    assert set(js) == {"found", "score", "inliers", "outline", "homography"} and len(js["outline"]) == 4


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
