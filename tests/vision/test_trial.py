"""The recognition trial protocol run on in-memory manifests: outcomes, seeds, progress, table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.vision.trial import Manifest, TrialObject, TrialScene, markdown_table, perturb_scene, run_trials

# box.png's corners in box_in_scene.png, picked by hand (benchmarks/homography.py)
BOX = np.array([[118.0, 161.0], [284.0, 175.0], [267.0, 297.0], [88.0, 273.0]])


@pytest.fixture(scope="module")
def manifest(box_images) -> Manifest:
    box, scene = box_images
    blank = np.full_like(scene, 128)  # an empty wall: the box is absent
    return Manifest("mem", "<memory>", (TrialObject("box", (box,), (Path("box.png"),)),),
                    (TrialScene("cluttered", scene, Path("scene.png"), {"box": BOX}),
                     TrialScene("wall", blank, Path("wall.png"), {})))


def test_box_found_good_in_its_scene_and_not_on_a_blank_wall(manifest):
    calls = []
    report = run_trials(manifest, trials=2, seed=3, on_progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    found = [r for r in report["results"] if r["scene"] == "cluttered"]
    assert len(found) == 2 and all(r["found"] and r["grade"] == "good" and r["coverage"] > 0.9 for r in found)
    assert np.allclose(found[0]["outline"], BOX, atol=6) and all(r["confident"] for r in found)
    wall = [r for r in report["results"] if r["scene"] == "wall"]
    assert all(not r["present"] and not r["found"] and not r["confident"] and r["grade"] is None for r in wall)
    assert report["summary"]["recognized"] == 2 and report["summary"]["false_positives"] == 0
    table = markdown_table(report)
    assert "| box | 2/2 good | absent, 0/2 |" in table.splitlines()


def test_min_inliers_above_what_any_match_gives_recognizes_nothing(manifest):
    report = run_trials(manifest, trials=1, min_inliers=100_000)
    assert report["summary"]["recognized"] == 0
    assert all(r["score"] > 0 for r in report["results"] if r["scene"] == "cluttered")


@pytest.mark.parametrize("option, value, field", [("trials", 0, "--trials"), ("min_inliers", -1, "--min-inliers")])
def test_bad_settings_name_their_option(manifest, option, value, field):
    with pytest.raises(BadInput, match=field):
        run_trials(manifest, **{option: value})


def test_perturbation_moves_a_dot_where_its_affine_map_says():
    img = np.zeros((120, 160), np.uint8)
    img[40:43, 100:103] = 255
    a = perturb_scene(img, rng=np.random.default_rng(7))
    b = perturb_scene(img, rng=np.random.default_rng(7))
    out, A, params = a
    assert np.array_equal(out, b[0]) and out.shape == img.shape and out.dtype == np.uint8 and img.max() == 255
    assert abs(params["rotation_deg"]) <= 3 and 0.95 <= params["scale"] <= 1.05
    expect = A[:, :2] @ [101.0, 41.0] + A[:, 2]
    y, x = np.unravel_index(np.argmax(out.astype(float)), out.shape)
    assert np.hypot(x - expect[0], y - expect[1]) <= 1.5
