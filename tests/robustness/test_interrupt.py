"""Nothing lost (issue 11, item 3): Ctrl-C during a long ``slam``, ``demo`` or ``nav-trial``.

Each test starts the real command in its own process group, waits until its report says
``"status": "running"`` (and a little more, so the work is under way), sends SIGINT to the
whole group as a terminal's Ctrl-C does, and checks: exit code 130, a report that says
``interrupted`` with what was done, every file readable (TUM, map_server PGM + YAML, MCAP with
its footer, the ROS 2 bag, JSON, PNG), no temporary file left behind, and a second run into the
same ``--out`` that succeeds and replaces the files. The mechanism itself
(:class:`seeknav.cli.runs.InterruptibleRun`) is tested in-process first.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from seeknav.cli.runs import EXIT_INTERRUPTED, InterruptibleRun, exit_status, stop_requested
from seeknav.io.foxglove import foxglove_available, mcap_topics
from seeknav.io.map_server import read_map
from seeknav.io.outdir import LOCK_NAME, MANIFEST_NAME
from seeknav.io.ros2bag import read_ros2_bag
from seeknav.io.tum import read_tum


# ------------------------------------------------------------------------- the mechanism
def test_the_first_sigint_asks_to_stop_the_second_raises(tmp_path):
    before = signal.getsignal(signal.SIGINT)
    with InterruptibleRun(tmp_path / "report.json", command="test") as run:
        assert json.loads((tmp_path / "report.json").read_text())["status"] == "running"
        assert not run.stop_requested and not stop_requested()
        signal.raise_signal(signal.SIGINT)  # handled: no KeyboardInterrupt here
        assert run.stop_requested and stop_requested()
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        report = run.finish({"scans": 3}, done={"scans": 3})
    assert signal.getsignal(signal.SIGINT) is before and not stop_requested()
    assert report["status"] == "interrupted" and report["interrupted"]["done"] == {"scans": 3}
    assert report["interrupted"]["after_s"] >= 0
    assert exit_status(report, 0) == EXIT_INTERRUPTED == 130


def test_a_run_not_interrupted_is_completed_and_keeps_its_own_status():
    with InterruptibleRun(None) as run:
        assert run.finish({})["status"] == "completed"
    with InterruptibleRun(None) as run:
        report = run.finish({"status": "failed"})
    assert report["status"] == "failed" and "interrupted" not in report and exit_status(report, 1) == 1


def test_an_interrupted_run_overrides_the_commands_status():
    with InterruptibleRun(None) as run:
        run.request_stop()
        assert run.finish({"status": "failed"})["status"] == "interrupted"


def test_atomic_outputs_get_the_usual_file_mode(tmp_path):
    from seeknav.io.atomic import write_json_atomic

    mask = os.umask(0o022)
    os.umask(mask)
    path = write_json_atomic(tmp_path / "report.json", {"status": "completed"})
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's owner-only 0600


# ------------------------------------------------------------------------- the commands
def _start(args: list[str], out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "seeknav", *args, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)


def _status(path: Path) -> str | None:
    try:
        return json.loads(path.read_text()).get("status")
    except (OSError, ValueError):
        return None


def _interrupt_when(proc: subprocess.Popen, ready, *, then: float, timeout: float = 120.0) -> tuple[int, str]:
    """Wait until ``ready()``, ``then`` seconds more, Ctrl-C the process group; (exit code, stderr)."""
    deadline = time.monotonic() + timeout
    while not ready():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended (code {proc.returncode}) before it was interrupted:\n{err}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("the command never got to work")
        time.sleep(0.05)
    time.sleep(then)
    assert proc.poll() is None, "the command finished before the interrupt: use a longer input"
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("the command did not stop within 60 s of Ctrl-C")
    assert "Traceback" not in err, err
    return proc.returncode, err


def _no_temporaries(out: Path) -> None:
    left = [p.name for p in out.rglob(".*") if p.name not in (LOCK_NAME, MANIFEST_NAME)]  # the run's own bookkeeping
    assert not left, f"temporary files left in {out}: {left}"


@pytest.mark.slow
def test_slam_interrupted_keeps_the_trajectory_map_and_report(tmp_path, data_dir):
    log = data_dir / "laser" / "radish_corrected" / "intel-corrected.log.gz"
    out = tmp_path / "out"
    proc = _start(["slam", str(log)], out)
    code, err = _interrupt_when(proc, lambda: _status(out / "report.json") == "running", then=1.0)
    assert code == 130 and "interrupted" in err
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted"
    n = report["scans"]
    assert 0 < n < report["records_read"] == 910
    assert report["interrupted"]["done"]["scans"] == n and report["interrupted"]["after_s"] > 0
    # every output holds the n scans used
    stamps, poses = read_tum(out / "trajectory.tum")
    assert len(stamps) == len(poses) == n
    grid = read_map(out / "map.yaml")
    assert grid.occupied_mask().any() and grid.free_mask().any()
    assert cv2.imread(str(out / "map.png")) is not None
    if foxglove_available():
        topics = {t.name: t.count for t in mcap_topics(out / "run.mcap").values()}  # needs the footer
        assert topics["/scan"] == n and topics["/trajectory"] == 1
    bag = {type(v).__name__: v for v in read_ros2_bag(out / "map_bag", maps=True, paths=True)}
    assert len(bag["StampedPath"].poses) == n
    _no_temporaries(out)

    # a rerun into the same folder replaces everything
    done = subprocess.run([sys.executable, "-m", "seeknav", "slam", str(log), "--max-scans", "20", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    again = json.loads((out / "report.json").read_text())
    assert again["status"] == "completed" and again["scans"] == 20 and "interrupted" not in again
    assert len(read_tum(out / "trajectory.tum")[0]) == 20
    read_map(out / "map.yaml")
    _no_temporaries(out)


@pytest.mark.slow
def test_demo_interrupted_keeps_the_mission_state_trace_and_log(tmp_path):
    out = tmp_path / "out"
    proc = _start(["demo", "--quiet"], out)
    code, _ = _interrupt_when(proc, lambda: _status(out / "report.json") == "running", then=1.0)
    assert code == 130
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted" and report["success"] is False
    done = report["interrupted"]["done"]
    assert done["mission_state"] == report["mission_state"] and isinstance(report["mission_state"], str)
    assert 0 < report["simulated_s"] < 400 and done["simulated_s"] == report["simulated_s"]
    assert report["spoken"] and report["spoken"][0]["text"].startswith("Hello, I am NAO")
    trace = json.loads((out / "trace.json").read_text())
    assert len(trace) == done["trace_events"] and trace[-1]["event"] == "interrupted"
    for name in ("trajectory.png", "map.png", *report["outputs"]["recognitions"]):
        assert cv2.imread(str(out / name)) is not None, name
    if foxglove_available():
        topics = {t.name: t.count for t in mcap_topics(out / "run.mcap").values()}
        assert topics["/tf"] > 10 and topics["/speech"] == len(report["spoken"])
        assert topics["/trajectory/estimate"] == 1  # written at the end: the file was closed, not dropped
    _no_temporaries(out)

    done_run = subprocess.run([sys.executable, "-m", "seeknav", "demo", "--quiet", "--max-time", "3", "--out", str(out)],
                              capture_output=True, text=True, timeout=300)
    assert done_run.returncode == 1, done_run.stderr  # 3 s is too short for the mission: failed, not interrupted
    again = json.loads((out / "report.json").read_text())
    assert again["status"] == "failed" and "interrupted" not in again and again["simulated_s"] <= 3.1
    ending = [e for e in json.loads((out / "trace.json").read_text()) if e["event"] == "end"]
    assert len(ending) == 1 and ending[0]["detail"] == "time limit 3 s" == again["reason"]
    from seeknav.mission.landmark import LINES

    assert again["spoken"][-1]["text"] == LINES["timeout"]  # the time limit has its spoken line too
    _no_temporaries(out)


ROOM = """\
name: interrupt-room
seed: 5
world:
  walls:
    - {polyline: [[0, 0], [5, 0], [5, 3.5], [0, 3.5]], closed: true}
  boxes:
    - {center: [2.5, 1.8], size: [0.8, 0.5], height: 0.8}
goals: [[4.2, 0.8], [4.2, 2.8], [0.8, 2.8], [0.8, 0.8]]
robot:
  kind: differential
  start: {x: 0.8, y: 0.8, theta_deg: 0}
  radius: 0.22
  laser: {model: urg-04lx, height: 0.3, range_noise: 0.01}
  motion: {max_speed: 0.4, max_turn_rate: 1.2}
"""


@pytest.mark.slow
def test_nav_trial_interrupted_keeps_the_map_and_the_goals_done(tmp_path):
    out = tmp_path / "out"
    scenario = tmp_path / "room.yaml"
    scenario.write_text(ROOM)
    args = ["nav-trial", "--scenario", str(scenario), "--trials", "3", "--explore-time", "30", "--goal-timeout", "40"]
    proc = _start(args, out)
    # the map is written when the exploration ends; the trials run after it
    code, _ = _interrupt_when(proc, lambda: (out / "map.yaml").exists(), then=1.0)
    assert code == 130
    report = json.loads((out / "nav_trial.json").read_text())
    assert report["status"] == "interrupted"
    done = report["interrupted"]["done"]
    assert 1 <= done["trials"] < 3 and len(report["trials"]) == done["trials"]
    assert done["goals_done"] == sum(len(t["goals"]) for t in report["trials"]) == report["summary"]["goals_total"]
    for t in report["trials"]:
        assert len(t["goals"]) <= 4 and all("reached" in g and "time_s" in g for g in t["goals"])
    grid = read_map(out / "map.yaml")
    assert grid.free_mask().any()
    assert (out / "nav_trial.md").read_text().startswith("Navigation trial")
    assert cv2.imread(str(out / "nav_trial.png")) is not None
    if foxglove_available():
        assert "/map" in {t.name for t in mcap_topics(out / "run.mcap").values()}
    list(read_ros2_bag(out / "map_bag", maps=True, paths=True))
    _no_temporaries(out)

    rerun = subprocess.run([sys.executable, "-m", "seeknav", "nav-trial", "--scenario", str(scenario), "--map",
                            str(out / "map.yaml"), "--trials", "1", "--goal-timeout", "5", "--out", str(out)],
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    again = json.loads((out / "nav_trial.json").read_text())
    assert again["status"] == "completed" and len(again["trials"]) == 1 and "interrupted" not in again
    _no_temporaries(out)
