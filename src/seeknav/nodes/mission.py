"""The mission node: the landmark mission over a robot node, a SLAM node and a recognizer node.

It runs :class:`~seeknav.mission.landmark.LandmarkMission` unchanged, on
:class:`~seeknav.nodes.robot.RemoteRobot` (the robot), :class:`~seeknav.nodes.slam.RemoteSlam`
(its EKF-SLAM) and :class:`~seeknav.nodes.recognizer.RemoteLook` (its recognition). While the
SLAM node does not answer, the robot is stopped and time passes (the mission never drives on
a pose nobody estimates); when a SLAM node answers again the mission goes on where it was.

It writes ``mission.json`` (what the mission knows: no ground truth), ``trace.json`` and the
spoken lines into its output folder.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from seeknav.nodes.recognizer import RemoteLook
from seeknav.nodes.robot import RemoteRobot, RobotDescription
from seeknav.nodes.slam import RemoteSlam
from seeknav.nodes.transport import Node

__all__ = ["run_mission_node"]


def run_mission_node(node: Node, scenario: Any, *, out: Path, config: Any = None, max_time: float = 400.0,
                     echo=None, log=print, dt: float = 0.1, start_timeout: float = 120.0) -> dict[str, Any]:
    """Run the landmark mission of ``scenario`` (its robot description and trained landmark
    names; never its world) over the other nodes; returns the mission's report."""
    from seeknav.io.atomic import write_json_atomic
    from seeknav.mission.landmark import Landmark, LandmarkMission, LandmarkMissionConfig
    from seeknav.mission.speech import make_speaker
    from seeknav.mission.trace import TraceEvent

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if config is None:
        config = LandmarkMissionConfig(walk_drift_deg_per_m=scenario.robot.walk.drift_deg_per_m)
    from seeknav.nodes import protocol as P
    from seeknav.nodes.transport import NodeUnavailable

    for service in (P.SLAM_SERVICE, P.RECOGNIZE_SERVICE):  # the robot starts only once we subscribe
        if not node.context.wait_for("SS", node.resolve(service), start_timeout):
            raise NodeUnavailable(f"mission: no {service} service within {start_timeout:g} s")
    description = RobotDescription.of_scenario(scenario)
    robot = RemoteRobot(node, description)
    robot.wait_ready()
    paused: list[dict[str, Any]] = []
    mission_ref: list[Any] = []

    def on_pause(reason: str) -> None:
        log(f"mission: paused at {robot.now():.1f} s: {reason}")
        paused.append({"from_s": round(robot.now(), 3), "reason": reason})
        if mission_ref:
            mission_ref[0].trace.append(TraceEvent(robot.now(), mission_ref[0].state, "paused", reason))

    def on_resume() -> None:
        paused[-1]["to_s"] = round(robot.now(), 3)
        log(f"mission: resumed at {robot.now():.1f} s")
        if mission_ref:
            mission_ref[0].resumed("slam node back")

    def wait() -> None:  # the robot stands still and time passes as it would on a real robot
        robot.idle_step(dt)
        time.sleep(dt)

    slam = RemoteSlam(node, drift_per_m=config.ekf_drift_per_m, localization=config.localization,
                      initial_pose=scenario.robot.start,
                      clock=robot.now, on_wait=wait, on_pause=on_pause, on_resume=on_resume)
    look = RemoteLook(node)
    trained = [p for p in scenario.world.posters if p.role in ("forward", "back")]
    # the recognizer node has the models; the mission keeps what its checks need: the board's
    # width (the laser fix) and the training image (the arrival's look-alike check)
    landmarks = [Landmark(p.name, p.role, width=getattr(p, "width", None), image=p.texture) for p in trained]
    speaker = make_speaker(out / "speech", echo=echo)
    mission = LandmarkMission(robot, landmarks, speaker=speaker, config=config, rng=None, initial_pose=scenario.robot.start,
                              slam=slam, look=look)
    mission_ref.append(mission)
    started = time.perf_counter()
    try:
        while mission.tick() == "running" and robot.now() < max_time:
            robot.step(dt)
    finally:
        robot.finish()
    if mission.status == "running":
        mission.abort(f"time limit {max_time:g} s")
    report = {
        "scenario": scenario.name,
        "success": mission.status == "succeeded",
        "status": mission.status,
        "reason": mission.reason,
        "arrivals": mission.arrivals,
        "landmarks": [
            {"name": lm.label, "role": mission.landmarks[lm.label].role,
             "estimated": [round(float(v), 4) for v in lm.position], "visited": lm.label in mission.visited}
            for lm in mission.latest_estimates().values()
        ],
        "visited": list(mission.visited),
        "spoken": [u.as_dict() for u in speaker.log],
        "path_length_m": round(mission.path_length, 3),
        "simulated_s": round(robot.now(), 3),
        "wall_time_s": round(time.perf_counter() - started, 3),
        "slam_calls": slam.calls,
        "paused": paused,
        "idle_ticks": robot.idle_ticks,
        "estimate": [[round(t, 3), round(p.x, 5), round(p.y, 5), round(p.theta, 5)] for t, p, _ in mission.poses],
    }
    write_json_atomic(out / "trace.json", [e.as_dict() for e in mission.trace])
    write_json_atomic(out / "mission.json", report)
    log(f"mission: {mission.status} after {robot.now():.1f} s simulated")
    return report
