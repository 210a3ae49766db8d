"""atheris harness: keypoint text files (``read_keypoints``)."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.keypoints import read_keypoints


PARSER = 'keypoint text (`read_keypoints`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    path = _common.put("fuzz.kp", data)
    _common.expect(lambda: read_keypoints(path), source=path)


def features(n: int, dim: int, binary: bool, seed: int = 0):
    import numpy as np

    from seeknav.vision.features import Features

    rng = np.random.default_rng(seed)
    if binary:
        desc = rng.integers(0, 256, (n, dim)).astype(np.uint8)
    else:
        desc = rng.normal(size=(n, dim)).astype(np.float32)
        if n:
            desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    return Features(rng.uniform(0, 100, (n, 2)), rng.uniform(1, 5, n), rng.uniform(-3, 3, n), np.zeros(n), desc,
                    "orb" if binary else "harris-sift", binary)


def seeds() -> dict[str, bytes]:
    from seeknav.io.keypoints import format_keypoints

    return {"float": format_keypoints(features(3, 8, False)).encode(),
            "binary": format_keypoints(features(2, 4, True)).encode(),
            "none": format_keypoints(features(0, 8, False)).encode(),
            "empty": b""}


if __name__ == "__main__":
    _common.main(TestOneInput)
