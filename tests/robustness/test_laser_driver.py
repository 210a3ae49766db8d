"""Class 6 of issue 20: the laser driver. Implausible sensor parameters are one line, not a
traceback; ``--duration`` is wall time whatever the sensor sends; a sensor that goes silent
mid-recording leaves a bag with every scan recorded before."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("serial")

from seeknav.drivers.emulator import URG_04LX, UrgEmulator, sequence_source  # noqa: E402
from seeknav.io.ros2bag import read_ros2_bag  # noqa: E402
from seeknav.sensors.laser import LaserScan  # noqa: E402

N = URG_04LX.n_steps



@pytest.mark.parametrize(("change", "words"), [
    ({"ares": 0}, "ARES 0"),
    ({"amin": 700, "amax": 100}, "AMIN 700, AFRT 384, AMAX 100"),
    ({"afrt": 5000}, "AFRT 5000"),
    ({"dmin": 30, "dmax": 10}, "DMIN 30 mm, DMAX 10 mm"),
    ({"scan_rpm": 0}, "SCAN 0 rpm"),
])
def test_implausible_sensor_parameters_are_one_line(tmp_path, cli, change, words):
    model = dataclasses.replace(URG_04LX, **change)
    with UrgEmulator(sequence_source([np.ones(N)]), speed=None, model=model) as emu:
        code, _, err = cli(["laser", "--port", emu.port, "--out", str(tmp_path / "bag"), "--scans", "2",
                            "--timeout", "0.5"])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert "implausible sensor parameters" in lines[0] and words in lines[0] and "--port" in lines[0], lines[0]
    assert not (tmp_path / "bag").exists()


def test_duration_is_wall_time_when_every_frame_is_bad(tmp_path, cli):
    with UrgEmulator(sequence_source([np.ones(N)]), speed=1.0) as emu:
        emu.corrupt_checksums()  # every scan the sensor sends has a wrong check character
        code, out, err = cli(["laser", "--port", emu.port, "--out", str(tmp_path / "bag"), "--duration", "1.5",
                              "--json"])
    assert code == 0, err
    import json

    report = json.loads(out)
    assert report["scans"] == 0 and report["driver"]["checksum_errors"] > 0  # it ended, on time, with none


def test_a_sensor_that_goes_silent_keeps_the_scans_recorded(tmp_path, cli):
    bag = tmp_path / "bag"
    sent = []
    holder = {}

    def on_scan(s):
        sent.append(s)
        if len(sent) == 13:
            holder["emu"].stop_responding()

    with UrgEmulator(sequence_source([np.full(N, 1.5)]), speed=4.0, on_scan=on_scan) as emu:
        holder["emu"] = emu
        code, _, err = cli(["laser", "--port", emu.port, "--out", str(bag), "--scans", "100", "--timeout", "0.3"])
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1, err
    scans = [m for m in read_ros2_bag(bag) if isinstance(m, LaserScan)]
    assert 1 <= len(scans) <= 13
    assert f"the {len(scans)} scans recorded before are in {bag}" in lines[0], lines[0]
