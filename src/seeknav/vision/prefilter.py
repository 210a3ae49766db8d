"""Pre-filtering before feature detection: an edge-preserving bilateral filter, then a
contrast stretch (the wheeled robot study's second iteration).

References
----------
C. Tomasi and R. Manduchi, "Bilateral filtering for gray and color images", ICCV 1998.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput
from seeknav.vision.image import as_uint8

__all__ = ["PrefilterOptions", "prefilter"]


@dataclass(frozen=True, slots=True)
class PrefilterOptions:
    """Options of :func:`prefilter`.

    Parameters
    ----------
    diameter
        Bilateral neighbourhood diameter in pixels (odd, >= 3).
    sigma_color
        Bilateral range sigma, in grey levels (0..255).
    sigma_space
        Bilateral spatial sigma, in pixels.
    low_percentile, high_percentile
        The grey levels at these percentiles are stretched to 0 and 255.
    """

    diameter: int = 5
    sigma_color: float = 20.0
    sigma_space: float = 3.0
    low_percentile: float = 1.0
    high_percentile: float = 99.0

    def __post_init__(self) -> None:
        if self.diameter < 3:
            raise BadInput(f"must be >= 3, got {self.diameter}", field="prefilter.diameter")
        if not 0.0 <= self.low_percentile < self.high_percentile <= 100.0:
            raise BadInput("need 0 <= low_percentile < high_percentile <= 100", field="prefilter.percentiles")


def prefilter(image: np.ndarray, *, options: PrefilterOptions | None = None) -> NDArray[np.uint8]:
    """Bilateral filter then linear contrast stretch of a grey image.

    Parameters
    ----------
    image
        ``(rows, cols)`` grey image, ``uint8`` or ``float32`` in 0..1.
    options
        :class:`PrefilterOptions`; the defaults when ``None``.

    Returns
    -------
    ndarray of uint8, shape (rows, cols)
        A new image; the input is not changed. A flat image stays flat.
    """
    opts = options or PrefilterOptions()
    img = as_uint8(image)
    smooth = cv2.bilateralFilter(img, opts.diameter, opts.sigma_color, opts.sigma_space)
    lo, hi = np.percentile(smooth, [opts.low_percentile, opts.high_percentile])
    if hi - lo < 1.0:
        return smooth
    lut = np.clip((np.arange(256, dtype=np.float64) - lo) * (255.0 / (hi - lo)), 0, 255).round().astype(np.uint8)
    return cv2.LUT(smooth, lut)
