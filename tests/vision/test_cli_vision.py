from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from seeknav.cli.main import main
from seeknav.io.keypoints import read_keypoints


@pytest.fixture()
def pair(tmp_path, box_images):
    box, scene = box_images
    a, b = tmp_path / "box.png", tmp_path / "scene.png"
    cv2.imwrite(str(a), box)
    cv2.imwrite(str(b), scene)
    return a, b


def test_features_command_writes_a_readable_file(pair, tmp_path, capsys):
    out = tmp_path / "k.txt"
    assert main(["features", str(pair[0]), "--method", "surf", "--out", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["count"] == len(read_keypoints(out)) > 0 and info["dimension"] == 64


def test_match_command_json(pair, capsys):
    assert main(["match", str(pair[0]), str(pair[1]), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) == {"matches", "inliers", "homography", "time_ms"}
    assert res["inliers"] >= 20 and np.array(res["homography"]).shape == (3, 3)
    # the box's top-left corner lands near its place in the scene
    H = np.array(res["homography"])
    p = H @ [0, 0, 1]
    assert np.hypot(p[0] / p[2] - 118, p[1] / p[2] - 161) < 6


def test_recognize_command_json_and_model_file(pair, tmp_path, capsys):
    model = tmp_path / "box.npz"
    draw = tmp_path / "draw"
    assert main(["recognize", "--json", "--method", "orb", "--save-model", str(model), "--draw", str(draw),
                 "--train", str(pair[0]), "--", str(pair[1])]) == 0
    res = json.loads(capsys.readouterr().out.splitlines()[0])
    assert res["found"] and len(res["outline"]) == 4 and res["time_ms"] > 0
    assert (draw / "scene-outline.png").exists() and (draw / "scene-matches.png").exists()
    assert main(["recognize", str(pair[1]), "--json", "--train", str(model)]) == 0
    assert json.loads(capsys.readouterr().out)["found"]


def test_match_with_and_without_views_agree_on_an_easy_pair(pair, capsys):
    results = []
    for flag in ("--views", "--no-views"):
        assert main(["match", str(pair[0]), str(pair[1]), "--json", flag]) == 0
        results.append(json.loads(capsys.readouterr().out))
    (v, nv) = results
    assert v["inliers"] >= nv["inliers"] >= 20  # the views add matches of the same box
    assert np.allclose(np.array(v["homography"]) @ [0, 0, 1] / (np.array(v["homography"]) @ [0, 0, 1])[2],
                       [118, 161, 1], atol=6)


def test_recognize_json_says_how_sure_it_is(pair, capsys):
    assert main(["recognize", "--train", str(pair[0]), str(pair[1]), "--views", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["found"] and res["confident"] and res["confidence"]["inlier_ratio"] > 0.8
    assert res["confidence"]["log10_nfa"] < -10


def test_recognize_options_and_scenes_in_any_order(pair, tmp_path, capsys):
    a, b = pair
    assert main(["recognize", "--train", str(a), str(b), "--json", "--min-score", "8"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["scene"] == str(b) and res["found"]
    # --train once per image: the second image trains too, and both scenes are looked at
    assert main(["recognize", str(b), "--train", str(a), "--json", "--train", str(a), str(a)]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["scene"] for r in lines] == [str(b), str(a)] and all(r["found"] for r in lines)
    assert main(["recognize", "--train", str(tmp_path / "m.npz"), "--train", str(a), str(b)]) == 2
    assert "--train" in capsys.readouterr().err


@pytest.mark.parametrize("content", [b"", b"not an image", None])
def test_bad_input_is_one_line_exit_2(pair, tmp_path, capsys, content):
    bad = tmp_path / "bad.png"
    if content is None:
        cv2.imwrite(str(bad), np.zeros((5, 5), np.uint8))  # tiny
    else:
        bad.write_bytes(content)
    assert main(["match", str(bad), str(pair[1])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "bad.png" in err or "too small" in err


def test_corrupt_model_is_one_line_exit_2(pair, tmp_path, capsys):
    bad = tmp_path / "m.npz"
    bad.write_bytes(b"PK\x03\x04 garbage")
    assert main(["recognize", "--train", str(bad), "--", str(pair[1])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "m.npz" in err
