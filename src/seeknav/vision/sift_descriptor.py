"""A fast SIFT-style descriptor for given keypoints: dominant orientation and the 4x4x8 histogram.

The image gradient is computed once per image (or pyramid level); then, for all keypoints at
once, a compiled kernel samples a rotated grid of ``4 * samples_per_bin`` x ``4 * samples_per_bin``
points over the keypoint's ``4 x 4`` spatial bins (each ``magnification * scale`` pixels wide),
takes the gradient magnitude and direction at the nearest pixel, turns the direction into the keypoint's frame and votes into the
``4 x 4 x 8`` histogram with trilinear interpolation and a Gaussian weight of half the window
width. The vector is normalized, clamped at 0.2 and normalized again (Lowe 2004, section 6.1).

The dominant orientation is the peak of a 36-bin histogram of gradient directions in a Gaussian
window of ``1.5 * scale`` (smoothed, parabolically interpolated; Lowe 2004, section 5).

RootSIFT (:func:`root_sift`) maps a descriptor to the square root of its L1-normalized form, so
that the angle between two of them is governed by the Hellinger kernel of the histograms
(Arandjelovic and Zisserman 2012).

References
----------
D. G. Lowe, "Distinctive image features from scale-invariant keypoints", IJCV 60(2), 2004.
R. Arandjelovic and A. Zisserman, "Three things everyone should know to improve object
retrieval", CVPR 2012 (RootSIFT).
"""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["gradient_polar", "dominant_orientations", "sift_descriptors", "root_sift"]


@numba.njit(cache=True, fastmath=True)
def _orientation_kernel(mag, ang, xs, ys, scales, nbins, peak_ratio, max_peaks):  # pragma: no cover - compiled
    n = len(xs)
    rows, cols = mag.shape
    out = np.full((n, max_peaks), np.nan)
    hist = np.zeros(nbins)
    smooth = np.zeros(nbins)
    two_pi = 2.0 * math.pi
    last_s = -1.0
    radius = 0
    table = np.zeros((1, 1))
    for i in range(n):
        s = scales[i]
        if s != last_s:  # the Gaussian window, once per distinct scale
            sw = 1.5 * s
            radius = int(round(3.0 * sw))
            inv2 = 1.0 / (2.0 * sw * sw)
            table = np.zeros((2 * radius + 1, 2 * radius + 1))
            for dy in range(-radius, radius + 1):
                for dx in range(-radius, radius + 1):
                    if dx * dx + dy * dy <= radius * radius:
                        table[dy + radius, dx + radius] = math.exp(-(dx * dx + dy * dy) * inv2)
            last_s = s
        cx = int(round(xs[i]))
        cy = int(round(ys[i]))
        hist[:] = 0.0
        for dy in range(-radius, radius + 1):
            y = cy + dy
            if y < 0 or y >= rows:
                continue
            for dx in range(-radius, radius + 1):
                x = cx + dx
                if x < 0 or x >= cols:
                    continue
                w = table[dy + radius, dx + radius]
                if w == 0.0:
                    continue
                bi = int(ang[y, x] * (nbins / two_pi) + 0.5)
                if bi >= nbins:
                    bi -= nbins
                hist[bi] += mag[y, x] * w
        # smooth with [1 4 6 4 1] / 16
        for b in range(nbins):
            smooth[b] = (hist[(b - 2) % nbins] + hist[(b + 2) % nbins]
                         + 4.0 * (hist[(b - 1) % nbins] + hist[(b + 1) % nbins]) + 6.0 * hist[b]) / 16.0
        top = smooth.max()
        if top <= 0.0:
            out[i, 0] = 0.0
            continue
        # peaks in descending order of height
        found = 0
        used = np.zeros(nbins, np.bool_)
        while found < max_peaks:
            best = -1
            bestv = 0.0
            for b in range(nbins):
                if used[b]:
                    continue
                v = smooth[b]
                if v >= peak_ratio * top and v > smooth[(b - 1) % nbins] and v >= smooth[(b + 1) % nbins] and v > bestv:
                    best = b
                    bestv = v
            if best < 0:
                break
            used[best] = True
            left = smooth[(best - 1) % nbins]
            right = smooth[(best + 1) % nbins]
            den = left - 2.0 * bestv + right
            off = 0.5 * (left - right) / den if den != 0.0 else 0.0
            peak = (best + off) * two_pi / nbins
            out[i, found] = (peak + math.pi) % two_pi - math.pi
            found += 1
        if found == 0:
            out[i, 0] = 0.0
    return out


@numba.njit(cache=True, fastmath=True)
def _descriptor_kernel(mag, ang, xs, ys, scales, thetas, spb, magnification):  # pragma: no cover - compiled
    n = len(xs)
    rows, cols = mag.shape
    nb = 4
    no = 8
    out = np.zeros((n, nb * nb * no), np.float32)
    hist = np.zeros((nb + 2) * (nb + 2) * (no + 2))
    ns = nb * spb
    inv_w = 1.0 / (2.0 * (0.5 * nb) ** 2)
    coord = np.empty(ns)
    for a in range(ns):
        coord[a] = (a + 0.5) / spb - 0.5 * nb
    weight = np.empty((ns, ns))
    for a in range(ns):
        for b in range(ns):
            weight[a, b] = math.exp(-(coord[a] ** 2 + coord[b] ** 2) * inv_w)
    to_bin = no / (2.0 * math.pi)
    for i in range(n):
        theta = thetas[i] % (2.0 * math.pi)
        c = math.cos(theta)
        s = math.sin(theta)
        bw = magnification * scales[i]
        hist[:] = 0.0
        for a in range(ns):
            v = coord[a]
            for b in range(ns):
                u = coord[b]
                px = int(xs[i] + bw * (c * u - s * v) + 0.5)
                py = int(ys[i] + bw * (s * u + c * v) + 0.5)
                if px < 0 or py < 0 or px >= cols or py >= rows:
                    continue
                m = mag[py, px] * weight[a, b]
                if m == 0.0:
                    continue
                ob = (ang[py, px] - theta) * to_bin
                if ob < 0:
                    ob += no
                if ob >= no:
                    ob -= no
                rb = v + 0.5 * nb - 0.5
                cb = u + 0.5 * nb - 0.5
                r0 = int(math.floor(rb))
                c0 = int(math.floor(cb))
                o0 = int(math.floor(ob))
                fr = rb - r0
                fc = cb - c0
                fo = ob - o0
                for dr in range(2):
                    wr = fr if dr else 1.0 - fr
                    for dc in range(2):
                        wc = fc if dc else 1.0 - fc
                        for do in range(2):
                            wo = fo if do else 1.0 - fo
                            idx = ((r0 + 1 + dr) * (nb + 2) + (c0 + 1 + dc)) * (no + 2) + (o0 + do)
                            hist[idx] += m * wr * wc * wo
        # fold the orientation wrap and drop the spatial padding
        total = 0.0
        for r in range(nb):
            for cc in range(nb):
                base = ((r + 1) * (nb + 2) + (cc + 1)) * (no + 2)
                for o in range(no):
                    val = hist[base + o]
                    if o < 2:
                        val += hist[base + o + no]
                    out[i, (r * nb + cc) * no + o] = val
                    total += val * val
        if total <= 0.0:
            continue
        norm = math.sqrt(total)
        total = 0.0
        for k in range(nb * nb * no):
            val = min(out[i, k] / norm, 0.2)
            out[i, k] = val
            total += val * val
        norm = math.sqrt(total)
        for k in range(nb * nb * no):
            out[i, k] /= norm
    return out


def gradient_polar(gx: NDArray[np.float32], gy: NDArray[np.float32]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Gradient magnitude and direction (radians in ``[0, 2 pi)``), once per image, by OpenCV."""
    return cv2.cartToPolar(np.ascontiguousarray(gx, np.float32), np.ascontiguousarray(gy, np.float32))


def dominant_orientations(gx: NDArray[np.float32], gy: NDArray[np.float32], points: NDArray[np.float64],
                          scales: NDArray[np.float64], *, peak_ratio: float = 0.8,
                          max_peaks: int = 1) -> NDArray[np.float64]:
    """Dominant gradient orientations at keypoints (Lowe 2004, section 5).

    Parameters
    ----------
    gx, gy
        ``(rows, cols)`` ``float32`` image gradient (any consistent units).
    points
        ``(N, 2)`` keypoint ``(x, y)`` in the gradient image's pixels.
    scales
        ``(N,)`` keypoint scales in the same pixels (window sigma = 1.5 scale).
    peak_ratio
        Further peaks at least this fraction of the highest also count (when ``max_peaks > 1``).
    max_peaks
        Orientations kept per keypoint.

    Returns
    -------
    ndarray, shape (N, max_peaks)
        Radians in ``[-pi, pi)``; NaN where a keypoint has fewer peaks. Column 0 is always set.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    mag, ang = gradient_polar(gx, gy)
    return _orientation_kernel(mag, ang, pts[:, 0].copy(), pts[:, 1].copy(),
                               np.asarray(scales, dtype=np.float64), 36, float(peak_ratio), int(max_peaks))


def sift_descriptors(gx: NDArray[np.float32], gy: NDArray[np.float32], points: NDArray[np.float64],
                     scales: NDArray[np.float64], orientations: NDArray[np.float64], *,
                     samples_per_bin: int = 4, magnification: float = 3.0) -> NDArray[np.float32]:
    """128-D SIFT descriptors at oriented keypoints (Lowe 2004, section 6).

    Parameters
    ----------
    gx, gy
        ``(rows, cols)`` ``float32`` image gradient, computed once for the image.
    points
        ``(N, 2)`` keypoint ``(x, y)`` in the gradient image's pixels.
    scales
        ``(N,)`` keypoint scales; each spatial bin is ``magnification * scale`` pixels wide.
    orientations
        ``(N,)`` radians; the descriptor is taken in the rotated frame.
    samples_per_bin
        Samples per bin side (the grid is ``4 * samples_per_bin`` squared).
    magnification
        Bin width in units of the keypoint scale (3 in Lowe 2004).

    Returns
    -------
    ndarray of float32, shape (N, 128)
        Unit-length rows (all-zero for a keypoint on a flat patch).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    mag, ang = gradient_polar(gx, gy)
    return _descriptor_kernel(mag, ang, pts[:, 0].copy(), pts[:, 1].copy(), np.asarray(scales, np.float64),
                              np.asarray(orientations, np.float64), int(samples_per_bin), float(magnification))


def root_sift(descriptors: NDArray[np.floating]) -> NDArray[np.float32]:
    """RootSIFT: ``sqrt(d / |d|_1)`` per row, which is unit-length (all-zero rows stay zero).

    Parameters
    ----------
    descriptors
        ``(N, D)`` non-negative histogram descriptors (negative values count as 0).

    Returns
    -------
    ndarray of float32, shape (N, D)

    Examples
    --------
    >>> d = root_sift(np.array([[1.0, 3.0, 0.0]]))
    >>> np.round(d, 3).tolist(), round(float(np.linalg.norm(d)), 6)
    ([[0.5, 0.866, 0.0]], 1.0)
    """
    d = np.maximum(np.asarray(descriptors, dtype=np.float32), 0.0)
    l1 = d.sum(axis=1, keepdims=True)
    return np.sqrt(np.divide(d, l1, out=np.zeros_like(d), where=l1 > 0))
