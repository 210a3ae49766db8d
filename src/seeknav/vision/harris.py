"""Harris corners from Gaussian-derivative filters, as the humanoid paper uses them.

The structure tensor of the image ``I`` at derivative scale ``sigma_d`` and integration scale
``sigma_i`` is

.. math::

    M = g_{\\sigma_i} * \\begin{pmatrix} I_x^2 & I_x I_y \\\\ I_x I_y & I_y^2 \\end{pmatrix},
    \\qquad I_x = \\partial_x (g_{\\sigma_d} * I),

and the Harris & Stephens response is :math:`R = \\det M - k\\,(\\operatorname{tr} M)^2`.
Corners are the pixels whose response exceeds ``threshold * max(R)``, taken in descending order
of response, each one blocking a square of half-width ``min_distance`` around it.

References
----------
C. Harris and M. Stephens, "A combined corner and edge detector", Alvey Vision Conference, 1988.
J. E. Solem, *Programming Computer Vision with Python*, O'Reilly 2012, ch. 2 (the sigma = 3,
threshold = 0.1, minimum-distance form that the humanoid landmark paper follows).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numba
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.image import as_float32

__all__ = ["gaussian_gradients", "harris_response", "harris_corners", "HarrisCorners"]


@lru_cache(maxsize=32)
def _gaussian_kernels(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """A sampled Gaussian (sum 1) and its derivative kernel (unit response to a ramp), radius 3 sigma."""
    radius = max(1, int(np.ceil(3.0 * sigma)))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    g = np.exp(-0.5 * (x / sigma) ** 2)
    g /= g.sum()
    # cv2 filters correlate: a kernel increasing with x gives the derivative towards +x
    d = x * g
    d /= np.sum(x * d)
    return g.astype(np.float32), d.astype(np.float32)


def gaussian_gradients(image: NDArray[np.float32], sigma: float) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Image derivatives ``(I_x, I_y)`` by Gaussian-derivative filters of scale ``sigma`` (pixels).

    ``image`` is a ``float32`` ``(rows, cols)`` array; borders are reflected. Returns two
    ``float32`` arrays of the same shape, in grey levels per pixel.
    """
    g, d = _gaussian_kernels(float(sigma))
    ix = cv2.sepFilter2D(image, cv2.CV_32F, d, g, borderType=cv2.BORDER_REFLECT_101)
    iy = cv2.sepFilter2D(image, cv2.CV_32F, g, d, borderType=cv2.BORDER_REFLECT_101)
    return ix, iy


@numba.njit(cache=True, fastmath=True)
def _products(ix, iy):  # pragma: no cover - compiled
    rows, cols = ix.shape
    out = np.empty((rows, cols, 3), np.float32)
    for r in range(rows):
        for c in range(cols):
            x = ix[r, c]
            y = iy[r, c]
            out[r, c, 0] = x * x
            out[r, c, 1] = y * y
            out[r, c, 2] = x * y
    return out


@numba.njit(cache=True, fastmath=True)
def _corner_measure(w, k, noble):  # pragma: no cover - compiled
    rows, cols = w.shape[0], w.shape[1]
    out = np.empty((rows, cols), np.float32)
    for r in range(rows):
        for c in range(cols):
            a = w[r, c, 0]
            b = w[r, c, 1]
            x = w[r, c, 2]
            det = a * b - x * x
            tr = a + b
            if noble:
                out[r, c] = det / (tr + np.float32(1e-12))
            else:
                out[r, c] = det - k * tr * tr
    return out


def _structure_response(ix: np.ndarray, iy: np.ndarray, sigma_i: float, k: float,
                        measure: str = "harris") -> NDArray[np.float32]:
    """The corner measure of the structure tensor integrated over a Gaussian of ``sigma_i``.

    ``measure="harris"``: Harris & Stephens, ``det - k tr^2``; ``"noble"``: Noble's
    ``det / tr`` (the form of Solem's ``compute_harris_response``).
    """
    if measure not in ("harris", "noble"):
        raise BadInput(f"unknown corner measure {measure!r}; choose harris or noble", field="measure")
    g, _ = _gaussian_kernels(float(sigma_i))
    w = cv2.sepFilter2D(_products(ix, iy), cv2.CV_32F, g, g, borderType=cv2.BORDER_REFLECT_101)
    return _corner_measure(w, np.float32(k), measure == "noble")


def harris_response(image: np.ndarray, *, sigma: float = 3.0, integration_sigma: float | None = None,
                    k: float = 0.04) -> NDArray[np.float32]:
    """The Harris & Stephens corner response of a grey image.

    Parameters
    ----------
    image
        ``(rows, cols)`` ``uint8`` or ``float32`` (0..1) grey image.
    sigma
        Scale of the Gaussian-derivative filters, pixels.
    integration_sigma
        Scale of the Gaussian window of the structure tensor, pixels (default: ``sigma``).
    k
        Harris' trace weight.

    Returns
    -------
    ndarray of float32, shape (rows, cols)
    """
    if not sigma > 0:
        raise BadInput(f"must be > 0, got {sigma}", field="sigma")
    img = as_float32(image)
    ix, iy = gaussian_gradients(img, sigma)
    return _structure_response(ix, iy, sigma if integration_sigma is None else integration_sigma, k)


@numba.njit(cache=True)
def _greedy_min_distance(ys, xs, rows, cols, min_distance):  # pragma: no cover - compiled
    """Accept candidates in the given (descending) order; each blocks a square around it."""
    blocked = np.zeros((rows, cols), np.bool_)
    keep = np.zeros(len(ys), np.bool_)
    for i in range(len(ys)):
        y = ys[i]
        x = xs[i]
        if blocked[y, x]:
            continue
        keep[i] = True
        y0 = max(0, y - min_distance)
        y1 = min(rows, y + min_distance + 1)
        x0 = max(0, x - min_distance)
        x1 = min(cols, x + min_distance + 1)
        for yy in range(y0, y1):
            for xx in range(x0, x1):
                blocked[yy, xx] = True
    return keep


@dataclass(frozen=True, slots=True)
class HarrisCorners:
    """Corners found by :func:`harris_corners`.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        ``(x, y)`` with sub-pixel refinement, in descending order of response.
    responses : ndarray, shape (N,)
    """

    points: NDArray[np.float64]
    responses: NDArray[np.float64]


def corners_from_response(response: NDArray[np.float32], *, threshold: float = 0.1, min_distance: int = 10,
                          border: int | None = None, max_corners: int | None = None,
                          subpixel: bool = True) -> HarrisCorners:
    """Pick corners from a response map: relative threshold, descending order, minimum distance.

    ``border`` (default ``min_distance``) pixels along the edges are excluded.
    """
    rows, cols = response.shape
    border = min_distance if border is None else int(border)
    rmax = float(response.max()) if response.size else 0.0
    if not rmax > 0:
        return HarrisCorners(np.zeros((0, 2)), np.zeros(0))
    inner = response[border:rows - border, border:cols - border]
    # candidates: 3x3 local maxima above the threshold (a non-maximum is always blocked by a
    # stronger neighbour one pixel away, so this only saves sorting them)
    peak = cv2.dilate(response, np.ones((3, 3), np.uint8))[border:rows - border, border:cols - border]
    ys, xs = np.nonzero((inner > threshold * rmax) & (inner >= peak))
    ys = ys + border
    xs = xs + border
    vals = response[ys, xs]
    order = np.argsort(-vals, kind="stable")
    ys, xs, vals = ys[order], xs[order], vals[order]
    keep = _greedy_min_distance(ys.astype(np.int64), xs.astype(np.int64), rows, cols, int(min_distance))
    ys, xs, vals = ys[keep], xs[keep], vals[keep]
    if max_corners is not None:
        ys, xs, vals = ys[:max_corners], xs[:max_corners], vals[:max_corners]
    px = xs.astype(np.float64)
    py = ys.astype(np.float64)
    if subpixel and len(ys):
        yc = np.clip(ys, 1, rows - 2)
        xc = np.clip(xs, 1, cols - 2)
        c = response[yc, xc].astype(np.float64)
        dxx = response[yc, xc + 1] + response[yc, xc - 1] - 2 * c
        dyy = response[yc + 1, xc] + response[yc - 1, xc] - 2 * c
        gx = 0.5 * (response[yc, xc + 1] - response[yc, xc - 1])
        gy = 0.5 * (response[yc + 1, xc] - response[yc - 1, xc])
        ox = np.where(dxx < 0, -gx / np.where(dxx < 0, dxx, -1.0), 0.0)
        oy = np.where(dyy < 0, -gy / np.where(dyy < 0, dyy, -1.0), 0.0)
        px = xc + np.clip(ox, -0.5, 0.5)
        py = yc + np.clip(oy, -0.5, 0.5)
    return HarrisCorners(np.column_stack([px, py]), vals.astype(np.float64))


def harris_corners(image: np.ndarray, *, sigma: float = 3.0, threshold: float = 0.1, min_distance: int = 10,
                   k: float = 0.04, max_corners: int | None = None, subpixel: bool = True) -> HarrisCorners:
    """Harris corners of a grey image (single scale, the paper's form).

    Parameters
    ----------
    image
        ``(rows, cols)`` ``uint8`` or ``float32`` (0..1) grey image.
    sigma
        Scale of the Gaussian-derivative filters and of the integration window, pixels.
    threshold
        Keep responses above ``threshold * max(response)``.
    min_distance
        Minimum distance between corners (half-width of the blocked square) and the excluded
        border, pixels.
    k
        Harris' trace weight.
    max_corners
        Keep at most this many (the strongest).
    subpixel
        Refine each corner by a quadratic fit of the response.

    Returns
    -------
    HarrisCorners

    Examples
    --------
    >>> img = np.zeros((64, 64), np.uint8); img[20:44, 20:44] = 255
    >>> c = harris_corners(img, sigma=2.0, min_distance=5)
    >>> len(c.points)
    4
    """
    if not 0 < threshold < 1:
        raise BadInput(f"must be in (0, 1), got {threshold}", field="threshold")
    if min_distance < 1:
        raise BadInput(f"must be >= 1, got {min_distance}", field="min_distance")
    resp = harris_response(image, sigma=sigma, k=k)
    return corners_from_response(resp, threshold=threshold, min_distance=min_distance,
                                 max_corners=max_corners, subpixel=subpixel)
