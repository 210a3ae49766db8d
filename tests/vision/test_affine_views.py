"""Affine view synthesis: the simulated views' geometry, and features mapped back to the image."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.vision.affine_views import (HALF_STEP_ZOOMS, TILT_SIGMA_POWER, simulate_view, synthesized_features,
                                        view_affines)
from seeknav.vision.features import create_method


@pytest.mark.parametrize("tilt, longitude", [(1.0, 0.3), (2.0, 0.0), (2.0, 1.0), (math.sqrt(2), 2.5)])
def test_a_bright_dot_lands_where_the_affine_map_says(tilt, longitude):
    img = np.zeros((100, 160), np.uint8)
    img[30:33, 120:123] = 255
    view, A, valid = simulate_view(img, tilt, longitude)
    expect = A @ [121.0, 31.0, 1.0]
    w = view.astype(float) * (view > 0.5 * view.max())
    ys, xs = np.mgrid[: view.shape[0], : view.shape[1]]
    x, y = (w * xs).sum() / w.sum(), (w * ys).sum() / w.sum()  # the dot's centroid
    assert np.hypot(x - expect[0], y - expect[1]) <= 0.6
    # the view is about 1/tilt as wide as the rotated image and holds all of it
    assert valid.sum() == pytest.approx(img.size / tilt, rel=0.08)


def test_longitudes_get_denser_with_the_tilt_and_bad_tilts_are_refused():
    assert len(view_affines([math.sqrt(2)])) == 4 and len(view_affines([2.0])) == 5
    with pytest.raises(BadInput, match="tilts"):
        view_affines([1.0])


def test_synthesized_features_hold_the_image_own_first_and_stay_inside_it(boat_crop):
    method = create_method("harris-sift")
    own = method(boat_crop)
    both = synthesized_features(method, boat_crop, tilts=(2.0,))
    assert len(both) > 2 * len(own)
    assert np.array_equal(both.points[: len(own)], own.points)
    h, w = boat_crop.shape
    assert (both.points >= -1).all() and (both.points[:, 0] <= w).all() and (both.points[:, 1] <= h).all()
    # a corner found in a simulated view sits where the image's own corner is, after mapping back
    extra = both.points[len(own):]
    nearest = np.min(np.linalg.norm(extra[:, None, :] - own.points[None, :, :], axis=2), axis=1)
    assert np.median(nearest) < 3.0
    # the image's own keypoints are the precise ones; a tilt-2 view's count t**power times less sure
    assert np.array_equal(both.sigmas()[: len(own)], np.ones(len(own)))
    assert np.allclose(both.sigmas()[len(own):], 2.0 ** TILT_SIGMA_POWER)
    assert own.position_sigmas is None and both.subset(np.arange(3)).position_sigmas.shape == (3,)


def test_a_zoom_view_between_the_pyramid_scales_matches_a_scene_zoomed_out_there(data_dir):
    # harris-sift samples scale in steps of 2**(1/3); a scene 2**(5/6) smaller than the model falls
    # half-way between two of them, where the model's own descriptors are one size off
    from seeknav.vision.pair import MatchOptions, fit_pair

    img = cv2.imread(str(data_dir / "images" / "oxford_affine" / "boat" / "img1.pgm"), cv2.IMREAD_GRAYSCALE)
    zoom = 2.0 ** (5.0 / 6.0)
    small = cv2.resize(cv2.GaussianBlur(img, (0, 0), 0.6 * math.sqrt(zoom ** 2 - 1)),
                       (round(img.shape[1] / zoom), round(img.shape[0] / zoom)), interpolation=cv2.INTER_LINEAR)
    method = create_method("harris-sift")
    own = method(img)
    with_zoom = synthesized_features(method, img, tilts=(), zooms=HALF_STEP_ZOOMS)
    assert np.array_equal(with_zoom.points[: len(own)], own.points) and len(with_zoom) > 1.3 * len(own)
    extra = slice(len(own), None)
    assert np.median(with_zoom.scales[extra]) > np.median(own.scales)  # the shrunk view's corners are coarser
    h, w = img.shape
    assert (with_zoom.points[extra] >= -1).all() and (with_zoom.points[extra, 0] <= w).all()
    scene = method(small)
    opts = MatchOptions(separation=5.0)
    plain = fit_pair(own, scene, rng=np.random.default_rng(0), options=opts).homography.n_inliers
    zoomed = fit_pair(with_zoom, scene, rng=np.random.default_rng(0), options=opts).homography.n_inliers
    assert zoomed >= 1.25 * plain  # (960 -> 1377 inliers)
    with pytest.raises(BadInput, match="zooms"):
        synthesized_features(method, img, tilts=(), zooms=(1.0,))
