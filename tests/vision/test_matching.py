from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.vision import Features, is_recognized, match_descriptors, match_features, ratio_matches
from seeknav.vision.matching import Matches, descriptor_distances


def unit(*rows):
    a = np.array(rows, dtype=np.float32)
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def test_angle_distance():
    d = descriptor_distances(unit([1, 0, 0]), unit([0, 1, 0], [1, 1, 0], [2, 0, 0]))
    assert np.allclose(d, [[math.pi / 2, math.pi / 4, 0.0]], atol=1e-6)


def test_ratio_test_rejects_ambiguous_and_keeps_distinct():
    a = unit([1, 0, 0, 0], [0, 0, 1, 0])
    # a[0] has two almost equally close candidates; a[1] has one clear nearest
    b = unit([1, 0.10, 0, 0], [1, -0.11, 0, 0], [0, 0, 1, 0.05], [0, 1, 0, 0])
    m = ratio_matches(a, b, ratio=0.8)
    assert m.query.tolist() == [1] and m.train.tolist() == [2]
    loose = ratio_matches(a, b, ratio=1.0)
    assert loose.query.tolist() == [0, 1]


def test_two_way_check_removes_one_way_matches():
    # both a[0] and a[1] pick b[0] as their nearest (ratio passes); b[0] picks only a[0]
    a = unit([1, 0, 0], [1, 0.3, 0])
    b = unit([1, 0.02, 0], [0, 0, 1])
    one_way = match_descriptors(a, b, ratio=0.8, two_way=False)
    assert one_way.query.tolist() == [0, 1] and one_way.train.tolist() == [0, 0]
    two_way = match_descriptors(a, b, ratio=0.8)
    assert two_way.query.tolist() == [0] and two_way.train.tolist() == [0]


def test_hamming_matching():
    a = np.array([[0b00001111], [0b11110000]], np.uint8)
    b = np.array([[0b11110001], [0b00001111], [0b10101010]], np.uint8)
    assert descriptor_distances(a, b, binary=True).tolist() == [[7, 0, 4], [1, 8, 4]]
    m = match_descriptors(a, b, binary=True, ratio=0.8)
    assert sorted(zip(m.query.tolist(), m.train.tolist())) == [(0, 1), (1, 0)]


def test_recognized_at_five():
    m = Matches(np.arange(5), np.arange(5), np.zeros(5))
    assert is_recognized(m) and not is_recognized(Matches(np.arange(4), np.arange(4), np.zeros(4)))


def test_mismatched_methods_refused():
    fa = Features(np.zeros((1, 2)), [1.0], [0.0], [1.0], unit([1] * 128), "sift")
    fb = Features(np.zeros((1, 2)), [1.0], [0.0], [1.0], np.zeros((1, 32), np.uint8), "orb", True)
    with pytest.raises(BadInput):
        match_features(fa, fb)
    assert len(match_features(fa, Features.empty(128))) == 0


def _features(points, descriptors):
    n = len(points)
    return Features(np.asarray(points, float), np.ones(n), np.zeros(n), np.ones(n), unit(*descriptors))


def test_fginn_lets_two_descriptors_of_one_place_pass_but_not_of_two_places():
    # B holds two near-identical descriptors: at one place (copies) and, in b2, at another place
    a = unit([1, 0, 0, 0])
    b_same = np.array([[10.0, 10.0], [11.0, 10.0], [200.0, 50.0]])
    b_apart = np.array([[10.0, 10.0], [90.0, 10.0], [200.0, 50.0]])
    b = unit([1, 0.05, 0, 0], [1, -0.06, 0, 0], [0, 1, 0, 0])
    assert len(ratio_matches(a, b, ratio=0.8)) == 0  # the plain test cannot tell them apart
    m = ratio_matches(a, b, ratio=0.8, points_b=b_same, separation=5.0)
    assert m.query.tolist() == [0] and m.train.tolist() == [0]
    assert len(ratio_matches(a, b, ratio=0.8, points_b=b_apart, separation=5.0)) == 0


def test_guided_matches_only_pair_features_the_homography_puts_close():
    from seeknav.vision.matching import guided_matches

    rng = np.random.default_rng(1)
    desc = rng.normal(size=(6, 8)) ** 2
    pts = rng.uniform(0, 100, size=(6, 2))
    H = np.array([[1.0, 0, 20.0], [0, 1.0, -5.0], [0, 0, 1.0]])
    a = _features(pts, desc)
    moved = pts + [20.0, -5.0]
    moved[5] += [30.0, 0.0]  # this one is not where H puts it
    b = _features(moved, desc + 0.01 * rng.normal(size=desc.shape) ** 2)
    g = guided_matches(a, b, H, radius=4.0, ratio=0.9)
    assert g.query.tolist() == [0, 1, 2, 3, 4] and g.train.tolist() == [0, 1, 2, 3, 4]
    # with a wrong homography nothing is near, so nothing matches
    assert len(guided_matches(a, b, np.eye(3), radius=4.0)) == 0
