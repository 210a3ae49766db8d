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
from seeknav.io.text import read_bytes
from seeknav.limits import MAX_IMAGE_BYTES, MAX_PIXELS

__all__ = ["read_image", "read_gray", "read_color", "write_image", "decode_image", "image_size"]


def read_image(path: str | Path, *, color: bool = False) -> np.ndarray:
    """Read an image file as ``uint8``: grey ``(rows, cols)`` or BGR ``(rows, cols, 3)``.

    The file is read once through :func:`~seeknav.io.text.read_bytes` (a regular file of at
    most :data:`~seeknav.limits.MAX_IMAGE_BYTES`), and its size in pixels is checked on its
    header (:func:`image_size`) against :data:`~seeknav.limits.MAX_PIXELS` before decoding.

    Raises
    ------
    BadInput
        Missing, not a regular file, unreadable, empty, too large or not an image.
    """
    p = Path(path)
    raw = read_bytes(p, max_bytes=MAX_IMAGE_BYTES)
    if not raw:
        raise BadInput("empty file, not an image", source=p)
    problem = _size_problem(raw)
    if problem:
        raise BadInput(problem, source=p)
    data = np.frombuffer(raw, dtype=np.uint8)
    img, said = decode_image(data, color=color)
    if img is None or img.size == 0:
        why = f" ({said})" if said else ""
        raise BadInput(f"not a readable image (PNG, JPEG, PPM/PGM, TIFF, ...){why}", source=p)
    if said:  # a decoder's warning about an image it could read: pass it on
        print(said, file=sys.stderr)
    return img


_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_problem(data: bytes) -> str:
    """What is wrong with the chunk structure of a PNG file ("" when fine or not a PNG).

    A corrupt chunk length in a few bytes can make the decoder allocate and read gigabytes;
    this walk over the chunk headers refuses such files before decoding.
    """
    if not data.startswith(_PNG_MAGIC):
        return ""
    pos = len(_PNG_MAGIC)
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        if length > len(data) - pos - 12:
            return f"PNG chunk {kind!r} at byte {pos} claims {length} bytes, the file has {len(data) - pos - 12} left"
        if kind == b"IEND":
            return ""
        pos += 12 + length
    return "PNG file ends before its IEND chunk (truncated)"


def _pnm_size(data: bytes) -> tuple[int, int] | None:
    """Width and height of a PBM/PGM/PPM (``P1``-``P6``), PAM (``P7``) or PFM header."""
    magic = data[:2]
    if magic == b"P7":
        fields = dict(line.split(None, 1) for line in data[:4096].decode("latin-1").splitlines()[1:]
                      if len(line.split(None, 1)) == 2 and not line.startswith("#"))
        try:
            return int(fields["WIDTH"]), int(fields["HEIGHT"])
        except (KeyError, ValueError):
            return None
    if magic not in (b"P1", b"P2", b"P3", b"P4", b"P5", b"P6", b"PF", b"Pf"):
        return None
    tokens: list[bytes] = []
    for line in data[2:4096].split(b"\n"):
        tokens += line.split(b"#", 1)[0].split()
        if len(tokens) >= 2:
            try:
                return int(tokens[0]), int(tokens[1])
            except ValueError:
                return None
    return None


def _jpeg_size(data: bytes) -> tuple[int, int] | None:
    """Width and height of a JPEG's first start-of-frame marker."""
    pos = 2
    while pos + 9 < len(data):
        if data[pos] != 0xFF:
            return None
        marker = data[pos + 1]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7 or marker == 0xFF:
            pos += 1 if marker == 0xFF else 2
            continue
        length = int.from_bytes(data[pos + 2 : pos + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            return int.from_bytes(data[pos + 7 : pos + 9], "big"), int.from_bytes(data[pos + 5 : pos + 7], "big")
        pos += 2 + length
    return None


def _tiff_size(data: bytes) -> tuple[int, int] | None:
    """Width and height (tags 256 and 257) of a TIFF's first image directory."""
    order = "little" if data[:2] == b"II" else "big"
    if len(data) < 8:
        return None
    ifd = int.from_bytes(data[4:8], order)
    if ifd + 2 > len(data):
        return None
    count = int.from_bytes(data[ifd : ifd + 2], order)
    size: dict[int, int] = {}
    for i in range(min(count, 512)):
        e = ifd + 2 + 12 * i
        if e + 12 > len(data):
            break
        tag, kind = int.from_bytes(data[e : e + 2], order), int.from_bytes(data[e + 2 : e + 4], order)
        if tag in (256, 257):
            width = 2 if kind == 3 else 4
            size[tag] = int.from_bytes(data[e + 8 : e + 8 + width], order)
    if 256 in size and 257 in size:
        return size[256], size[257]
    return None


def _webp_size(data: bytes) -> tuple[int, int] | None:
    """Width and height of a WebP (``VP8``, ``VP8L`` or ``VP8X`` first chunk)."""
    kind, body = data[12:16], data[20:]
    if kind == b"VP8X" and len(body) >= 10:
        return 1 + int.from_bytes(body[4:7], "little"), 1 + int.from_bytes(body[7:10], "little")
    if kind == b"VP8L" and len(body) >= 5:
        bits = int.from_bytes(body[1:5], "little")
        return 1 + (bits & 0x3FFF), 1 + ((bits >> 14) & 0x3FFF)
    if kind == b"VP8 " and len(body) >= 10:
        return int.from_bytes(body[6:8], "little") & 0x3FFF, int.from_bytes(body[8:10], "little") & 0x3FFF
    return None


def image_size(data: bytes) -> tuple[str, int, int] | None:
    """``(format, width, height)`` from an image file's header, without decoding it.

    Reads the headers of PNG, JPEG, PBM/PGM/PPM/PAM/PFM, BMP, TIFF, WebP, GIF, Sun raster and
    Radiance HDR; ``None`` for another format (OpenCV's own pixel limit, set to
    :data:`~seeknav.limits.MAX_PIXELS` when seeknav is imported first, guards those).

    Examples
    --------
    >>> image_size(b"P5\\n# a comment\\n100000 100000\\n255\\n")
    ('PNM', 100000, 100000)
    """
    if data.startswith(_PNG_MAGIC) and len(data) >= 24 and data[12:16] == b"IHDR":
        return "PNG", int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    if data[:2] == b"\xff\xd8":
        size = _jpeg_size(data)
        return None if size is None else ("JPEG", *size)
    if data[:1] == b"P":
        size = _pnm_size(data)
        return None if size is None else ("PNM", *size)
    if data[:2] == b"BM" and len(data) >= 26:
        header = int.from_bytes(data[14:18], "little")
        if header == 12:
            return "BMP", int.from_bytes(data[18:20], "little"), int.from_bytes(data[20:22], "little")
        w = int.from_bytes(data[18:22], "little", signed=True)
        h = int.from_bytes(data[22:26], "little", signed=True)
        return "BMP", abs(w), abs(h)
    if data[:4] in (b"II*\x00", b"MM\x00*"):
        size = _tiff_size(data)
        return None if size is None else ("TIFF", *size)
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        size = _webp_size(data)
        return None if size is None else ("WebP", *size)
    if data[:6] in (b"GIF87a", b"GIF89a") and len(data) >= 10:
        return "GIF", int.from_bytes(data[6:8], "little"), int.from_bytes(data[8:10], "little")
    if data[:4] == b"\x59\xa6\x6a\x95" and len(data) >= 12:
        return "Sun raster", int.from_bytes(data[4:8], "big"), int.from_bytes(data[8:12], "big")
    if data[:2] == b"#?":
        for line in data[:8192].split(b"\n")[1:64]:
            parts = line.split()
            if len(parts) == 4 and parts[0] in (b"-Y", b"+Y") and parts[2] in (b"+X", b"-X"):
                try:
                    return "Radiance HDR", int(parts[3]), int(parts[1])
                except ValueError:
                    return None
    return None


def _size_problem(data: bytes) -> str:
    """Why the image in ``data`` is not decoded: too many pixels by its header, a corrupt PNG
    chunk structure ("" when neither)."""
    size = image_size(data)
    if size is not None:
        kind, w, h = size
        if w < 1 or h < 1:
            return f"{kind} header says {w}x{h} pixels"
        if w * h > MAX_PIXELS:
            return f"{kind} of {w}x{h} pixels, more than the {MAX_PIXELS} read"
    return _png_problem(data)


def decode_image(data: np.ndarray, *, color: bool = False) -> tuple[np.ndarray | None, str]:
    """``cv2.imdecode`` of the bytes ``data``, and what the decoder printed meanwhile.

    libpng prints its errors itself on the process's standard error (``libpng error: ...``),
    which would break the CLI's one-line messages; they are collected and returned instead
    (one line, empty when it said nothing). An image whose header claims more than
    :data:`~seeknav.limits.MAX_PIXELS` pixels, or a PNG whose chunk headers are corrupt, is
    not decoded at all: ``(None, what is wrong)``.
    """
    problem = _size_problem(np.asarray(data, dtype=np.uint8).tobytes())
    if problem:
        return None, problem
    flags = cv2.IMREAD_COLOR if color else cv2.IMREAD_GRAYSCALE

    def decode() -> np.ndarray | None:
        try:
            return cv2.imdecode(data, flags)
        except cv2.error:  # OpenCV's own checks (its pixel limit, a corrupt header)
            return None

    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no file descriptor 2: nothing to capture
        return decode(), ""
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            img = decode()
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
