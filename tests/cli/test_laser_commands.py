"""``seeknav odom`` and ``seeknav lines`` end to end on a short real log, and their bad-input exits."""

from __future__ import annotations

import gzip
import json

import pytest

from seeknav.cli.main import main
from seeknav.io.tum import read_tum


@pytest.fixture(scope="module")
def short_intel(data_dir, tmp_path_factory):
    """The first 40 scans of the Intel log (and their ODOM lines) as a plain CARMEN log."""
    out = tmp_path_factory.mktemp("logs") / "intel40.log"
    lines, scans = [], 0
    with gzip.open(data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz", "rt") as fh:
        for line in fh:
            lines.append(line)
            scans += line.startswith("FLASER")
            if scans == 40:
                break
    out.write_text("".join(lines))
    return out


def test_odom_writes_one_pose_per_scan_and_beats_wheel(short_intel, tmp_path, capsys):
    assert main(["odom", str(short_intel), "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    stamps, poses = read_tum(tmp_path / "trajectory.tum")
    assert len(poses) == report["scans"] == 40
    assert (tmp_path / "trajectory.png").stat().st_size > 1000
    assert report["relative_error_laser"]["rotation_mean_deg"] < report["relative_error_wheel"]["rotation_mean_deg"]
    assert report["used"]["laser"] >= 37


def test_lines_writes_png_and_geojson(short_intel, tmp_path):
    assert main(["lines", str(short_intel), "--out", str(tmp_path)]) == 0
    gj = json.loads((tmp_path / "lines.geojson").read_text())
    assert gj["type"] == "FeatureCollection" and len(gj["features"]) > 10
    assert all(f["geometry"]["type"] == "LineString" for f in gj["features"])
    assert main(["lines", str(short_intel), "--out", str(tmp_path / "svg"), "--format", "svg", "--every", "5"]) == 0
    assert (tmp_path / "svg" / "lines.svg").read_text().startswith("<svg")


def test_bad_log_is_a_one_line_error_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.log"
    bad.write_text("FLASER 180 1 2 3\n")
    assert main(["odom", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}:1: num_readings:" in err
    assert not (tmp_path / "o" / "trajectory.tum").exists()
    assert main(["lines", str(tmp_path / "missing.log"), "--out", str(tmp_path / "l")]) == 2
