"""CARMEN logs: real files, round trips, and every kind of malformed line."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.carmen import format_flaser, format_odom, read_carmen
from seeknav.io.laserlog import read_laser_log
from seeknav.robot import Odometry
from seeknav.sensors.laser import SICK_LMS200_1DEG, SICK_LMS200_HALF_DEG_361


def flaser(n=180, ranges=None, pose="1 2 0.5", odom="1 2 0.5", stamp="10.0"):
    r = " ".join(["1.5"] * n) if ranges is None else ranges
    return f"FLASER {n} {r} {pose} {odom} {stamp} host {stamp}"


def test_reads_real_intel_log(data_dir):
    log = read_laser_log(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz")
    recs = list(log)
    assert log.format == "carmen" and len(recs) == 910 and log.skipped_count == 0
    first = recs[0]
    assert len(first.scan) == 180 and first.scan.angle_min == pytest.approx(-math.pi / 2)
    assert first.scan.angle_increment == pytest.approx(math.radians(1.0))
    # 81.83 m is the SICK's no-return code: at or above range_max, not a point
    assert np.all(first.scan.points().max(axis=0) < 80)
    assert first.logged_pose is not None and first.odometry is not None
    # the wheel odometry is integrated from ODOM increments and drifts away from the corrected pose
    assert recs[-1].logged_pose.distance_to(recs[-1].odometry.odom_T_base) > 1.0
    # the log's stamps are kept as written (in this log they are not even monotonic)
    assert all(math.isfinite(r.stamp) for r in recs) and recs[0].stamp == pytest.approx(32.9068)


def test_wheel_increment_skips_the_re_anchor_lines(tmp_path):
    # corrected logs re-anchor ODOM on the scan pose; such a line is no motion
    lines = [
        "ODOM 0 0 0 0 0 0 1.0 h 1.0",
        flaser(pose="0 0 0", odom="0 0 0", stamp="1.0"),
        "ODOM 0 0 0 0 0 0 0 h 0",               # re-anchor (same pose as the scan)
        "ODOM 0.5 0 0 0 0 0 1.5 h 1.5",
        flaser(pose="0.4 0.1 0", odom="0.4 0.1 0", stamp="2.0"),
        "ODOM 0.4 0.1 0 0 0 0 0 h 0",           # re-anchor on the corrected pose
        "ODOM 0.9 0.1 0 0 0 0 2.5 h 2.5",
        flaser(pose="0.85 0.1 0", odom="0.85 0.1 0", stamp="3.0"),
    ]
    path = tmp_path / "anchor.log"
    path.write_text("\n".join(lines) + "\n")
    odo = [r.odometry.odom_T_base for r in read_carmen(path)]
    assert odo[0].is_close(Pose2(0, 0, 0)) and odo[1].is_close(Pose2(0.5, 0, 0))
    assert odo[2].is_close(Pose2(1.0, 0, 0), atol=1e-9)  # 0.5 + 0.5, not 0.5 + (0.9 - 0.5) + jump


def test_round_trip_plain_and_gzip(tmp_path):
    rng = np.random.default_rng(1)
    scans = []
    text = []
    for k in range(3):
        ranges = rng.uniform(0.5, 30.0, 361).round(3)
        ranges[5] = np.inf
        scan = SICK_LMS200_HALF_DEG_361.scan(ranges, stamp=10.0 + k)
        pose = Pose2(k * 0.1, -k * 0.2, 0.1 * k)
        text.append(format_odom(Odometry(10.0 + k, pose)))
        text.append(format_flaser(scan, pose, pose))
        scans.append((scan, pose))
    for path in (tmp_path / "rt.log", tmp_path / "rt.log.gz"):
        data = ("\n".join(text) + "\n").encode()
        path.write_bytes(gzip.compress(data) if path.suffix == ".gz" else data)
        recs = list(read_laser_log(path))
        assert len(recs) == 3
        for rec, (scan, pose) in zip(recs, scans):
            assert np.array_equal(rec.scan.ranges, scan.ranges)
            assert rec.scan.angle_increment == pytest.approx(math.radians(0.5))
            assert rec.logged_pose.is_close(pose, atol=1e-6) and rec.stamp == scan.stamp


def test_robotlaser1(tmp_path):
    n = 5
    line = ("ROBOTLASER1 0 -0.5 1.0 0.25 20.0 0.01 0 "
            f"{n} 1 2 3 4 25 0 1.0 2.0 0.1 0.9 2.0 0.1 0 0 0 0 0 7.5 host 7.5")
    path = tmp_path / "r.log"
    path.write_text(line + "\n")
    (rec,) = list(read_carmen(path))
    assert rec.scan.angle_min == -0.5 and rec.scan.angle_increment == 0.25 and rec.scan.range_max == 20.0
    assert rec.scan.valid_mask().tolist() == [True, True, True, True, False]  # 25 m >= 20 m: no return
    assert rec.logged_pose.is_close(Pose2(1.0, 2.0, 0.1)) and rec.odometry.odom_T_base.is_close(Pose2(0.9, 2.0, 0.1))


@pytest.mark.parametrize(
    "bad, field, words",
    [
        (flaser(ranges=" ".join(["1.0"] * 170)), "num_readings", "says 180 ranges"),
        (flaser(n=175, ranges=" ".join(["1.0"] * 175)), "num_readings", "no 180-degree SICK"),
        (flaser(ranges=" ".join(["1.0"] * 179 + ["nan"])), "ranges[179]", "NaN"),
        (flaser(ranges=" ".join(["-0.5"] + ["1.0"] * 179)), "ranges[0]", "negative"),
        (flaser(ranges=" ".join(["1.0"] * 10 + ["x1"] + ["1.0"] * 169)), "ranges[10]", "not a number"),
        (flaser(pose="1 nan 0"), "x", "not finite"),
        ("FLASER", "num_readings", "without a beam count"),
        ("ODOM 1 2", "ODOM", "needs 9 fields"),
    ],
)
def test_malformed_lines_name_file_line_and_field(tmp_path, bad, field, words):
    path = tmp_path / "bad.log"
    path.write_text(flaser(stamp="1.0") + "\n" + bad + "\n" + flaser(stamp="3.0") + "\n")
    with pytest.raises(BadInput) as info:
        list(read_carmen(path))
    err = info.value
    assert err.line == 2 and err.field == field and words in err.message
    assert err.one_line().startswith(f"{path}:2: {field}: ")
    # with skip, the two good scans come through and the bad line is counted
    log = read_carmen(path, on_error="skip")
    assert [r.stamp for r in log] == [1.0, 3.0]
    assert log.skipped_count == 1 and log.skipped[0].line == 2


def test_inf_and_zero_ranges_are_kept_as_no_return_and_invalid(tmp_path):
    ranges = ["inf", "0", "2.0"] + ["1.0"] * 177
    path = tmp_path / "z.log"
    path.write_text(flaser(ranges=" ".join(ranges)) + "\n")
    (rec,) = list(read_carmen(path))
    assert rec.scan.ranges[0] == np.inf and rec.scan.ranges[1] == 0.0
    assert rec.scan.no_return_mask()[0] and not rec.scan.valid_mask()[:2].any()


def test_truncated_gzip_keeps_what_was_read(tmp_path):
    data = gzip.compress(("\n".join(flaser(stamp=f"{k}.0") for k in range(200)) + "\n").encode())
    path = tmp_path / "cut.log.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(BadInput, match="truncated"):
        list(read_laser_log(path))
    log = read_laser_log(path, on_error="skip")
    recs = list(log)
    assert 0 < len(recs) < 200 and log.skipped_count == 1 and "truncated" in log.skipped[0].message


def test_truncated_last_line_is_a_beam_count_error(tmp_path):
    full = flaser(stamp="1.0")
    path = tmp_path / "cut.log"
    path.write_text(full + "\n" + full[: len(full) // 2])
    with pytest.raises(BadInput) as info:
        list(read_carmen(path))
    assert info.value.line == 2 and info.value.field == "num_readings"


def test_format_flaser_rejects_a_non_sick_scan():
    with pytest.raises(ValueError):
        format_flaser(SICK_LMS200_1DEG.scan(np.ones(100)), Pose2(), Pose2())
