"""``seeknav recog-trial``: the recognition protocol on real images, its table, and bad manifests."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from seeknav.cli.main import main

# box.png's corners in box_in_scene.png, picked by hand (benchmarks/homography.py)
BOX = [[118.0, 161.0], [284.0, 175.0], [267.0, 297.0], [88.0, 273.0]]


def _rot90_points(points: list[list[float]], width: int) -> list[list[float]]:
    """Where ``np.rot90`` (a quarter turn counter-clockwise) moves pixel positions (x, y)."""
    return [[y, width - 1 - x] for x, y in points]


@pytest.fixture(scope="module")
def trial(tmp_path_factory, data_dir: Path):
    """A 2-object x 2-scene manifest on the shared data, run once with 2 trials."""
    root = tmp_path_factory.mktemp("recog")
    scene = cv2.imread(str(data_dir / "images/opencv_samples/box_in_scene.png"), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(root / "turned.png"), np.ascontiguousarray(np.rot90(scene)))
    leuven = cv2.imread(str(data_dir / "images/oxford_affine/leuven/img1.ppm"), cv2.IMREAD_GRAYSCALE)
    cv2.imwrite(str(root / "leuven.png"), leuven[100:400, 100:500])  # never in these scenes
    manifest = root / "trial.yaml"
    manifest.write_text(f"""\
name: test
data_root: {data_dir}
objects:
  - name: box
    train: images/opencv_samples/box.png
  - name: leuven
    train: [{root / "leuven.png"}]
scenes:
  - image: images/opencv_samples/box_in_scene.png
    objects:
      box: {BOX}
      leuven: absent
  - name: turned
    image: {root / "turned.png"}
    objects:
      box: {_rot90_points(BOX, scene.shape[1])}
""")
    out = root / "out"
    assert main(["recog-trial", str(manifest), "--out", str(out), "--trials", "2", "--seed", "5"]) == 0
    return manifest, out, json.loads((out / "recog_trial.json").read_text())


def _records(report, obj, scene):
    return [r for r in report["results"] if r["object"] == obj and r["scene"] == scene]


def test_box_is_recognized_with_a_good_outline_and_the_absent_object_is_not(trial):
    _, _, report = trial
    assert len(report["results"]) == 2 * 2 * 2
    for scene in ("box_in_scene", "turned"):  # the scene's stem names it; a quarter turn changes nothing
        recs = _records(report, "box", scene)
        assert [r["trial"] for r in recs] == [1, 2]
        for r in recs:
            assert r["present"] and r["found"] and r["score"] >= 20 and r["inliers"] >= 20
            assert r["grade"] == "good" and r["coverage"] > 0.9 and r["time_ms"] > 0
            assert np.allclose(r["outline"], BOX if scene == "box_in_scene" else _rot90_points(BOX, 512), atol=6)
        for r in _records(report, "leuven", scene):
            assert not r["present"] and not r["found"] and r["coverage"] is None and r["grade"] is None
    s = report["summary"]
    assert (s["recognized"], s["present"], s["false_positives"], s["absent"]) == (4, 4, 0, 4)
    assert s["grades"] == {"good": 4, "okay": 0, "bad": 0}


def test_markdown_table_has_a_row_per_object_and_a_column_per_scene(trial):
    _, out, _ = trial
    lines = (out / "recog_trial.md").read_text().splitlines()
    assert "| object | box_in_scene | turned |" in lines
    assert "| box | 2/2 good | 2/2 good |" in lines
    assert "| leuven | absent, 0/2 | absent, 0/2 |" in lines
    assert any(line.startswith("Recognized 4/4 where present (outlines: 4 good") for line in lines)


def test_same_seed_same_result_and_perturbed_trials_differ(trial, tmp_path):
    manifest, _, report = trial
    again, shaken = tmp_path / "again", tmp_path / "shaken"
    assert main(["recog-trial", str(manifest), "--out", str(again), "--trials", "2", "--seed", "5"]) == 0
    rep2 = json.loads((again / "recog_trial.json").read_text())
    strip = lambda rep: [{k: v for k, v in r.items() if not k.endswith("_ms")} for r in rep["results"]]  # noqa: E731
    assert strip(rep2) == strip(report)
    assert main(["recog-trial", str(manifest), "--out", str(shaken), "--trials", "2", "--perturb", "--draw"]) == 0
    rep3 = json.loads((shaken / "recog_trial.json").read_text())
    box = _records(rep3, "box", "box_in_scene")
    p1, p2 = box[0]["perturbation"], box[1]["perturbation"]
    assert p1 != p2 and abs(p1["rotation_deg"]) <= 3 and 0.85 <= p1["gain"] <= 1.15
    # the true outline moves with the warp, so a small perturbation still grades good
    assert all(r["found"] and r["grade"] == "good" for r in box)
    assert box[0]["outline"] != box[1]["outline"]
    assert (shaken / "pictures" / "box_in_scene--box.png").is_file()


GOOD = """\
objects:
  - name: box
    train: [{box}]
scenes:
  - image: {scene}
    objects:
      box: [[118, 161], [284, 175], [267, 297], [88, 273]]
"""


QUAD = "[[118, 161], [284, 175], [267, 297], [88, 273]]"


@pytest.mark.parametrize("old, new, line, field, message", [
    (QUAD, "[[118, 161], [284, 175], [267, 297]]", 7, "scenes[0].objects.box", "expected 4 [x, y] corners"),
    (QUAD, "[[118, 161], [267, 297], [284, 175], [88, 273]]", 7, "scenes[0].objects.box", "convex quadrilateral"),
    (QUAD, "[[118, 161], [284, x], [267, 297], [88, 273]]", 7, "scenes[0].objects.box[1]",
     "expected a list of 2 numbers"),
    (QUAD, "maybe", 7, "scenes[0].objects.box", "'absent' or 'present'"),
    ("      box:", "      bx:", 7, "scenes[0].objects.bx", "unknown object (objects: box)"),
    ("box_in_scene.png", "no_such_scene.png", 5, "scenes[0].image", "no such file"),
    ("    train: [", "    trian: [", 2, "objects[0].train", "missing"),
    ("  - name: box", "  - name: my box", 2, "objects[0].name", "expected a name"),
    ("scenes:", "frames: 3\nscenes:", 4, "frames", "unknown field"),
])
def test_malformed_manifest_is_one_line_naming_file_line_and_field(tmp_path, data_dir, capsys, old, new, line,
                                                                   field, message):
    folder = data_dir / "images" / "opencv_samples"
    text = GOOD.format(box=folder / "box.png", scene=folder / "box_in_scene.png")
    assert old in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(old, new, 1))
    out = tmp_path / "out"
    assert main(["recog-trial", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"seeknav recog-trial: error: {path}:{line}: {field}: "), err
    assert message in err
    assert not out.exists()  # nothing written


def test_not_yaml_names_the_line_and_env_var_paths_expand(tmp_path, data_dir, capsys, monkeypatch):
    path = tmp_path / "bad.yaml"
    path.write_text("objects:\n  - name: box\n    train: [a.png\nscenes: []\n")
    assert main(["recog-trial", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"seeknav recog-trial: error: {path}:") and "not valid YAML" in err

    monkeypatch.setenv("SEEKNAV_DATA", str(tmp_path / "nowhere"))
    path.write_text("data_root: ${SEEKNAV_DATA}/images\nobjects: []\n")
    assert main(["recog-trial", str(path), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith(f"seeknav recog-trial: error: {path}:1: data_root: "
                                              f"{tmp_path / 'nowhere' / 'images'} is not a folder")
