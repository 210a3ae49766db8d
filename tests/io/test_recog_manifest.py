"""Recognition-trial manifests: paths, truth, and one-line errors that name file, line and field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seeknav.errors import ConfigError
from seeknav.io.images import read_gray
from seeknav.io.recog_manifest import load_manifest, parse_manifest

TEXT = """\
name: small
data_root: {root}
objects:
  - name: box
    train: images/opencv_samples/box.png
    outline: [[0, 0], [300, 0], [300, 200], [0, 200]]
  - name: graf
    train: [images/opencv_samples/graf1.png]
scenes:
  - image: images/opencv_samples/box_in_scene.png
    objects:
      box: [[118, 161], [284, 175], [267, 297], [88, 273]]
      graf: present
"""


def test_manifest_reads_images_truth_and_names(data_dir: Path, tmp_path: Path):
    path = tmp_path / "m.yaml"
    path.write_text(TEXT.format(root=data_dir))
    m = load_manifest(path)
    assert m.name == "small" and [o.name for o in m.objects] == ["box", "graf"]
    assert m.objects[0].images[0].shape == (223, 324) and m.objects[0].outline[2].tolist() == [300, 200]
    scene = m.scenes[0]
    assert scene.name == "box_in_scene" and scene.image.ndim == 2
    assert scene.truth["graf"] is None and scene.truth["box"].shape == (4, 2)
    colour = load_manifest(path, color=True)
    assert colour.scenes[0].image.shape == (384, 512, 3)


def test_relative_data_root_starts_at_the_manifest_folder(data_dir: Path, tmp_path: Path):
    (tmp_path / "d").symlink_to(data_dir)
    m = parse_manifest(TEXT.format(root="d"), base=tmp_path)
    assert np.array_equal(m.scenes[0].image, read_gray(data_dir / "images/opencv_samples/box_in_scene.png"))


@pytest.mark.parametrize("old, new, where", [
    ("      graf: present", "      graf: maybe", "m.yaml:13: scenes[0].objects.graf: expected 4 [x, y] corners"),
    ("  - name: graf", "  - name: box", "m.yaml:7: objects[1].name: 'box' is used twice"),
    ("[300, 200], [0, 200]", "[0, 200], [300, 200]", "m.yaml:6: objects[0].outline: the 4 corners must form"),
])
def test_malformed_field_is_named_with_its_line(data_dir: Path, tmp_path: Path, old, new, where):
    with pytest.raises(ConfigError) as err:
        parse_manifest(TEXT.format(root=data_dir).replace(old, new), source="m.yaml")
    assert str(err.value).startswith(where)


def test_missing_manifest_file_says_so(tmp_path: Path):
    with pytest.raises(ConfigError, match="no such file"):
        load_manifest(tmp_path / "none.yaml")
