"""Affine view synthesis: the simulated views' geometry, and features mapped back to the image."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.vision.affine_views import simulate_view, synthesized_features, view_affines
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
