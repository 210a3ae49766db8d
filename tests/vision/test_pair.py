"""The pair pipeline: match, fit, optionally a guided pass; and RootSIFT descriptors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from seeknav.errors import BadInput
import dataclasses

from seeknav.vision.features import Features, create_method
from seeknav.vision.homography import mean_corner_error
from seeknav.vision.pair import MatchOptions, fit_pair
from seeknav.vision.sift_descriptor import root_sift


@pytest.fixture(scope="module")
def warped(graf_crop):
    H = np.array([[0.9, 0.12, 25.0], [-0.08, 0.95, 18.0], [2e-4, -1e-4, 1.0]])
    h, w = graf_crop.shape
    return graf_crop, cv2.warpPerspective(graf_crop, H, (w, h), borderValue=128), H


@pytest.mark.parametrize("options", [MatchOptions(), MatchOptions(separation=5.0, guided_radius=6.0)])
def test_fit_recovers_a_known_warp(warped, options):
    a, b, H = warped
    m = create_method("harris-sift")
    fa, fb = m(a), m(b)
    fit = fit_pair(fa, fb, rng=np.random.default_rng(0), options=options)
    assert fit.homography.found and mean_corner_error(fit.homography.H, H, a.shape[1], a.shape[0]) < 1.5
    pa, pb = fit.inlier_points(fa, fb)
    assert len(pa) == fit.homography.n_inliers >= 30
    assert np.median(np.linalg.norm(cv2.perspectiveTransform(pa[None], H)[0] - pb, axis=1)) < 1.5
    if options.guided_radius:  # the guided pass is kept only when it finds more inliers
        assert fit.used is fit.matches or fit.homography.n_inliers >= 30


def test_the_fit_trusts_the_precise_keypoints_more(warped):
    """Half the correspondences shifted 1.5 px (as a synthesized view's keypoints may be): with
    their position_sigmas at 4 the fit follows the exact half, without them it splits the shift."""
    a, b, H = warped
    h, w = a.shape
    rng = np.random.default_rng(1)
    pa = np.column_stack([rng.uniform(0, w, 200), rng.uniform(0, h, 200)])
    pb = cv2.perspectiveTransform(pa[None], H)[0]
    pb[100:] += [1.5, 0.0]
    desc = np.abs(rng.normal(size=(200, 128))).astype(np.float32)  # distinct: each matches its twin
    ones = np.ones(200)
    fa = Features(pa, ones, np.zeros(200), ones, desc)
    fb = Features(pb, ones, np.zeros(200), ones, desc)
    plain = fit_pair(fa, fb, rng=np.random.default_rng(0))
    sure = fit_pair(dataclasses.replace(fa, position_sigmas=np.r_[np.ones(100), np.full(100, 4.0)]), fb,
                    rng=np.random.default_rng(0))
    assert len(plain.matches) == 200 and plain.homography.n_inliers == sure.homography.n_inliers == 200
    e_plain = mean_corner_error(plain.homography.H, H, w, h)
    e_sure = mean_corner_error(sure.homography.H, H, w, h)
    assert e_sure < 0.2 < 0.5 < e_plain


def test_bad_options_name_the_field():
    with pytest.raises(BadInput, match="guided_radius"):
        MatchOptions(guided_radius=0)
    with pytest.raises(BadInput, match="separation"):
        MatchOptions(separation=-1.0)


def test_root_sift_is_unit_length_and_the_sqrt_of_l1_normalized(boat_crop):
    d = np.abs(np.random.default_rng(0).normal(size=(5, 128))).astype(np.float32)
    r = root_sift(d)
    assert np.allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-5)
    assert np.allclose(r ** 2, d / d.sum(axis=1, keepdims=True), atol=1e-6)
    assert np.array_equal(root_sift(np.zeros((2, 4))), np.zeros((2, 4)))
    plain = create_method("harris-sift")(boat_crop)
    rooted = create_method("harris-sift", root=True)(boat_crop)
    assert np.array_equal(plain.points, rooted.points)
    assert np.allclose(rooted.descriptors, root_sift(plain.descriptors), atol=1e-6)
