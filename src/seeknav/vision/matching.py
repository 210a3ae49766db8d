"""Descriptor matching: the angle between unit descriptors, Lowe's ratio test and the two-way check.

For float descriptors normalized to unit length, the distance of two descriptors is the angle
``arccos(a . b)`` between them. A feature of A is matched to its nearest feature of B when the
nearest distance is below ``ratio`` times the second nearest (Lowe 2004, section 7.1); the
two-way check keeps the match only if the same test from B to A picks the same pair (the
humanoid paper's match both ways). The *score* of two images is the number of two-way matches;
an object is recognized at ``score >= min_score`` (N = 5 in the paper).

Binary descriptors (ORB, AKAZE) use the Hamming distance instead of the angle.

References
----------
D. G. Lowe, "Distinctive image features from scale-invariant keypoints", IJCV 60(2), 2004.
J. E. Solem, *Programming Computer Vision with Python*, O'Reilly 2012, section 2.2 (two-sided
matching by descriptor angle).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.features import Features, normalize_rows

__all__ = [
    "DEFAULT_RATIO",
    "DEFAULT_MIN_SCORE",
    "Matches",
    "descriptor_distances",
    "ratio_matches",
    "match_descriptors",
    "match_features",
    "is_recognized",
]

#: Lowe's ratio (2004): a match is kept when nearest < ratio * second nearest.
DEFAULT_RATIO = 0.8
#: The humanoid paper's N: an object is recognized at this many two-way matches.
DEFAULT_MIN_SCORE = 5

_HAMMING_LUT = np.array([bin(i).count("1") for i in range(256)], dtype=np.uint8)


@dataclass(frozen=True, slots=True)
class Matches:
    """Pairs of feature indices.

    Attributes
    ----------
    query : ndarray of int64, shape (M,)
        Index into the first set (A).
    train : ndarray of int64, shape (M,)
        Index into the second set (B).
    distances : ndarray of float64, shape (M,)
        Angle in radians (float descriptors) or Hamming distance in bits (binary).
    """

    query: NDArray[np.int64]
    train: NDArray[np.int64]
    distances: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.query)

    @property
    def score(self) -> int:
        """The number of matches."""
        return len(self.query)

    def points(self, a: Features, b: Features) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The matched positions: ``(M, 2)`` in A and ``(M, 2)`` in B."""
        return a.points[self.query], b.points[self.train]

    @classmethod
    def empty(cls) -> "Matches":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))


def descriptor_distances(a: np.ndarray, b: np.ndarray, *, binary: bool = False) -> NDArray[np.float64]:
    """All distances between two descriptor sets.

    Parameters
    ----------
    a, b
        ``(N, D)`` and ``(M, D)`` descriptors: float (normalized here to unit length) or, when
        ``binary``, packed ``uint8`` bits.
    binary
        Hamming distance (bits) instead of the angle (radians).

    Returns
    -------
    ndarray, shape (N, M)
    """
    if binary:
        a8 = np.asarray(a, np.uint8)
        b8 = np.asarray(b, np.uint8)
        return _HAMMING_LUT[a8[:, None, :] ^ b8[None, :, :]].sum(axis=2, dtype=np.int64).astype(np.float64)
    ua = normalize_rows(a)
    ub = normalize_rows(b)
    return np.arccos(np.clip(ua @ ub.T, -1.0, 1.0).astype(np.float64))


def _two_nearest_angles(ua: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest index, nearest and second-nearest angle for each row of ``ua`` among ``ub``."""
    sim = ua @ ub.T
    n, m = sim.shape
    rows = np.arange(n)
    best = np.argmax(sim, axis=1)
    first = sim[rows, best].copy()
    if m > 1:
        sim[rows, best] = -2.0
        second = sim.max(axis=1)
    else:
        second = np.full(n, -1.0, dtype=sim.dtype)
    return best, np.arccos(np.clip(first, -1, 1)).astype(np.float64), np.arccos(np.clip(second, -1, 1)).astype(np.float64)


def _two_nearest_hamming(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, m = len(a), len(b)
    if m == 1:
        d = descriptor_distances(a, b, binary=True)[:, 0]
        return np.zeros(n, np.int64), d, np.full(n, np.inf)
    knn = cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(np.ascontiguousarray(a, np.uint8),
                                                   np.ascontiguousarray(b, np.uint8), k=2)
    best = np.array([k[0].trainIdx for k in knn], dtype=np.int64)
    first = np.array([k[0].distance for k in knn], dtype=np.float64)
    second = np.array([k[1].distance if len(k) > 1 else np.inf for k in knn], dtype=np.float64)
    return best, first, second


def ratio_matches(a: np.ndarray, b: np.ndarray, *, ratio: float = DEFAULT_RATIO,
                  binary: bool = False) -> Matches:
    """One-way matches from A to B that pass Lowe's ratio test.

    Parameters
    ----------
    a, b
        ``(N, D)`` and ``(M, D)`` descriptors.
    ratio
        Keep ``i -> j`` when ``d(i, j) < ratio * d(i, j2)``, ``j2`` the second nearest. With
        one feature in B there is no second nearest and every nearest match passes.
    binary
        Hamming distances for packed binary descriptors.

    Returns
    -------
    Matches
        At most one per row of ``a``, in row order.
    """
    if not 0 < ratio <= 1:
        raise BadInput(f"must be in (0, 1], got {ratio}", field="ratio")
    if len(a) == 0 or len(b) == 0:
        return Matches.empty()
    if np.shape(a)[1] != np.shape(b)[1]:
        raise BadInput(f"descriptor lengths differ: {np.shape(a)[1]} and {np.shape(b)[1]}", field="descriptors")
    if binary:
        best, first, second = _two_nearest_hamming(a, b)
    else:
        best, first, second = _two_nearest_angles(normalize_rows(a), normalize_rows(b))
    ok = first < ratio * second if ratio < 1 else first <= second
    if len(b) == 1:
        ok = np.ones(len(a), bool)
    idx = np.nonzero(ok)[0]
    return Matches(idx.astype(np.int64), best[idx].astype(np.int64), first[idx])


def match_descriptors(a: np.ndarray, b: np.ndarray, *, ratio: float = DEFAULT_RATIO, two_way: bool = True,
                      binary: bool = False) -> Matches:
    """Match descriptor sets A and B: ratio test, then (by default) the two-way check.

    With ``two_way`` a pair ``(i, j)`` is kept only when ``i -> j`` passes the ratio test from A
    to B and ``j -> i`` passes it from B to A.

    Returns
    -------
    Matches
        Sorted by ``query`` index.
    """
    ab = ratio_matches(a, b, ratio=ratio, binary=binary)
    if not two_way or len(ab) == 0:
        return ab
    ba = ratio_matches(b, a, ratio=ratio, binary=binary)
    back = np.full(len(b), -1, np.int64)
    back[ba.query] = ba.train
    keep = back[ab.train] == ab.query
    return Matches(ab.query[keep], ab.train[keep], ab.distances[keep])


def match_features(a: Features, b: Features, *, ratio: float = DEFAULT_RATIO, two_way: bool = True) -> Matches:
    """Match two :class:`Features` sets of the same method (see :func:`match_descriptors`)."""
    if a.binary != b.binary or (len(a) and len(b) and a.dimension != b.dimension):
        raise BadInput(f"cannot match {a.method or 'features'} ({a.dimension}-D) with "
                       f"{b.method or 'features'} ({b.dimension}-D)", field="method")
    return match_descriptors(a.descriptors, b.descriptors, ratio=ratio, two_way=two_way, binary=a.binary)


def is_recognized(matches: Matches, *, min_score: int = DEFAULT_MIN_SCORE) -> bool:
    """The paper's decision: recognized when the number of (two-way) matches is at least N."""
    return matches.score >= int(min_score)
