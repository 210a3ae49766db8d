"""Class 5 of issue 20: a command without a running report of its own (find-object), stopped by
SIGTERM after it wrote into its --out, leaves a report.json that says so, never an earlier
run's report beside this run's files."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from seeknav.io.outdir import MANIFEST_NAME, PREVIOUS_NAME

SRC = str(Path(__file__).resolve().parents[2] / "src")


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="find-object writes its first file (a WAV) with espeak-ng")
def test_sigterm_after_the_first_output_replaces_the_earlier_report(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text(json.dumps({"status": "completed", "success": True}))  # an earlier run's
    (out / "trajectory.png").write_bytes(b"an earlier run's picture")
    (out / MANIFEST_NAME).write_text(json.dumps({"files": ["report.json", "trajectory.png"]}))
    proc = subprocess.Popen([sys.executable, "-m", "seeknav", "find-object", "--scenario", "lab-five-goals",
                             "--out", str(out)], env=dict(os.environ, PYTHONPATH=SRC),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if any((out / "speech").glob("*.wav")):
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and err.strip().splitlines() == ["seeknav find-object: terminated"], err
    report = json.loads((out / "report.json").read_text())
    assert report == {"command": "find-object", "status": "interrupted", "interrupted": {"signal": "SIGTERM"}}
    assert (out / PREVIOUS_NAME / "trajectory.png").read_bytes() == b"an earlier run's picture"
    listed = set(json.loads((out / MANIFEST_NAME).read_text())["files"])
    assert "report.json" in listed and any(name.startswith("speech/") for name in listed)
    assert not [p for p in out.rglob("*") if ".seeknav-tmp." in p.name]


@pytest.mark.parametrize("target", ["copy.log", "copy.bag"])
def test_sigterm_during_convert_leaves_no_output_and_no_temporary(tmp_path, target):
    import numpy as np

    from seeknav.geometry import Pose2
    from seeknav.io.carmen import format_flaser
    from seeknav.sensors.laser import SICK_LMS200_1DEG

    spec = SICK_LMS200_1DEG
    line = format_flaser(spec.scan(np.full(spec.n_beams, 2.5), stamp=0.0), Pose2(0, 0, 0), Pose2(0, 0, 0))
    log = tmp_path / "long.log"
    with open(log, "w") as fh:
        for k in range(40000):
            fh.write(_restamp(line, k * 0.1) + "\n")
    out = tmp_path / target
    proc = subprocess.Popen([sys.executable, "-m", "seeknav", "convert", str(log), str(out)],
                            env=dict(os.environ, PYTHONPATH=SRC), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if [p for p in tmp_path.iterdir() if ".seeknav-tmp." in p.name]:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "convert ended before it could be stopped"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and err.strip().splitlines() == ["seeknav convert: terminated"], err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.log"]


def _restamp(line: str, stamp: float) -> str:
    """A CARMEN laser line with its timestamps (the last and third-last fields) set to ``stamp``."""
    parts = line.split()
    parts[-1] = parts[-3] = f"{stamp:.3f}"
    return " ".join(parts)


def test_a_signal_inside_compiled_code_is_still_the_signal():
    from seeknav.cli.runs import Terminated, signal_cause

    try:
        try:
            raise Terminated
        except Terminated as inner:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from inner
    except SystemError as wrapped:
        assert isinstance(signal_cause(wrapped), Terminated)
    assert signal_cause(SystemError("a real error")) is None
    assert isinstance(signal_cause(KeyboardInterrupt()), KeyboardInterrupt)
