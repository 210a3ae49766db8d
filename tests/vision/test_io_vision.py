from __future__ import annotations

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.io.images import read_gray
from seeknav.io.keypoints import read_keypoints, write_keypoints
from seeknav.io.object_model import load_object_model, save_object_model
from seeknav.vision import create_method, train_object_model


@pytest.mark.parametrize("name", ["harris-sift", "orb"])
def test_keypoint_file_round_trip(name, tmp_path, boat_crop):
    f = create_method(name)(boat_crop)
    path = write_keypoints(tmp_path / "k.txt", f)
    text = path.read_text()
    assert text.startswith("# seeknav keypoints 1\n") and f"# count: {len(f)}" in text
    g = read_keypoints(path)
    assert g.method == name and g.binary == f.binary and len(g) == len(f)
    assert np.array_equal(g.points, f.points) and np.array_equal(g.scales, f.scales)
    assert np.array_equal(g.orientations, f.orientations)
    assert np.array_equal(g.descriptors, f.descriptors) and g.descriptors.dtype == f.descriptors.dtype


def test_corrupt_keypoint_files(tmp_path, boat_crop):
    f = create_method("harris-sift")(boat_crop).subset(np.arange(3))
    good = write_keypoints(tmp_path / "k.txt", f).read_text().splitlines()
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(good[:-1]) + "\n")
    with pytest.raises(BadInput, match="header says 3"):
        read_keypoints(bad)
    lines = list(good)
    lines[-2] = lines[-2].replace(lines[-2].split()[5], "abc", 1)
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(BadInput) as exc:
        read_keypoints(bad)
    assert exc.value.line == len(lines) - 1 and "not a number" in exc.value.one_line()
    bad.write_text("hello\n")
    with pytest.raises(BadInput, match="not a seeknav keypoint file"):
        read_keypoints(bad)


def test_object_model_round_trip_and_corrupt_files(tmp_path, boat_crop):
    model = train_object_model([boat_crop], method="surf", rng=np.random.default_rng(0), name="boat")
    path = save_object_model(tmp_path / "m.npz", model)
    back = load_object_model(path)
    assert back.method == "surf" and back.options == model.options and back.size == model.size
    assert np.array_equal(back.features.descriptors, model.features.descriptors)
    assert np.array_equal(back.support, model.support) and np.array_equal(back.outline, model.outline)
    data = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(BadInput, match="trunc.npz"):
        load_object_model(tmp_path / "trunc.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(BadInput, match="meta"):
        load_object_model(tmp_path / "other.npz")
    with pytest.raises(BadInput, match="no such file"):
        load_object_model(tmp_path / "missing.npz")


def test_a_model_with_synthesized_views_keeps_their_position_sigmas(tmp_path, boat_crop):
    model = train_object_model([boat_crop], method="harris-sift", rng=np.random.default_rng(0), tilts=(2.0,))
    sig = model.features.position_sigmas
    assert sig is not None and (sig == 1).any() and (sig > 1).any()
    back = load_object_model(save_object_model(tmp_path / "views.npz", model))
    assert np.array_equal(back.features.position_sigmas, sig)
    plain = load_object_model(save_object_model(tmp_path / "plain.npz", train_object_model(
        [boat_crop], method="harris-sift", rng=np.random.default_rng(0))))
    assert plain.features.position_sigmas is None


def test_unreadable_image_files(tmp_path):
    (tmp_path / "junk.png").write_bytes(b"not an image")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(BadInput, match="not a readable image"):
        read_gray(tmp_path / "junk.png")
    with pytest.raises(BadInput, match="empty"):
        read_gray(tmp_path / "empty.png")
