from __future__ import annotations

import cv2
import numpy as np
import pytest

from seeknav.vision import create_method, estimate_homography, grade_outline, match_features, mean_corner_error
from seeknav.vision.homography import is_convex_quad, outline_coverage, project_points, refine_homography


def test_homography_recovery_on_a_synthetic_warp(graf_crop):
    h, w = graf_crop.shape
    H_true = np.array([[0.9, 0.12, 12.0], [-0.08, 0.95, 20.0], [2e-4, -1e-4, 1.0]])
    warped = cv2.warpPerspective(graf_crop, H_true, (w, h), flags=cv2.INTER_LINEAR)
    method = create_method("harris-sift")
    fa, fb = method(graf_crop), method(warped)
    m = match_features(fa, fb)
    pa, pb = m.points(fa, fb)
    res = estimate_homography(pa, pb, rng=np.random.default_rng(0))
    assert res.found and res.n_inliers >= 30
    assert mean_corner_error(res.H, H_true, w, h) <= 1.0


def test_estimate_is_seeded_and_handles_too_few_points():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 200, (60, 2))
    H = np.array([[1.1, 0.05, 3.0], [-0.02, 0.95, -4.0], [1e-4, 0.0, 1.0]])
    b = project_points(H, a) + rng.normal(0, 0.3, a.shape)
    b[:15] = rng.uniform(0, 200, (15, 2))  # outliers
    r1 = estimate_homography(a, b, rng=np.random.default_rng(5))
    r2 = estimate_homography(a, b, rng=np.random.default_rng(5))
    assert np.array_equal(r1.H, r2.H) and np.array_equal(r1.inliers, r2.inliers)
    assert not r1.inliers[:15].any() and r1.inliers[15:].mean() > 0.9
    assert not estimate_homography(a[:3], b[:3], rng=rng).found


def test_refinement_reaches_the_exact_homography():
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 300, (40, 2))
    H = np.array([[0.8, 0.1, 20.0], [-0.1, 1.2, 5.0], [3e-4, 1e-4, 1.0]])
    b = project_points(H, a)
    start = H + np.array([[0.01, 0, 1.0], [0, -0.01, 0.5], [1e-5, 0, 0]])
    Hr = refine_homography(start, a, b)
    assert np.allclose(Hr, H, atol=1e-6)


def rect(w, h, x0=0.0, y0=0.0):
    return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]], float)


@pytest.mark.parametrize("height, grade", [(100, "good"), (76, "good"), (75, "okay"), (26, "okay"),
                                           (25, "bad"), (10, "bad")])
def test_outline_grading_at_the_thresholds(height, grade):
    true = rect(100, 100)
    cov = outline_coverage(rect(100, height), true)
    assert cov == pytest.approx(height / 100)
    assert grade_outline(cov) == grade


def test_an_outline_much_larger_than_the_object_is_not_good():
    assert grade_outline(outline_coverage(rect(200, 200, -50, -50), rect(100, 100))) == "bad"
    assert outline_coverage(None, rect(10, 10)) == 0.0
    bowtie = np.array([[0, 0], [100, 100], [100, 0], [0, 100]], float)
    assert not is_convex_quad(bowtie) and outline_coverage(bowtie, rect(100, 100)) == 0.0
