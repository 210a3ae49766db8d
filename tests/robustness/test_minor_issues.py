"""The minor issues of issue 20 (class 8): a processing error names its file, a scenario far
too large is refused by its size, and ``info`` counts a bag's messages itself."""

from __future__ import annotations

import re

import cv2
import numpy as np
import pytest

from seeknav.geometry import Pose2
from seeknav.io.ros2bag import Ros2BagWriter
from seeknav.robot import Odometry
from seeknav.sensors.laser import HOKUYO_URG04LX



@pytest.mark.parametrize("command", ["features {img} --out {dir}/k.txt", "match {img} {img}",
                                     "recognize --train {img} -- {img}"])
def test_an_image_too_small_for_the_detector_names_its_file(tmp_path, cli, command):
    img = tmp_path / "one.png"
    cv2.imwrite(str(img), np.zeros((1, 1), np.uint8))
    code, _, err = cli(command.format(img=img, dir=tmp_path).split())
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and f"{img}:" in lines[0] and "too small" in lines[0], err


def test_a_scenario_far_too_large_is_refused_by_its_size(tmp_path, cli):
    path = tmp_path / "walls.yaml"
    walls = "".join(f"    - {{start: [{i}, 0], end: [{i}, 1]}}\n" for i in range(60_000))
    path.write_text(f"name: big\nworld:\n  walls:\n{walls}robot:\n  kind: differential\n")
    code, _, err = cli(["sim", "--scenario", str(path), "--out", str(tmp_path / "o")])
    assert code == 2 and re.search(rf"{path}: \d+ bytes, more than the \d+ read", err), err


def _bag(path, *, scans: int):
    with Ros2BagWriter(path) as bag:
        for k in range(scans):
            bag.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, 2.0), stamp=1.0 + 0.1 * k))
        for k in range(3):
            bag.write_odometry("/odom", Odometry(1.0 + 0.1 * k, Pose2(0.1 * k, 0, 0)))


def test_info_counts_the_messages_of_a_bag_instead_of_its_metadata(tmp_path, cli):
    import json

    bag = tmp_path / "bag"
    _bag(bag, scans=4)
    meta = bag / "metadata.yaml"
    meta.write_text(re.sub(r"message_count: \d+", "message_count: 999999", meta.read_text()))
    code, out, err = cli(["info", str(bag), "--json"])
    assert code == 0, err
    counts = {t["name"]: t["count"] for t in json.loads(out)["topics"]}
    assert counts == {"/scan": 4, "/odom": 3}


def test_info_of_a_log_without_scans_prints_no_none(tmp_path, cli):
    bag = tmp_path / "bag"
    _bag(bag, scans=0)
    code, out, err = cli(["info", str(bag)])
    assert code == 0, err
    assert "None" not in out and "0 at -" in out
