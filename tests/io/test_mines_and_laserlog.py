"""The Mines URG-04LX log and the common :func:`read_laser_log` entry point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.laserlog import detect_log_format, read_laser_log
from seeknav.io.mines import MINES_ROBOT, WheelParameters, format_mines_line, read_mines
from seeknav.sensors.laser import HOKUYO_URG04LX


def test_reads_real_mines_log(data_dir):
    log = read_laser_log(data_dir / "laser" / "urg04lx_mines" / "exp2.dat")
    recs = list(log)
    assert log.format == "mines" and len(recs) == 641 and log.skipped_count == 0
    scan = recs[0].scan
    assert len(scan) == 682 and scan.angle_increment == HOKUYO_URG04LX.angle_increment
    # zeros became no-return readings, nothing below range_min is valid
    assert np.isinf(scan.ranges).any() and not (scan.ranges == 0).any()
    assert recs[0].stamp == pytest.approx(361.431443)
    assert recs[0].base_T_laser.is_close(Pose2(0.145, 0.0, 0.0))
    assert recs[0].odometry.odom_T_base.is_close(Pose2.identity()) and recs[0].logged_pose is None
    assert recs[-1].odometry.odom_T_base.distance_to(Pose2.identity()) > 3.0


def test_encoder_counts_become_differential_drive_odometry(tmp_path):
    ranges = np.full(682, 1.0)
    per_m = 1.0 / (MINES_ROBOT.wheel_radius * MINES_ROBOT.rad_per_tick)  # counts per metre of wheel travel
    quarter = 0.5 * math.pi * MINES_ROBOT.half_axle * per_m  # counts for a quarter turn in place
    lines = [
        format_mines_line(0.0, 1000, 1000, ranges),
        format_mines_line(0.1, 1000 + round(per_m), 1000 + round(per_m), ranges),  # 1 m straight
        format_mines_line(0.2, 1000 + round(per_m) - round(quarter), 1000 + round(per_m) + round(quarter), ranges),
    ]
    path = tmp_path / "m.dat"
    path.write_text("\n".join(lines) + "\n")
    recs = list(read_mines(path))
    p1, p2 = recs[1].odometry.odom_T_base, recs[2].odometry.odom_T_base
    assert p1.is_close(Pose2(1.0, 0.0, 0.0), atol=1e-3)
    assert p2.x == pytest.approx(1.0, abs=1e-3) and p2.theta == pytest.approx(math.pi / 2, abs=2e-3)
    assert recs[1].odometry.v == pytest.approx(10.0, rel=1e-2)


def test_round_trip_ranges_and_zero_as_no_return(tmp_path):
    rng = np.random.default_rng(5)
    ranges = rng.uniform(0.05, 3.9, 682).round(3)
    ranges[:70] = np.inf
    path = tmp_path / "rt.dat"
    path.write_text(format_mines_line(12.5, 0, 0, ranges) + "\n")
    (rec,) = list(read_laser_log(path))
    assert np.array_equal(rec.scan.ranges, ranges) and rec.stamp == 12.5
    assert rec.scan.no_return_mask()[:70].all()


@pytest.mark.parametrize("mutate, field", [
    (lambda t: t[:-100], "ranges"),                       # beam count does not match
    (lambda t: t[:24 + 10] + ["-5"] + t[24 + 11:], "ranges[10]"),
    (lambda t: t[:24 + 3] + ["abc"] + t[24 + 4:], "ranges[3]"),
    (lambda t: ["12x"] + t[1:], "header[0]"),
])
def test_malformed_mines_lines(tmp_path, mutate, field):
    good = format_mines_line(1.0, 0, 0, np.ones(682))
    bad = " ".join(mutate(good.split()))
    path = tmp_path / "bad.dat"
    path.write_text("\n".join([good, bad, good]) + "\n")
    with pytest.raises(BadInput) as info:
        list(read_mines(path))
    assert info.value.line == 2 and info.value.field == field and str(path) in info.value.one_line()
    log = read_mines(path, on_error="skip")
    assert len(list(log)) == 2 and log.skipped_count == 1


def test_detects_formats_by_content_not_name(tmp_path):
    carmen = tmp_path / "scan.dat"
    carmen.write_text("# comment\nPARAM a 1\nODOM 0 0 0 0 0 0 1 h 1\n")
    mines = tmp_path / "log.txt"
    mines.write_text(format_mines_line(0.0, 0, 0, np.ones(682)) + "\n")
    assert detect_log_format(carmen) == "carmen" and detect_log_format(mines) == "mines"
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01garbage")
    with pytest.raises(BadInput, match="not a laser log"):
        read_laser_log(junk)
    with pytest.raises(BadInput, match="no such file"):
        read_laser_log(tmp_path / "missing.log")
    with pytest.raises(BadInput, match="on_error"):
        read_laser_log(carmen, on_error="ignore")


def test_ros2_bag_scans_with_odometry_and_mount(tmp_path):
    from seeknav.io.ros2bag import Ros2BagWriter
    from seeknav.robot import Odometry

    path = tmp_path / "bag"
    with Ros2BagWriter(path) as bag:
        bag.write_tf_static(0.0, "base_link", "laser", Pose2(0.2, 0.0, 0.0), z=0.3)
        bag.write_odometry("/odom", Odometry(0.05, Pose2(1.0, 0.0, 0.0)))
        bag.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, 2.0), stamp=0.1))
        bag.write_odometry("/odom", Odometry(0.15, Pose2(2.0, 0.0, 0.0)))
        bag.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, np.nan), stamp=0.2))
    log = read_laser_log(path)
    recs = list(log)
    assert log.format == "ros2" and [r.stamp for r in recs] == pytest.approx([0.1, 0.2])
    assert recs[0].odometry.odom_T_base.is_close(Pose2(1.0, 0.0, 0.0))
    assert recs[1].odometry.odom_T_base.is_close(Pose2(2.0, 0.0, 0.0))
    assert recs[0].base_T_laser.is_close(Pose2(0.2, 0.0, 0.0), atol=1e-6)
    assert recs[1].scan.valid_mask().sum() == 0  # NaN survives as an invalid reading


def test_wheel_parameters_are_validated():
    with pytest.raises(BadInput):
        WheelParameters(wheel_radius=0.0)


def test_wheel_counts_invert_the_increment():
    from seeknav.geometry import Pose2
    from seeknav.io.mines import MINES_ROBOT

    for step in (Pose2(0.3, 0.0, 0.0), Pose2(0.2, 0.01, 0.1), Pose2(0.0, 0.0, -0.5), Pose2(-0.1, 0.0, 0.05)):
        dl, dr = MINES_ROBOT.counts_for(step)
        back = MINES_ROBOT.increment(dl, dr)
        assert abs(back.theta - step.theta) < 1e-12
        assert abs(back.x - step.x) < 1e-3 and abs(back.y - step.y) < 0.011


def _carmen_text(n=12):
    lines = []
    for k in range(n):
        ranges = " ".join(f"{2.0 + 0.01 * ((k + b) % 7):.3f}" for b in range(180))
        lines.append(f"FLASER 180 {ranges} {0.1 * k} 0 0 {0.1 * k} 0 0 {100 + 0.2 * k:.3f} h {100 + 0.2 * k:.3f}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("suffix, opener", [(".clf.gz", "gzip"), (".clf.bz2", "bz2"), (".clf.xz", "lzma")])
def test_compressed_logs_read_as_the_plain_one(tmp_path, suffix, opener):
    import importlib

    text = _carmen_text()
    plain = tmp_path / "log.clf"
    plain.write_text(text)
    packed = tmp_path / f"log{suffix}"
    with importlib.import_module(opener).open(packed, "wt") as fh:
        fh.write(text)
    named = tmp_path / "no_suffix"  # told by the magic bytes, not the name
    named.write_bytes(packed.read_bytes())
    a = list(read_laser_log(plain))
    for path in (packed, named):
        b = list(read_laser_log(path))
        assert len(b) == len(a) == 12
        assert all(np.array_equal(x.scan.ranges, y.scan.ranges) and x.stamp == y.stamp for x, y in zip(a, b))
        assert detect_log_format(path) == "carmen"


@pytest.mark.parametrize("opener, n", [("gzip", 400), ("bz2", 2500), ("lzma", 400)])
def test_a_truncated_compressed_log_is_one_line_and_skip_keeps_what_came_before(tmp_path, opener, n):
    # (bzip2 decompresses in blocks of 900 kB of text: the cut must leave a whole block)
    import importlib

    path = tmp_path / "cut.log"
    with importlib.import_module(opener).open(path, "wt") as fh:
        fh.write(_carmen_text(n))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(BadInput) as info:
        list(read_laser_log(path))
    assert "truncated or corrupt" in str(info.value) and "\n" not in str(info.value)
    log = read_laser_log(path, on_error="skip")
    kept = list(log)
    assert 0 < len(kept) < n and log.skipped_count == 1
