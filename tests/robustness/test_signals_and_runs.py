"""Class 5 of issue 20: SIGTERM is handled as Ctrl-C is, temporaries of killed runs are
cleaned, a run owns its --out (a lock; files an earlier run left are moved aside), a closed
pipe and a full disk are one line, and launched nodes end with their launch."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from seeknav.cli.main import main
from seeknav.cli.runs import InterruptibleRun, exit_status
from seeknav.io.outdir import MANIFEST_NAME, PREVIOUS_NAME, clean_stale_temps, release_all

SRC = str(Path(__file__).resolve().parents[2] / "src")



def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid  # exited and reaped: no process has it (pids are not reused this fast)


def test_sigterm_stops_a_run_as_sigint_does(tmp_path):
    with InterruptibleRun(tmp_path / "report.json", command="test") as run_:
        signal.raise_signal(signal.SIGTERM)  # handled: a request to stop
        assert run_.stop_requested
        report = run_.finish({}, done={"ticks": 1})
    assert report["interrupted"]["signal"] == "SIGTERM" and exit_status(report, 0) == 143


def test_sigterm_to_a_real_demo_writes_an_interrupted_report(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "seeknav", "demo", "--out", str(out)],
                            env=dict(os.environ, PYTHONPATH=SRC), stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if json.loads((out / "report.json").read_text()).get("status") == "running":
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "interrupted" and report["interrupted"]["signal"] == "SIGTERM"
    assert "Traceback" not in err
    assert not [p.name for p in out.iterdir() if ".seeknav-tmp." in p.name]


def test_temporaries_of_dead_processes_are_removed_and_live_ones_kept(tmp_path):
    dead = _dead_pid()
    (tmp_path / f".run.mcap.{dead}.seeknav-tmp.abc.mcap.tmp").write_bytes(b"x" * 1000)
    bag = tmp_path / f".map_bag.{dead}.seeknav-tmp.q1.tmp"
    bag.mkdir()
    (bag / "map_bag.db3").write_bytes(b"y")
    live = tmp_path / f".report.json.{os.getppid()}.seeknav-tmp.zz.json"
    live.write_text("{}")
    removed = clean_stale_temps(tmp_path)
    assert len(removed) == 2 and not bag.exists() and live.exists()


def test_a_rerun_cleans_what_a_killed_run_left(tmp_path, cli):
    out = tmp_path / "out"
    out.mkdir()
    dead = _dead_pid()
    stale = out / f".run.mcap.{dead}.seeknav-tmp.k9.mcap.tmp"
    stale.write_bytes(b"\0" * 4096)
    code, _, err = cli(["sim", "--scenario", "lab-five-goals", "--duration", "1", "--out", str(out)])
    assert code == 0, err
    assert not stale.exists()


def test_two_runs_into_one_folder_the_second_is_refused(tmp_path, cli):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from seeknav.io.outdir import claim
        claim({str(out)!r})
        print("held", flush=True)
        time.sleep(60)
        """)], env=dict(os.environ, PYTHONPATH=SRC), stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        code, _, err = cli(["sim", "--scenario", "lab-five-goals", "--duration", "1", "--out", str(out)])
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, err
        assert f"another seeknav run (process {holder.pid})" in lines[0] and "--out" in lines[0]
    finally:
        holder.kill()
        holder.wait()
    # the holder was killed outright: the kernel dropped its lock, the next run goes ahead
    code, _, err = cli(["sim", "--scenario", "lab-five-goals", "--duration", "1", "--out", str(out)])
    assert code == 0, err


def test_files_an_earlier_run_wrote_and_this_one_did_not_are_moved_aside(tmp_path, cli):
    out = tmp_path / "out"
    out.mkdir()
    (out / "speech_07.wav").write_bytes(b"RIFF")  # an earlier, longer run's output
    (out / "notes.txt").write_text("the user's own file")  # never seeknav's: stays
    (out / MANIFEST_NAME).write_text(json.dumps({"files": ["speech_07.wav"]}))
    code, _, err = cli(["sim", "--scenario", "lab-five-goals", "--duration", "1", "--out", str(out)])
    assert code == 0, err
    assert not (out / "speech_07.wav").exists() and (out / PREVIOUS_NAME / "speech_07.wav").read_bytes() == b"RIFF"
    assert (out / "notes.txt").exists()
    listed = set(json.loads((out / MANIFEST_NAME).read_text())["files"])
    assert "speech_07.wav" not in listed and listed <= {p.name for p in out.iterdir()}


def test_a_closed_pipe_ends_quietly(capsys, monkeypatch):
    class Closed:
        def write(self, text):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        def fileno(self):
            return os.open(os.devnull, os.O_WRONLY)

    monkeypatch.setattr(sys, "stdout", Closed())
    code = main(["scenarios"])
    assert code == 128 + signal.SIGPIPE
    assert "Traceback" not in capsys.readouterr().err


def test_a_full_disk_is_one_line_and_leaves_no_temporaries(tmp_path, cli, monkeypatch):
    import seeknav.io.atomic as atomic

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", str(dst))

    monkeypatch.setattr(atomic.os, "replace", full)
    out = tmp_path / "out"
    code, _, err = cli(["sim", "--scenario", "lab-five-goals", "--duration", "1", "--out", str(out)])
    lines = err.strip().splitlines()
    monkeypatch.undo()
    assert code == 1 and len(lines) == 1 and "No space left on device" in lines[0], err
    assert not [p.name for p in out.iterdir() if ".seeknav-tmp." in p.name]


def test_a_launched_node_ends_with_its_launch_even_on_sigkill(tmp_path):
    """The node side of launch's lifetime tie: a node started with the launch's pid in its
    environment gets SIGTERM from the kernel when that process is SIGKILLed."""
    launcher = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import os, subprocess, sys, time
        from seeknav.nodes.launch import PARENT_ENV
        child = subprocess.Popen([sys.executable, "-c",
            "import time; from seeknav.nodes.launch import follow_parent; follow_parent(); print('up', flush=True);"
            " time.sleep(60)"], env=dict(os.environ, **{PARENT_ENV: str(os.getpid())}), stdout=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "up"
        print(child.pid, flush=True)
        time.sleep(60)
        """)], env=dict(os.environ, PYTHONPATH=SRC), stdout=subprocess.PIPE, text=True)
    node_pid = int(launcher.stdout.readline())
    launcher.kill()
    launcher.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            os.kill(node_pid, 0)
        except ProcessLookupError:
            break
        try:  # reaped by init; a zombie still answers kill 0, so look at its state too
            if Path(f"/proc/{node_pid}/stat").read_text().split()[2] == "Z":
                break
        except OSError:
            break
        time.sleep(0.1)
    else:
        os.kill(node_pid, signal.SIGKILL)
        pytest.fail("the node outlived its launch")


@pytest.fixture(autouse=True)
def _release():
    yield
    release_all()  # main releases its claims itself; this is for a test that failed half-way


@pytest.mark.parametrize(("raised", "status"), [(OSError(errno.ENOSPC, "No space left on device"), "failed"),
                                                (KeyboardInterrupt(), "interrupted")])
def test_a_run_that_dies_does_not_say_running_forever(tmp_path, raised, status):
    report = tmp_path / "report.json"
    with pytest.raises(type(raised)), InterruptibleRun(report, command="slam"):
        assert json.loads(report.read_text())["status"] == "running"
        raise raised
    written = json.loads(report.read_text())
    assert written["status"] == status
    if status == "failed":
        assert "No space left on device" in written["error"]
