import ast
import math
from pathlib import Path

import numpy as np
import pytest

import seeknav.mission.landmark as landmark_module
from seeknav.mission.landmark import LINES, LandmarkMissionConfig
from seeknav.robot import TappedRobot
from seeknav.sim import Simulation, load_scenario, parse_scenario


@pytest.fixture(scope="module")
def default_run(run_landmark_mission):
    return run_landmark_mission(load_scenario("nao-three-landmarks"), 7)


def test_the_mission_follows_the_papers_flow(default_run):
    mission, speaker, sim, seen = default_run
    assert mission.status == "succeeded"
    assert mission.visited == ["F1", "F2", "B"]
    said = [u.text for u in speaker.log]
    assert said[0] == LINES["hello"] and said[-1] == LINES["ends"]
    # the found/approach/too-close cycle, in order: the first forward landmark, the second, then back
    key = ("building_map", "found", "too_close", "forward_ends", "ends")
    wanted = [LINES[k] for k in ("building_map", "found", "too_close", "building_map", "found", "forward_ends",
                                 "building_map", "found", "ends")]
    assert [t for t in said if t in {LINES[k] for k in key}] == wanted
    stamps = [u.stamp for u in speaker.log]
    assert stamps == sorted(stamps)
    # the trace records every state change and utterance, in time order
    assert [e.stamp for e in mission.trace] == sorted(e.stamp for e in mission.trace)
    assert {"search", "approach", "moving", "done"} <= {e.state for e in mission.trace}
    assert seen["scans"] > 100 and seen["frames"] > 10


def test_every_arrival_is_measured_by_the_laser_at_the_safe_distance(default_run):
    mission, speaker, sim, _ = default_run
    assert [a["landmark"] for a in mission.arrivals] == ["F1", "F2", "B"]
    for a in mission.arrivals:
        assert abs(a["laser_distance_m"] - mission.config.safe_distance) <= mission.config.arrival_tolerance
    verified = [e for e in mission.trace if e.event == "arrival-verified"]
    assert len(verified) == 3
    assert mission.reason.startswith("every landmark reached")


def test_a_timeout_ends_with_a_reason_and_a_spoken_line(run_landmark_mission):
    mission, speaker, _, _ = run_landmark_mission(load_scenario("nao-three-landmarks"), 0, max_time=0.5)
    assert mission.status == "running"
    mission.abort("time limit 0.5 s")
    assert mission.status == "failed" and mission.reason == "time limit 0.5 s"
    assert speaker.log[-1].text == LINES["timeout"]
    mission.abort("again")  # an ended mission stays as it ended
    assert mission.reason == "time limit 0.5 s"


OCCLUDED = """
name: occluded
world:
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 4], [0, 4]], closed: true}
  boxes:
    - {center: [3.0, 0.35], size: [1.2, 0.5], height: 0.75}
    - {center: [4.33, 1.43], size: [0.12, 0.12], height: 1.2}   # a pillar before F2
landmarks:
  - {name: F1, role: forward, texture: graf.png, center: [2.6, 2.7], facing_deg: 200, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: boat.png, center: [4.7, 1.1], facing_deg: 145, width: 0.6, bottom: 0.25}
  - {name: B,  role: back,    texture: bikes.png, center: [0.25, 1.4], facing_deg: 0, width: 0.6, bottom: 0.25}
robot:
  kind: humanoid
  start: {x: 0.9, y: 2.0, theta_deg: 90}
  radius: 0.18
  camera: {model: nao}
  motion: {drift_deg_per_m: 3.0}
"""


def test_a_pillar_before_a_landmark_is_not_taken_for_it(run_landmark_mission):
    mission, _, sim, _ = run_landmark_mission(parse_scenario(OCCLUDED), 1, max_time=150.0)
    f2 = mission.latest_estimates()["F2"].position
    assert np.linalg.norm(f2 - sim.world.poster("F2").center[:2]) < 0.15  # the board, not the pillar 0.5 m before it
    rejected = [e for e in mission.trace if e.event == "occluder-rejected" and e.detail.startswith("F2")]
    assert rejected and "before the board" in rejected[0].detail


def test_landmarks_are_where_the_laser_put_them(default_run):
    mission, _, sim, _ = default_run
    world = sim.scenario.world
    estimates = {lm.label: lm.position for lm in (*mission.ekf.retired, *mission.ekf.landmarks)}
    assert set(estimates) == {"F1", "F2", "B"}
    # localized by laser SLAM, the walk's drift stays out of the heading: every landmark within 0.15 m
    for name in ("F1", "F2", "B"):
        assert np.linalg.norm(estimates[name] - world.poster(name).center[:2]) < 0.15
    # it stopped at the safe distance of the back landmark, by the truth
    b = world.poster("B").center[:2]
    assert np.linalg.norm(sim.truth.pose().translation - b) < 0.30 + 0.15
    assert sim.truth.bumps() == 0


def test_the_robot_gives_up_after_a_full_turn_when_no_landmark_is_visible(run_landmark_mission):
    text = """
name: blind
world:
  walls:
    - {polyline: [[0, 0], [4, 0], [4, 4], [0, 4]], closed: true}
    - {polyline: [[5, 0], [7, 0], [7, 2], [5, 2]], closed: true}
landmarks:   # both outside the robot's room
  - {name: F1, role: forward, texture: graf.png, center: [6, 1], facing_deg: 0, width: 0.6}
  - {name: B, role: back, texture: bikes.png, center: [6.5, 1], facing_deg: 90, width: 0.6}
robot:
  kind: humanoid
  start: {x: 2, y: 2, theta_deg: 0}
  camera: {model: nao}
"""
    mission, speaker, sim, _ = run_landmark_mission(parse_scenario(text), 3, max_time=60.0)
    said = [u.text for u in speaker.log]
    assert mission.status == "failed"
    assert said[-1] == LINES["none_found"]
    turns = said.count(LINES["no_object"])
    assert turns == 360 // 40  # nine right turns of 40 degrees: the full 360, not 8 x 40 = 320
    # in place, and back at the heading it started with
    assert abs(math.degrees(math.remainder(sim.truth.pose().theta, math.tau))) < 10.0
    assert sim.truth.pose().distance_to(sim.scenario.robot.start) < 0.05
    assert mission.reason.startswith("nothing recognized in a full turn")


def test_the_mission_module_never_touches_the_simulator():
    """The mission sees only the Robot interface: it imports nothing from seeknav.sim."""
    tree = ast.parse(Path(landmark_module.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m and m.startswith("seeknav.sim") for m in imported)


def test_the_tapped_robot_has_no_ground_truth():
    sim = Simulation(load_scenario("nao-three-landmarks"))
    robot = TappedRobot(sim.robot)
    for name in ("truth", "_sim", "pose", "world", "scenario"):
        assert not hasattr(robot, name)


def test_config_is_validated():
    with pytest.raises(ValueError):
        LandmarkMissionConfig(turn_deg=0)
    with pytest.raises(ValueError):
        LandmarkMissionConfig(forward_landmarks=4, total_landmarks=3)
