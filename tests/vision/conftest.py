"""Small real images for the vision tests (crops keep the run fast)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="session")
def boat_crop(data_dir: Path) -> np.ndarray:
    img = cv2.imread(str(data_dir / "images" / "oxford_affine" / "boat" / "img1.pgm"), cv2.IMREAD_GRAYSCALE)
    return np.ascontiguousarray(img[150:450, 250:550])


@pytest.fixture(scope="session")
def graf_crop(data_dir: Path) -> np.ndarray:
    img = cv2.imread(str(data_dir / "images" / "oxford_affine" / "graf" / "img1.ppm"), cv2.IMREAD_GRAYSCALE)
    return np.ascontiguousarray(img[150:450, 200:500])


@pytest.fixture(scope="session")
def box_images(data_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    folder = data_dir / "images" / "opencv_samples"
    return (cv2.imread(str(folder / "box.png"), cv2.IMREAD_GRAYSCALE),
            cv2.imread(str(folder / "box_in_scene.png"), cv2.IMREAD_GRAYSCALE))
