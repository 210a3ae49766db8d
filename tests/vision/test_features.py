from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.vision import create_method, match_features, method_names, project_points
from seeknav.vision.harris import harris_corners


def test_registry_names_and_errors():
    assert {"harris-sift", "sift", "surf", "orb", "akaze"} <= set(method_names())
    with pytest.raises(BadInput, match="unknown feature method"):
        create_method("nope")
    with pytest.raises(BadInput, match="bad options"):
        create_method("harris-sift", no_such_option=1)
    with pytest.raises(BadInput):
        create_method("harris-sift", sigma=-1.0)


@pytest.mark.parametrize("image, message", [
    (np.zeros((40, 40, 3), np.uint8), "colour"),
    (np.zeros((40, 40), np.float64), "dtype"),
    (np.zeros((8, 40), np.uint8), "too small"),
    (np.zeros((0, 0), np.uint8), "empty"),
    (np.full((40, 40), np.nan, np.float32), "NaN"),
    ([[1, 2], [3, 4]], "numpy array"),
])
def test_bad_images_raise_one_line_bad_input(image, message):
    with pytest.raises(BadInput, match=message) as exc:
        create_method("harris-sift")(image)
    assert "\n" not in exc.value.one_line()


def test_flat_image_has_no_features():
    for name in ("harris-sift", "surf", "sift"):
        f = create_method(name)(np.full((64, 64), 128, np.uint8))
        assert len(f) == 0 and f.descriptors.shape[1] in (64, 128)


def test_harris_corners_of_a_square_in_descending_order():
    img = np.zeros((80, 80), np.uint8)
    img[20:60, 20:60] = 255
    c = harris_corners(img, sigma=2.0, min_distance=5)
    assert len(c.points) == 4
    assert np.all(np.diff(c.responses) <= 0)
    true = np.array([[19.5, 19.5], [59.5, 19.5], [19.5, 59.5], [59.5, 59.5]])
    d = np.linalg.norm(c.points[:, None] - true[None], axis=2).min(axis=1)
    assert np.all(d < 3.0)


def test_paper_form_is_single_scale(boat_crop):
    f = create_method("harris-sift", levels=1, finer_levels=0)(boat_crop)
    assert len(f) > 20
    assert np.allclose(f.scales, 3.0)
    # min distance 10 between corners (square blocking: Chebyshev distance > 10)
    p = f.points
    cheb = np.abs(p[:, None] - p[None]).max(axis=2) + np.eye(len(p)) * 1e9
    assert cheb.min() > 9.0


@pytest.mark.parametrize("name", ["harris-sift", "surf", "sift", "orb", "akaze"])
def test_descriptor_types(name, boat_crop):
    f = create_method(name)(boat_crop)
    assert len(f) > 20
    assert f.points.shape == (len(f), 2) and f.scales.shape == (len(f),)
    assert np.all((f.orientations >= -math.pi) & (f.orientations < math.pi))
    if f.binary:
        assert f.descriptors.dtype == np.uint8
    else:
        assert f.descriptors.dtype == np.float32
        assert np.allclose(np.linalg.norm(f.descriptors, axis=1), 1.0, atol=1e-4)
        assert f.dimension == (64 if name == "surf" else 128)


def _consistent(fa, fb, m, A):
    pa, pb = m.points(fa, fb)
    H = np.vstack([A, [0, 0, 1]])
    return np.linalg.norm(project_points(H, pa) - pb, axis=1) < 2.5


@pytest.mark.parametrize("name", ["harris-sift", "surf"])
@pytest.mark.parametrize("angle_deg", [30.0, 90.0])
def test_rotation_invariance(name, angle_deg, boat_crop):
    h, w = boat_crop.shape
    A = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), angle_deg, 1.0)
    rotated = cv2.warpAffine(boat_crop, A, (w, h), flags=cv2.INTER_LINEAR)
    method = create_method(name)
    fa, fb = method(boat_crop), method(rotated)
    m = match_features(fa, fb)
    ok = _consistent(fa, fb, m, A)
    assert ok.sum() >= 25
    assert ok.mean() > 0.7
    # the orientations of the good matches turn with the image (image y down: angle -> -angle)
    dtheta = np.angle(np.exp(1j * (fb.orientations[m.train[ok]] - fa.orientations[m.query[ok]]
                                   + math.radians(angle_deg))))
    assert np.median(np.abs(dtheta)) < math.radians(10)


@pytest.mark.parametrize("scale", [0.6, 1.5])
def test_scale_invariance(scale, boat_crop):
    A = np.array([[scale, 0, (scale - 1) * 0.5], [0, scale, (scale - 1) * 0.5]])
    resized = cv2.resize(boat_crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    method = create_method("harris-sift")
    fa, fb = method(boat_crop), method(resized)
    m = match_features(fa, fb)
    ok = _consistent(fa, fb, m, A)
    assert ok.sum() >= 20 and ok.mean() > 0.7
    ratio = fb.scales[m.train[ok]] / fa.scales[m.query[ok]]
    assert abs(np.median(ratio) / scale - 1) < 0.3


def test_single_scale_form_loses_scale_change(boat_crop):
    """The paper's single-scale detector matches far fewer features across a zoom than the default."""
    resized = cv2.resize(boat_crop, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    A = np.array([[0.5, 0, -0.25], [0, 0.5, -0.25]])
    counts = []
    for opts in ({"levels": 1, "finer_levels": 0}, {}):
        method = create_method("harris-sift", **opts)
        fa, fb = method(boat_crop), method(resized)
        counts.append(int(_consistent(fa, fb, match_features(fa, fb), A).sum()))
    assert counts[1] > 3 * max(counts[0], 1)


def test_prefilter_switch_changes_features(boat_crop):
    plain = create_method("harris-sift", prefilter=False)(boat_crop)
    filtered = create_method("harris-sift", prefilter=True)(boat_crop)
    assert create_method("surf").prefilter and not create_method("harris-sift").prefilter
    assert len(plain) != len(filtered) or not np.allclose(plain.points, filtered.points)


def test_input_not_modified(boat_crop):
    img = boat_crop.copy()
    create_method("harris-sift", prefilter=True)(img)
    assert np.array_equal(img, boat_crop)
