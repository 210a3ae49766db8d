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
