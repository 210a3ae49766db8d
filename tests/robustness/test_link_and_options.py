"""Class 4 (an emulator's ``--link`` never replaces a user's file) and class 3 (every numeric
option of the CLI has a sane range, named in the one-line error) of issue 20."""

from __future__ import annotations

import pytest

pytest.importorskip("serial")

from seeknav.drivers.emulator import UrgEmulator, sequence_source  # noqa: E402
from seeknav.errors import BadInput  # noqa: E402
from seeknav.sensors.laser import HOKUYO_URG04LX  # noqa: E402

SOURCE = sequence_source([HOKUYO_URG04LX.scan([1.0] * HOKUYO_URG04LX.n_beams)])



@pytest.mark.parametrize("kind", ["file", "folder"])
def test_the_emulator_link_never_replaces_a_file(tmp_path, kind):
    target = tmp_path / "precious"
    if kind == "file":
        target.write_text("keep me")
    else:
        target.mkdir()
    with pytest.raises(BadInput, match="exists and is not a symbolic link"):
        UrgEmulator(SOURCE, link=target)
    assert (target.read_text() == "keep me") if kind == "file" else target.is_dir()


def test_the_laser_command_says_so_in_one_line(tmp_path, cli):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    code, _, err = cli(["laser", "--emulate", "--link", str(target), "--duration", "0.1"])
    assert code == 2 and len(err.strip().splitlines()) == 1 and str(target) in err, err
    assert target.read_text() == "keep me"


def test_a_stale_link_is_replaced(tmp_path):
    link = tmp_path / "ttyACM0"
    link.symlink_to(tmp_path / "gone")
    with UrgEmulator(SOURCE, link=link) as emu:
        assert link.resolve() == __import__("pathlib").Path(emu._pty_path).resolve()
    assert not link.exists()


@pytest.mark.parametrize("argv", [
    "sim --duration 1e12",
    "sim --duration -1",
    "demo --max-time 1e300",
    "demo --turn-deg 0",
    "demo --min-score 0",
    "lines LOG --every 0",
    "lines LOG --delta 1e9",
    "lines LOG --min-points 1000000000",
    "slam LOG --max-scans 0",
    "odom LOG --max-scans -5",
    "nav-trial --trials 1000000000",
    "nav-trial --goal-timeout nan",
    "match A B --ratio 5",
    "recognize --ratio 0 --train A -- B",
    "laser --emulate --timeout 1e9",
    "laser --emulate --speed 0",
    "node robot --domain-id 1000",
    "launch --max-time inf",
    "find-object --standoff 1e6",
])
def test_numeric_options_have_a_range_named_in_one_line(argv, cli, tmp_path):
    args = argv.split() + (["--out", str(tmp_path / "o")] if argv.split()[0] in ("sim", "demo", "nav-trial") else [])
    code, _, err = cli(args)
    lines = err.strip().splitlines()
    option = [a for a in argv.split() if a.startswith("--")][-1]
    assert code == 2 and len(lines) == 1, err
    assert f"argument {option}" in lines[0] and ("out of range" in lines[0] or "finite" in lines[0]), lines[0]
