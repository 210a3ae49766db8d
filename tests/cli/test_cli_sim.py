import json
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from seeknav.cli.main import COMMANDS, main
from seeknav.io.ros2bag import Ros2BagReader
from seeknav.io.tum import read_tum
from seeknav.io.outdir import LOCK_NAME, MANIFEST_NAME


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "seeknav", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage: seeknav" in capsys.readouterr().out


def test_sim_records_a_bag_pictures_and_trajectories(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sim", "--scenario", "nao-three-landmarks", "--out", str(out), "--duration", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scenario"] == "nao-three-landmarks" and report["seed"] == 7
    assert report["scans"] == 30 and report["frames"] == 15
    for name in ("world.png", "camera.png", "truth.tum", "odometry.tum", "report.json"):
        assert (out / name).stat().st_size > 0, name
    topics = Ros2BagReader(out / "bag").topics()
    assert topics["/scan"].msgtype == "sensor_msgs/msg/LaserScan" and topics["/scan"].count == 30
    assert topics["/odom"].count == 30 and topics["/camera/image_raw"].count == 15
    assert "/tf_static" in topics and "/ground_truth/pose" in topics
    with AnyReader([out / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        statics, scans = set(), []
        for conn, _, raw in reader.messages():
            if conn.topic == "/tf_static":
                msg = reader.deserialize(raw, conn.msgtype)
                statics |= {(t.header.frame_id, t.child_frame_id) for t in msg.transforms}
            elif conn.topic == "/scan":
                scans.append(reader.deserialize(raw, conn.msgtype))
    # the images' frame (camera_optical) hangs off the camera frame; the URG-04LX turns once in 0.1 s
    assert statics == {("base_link", "laser"), ("base_link", "camera"), ("camera", "camera_optical")}
    assert all(s.scan_time == pytest.approx(0.1) and s.time_increment == pytest.approx(0.1 / 1024) for s in scans)
    stamps, poses = read_tum(out / "truth.tum")
    assert len(poses) == 31 and np.all(np.diff(stamps) > 0)
    # a rerun into the same folder is safe and, with the same seed, gives the same run
    first = (out / "truth.tum").read_text()
    assert main(["sim", "--scenario", "nao-three-landmarks", "--out", str(out), "--duration", "3"]) == 0
    assert (out / "truth.tum").read_text() == first
    assert not [p for p in out.iterdir() if p.name.startswith(".") and p.name not in (LOCK_NAME, MANIFEST_NAME)]


def test_bad_scenario_is_one_line_and_exit_code_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nworld:\n  walls:\n    - {start: [0, 0], end: [1, oops]}\nrobot: {kind: differential}\n")
    out = tmp_path / "out"
    result = run_cli("sim", "--scenario", str(bad), "--out", str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert f"{bad}:4: world.walls[0].end: expected a list of 2 numbers" in lines[0]
    assert not out.exists()


def test_unknown_scenario_and_bad_duration_exit_2(tmp_path):
    r = run_cli("sim", "--scenario", "nowhere", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "unknown scenario" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run_cli("sim", "--duration", "-1", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "--duration" in r.stderr


def test_out_that_is_a_file_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("keep me")
    r = run_cli("sim", "--out", str(f), "--duration", "1")
    assert r.returncode == 2 and "not a folder" in r.stderr
    assert f.read_text() == "keep me"


def test_scenarios_lists_the_shipped_ones(capsys):
    assert main(["scenarios", "--json"]) == 0
    names = {row["name"] for row in json.loads(capsys.readouterr().out)}
    assert {"nao-three-landmarks", "lab-five-goals"} <= names


def test_demo_runs_the_landmark_mission(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["success"] and report["visited"] == ["F1", "F2", "B"]
    assert {lm["name"] for lm in report["landmarks"]} == {"F1", "F2", "B"}
    assert report["spoken"][0]["text"].startswith("Hello, I am NAO")
    assert report["spoken"][-1]["text"] == "Experiment ends, thanks."
    for name in ("report.json", "trajectory.png", "map.png", "trace.json", "recognitions/F1.png"):
        assert (out / name).stat().st_size > 0, name
