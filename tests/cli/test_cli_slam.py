"""``seeknav slam``: outputs, bad input, duplicated and out-of-order stamps."""

import json
import math
import sys

import numpy as np
import pytest

pytest.importorskip("gtsam")

from seeknav.cli.main import main  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.carmen import format_flaser  # noqa: E402
from seeknav.io.foxglove import foxglove_available, mcap_topics  # noqa: E402
from seeknav.io.map_server import read_map  # noqa: E402
from seeknav.io.ros2bag import read_ros2_bag  # noqa: E402
from seeknav.io.tum import read_tum  # noqa: E402
from seeknav.sensors.laser import SICK_LMS200_1DEG  # noqa: E402
from seeknav.sim.raycast import cast_rays  # noqa: E402

SEGS = np.array([(0, 0, 8, 0), (8, 0, 8, 6), (8, 6, 0, 6), (0, 6, 0, 0), (3, 2, 4, 2), (4, 2, 4, 3.5),
                 (6, 4.5, 7, 5.2)], dtype=float)


def write_log(path, stamps, *, extra=""):
    """A CARMEN log of a robot driving along x in a small room (one FLASER line per stamp)."""
    spec = SICK_LMS200_1DEG
    lines = []
    for k, t in enumerate(stamps):
        pose = Pose2(1.0 + 0.1 * k, 1.0, 0.02 * k)
        r, _ = cast_rays((pose.x, pose.y), pose.theta, angle_min=spec.angle_min, angle_increment=spec.angle_increment,
                         n_rays=spec.n_beams, segments=SEGS)
        scan = spec.scan(np.where(np.isfinite(r), r, 0.0), stamp=t)
        lines.append(format_flaser(scan, pose, pose))
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def test_slam_writes_its_files(tmp_path, capsys):
    log = write_log(tmp_path / "room.log", [float(k) for k in range(12)])
    out = tmp_path / "out"
    assert main(["slam", str(log), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for name in ("trajectory.tum", "map.pgm", "map.yaml", "map.png", "report.json"):
        assert (out / name).is_file(), name
    stamps, poses = read_tum(out / "trajectory.tum")
    assert list(stamps) == [float(k) for k in range(12)]  # one pose per scan, log order
    # the logged odometry is exact here: SLAM keeps to it
    assert poses[-1].is_close(Pose2(2.1, 1.0, 0.22), atol=0.03)
    grid = read_map(out / "map.yaml")
    assert grid.occupied_mask().any() and grid.free_mask().any()
    assert report["scans"] == 12 and report["wall_time_s"] > 0 and report["peak_memory_mb"] > 0
    # both are rounded in the report (wall time to the millisecond)
    assert report["mean_s_per_scan"] == pytest.approx(report["wall_time_s"] / 12, rel=1e-3, abs=1e-4)
    assert report["real_time_factor"] > 0
    assert report["stamps_increasing"] is True
    assert json.loads((out / "report.json").read_text())["scans"] == 12
    # the run for Foxglove: every scan, map -> base_link at every scan (+ base_link -> laser), the result
    if foxglove_available():
        assert report["outputs"]["mcap"] == "run.mcap"
        topics = {t.name: (t.schema, t.count) for t in mcap_topics(out / "run.mcap").values()}
        assert topics == {"/scan": ("foxglove.LaserScan", 12), "/tf": ("foxglove.FrameTransform", 13),
                          "/trajectory": ("foxglove.PosesInFrame", 1), "/map": ("foxglove.Grid", 1)}
    else:
        assert "mcap" not in report["outputs"] and not (out / "run.mcap").exists()
    assert report["outputs"]["map_bag"] == "map_bag"
    # the result as ROS 2 messages: the map of map.yaml (there thresholded; here its percentages),
    # the trajectory of trajectory.tum
    bag = {type(v).__name__: v for v in read_ros2_bag(out / "map_bag", maps=True, paths=True)}
    in_bag = bag["StampedGrid"]
    assert in_bag.values.shape == grid.shape and in_bag.grid.origin == pytest.approx(grid.origin)
    assert np.array_equal(in_bag.grid.occupied_mask(), grid.occupied_mask())
    assert np.array_equal(in_bag.grid.free_mask(), grid.free_mask())
    assert len(np.unique(in_bag.values)) > 3  # occupancy percentages, not just -1 / 0 / 100
    assert bag["StampedPath"].stamps == pytest.approx(list(stamps))
    assert all(a.is_close(b, atol=1e-6) for a, b in zip(bag["StampedPath"].poses, poses))


def test_a_malformed_log_exits_2_with_one_line(tmp_path, capsys):
    log = write_log(tmp_path / "bad.log", [0.0, 1.0], extra="FLASER 180 1.0 2.0 oops\n")
    assert main(["slam", str(log), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.log:3" in err


def test_skip_reports_the_malformed_lines(tmp_path, capsys):
    log = write_log(tmp_path / "bad.log", [0.0, 1.0, 2.0], extra="FLASER 180 1.0 2.0 oops\n")
    assert main(["slam", str(log), "--out", str(tmp_path / "out"), "--on-error", "skip", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["skipped_lines"] == 1 and report["scans"] == 3


def test_duplicated_and_out_of_order_stamps_are_reported(tmp_path, capsys):
    stamps = [0.0, 1.0, 1.0, 3.0, 2.5, 4.0, 5.0, 60.0]
    log = write_log(tmp_path / "stamps.log", stamps)
    out = tmp_path / "out"
    assert main(["slam", str(log), "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    issues = report["input_issues"]
    assert issues["duplicated_stamps"] == 1
    assert issues["out_of_order_stamps"] == 1
    assert issues["time_gaps"] == 1 and issues["largest_time_gap_s"] == pytest.approx(55.0)
    assert report["stamps_increasing"] is False and report["real_time_factor"] is None
    # every scan is still used, in log order
    got, _ = read_tum(out / "trajectory.tum")
    assert list(got) == stamps


def test_scans_without_valid_beams_are_counted(tmp_path, capsys):
    log = write_log(tmp_path / "room.log", [float(k) for k in range(6)])
    text = log.read_text().splitlines()
    toks = text[3].split()
    toks[2:182] = ["0.000"] * 180  # every reading of the 4th scan is 0 (invalid)
    text[3] = " ".join(toks)
    log.write_text("\n".join(text) + "\n")
    assert main(["slam", str(log), "--out", str(tmp_path / "out"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["input_issues"]["scans_without_valid_beam"] == 1
    assert report["input_issues"]["zero_readings"] >= 180
    assert report["slam"]["scans_without_points"] == 1 and report["scans"] == 6


def test_gmapping_missing_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "seeknav.slam.rbpf", None)  # import fails
    log = write_log(tmp_path / "room.log", [0.0, 1.0])
    assert main(["slam", str(log), "--method", "gmapping", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gmapping" in err


def test_slam_on_a_real_log(tmp_path, capsys, data_dir):
    log = data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz"
    out = tmp_path / "out"
    assert main(["slam", str(log), "--out", str(out), "--max-scans", "40", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scans"] == 40 and report["slam"]["odometry_fallbacks"] <= 4
    _, poses = read_tum(out / "trajectory.tum")
    assert len(poses) == 40 and all(math.isfinite(p.x) for p in poses)
    from seeknav.io.laserlog import read_laser_log

    recs = [r for _, r in zip(range(40), read_laser_log(log))]
    ref = [r.logged_pose for r in recs]
    odo = [r.odometry.odom_T_base for r in recs]

    def drift(est):  # error of the motion from the first to the last scan against the corrected poses
        e = ref[0].between(ref[-1]).between(est[0].between(est[-1]))
        return math.hypot(e.x, e.y)

    # the reader's integrated ODOM stream of this log drifts by metres; SLAM far less
    assert drift(poses) < 0.5 * drift(odo)
