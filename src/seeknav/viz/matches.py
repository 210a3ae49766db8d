"""Pictures of matches and recognized outlines (as the humanoid paper's match and recognition
figures), drawn with OpenCV into BGR images."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["draw_matches", "draw_outline"]


def _bgr(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img.copy()


def draw_outline(image: np.ndarray, outline: np.ndarray | None, *, color=(0, 255, 0), label: str = "") -> np.ndarray:
    """The image (grey or BGR) with a polygon ``(K, 2)`` drawn on it, as a new BGR image."""
    out = _bgr(image)
    if outline is not None:
        cv2.polylines(out, [np.round(outline).astype(np.int32).reshape(-1, 1, 2)], True, color, 2, cv2.LINE_AA)
    if label:
        cv2.putText(out, label, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, color, 2, cv2.LINE_AA)
    return out


def draw_matches(image_a: np.ndarray, image_b: np.ndarray, points_a: np.ndarray, points_b: np.ndarray, *,
                 inliers: np.ndarray | None = None, outline_b: np.ndarray | None = None) -> np.ndarray:
    """A and B side by side with a line per match (inliers green, others red) and B's outline."""
    a, b = _bgr(image_a), draw_outline(image_b, outline_b)
    h = max(a.shape[0], b.shape[0])
    canvas = np.zeros((h, a.shape[1] + b.shape[1], 3), np.uint8)
    canvas[: a.shape[0], : a.shape[1]] = a
    canvas[: b.shape[0], a.shape[1]:] = b
    ok = np.ones(len(points_a), bool) if inliers is None else np.asarray(inliers, bool)
    for (xa, ya), (xb, yb), good in zip(points_a, points_b, ok):
        color = (0, 200, 0) if good else (0, 0, 220)
        pa = (int(round(xa)), int(round(ya)))
        pb = (int(round(xb)) + a.shape[1], int(round(yb)))
        cv2.line(canvas, pa, pb, color, 1, cv2.LINE_AA)
        cv2.circle(canvas, pa, 2, color, -1)
        cv2.circle(canvas, pb, 2, color, -1)
    return canvas
