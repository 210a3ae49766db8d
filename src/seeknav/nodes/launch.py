"""Launch the landmark mission as separate node processes on this machine (``seeknav launch demo``).

Four processes, ``seeknav node robot|slam|recognizer|mission --peer``, on loopback: the robot node
listens on a free port and the others connect to it (gossip scouting joins them to each
other). The launcher watches ``/clock`` and can crash the SLAM node (SIGKILL) at a simulated
time and start a new one after a pause, to show that the mission waits and goes on. When the
mission ends it gathers the mission's report and the robot's ground truth into
``report.json``, with each node's log under ``logs/``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from seeknav.errors import SeeknavError

__all__ = ["launch_demo", "free_port", "follow_parent", "PARENT_ENV"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _node_command(component: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "seeknav", "node", component, *extra]


def launch_demo(out: Path, *, scenario: str = "nao-three-landmarks", seed: int | None = None,
                max_time: float = 400.0, domain_id: int = 0, kill_slam_at: float | None = None,
                slam_down_s: float = 3.0, timeout: float = 900.0, log=print,
                on_clock=lambda sim_s: None) -> dict[str, Any]:
    """Run the landmark mission as four node processes and return the evaluated report.

    Parameters
    ----------
    out
        Output folder: report.json, mission.json, truth.json, trace.json, speech/, logs/.
    kill_slam_at
        Simulated second at which the SLAM node is killed (SIGKILL); a new one starts
        ``slam_down_s`` wall seconds later.
    timeout
        Wall seconds the whole run may take before every node is stopped.
    on_clock
        Called with the robot's simulated time as it goes (a progress bar).
    """
    from seeknav.io.atomic import write_json_atomic
    from seeknav.nodes import protocol as P
    from seeknav.nodes.transport import Context, ZenohSettings
    from seeknav.sim.scenario import load_scenario

    out = Path(out)
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    scen = load_scenario(scenario)
    run_seed = scen.seed if seed is None else int(seed)
    hub = f"tcp/127.0.0.1:{free_port()}"
    # peer mode: the nodes of one run find each other through the hub, not a router
    common = ["--peer", "--domain-id", str(domain_id), "--scenario", str(scenario), "--seed", str(run_seed)]
    env = dict(os.environ, PYTHONUNBUFFERED="1", **{PARENT_ENV: str(os.getpid())})
    procs: dict[str, subprocess.Popen] = {}
    files: list[Any] = []
    events: list[dict[str, Any]] = []

    for stale in ("mission.json", "truth.json"):  # a rerun into the same folder never reads the last run's
        (out / stale).unlink(missing_ok=True)

    def start(component: str, *extra: str) -> subprocess.Popen:
        f = open(logs / f"{component}.log", "a" if component in procs else "w")  # a restart appends
        files.append(f)
        proc = subprocess.Popen(_node_command(component, *common, *extra), stdout=f, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
        procs[component] = proc
        return proc

    started = time.perf_counter()
    clock_ctx = None
    try:
        start("robot", "--listen", hub, "--out", str(out))
        start("slam", "--connect", hub)
        start("recognizer", "--connect", hub)
        mission = start("mission", "--connect", hub, "--out", str(out), "--max-time", str(max_time), "--quiet")
        clock_ctx = Context(ZenohSettings(connect=(hub,), router=None, domain_id=domain_id))
        clock = clock_ctx.node("launcher").subscription(P.CLOCK, "rosgraph_msgs/msg/Clock")
        killed = False
        sim_now = 0.0
        while mission.poll() is None:
            if time.perf_counter() - started > timeout:
                raise TimeoutError(f"the launched demo took more than {timeout:g} s")
            for item in clock.take_all():
                c = item.msg.clock
                sim_now = max(sim_now, c.sec + c.nanosec * 1e-9)
            on_clock(sim_now)
            for name, proc in procs.items():  # a node that died while the mission runs ends the launch
                if name != "mission" and proc.returncode is None and proc.poll() not in (None, 0):
                    if not (name == "slam" and kill_slam_at is not None and not killed):
                        events.append({"event": f"{name} died", "exit_code": proc.returncode,
                                       "sim_s": round(sim_now, 3)})
                        raise SeeknavError(f"the {name} node died (exit code {proc.returncode}) at "
                                           f"{sim_now:.1f} s simulated; see {logs / (name + '.log')}")
            if kill_slam_at is not None and not killed and sim_now >= kill_slam_at:
                procs["slam"].kill()
                procs["slam"].wait()
                killed = True
                events.append({"event": "slam killed", "sim_s": round(sim_now, 3)})
                log(f"launch: killed the slam node at {sim_now:.1f} s simulated")
                time.sleep(slam_down_s)
                start("slam", "--connect", hub)
                events.append({"event": "slam restarted", "after_wall_s": slam_down_s})
                log("launch: started a new slam node")
            time.sleep(0.05)
        if mission.returncode in (0, 1):  # it finished: the robot node writes its truth and exits
            try:
                procs["robot"].wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
    finally:
        if clock_ctx is not None:
            clock_ctx.close()
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        for f in files:
            f.close()
    wall = time.perf_counter() - started
    mission_report = _read(out / "mission.json")
    truth = _read(out / "truth.json")
    report = evaluate(mission_report, truth, scen)
    report.update(seed=run_seed, wall_time_s=round(wall, 3), events=events,
                  exit_codes={name: proc.returncode for name, proc in procs.items()},
                  outputs={"mission": "mission.json", "truth": "truth.json", "trace": "trace.json", "logs": "logs/"})
    write_json_atomic(out / "report.json", report)
    return report


PARENT_ENV = "SEEKNAV_LAUNCH_PID"
"""The environment variable through which a launch tells its nodes its process id."""


def follow_parent() -> None:
    """In a node started by a launch (:data:`PARENT_ENV` set): ask the kernel for SIGTERM when
    the launching process dies, even by SIGKILL (Linux ``PR_SET_PDEATHSIG``), so that no node
    outlives its launch; a launch already gone means SIGTERM at once."""
    parent = os.environ.get(PARENT_ENV)
    if not parent:
        return
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if str(os.getppid()) != parent:  # the launch died before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def _read(path: Path) -> dict[str, Any]:
    from seeknav.errors import SeeknavError

    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise SeeknavError(f"{path}: the node did not write it ({err}); see {path.parent / 'logs'}") from None


def evaluate(mission: dict[str, Any], truth: dict[str, Any], scenario: Any) -> dict[str, Any]:
    """The mission's report beside the truth: landmark errors, and how far the robot moved while
    the mission was paused (it should not move at all)."""
    report = {k: v for k, v in mission.items() if k != "estimate"}
    for lm in report["landmarks"]:
        true = truth["landmarks"].get(lm["name"]) or scenario.world.poster(lm["name"]).center[:2]
        lm["true"] = [round(float(v), 4) for v in true]
        lm["error_m"] = round(math.dist(lm["estimated"], lm["true"]), 4)
    path = truth["truth_path"]
    for pause in report.get("paused", []):
        inside = [p for p in path if pause["from_s"] <= p[0] <= pause.get("to_s", math.inf)]
        moved = max((math.dist(inside[0][1:3], p[1:3]) for p in inside), default=0.0)
        pause["moved_m"] = round(moved, 4)
    report["bumps"] = truth["bumps"]
    report["robot_ticks"] = truth["ticks"]
    return report
