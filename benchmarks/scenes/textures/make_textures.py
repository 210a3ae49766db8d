"""Draw the procedural poster textures of the held-out scenes (``notice.png``, ``shapes.png``,
``notice-b.png``).

Run from anywhere: ``python benchmarks/scenes/textures/make_textures.py``; the same files come
out every time (a fixed seed). ``notice.png`` is a printed notice (lines of text in several
fonts and sizes, a frame and a pictogram), ``shapes.png`` a poster of overlapping filled
polygons and discs of many grey levels: two kinds of surface the photographic textures of the
other scenes do not have (thin strokes, large flat regions with straight edges).
``notice-b.png`` is a second notice printed on the same template (the same frame, title and
pictogram, other words in the body): the decoy of the ``decoy`` scene, similar to ``notice.png``
but not the same poster.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent


def notice(rng: np.random.Generator) -> np.ndarray:
    img = np.full((300, 420), 235, np.uint8)
    cv2.rectangle(img, (6, 6), (413, 293), 30, 4)
    cv2.putText(img, "LAB 3 - NOTICE", (24, 58), cv2.FONT_HERSHEY_DUPLEX, 1.3, 20, 3, cv2.LINE_AA)
    fonts = [cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_COMPLEX, cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_PLAIN]
    words = ["robots", "keep", "doors", "closed", "safety", "glasses", "exit", "level", "room", "7B", "04",
             "charge", "station", "visitors", "sign", "in", "quiet", "zone", "test", "area", "N", "E", "2026"]
    y = 95
    for line in range(6):
        x = 24
        font = fonts[line % len(fonts)]
        scale = 0.6 + 0.15 * (line % 3)
        while x < 300:
            w = str(rng.choice(words))
            (tw, th), _ = cv2.getTextSize(w, font, scale, 1)
            cv2.putText(img, w, (x, y), font, scale, int(rng.integers(0, 90)), 1 + line % 2, cv2.LINE_AA)
            x += tw + 12
        y += 32
    # a pictogram: a triangle with an exclamation mark
    tri = np.array([[350, 95], [400, 185], [300, 185]], np.int32)
    cv2.fillPoly(img, [tri], 40)
    cv2.fillPoly(img, [np.array([[350, 115], [385, 176], [315, 176]], np.int32)], 220)
    cv2.line(img, (350, 130), (350, 158), 20, 6)
    cv2.circle(img, (350, 168), 4, 20, -1)
    return img


def shapes(rng: np.random.Generator) -> np.ndarray:
    img = np.full((320, 320), 128, np.uint8)
    for _ in range(45):
        grey = int(rng.integers(0, 256))
        if rng.random() < 0.4:
            c = rng.integers(10, 310, 2)
            cv2.circle(img, (int(c[0]), int(c[1])), int(rng.integers(6, 40)), grey, -1, cv2.LINE_AA)
        else:
            centre = rng.uniform(10, 310, 2)
            k = int(rng.integers(3, 7))
            ang = np.sort(rng.uniform(0, 2 * np.pi, k))
            r = rng.uniform(10, 55, k)
            pts = np.stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)], 1).astype(np.int32)
            cv2.fillPoly(img, [pts], grey, cv2.LINE_AA)
    return img


def main() -> None:
    rng = np.random.default_rng(2026)
    cv2.imwrite(str(HERE / "notice.png"), notice(rng))
    cv2.imwrite(str(HERE / "shapes.png"), shapes(rng))
    # its own generator, so the two files above stay as they were
    cv2.imwrite(str(HERE / "notice-b.png"), notice(np.random.default_rng(2027)))


if __name__ == "__main__":
    main()
