"""atheris harness: images (``read_gray``, ``read_color``). The first byte's low bit picks
grey or colour, the rest is the file. OpenCV's decoders are native code: atheris follows
seeknav's Python around them (the PNG header checks, the size bound, the errors)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.images import read_color, read_gray


PARSER = 'images (`read_gray`, `read_color`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    if not data:
        return
    color = bool(data[0] & 1)
    path = _common.put("fuzz.img", data[1:])

    def load() -> None:
        img = (read_color if color else read_gray)(path)
        if img.dtype.name != "uint8" or img.size == 0 or img.ndim != (3 if color else 2):
            raise AssertionError(f"read an image of dtype {img.dtype}, shape {img.shape}")

    _common.expect(load, source=path)


def seeds() -> dict[str, bytes]:
    import cv2
    import numpy as np

    gray = np.tile(np.arange(16, dtype=np.uint8) * 16, (12, 1))
    color = np.dstack([gray, gray[::-1], 255 - gray])
    out = {}
    for ext in (".png", ".jpg", ".pgm", ".bmp", ".tiff"):
        out["gray" + ext] = b"\x00" + cv2.imencode(ext, gray)[1].tobytes()
    for ext in (".png", ".ppm", ".jpg"):
        out["color" + ext] = b"\x01" + cv2.imencode(ext, color)[1].tobytes()
    return out


if __name__ == "__main__":
    _common.main(TestOneInput)
