"""``seeknav laser``: recording from a (emulated) URG-04LX into a ROS 2 bag, and ``--emulate``."""

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from seeknav.cli.main import main
from seeknav.io.ros2bag import Ros2BagReader, read_ros2_bag
from seeknav.sensors.laser import HOKUYO_URG04LX, LaserScan

pytest.importorskip("serial")

from seeknav.drivers.emulator import UrgEmulator, sequence_source  # noqa: E402


def test_laser_records_scans_into_a_bag(tmp_path, capsys):
    rng = np.random.default_rng(1)
    scans = [np.round(rng.uniform(0.1, 3.9, 682), 3) for _ in range(5)]
    bag = tmp_path / "scans"
    with UrgEmulator(sequence_source(scans), speed=None) as emu:
        assert main(["laser", "--port", emu.port, "--out", str(bag), "--scans", "12", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scans"] == 12 and report["driver"]["checksum_errors"] == 0
    assert report["sensor"]["parameters"]["AMAX"] == "725"
    topics = Ros2BagReader(bag).topics()
    assert topics["/scan"].msgtype == "sensor_msgs/msg/LaserScan" and topics["/scan"].count == 12
    got = [m for m in read_ros2_bag(bag) if isinstance(m, LaserScan)]
    for k, scan in enumerate(got):
        np.testing.assert_allclose(scan.ranges, scans[k % 5], atol=1e-6)  # float32 in the bag
        assert len(scan) == HOKUYO_URG04LX.n_beams
    assert all(b.stamp >= a.stamp for a, b in zip(got, got[1:]))


def test_laser_needs_out_and_a_reachable_port(tmp_path, capsys):
    assert main(["laser", "--port", str(tmp_path / "none")]) == 2
    assert "--out" in capsys.readouterr().err
    # a port with no sensor is bad input (exit 2), one line naming the port
    assert main(["laser", "--port", str(tmp_path / "none"), "--out", str(tmp_path / "b"), "--scans", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot open" in err and f"{tmp_path / 'none'}: --port:" in err
    assert not (tmp_path / "b").exists()


def test_emulate_prints_the_port_and_serves_a_recorder(tmp_path):
    link = tmp_path / "ttyURG"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "seeknav", "laser", "--emulate", "--scenario", "nao-three-landmarks",
         "--link", str(link), "--speed", "4", "--duration", "120"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        port = proc.stdout.readline().strip()
        assert port == str(link)
        bag = tmp_path / "bag"
        assert main(["laser", "--port", port, "--out", str(bag), "--scans", "5"]) == 0
        scans = [m for m in read_ros2_bag(bag) if isinstance(m, LaserScan)]
        assert len(scans) == 5 and scans[0].valid_mask().sum() > 300  # the simulated room
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=240)  # generous: a loaded 2-core CI machine
    assert proc.returncode == 0, err
    assert not link.exists()
