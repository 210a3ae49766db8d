"""Reading and writing images, with one-line errors for files that are not usable images."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from seeknav.errors import BadInput
from seeknav.io.atomic import atomic_path

__all__ = ["read_image", "read_gray", "read_color", "write_image", "decode_image"]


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
    img, said = decode_image(data, color=color)
    if img is None or img.size == 0:
        why = f" ({said})" if said else ""
        raise BadInput(f"not a readable image (PNG, JPEG, PPM/PGM, TIFF, ...){why}", source=p)
    if said:  # a decoder's warning about an image it could read: pass it on
        print(said, file=sys.stderr)
    return img


MAX_PIXELS = 1 << 28
"""Largest image (pixels) read: a bound on the memory a small, corrupt header can ask for."""

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_problem(data: bytes) -> str:
    """What is wrong with the chunk structure of a PNG file ("" when fine or not a PNG).

    A corrupt chunk length or image size in a few bytes can make the decoder allocate and
    read gigabytes; this walk over the chunk headers refuses such files before decoding.
    """
    if not data.startswith(_PNG_MAGIC):
        return ""
    pos = len(_PNG_MAGIC)
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        if length > len(data) - pos - 12:
            return f"PNG chunk {kind!r} at byte {pos} claims {length} bytes, the file has {len(data) - pos - 12} left"
        if kind == b"IHDR" and length >= 8:
            w, h = int.from_bytes(data[pos + 8 : pos + 12], "big"), int.from_bytes(data[pos + 12 : pos + 16], "big")
            if w * h > MAX_PIXELS:
                return f"PNG of {w}x{h} pixels, more than the {MAX_PIXELS} read"
        if kind == b"IEND":
            return ""
        pos += 12 + length
    return "PNG file ends before its IEND chunk (truncated)"


def decode_image(data: np.ndarray, *, color: bool = False) -> tuple[np.ndarray | None, str]:
    """``cv2.imdecode`` of the bytes ``data``, and what the decoder printed meanwhile.

    libpng prints its errors itself on the process's standard error (``libpng error: ...``),
    which would break the CLI's one-line messages; they are collected and returned instead
    (one line, empty when it said nothing). A PNG whose chunk headers are corrupt (see
    :data:`MAX_PIXELS`) is not decoded at all: ``(None, what is wrong)``.
    """
    problem = _png_problem(np.asarray(data, dtype=np.uint8).tobytes())
    if problem:
        return None, problem
    flags = cv2.IMREAD_COLOR if color else cv2.IMREAD_GRAYSCALE
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no file descriptor 2: nothing to capture
        return cv2.imdecode(data, flags), ""
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            img = cv2.imdecode(data, flags)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        said = " ".join(captured.read().decode("utf-8", "replace").split())
    return img, said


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
