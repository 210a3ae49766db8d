"""``seeknav convert`` and ``seeknav info``: conversions checked with rosbags and the log readers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from seeknav.cli.main import main
from seeknav.geometry import Pose2
from seeknav.io.laserlog import read_laser_records
from seeknav.io.mines import format_mines_line


def mines(data_dir: Path) -> Path:
    return data_dir / "laser" / "urg04lx_mines" / "exp2.dat"


def intel(data_dir: Path) -> Path:
    return data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz"


def read_bag(path: Path) -> dict[str, list]:
    """Every message of a bag by topic, read with rosbags only."""
    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    return out


def pose_of(p) -> Pose2:
    return Pose2.from_quaternion(p.position.x, p.position.y, p.orientation.x, p.orientation.y,
                                 p.orientation.z, p.orientation.w)


def stamp_of(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).view(np.uint32)


@pytest.fixture(scope="module")
def mines_bag(data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("convert") / "mines_bag"
    assert main(["convert", str(mines(data_dir)), str(out)]) == 0
    return out


def test_mines_to_bag_keeps_ranges_bit_exact_and_poses(data_dir, mines_bag):
    _, records = read_laser_records(mines(data_dir))
    bag = read_bag(mines_bag)
    scans, odom = bag["/scan"], bag["/odom"]
    assert len(scans) == len(odom) == len(records) == 641
    for rec, (_, scan), (_, od) in zip(records, scans, odom):
        assert np.array_equal(bits(scan.ranges), bits(rec.scan.ranges))  # inf (no return) included
        assert stamp_of(scan) == pytest.approx(rec.stamp, abs=1e-9)
        assert pose_of(od.pose.pose).is_close(rec.odometry.odom_T_base, atol=1e-12)
        assert od.twist.twist.linear.x == rec.odometry.v
    (_, tf), = bag["/tf_static"]
    t = tf.transforms[0]
    assert (t.header.frame_id, t.child_frame_id, t.transform.translation.x) == ("base_link", "laser", 0.145)
    assert len(bag["/tf"]) == 641 and "/logged_pose" not in bag


def test_carmen_to_bag_keeps_ranges_odometry_and_logged_poses(data_dir, tmp_path):
    n = 60
    _, records = read_laser_records(intel(data_dir), max_scans=n)
    out = tmp_path / "intel_bag"
    assert main(["convert", str(intel(data_dir)), str(out), "--max-scans", str(n), "--storage", "mcap"]) == 0
    assert any(p.suffix == ".mcap" for p in out.iterdir())
    bag = read_bag(out)
    assert [len(bag[t]) for t in ("/scan", "/odom", "/logged_pose")] == [n, n, n]
    for rec, (_, scan), (_, od), (_, lp) in zip(records, bag["/scan"], bag["/odom"], bag["/logged_pose"]):
        assert np.array_equal(bits(scan.ranges), bits(rec.scan.ranges))
        assert scan.range_max == 80.0 and len(scan.ranges) == 180
        assert pose_of(od.pose.pose).is_close(rec.odometry.odom_T_base, atol=1e-12)
        assert pose_of(lp.pose).is_close(rec.logged_pose, atol=1e-12) and lp.header.frame_id == "map"


def test_bag_back_to_carmen_and_to_mines(data_dir, mines_bag, tmp_path):
    _, original = read_laser_records(mines(data_dir))
    # bag -> Mines: the millimetre ranges come back exactly, the odometry to about one encoder count
    assert main(["convert", str(mines_bag), str(tmp_path / "back.dat")]) == 0
    _, back = read_laser_records(tmp_path / "back.dat")
    assert len(back) == 641
    assert all(np.array_equal(a.scan.ranges, b.scan.ranges) for a, b in zip(original, back))
    err = [a.odometry.odom_T_base.between(b.odometry.odom_T_base) for a, b in zip(original, back)]
    assert max(np.hypot(e.x, e.y) for e in err) < 2e-3 and max(abs(e.theta) for e in err) < 2e-3
    # bag -> CARMEN (gzip; ROBOTLASER1 for the URG geometry): ranges to the millimetre
    assert main(["convert", str(mines_bag), str(tmp_path / "back.log.gz")]) == 0
    log, carmen = read_laser_records(tmp_path / "back.log.gz")
    assert log.format == "carmen" and len(carmen) == 641
    for a, b in zip(original, carmen):
        assert np.array_equal(a.scan.ranges, b.scan.ranges)
        assert b.scan.angle_increment == pytest.approx(a.scan.angle_increment, abs=1e-7)
        assert b.odometry.odom_T_base.is_close(a.odometry.odom_T_base, atol=2e-6)
        assert b.base_T_laser.is_close(Pose2(0.145, 0.0, 0.0))


def test_carmen_round_trip_through_a_bag_uses_flaser_and_keeps_the_logged_pose(data_dir, tmp_path):
    n = 30
    _, records = read_laser_records(intel(data_dir), max_scans=n)
    assert main(["convert", str(intel(data_dir)), str(tmp_path / "bag"), "--max-scans", str(n)]) == 0
    assert main(["convert", str(tmp_path / "bag"), str(tmp_path / "again.txt"), "--to", "carmen"]) == 0
    text = (tmp_path / "again.txt").read_text()
    assert text.count("\nFLASER 180 ") == n and "ROBOTLASER1" not in text
    _, again = read_laser_records(tmp_path / "again.txt", )
    for a, b in zip(records, again, strict=True):
        assert np.abs(a.scan.ranges - b.scan.ranges).max() <= 5e-4  # float32 ranges, written to the mm
        assert b.logged_pose.is_close(a.logged_pose, atol=2e-6)
        assert b.odometry.odom_T_base.is_close(a.odometry.odom_T_base, atol=1e-5)
        assert b.stamp == pytest.approx(a.stamp, abs=1e-6)


def test_info_summarizes_text_logs_and_bags(data_dir, mines_bag, capsys):
    assert main(["info", str(mines(data_dir)), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["format"], info["scans"], info["beams"], info["odometry"]) == ("mines", 641, [682], True)
    assert info["duration_s"] == pytest.approx(424.593575 - 361.431443)
    assert info["scan_rate_hz"] == pytest.approx(640 / info["duration_s"], rel=1e-5)
    assert main(["info", str(mines_bag), "--json"]) == 0
    bag = json.loads(capsys.readouterr().out)
    topics = {t["name"]: t for t in bag["topics"]}
    assert topics["/scan"]["count"] == 641 and topics["/scan"]["type"] == "sensor_msgs/msg/LaserScan"
    assert topics["/scan"]["rate_hz"] == pytest.approx(info["scan_rate_hz"], rel=1e-6)
    assert topics["/tf_static"]["count"] == 1 and topics["/tf_static"]["rate_hz"] is None
    assert bag["scans"] == 641 and bag["duration_s"] == pytest.approx(info["duration_s"], abs=1e-6)
    assert main(["info", str(intel(data_dir)), "--json"]) == 0
    carmen = json.loads(capsys.readouterr().out)
    names = {t["name"]: t["count"] for t in carmen["topics"]}
    assert carmen["scans"] == names["FLASER"] == 910 and names["ODOM"] > 0 and carmen["logged_poses"] == 910
    assert carmen["stamps_not_increasing"] > 0  # the intel log has a few
    assert main(["info", str(mines(data_dir))]) == 0
    assert "641 at 10.13 Hz, 682 beams" in capsys.readouterr().out


def test_malformed_input_is_one_line_exit_2_and_leaves_outputs_alone(tmp_path, capsys):
    lines = [format_mines_line(1.0 + 0.1 * k, 0, 0, np.full(682, 1.0)) for k in range(3)]
    lines[1] = lines[1].rsplit(" ", 7)[0]
    bad = tmp_path / "bad.dat"
    bad.write_text("\n".join(lines) + "\n")
    for out in ("new_bag", "new.log", "new.dat"):
        assert main(["convert", str(bad), str(tmp_path / out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "bad.dat:2" in err
        assert not (tmp_path / out).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.dat"]  # no temporary left behind
    keep = tmp_path / "keep.log"
    keep.write_text("old\n")
    assert main(["convert", str(bad), str(keep)]) == 2 and "--overwrite" in capsys.readouterr().err
    assert main(["convert", str(bad), str(keep), "--overwrite"]) == 2 and keep.read_text() == "old\n"
    capsys.readouterr()
    assert main(["convert", str(bad), str(keep), "--overwrite", "--on-error", "skip", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 1 and keep.read_text().count("ROBOTLASER1") == 2
    assert main(["info", str(bad)]) == 2 and "bad.dat:2" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "missing.log")]) == 2


def test_a_scan_the_output_cannot_hold_is_refused(data_dir, tmp_path, capsys):
    assert main(["convert", str(intel(data_dir)), str(tmp_path / "x.dat"), "--max-scans", "3"]) == 2
    assert "682 URG-04LX beams" in capsys.readouterr().err and not (tmp_path / "x.dat").exists()
