"""Reading and writing images, with one-line errors for files that are not usable images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from seeknav.errors import BadInput
from seeknav.io.atomic import atomic_path

__all__ = ["read_image", "read_gray", "read_color", "write_image"]


def read_image(path: str | Path, *, color: bool = False) -> np.ndarray:
    """Read an image file as ``uint8``: grey ``(rows, cols)`` or BGR ``(rows, cols, 3)``.

    Raises
    ------
    BadInput
        Missing, unreadable, empty or not an image.
    """
    p = Path(path)
    if not p.is_file():
        raise BadInput("no such image file", source=p)
    data = np.fromfile(p, dtype=np.uint8)
    if data.size == 0:
        raise BadInput("empty file, not an image", source=p)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR if color else cv2.IMREAD_GRAYSCALE)
    if img is None or img.size == 0:
        raise BadInput("not a readable image (PNG, JPEG, PPM/PGM, TIFF, ...)", source=p)
    return img


def read_gray(path: str | Path) -> np.ndarray:
    """Read an image file as a grey ``(rows, cols)`` ``uint8`` array (colour is converted)."""
    return read_image(path, color=False)


def read_color(path: str | Path) -> np.ndarray:
    """Read an image file as a BGR ``(rows, cols, 3)`` ``uint8`` array."""
    return read_image(path, color=True)


def write_image(path: str | Path, image: np.ndarray) -> Path:
    """Write an image atomically; the format follows the suffix (``.png`` recommended)."""
    target = Path(path)
    ok, buf = cv2.imencode(target.suffix or ".png", image)
    if not ok:
        raise BadInput("cannot encode the image in this format", source=target)
    with atomic_path(target) as tmp:
        tmp.write_bytes(buf.tobytes())
    return target
