"""Tests of seeknav.io.replay: a log played through the Robot protocol."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.io.laserlog import read_laser_records
from seeknav.io.mines import format_mines_line
from seeknav.io.replay import LogReplayRobot, ReplayCommand
from seeknav.io.ros2bag import Ros2BagWriter
from seeknav.robot import CameraFrame, Odometry, Robot, TappedRobot
from seeknav.sensors.camera import PinholeCamera
from seeknav.sensors.laser import HOKUYO_URG04LX


def mines(data_dir: Path) -> Path:
    return data_dir / "laser" / "urg04lx_mines" / "exp2.dat"


def mission_loop(robot, dt: float, end: float) -> list:
    """The loop a mission runs: step, then read the newest scan."""
    seen = []
    scan = robot.latest_scan()  # the first scan is there at construction, as in the simulator
    if scan is not None:
        seen.append(scan)
    t = robot.now()
    while t < end:
        robot.step(dt)
        t = robot.now()
        scan = robot.latest_scan()
        if scan is not None:
            seen.append(scan)
    return seen


def test_a_mission_loop_sees_every_carmen_scan_once_in_order(data_dir):
    path = data_dir / "laser" / "radish_corrected" / "freiburg-101-corrected.log.gz"
    _, records = read_laser_records(path)
    robot = LogReplayRobot(path)
    assert isinstance(robot, Robot) and robot.format == "carmen"
    assert robot.start_time == records[0].stamp and robot.end_time == records[-1].stamp
    seen = mission_loop(robot, 0.1, robot.end_time)
    assert len(seen) == len(records) == robot.scan_count == 292
    assert [s.stamp for s in seen] == [r.stamp for r in records]
    assert all(np.array_equal(s.ranges, r.scan.ranges) for s, r in zip(seen, records))
    assert robot.stats["scans_dropped"] == 0 and robot.finished
    assert robot.latest_scan() is None  # nothing is returned twice


def test_mines_log_every_scan_once_with_a_step_below_its_shortest_gap(data_dir):
    _, records = read_laser_records(mines(data_dir))
    robot = LogReplayRobot(mines(data_dir))
    seen, odometry_ok, moving = [], [], []
    scan = robot.latest_scan()
    while True:
        if scan is not None:
            seen.append(scan)
            rec = records[len(seen) - 1]
            odometry_ok.append(robot.odometry().odom_T_base == rec.odometry.odom_T_base)
            moving.append(robot.is_moving() == (abs(rec.odometry.v) > 0.01 or abs(rec.odometry.w) > 0.01))
        if robot.finished and scan is None:
            break
        robot.step(0.01)  # the shortest gap between two scans of exp2.dat is 0.0102 s
        scan = robot.latest_scan()
    assert [s.stamp for s in seen] == [r.stamp for r in records] and len(seen) == 641
    assert all(odometry_ok) and all(moving)
    assert robot.base_T_laser == Pose2(0.145, 0.0, 0.0)
    assert len(robot.laser_spec.angles()) == 682 and robot.laser_spec.rate_hz == pytest.approx(10.2, abs=0.3)


def test_a_slow_loop_gets_the_newest_scan_and_the_older_ones_are_dropped(data_dir):
    _, records = read_laser_records(mines(data_dir))
    stamps = [r.stamp for r in records]
    robot = LogReplayRobot(mines(data_dir))
    seen = [s.stamp for s in mission_loop(robot, 0.1, robot.end_time)]
    stats = robot.stats
    assert stats["scans_dropped"] > 0 and stats["scans_returned"] + stats["scans_dropped"] == 641
    assert len(seen) == stats["scans_returned"] and seen == sorted(set(seen))
    assert seen[-1] == stamps[-1]
    # each scan left out was overtaken by a newer one within the same 0.1 s step
    for a, b in zip(seen, seen[1:]):
        skipped = [s for s in stamps if a < s < b]
        assert all(b - s < 0.1 + 1e-9 for s in skipped)


def test_an_unbounded_queue_keeps_every_scan_for_a_slow_loop(data_dir):
    robot = LogReplayRobot(mines(data_dir), queue_size=None)
    seen = []
    while True:
        scan = robot.latest_scan()
        if scan is None:
            if robot.finished:
                break
            robot.step(0.1)
            continue
        seen.append(scan.stamp)
    assert len(seen) == 641 and seen == sorted(seen) and robot.stats["scans_dropped"] == 0


def test_commands_are_recorded_and_change_nothing(tmp_path):
    path = tmp_path / "m.dat"
    path.write_text("\n".join(format_mines_line(1.0 + 0.1 * k, 10 * k, 12 * k, np.full(682, 1.0 + k))
                              for k in range(5)) + "\n")
    quiet, steered = LogReplayRobot(path), TappedRobot(LogReplayRobot(path))
    steered.command_velocity(0.5, -0.2)
    steered.step(0.15)
    steered.command_step(Pose2(0.1, 0.0, 0.0))
    steered.stop()
    quiet.step(0.15)
    assert quiet.latest_scan().stamp == steered.latest_scan().stamp == pytest.approx(1.1)
    assert quiet.odometry() == steered.odometry()
    assert steered._robot.commands == [
        ReplayCommand(1.0, "velocity", v=0.5, w=-0.2),
        ReplayCommand(pytest.approx(1.15), "step", step=Pose2(0.1, 0.0, 0.0)),
        ReplayCommand(pytest.approx(1.15), "stop"),
    ]
    assert steered.is_moving()  # the log moves on whatever it is told
    with pytest.raises(ValueError):
        quiet.command_velocity(math.nan, 0.0)
    with pytest.raises(ValueError):
        quiet.step(-0.1)


def test_bag_replay_with_odometry_images_and_the_laser_mounting(tmp_path):
    cam = PinholeCamera.from_fov(32, 24, hfov_deg=60)
    rng = np.random.default_rng(3)
    with Ros2BagWriter(tmp_path / "bag") as bag:
        bag.write_tf_static(0.0, "base_link", "laser", Pose2(0.2, 0.0, 0.1), z=0.3)
        for k in range(10):  # odometry at 20 Hz, scans at 10 Hz, images at 5 Hz
            t = 100.0 + 0.05 * k
            bag.write_odometry("/odom", Odometry(t, Pose2(0.01 * k, 0.0, 0.0), v=0.2))
            if k % 2 == 0:
                bag.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, 1.0 + k), stamp=t))
            if k % 4 == 0:
                frame = CameraFrame(t, rng.integers(0, 255, (24, 32), dtype=np.uint8), cam)
                bag.write_image("/camera/image_raw", frame)
                bag.write_camera_info("/camera/camera_info", frame)
    robot = LogReplayRobot(tmp_path / "bag")
    assert robot.format == "ros2" and robot.now() == 100.0
    assert robot.base_T_laser.is_close(Pose2(0.2, 0.0, 0.1))
    assert robot.camera is not None and robot.camera.K == pytest.approx(cam.K)
    scans, images, odom_x = [], [], []
    for _ in range(12):
        scan, image = robot.latest_scan(), robot.latest_image()
        scans += [scan.stamp] if scan else []
        images += [image.stamp] if image else []
        odom_x.append(robot.odometry().odom_T_base.x)
        robot.step(0.05)
    assert scans == pytest.approx([100.0, 100.1, 100.2, 100.3, 100.4])
    assert images == pytest.approx([100.0, 100.2, 100.4])
    assert odom_x[:10] == pytest.approx([0.01 * k for k in range(10)])
    assert robot.is_moving() and robot.finished
    with pytest.raises(BadInput, match="24"):
        LogReplayRobot(tmp_path / "bag", camera=PinholeCamera.from_fov(64, 48, hfov_deg=60))


def test_a_bag_with_two_laser_topics_must_name_one(tmp_path):
    with Ros2BagWriter(tmp_path / "bag") as bag:
        bag.write_scan("/front", HOKUYO_URG04LX.scan(np.full(682, 1.0), stamp=1.0))
        bag.write_scan("/rear", HOKUYO_URG04LX.scan(np.full(682, 2.0), stamp=1.0))
    with pytest.raises(BadInput, match="several"):
        LogReplayRobot(tmp_path / "bag")
    robot = LogReplayRobot(tmp_path / "bag", scan_topic="/rear")
    assert robot.latest_scan().ranges[0] == 2.0 and robot.latest_scan() is None


def test_a_malformed_line_is_reported_when_the_replay_reaches_it(tmp_path):
    good = [format_mines_line(1.0 + 0.1 * k, 0, 0, np.full(682, 1.0)) for k in range(4)]
    good[2] = good[2].rsplit(" ", 5)[0]  # line 3 is truncated
    path = tmp_path / "bad.dat"
    path.write_text("\n".join(good) + "\n")
    robot = LogReplayRobot(path)
    assert robot.latest_scan().stamp == 1.0
    with pytest.raises(BadInput) as err:
        robot.step(0.1)  # releases line 2, then reads line 3 to see whether it is due
    assert "bad.dat:3" in err.value.one_line()
    assert robot.latest_scan().stamp == pytest.approx(1.1)  # what was released stays available
    skipping = LogReplayRobot(path, on_error="skip", queue_size=None)
    skipping.step(1.0)
    assert skipping.stats["scans_released"] == 3 and len(skipping.skipped) == 1
    empty = tmp_path / "empty.dat"
    empty.write_text("")
    with pytest.raises(BadInput):
        LogReplayRobot(empty, format="mines")


def test_graph_slam_runs_on_the_replay_as_on_the_log(data_dir):
    from seeknav.slam.graph_slam import GraphSlam, GraphSlamOptions

    n = 40
    _, records = read_laser_records(mines(data_dir), max_scans=n)
    options = GraphSlamOptions(loop_closure=False)
    direct = GraphSlam(records[0].base_T_laser, options=options)
    for rec in records:
        direct.update(rec.scan, rec.odometry.odom_T_base)

    robot = LogReplayRobot(mines(data_dir))
    slam = GraphSlam(robot.base_T_laser, options=options)
    used = 0
    while used < n:
        scan = robot.latest_scan()
        if scan is not None:
            slam.update(scan, robot.odometry().odom_T_base)
            used += 1
        robot.step(0.01)
    est, ref = slam.trajectory(), direct.trajectory()
    assert len(est) == n and all(a.is_close(b, atol=1e-12) for a, b in zip(est, ref))
    assert slam.stats["odometry_fallbacks"] == 0 and slam.stats["matched"] > 0
    # the robot turned and the map has walls
    assert abs(est[-1].between(est[0]).theta) > 0.1 and slam.grid().occupied_mask().sum() > 50
