"""Checks and conversions for the grey images the vision algorithms take.

Images are ``(rows, cols)`` arrays, ``uint8`` (0..255) or ``float32`` (0..1), as the design
guide says. Anything else (an empty or tiny array, colour, another dtype, NaN) is a
:class:`~seeknav.errors.BadInput` with a one-line message.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from seeknav.errors import BadInput

__all__ = ["MIN_IMAGE_SIDE", "check_gray", "as_uint8", "as_float32"]

#: The smallest side, in pixels, of an image the detectors accept.
MIN_IMAGE_SIDE = 16


def check_gray(image: object, *, name: str = "image", min_side: int = MIN_IMAGE_SIDE) -> np.ndarray:
    """Validate a grey image and return it unchanged (as an ndarray).

    Parameters
    ----------
    image
        ``(rows, cols)`` array, ``uint8`` in 0..255 or ``float32`` in 0..1.
    name
        The name used in error messages (a file name, an argument name).
    min_side
        Smallest accepted number of rows and of columns.

    Raises
    ------
    BadInput
        Not an array, empty, too small, colour, another dtype, or non-finite values.
    """
    if not isinstance(image, np.ndarray):
        raise BadInput(f"expected a grey image as a numpy array, got {type(image).__name__}", field=name)
    if image.size == 0:
        raise BadInput("empty image", field=name)
    if image.ndim == 3 and image.shape[2] in (3, 4):
        raise BadInput(f"expected a grey image (rows, cols), got a colour image of shape {image.shape}", field=name)
    if image.ndim != 2:
        raise BadInput(f"expected a grey image of shape (rows, cols), got shape {image.shape}", field=name)
    if image.dtype not in (np.uint8, np.float32):
        raise BadInput(f"expected dtype uint8 or float32, got {image.dtype}", field=name)
    if min(image.shape) < min_side:
        raise BadInput(f"image of {image.shape[1]}x{image.shape[0]} pixels is too small "
                       f"(at least {min_side}x{min_side})", field=name)
    if image.dtype == np.float32 and not np.isfinite(image).all():
        raise BadInput("image has NaN or infinite pixels", field=name)
    return image


def as_uint8(image: np.ndarray) -> NDArray[np.uint8]:
    """A checked grey image as ``uint8`` (a ``float32`` image is scaled from 0..1 to 0..255)."""
    image = check_gray(image)
    if image.dtype == np.uint8:
        return image
    return np.clip(image * 255.0 + 0.5, 0, 255).astype(np.uint8)


def as_float32(image: np.ndarray) -> NDArray[np.float32]:
    """A checked grey image as ``float32`` in 0..1 (a new array; the input is never changed)."""
    image = check_gray(image)
    if image.dtype == np.uint8:
        return image.astype(np.float32) * np.float32(1.0 / 255.0)
    return image.copy()
