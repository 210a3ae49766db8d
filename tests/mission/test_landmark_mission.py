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


ONE_POSTER = """\
name: one-poster
seed: 1
world:
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 4], [0, 4]], closed: true}
  boxes:
    - {center: [%(box_x)s, 2.0], size: [0.4, 0.4], height: 1.0}
landmarks:
  - {name: F1, role: forward, texture: graf.png, center: [3.0, 3.95], facing_deg: -90, width: 0.6, bottom: 0.25}
  - {name: B, role: back, texture: boat.png, center: [5.95, 1.0], facing_deg: 180, width: 0.6, bottom: 0.25}
robot:
  kind: humanoid
  start: {x: %(x)s, y: %(y)s, theta_deg: %(theta)s}
  radius: 0.18
  laser: {range_noise: 0.0, dropout_prob: 0.0}
  camera: {model: nao, noise_sigma: 2.0}
"""


def _frame(scenario):
    sim = Simulation(scenario, seed=0)
    sim.robot.step(0.3)
    return sim, sim.robot.latest_image()


def test_the_trained_landmarks_see_a_poster_far_off_its_normal_and_only_confidently():
    from seeknav.mission.landmark import train_landmarks

    # 2 m from F1's centre, 60 degrees off its normal, looking at it
    a = math.radians(-90 + 60)  # the board faces -y
    x, y = 3.0 + 2.0 * math.cos(a), 3.95 + 2.0 * math.sin(a)
    theta = math.degrees(math.atan2(3.95 - y, 3.0 - x))
    scenario = parse_scenario(ONE_POSTER % {"box_x": 5.0, "x": round(x, 3), "y": round(y, 3), "theta": round(theta, 2)})
    sim, frame = _frame(scenario)
    from seeknav.vision.features import create_method

    features = create_method("harris-sift").detect_and_describe(frame.image)
    views = {lm.name: lm for lm in train_landmarks(scenario.world.posters, method="harris-sift",
                                                   rng=np.random.default_rng(0), min_score=5)}
    frontal = {lm.name: lm for lm in train_landmarks(scenario.world.posters, method="harris-sift",
                                                     rng=np.random.default_rng(0), min_score=5, tilts=())}
    assert views["F1"].width == pytest.approx(0.6) and views["F1"].recognizer.require_confidence
    hit = views["F1"].recognizer.detect_features(features, rng=np.random.default_rng(0))
    assert hit.found and hit.confident and hit.outline is not None
    assert hit.confidence.anisotropy > 1.4  # it is the oblique view that was recognized
    miss = frontal["F1"].recognizer.detect_features(features, rng=np.random.default_rng(0))
    assert miss.inliers < hit.inliers / 2
    # the other landmark's model finds only chance matches here, and chance is not confident
    other = views["B"].recognizer.detect_features(features, rng=np.random.default_rng(0))
    assert not other.found


def _mission_facing_a_box(box_x):
    from seeknav.mission.landmark import LandmarkMission, train_landmarks
    from seeknav.vision.features import create_method

    scenario = parse_scenario(ONE_POSTER % {"box_x": box_x, "x": 1.0, "y": 2.0, "theta": 0.0})
    sim = Simulation(scenario, seed=0)
    rng = np.random.default_rng(0)
    mission = LandmarkMission(sim.robot, train_landmarks(scenario.world.posters, method="harris-sift", rng=rng,
                                                         min_score=5, tilts=()),
                              extractor=create_method("harris-sift"), rng=rng, initial_pose=scenario.robot.start)
    sim.robot.step(0.1)
    mission._sense()  # the first scan
    return mission, sim


def test_the_walk_back_walks_a_free_leg_and_stops_before_a_blocked_one():
    mission, sim = _mission_facing_a_box(2.0)  # a box 1 m ahead, across the way back's next leg
    mission._return_to = [np.array([3.0, 2.0])]
    mission._enter("returning")
    mission._tick_returning(None, None)
    assert mission.state == "search" and not sim.robot.is_moving()
    assert any(e.event == "blocked" and "way back" in e.detail for e in mission.trace)
    # a free leg is walked; a leg behind the robot is turned towards first (the laser sees ahead)
    mission, sim = _mission_facing_a_box(5.0)
    mission._return_to = [np.array([2.0, 2.0]), np.array([1.0, 3.0])]
    mission._enter("returning")
    mission._tick_returning(None, None)
    assert mission.state == "moving" and mission._after_motion == "returning" and sim.robot.is_moving()
    assert len(mission._return_to) == 1
    while sim.robot.is_moving():
        sim.robot.step(0.1)
    assert sim.truth.pose().x == pytest.approx(2.0, abs=0.1)
    mission._sense()
    mission._enter("returning")
    mission._tick_returning(None, None)  # the next leg is 90 degrees to the left: turn first
    assert mission.state == "moving" and len(mission._return_to) == 1


def test_backing_off_only_where_nothing_was_touched():
    mission, sim = _mission_facing_a_box(5.0)
    # something touched just behind the robot (while it was backing)
    assert mission.contacts.add(0.0, mission.pose, forward=False)
    mission._step_back(0.2, "search")
    assert mission.state == "search" and not sim.robot.is_moving()
    assert any(e.event == "blocked" for e in mission.trace)
    mission.contacts = type(mission.contacts)(reach=0.2, keep_clear=0.18)
    mission._step_back(0.2, "search")
    assert mission.state == "moving" and sim.robot.is_moving()


def test_an_approach_that_gets_no_closer_steps_aside_and_then_stops_with_its_line():
    mission, sim = _mission_facing_a_box(5.0)
    mission.config = LandmarkMissionConfig(stall_after=2.0, max_stalls=1)
    mission._landmark_position = lambda name: np.array([3.0, 3.95])  # F1, mapped
    sim._motion.command_step = lambda step: None  # the body cannot move at all
    sim._motion.command_velocity = lambda v, w: None

    def approach():
        mission.target, mission._last_seen = "F1", math.inf
        mission._progress = (sim.robot.now(), math.inf)
        mission._enter("approach")

    approach()
    for _ in range(200):
        if mission.tick() != "running":
            break
        if mission.state != "approach":  # stepping aside, then looking: approach it again
            approach()
        sim.robot.step(0.1)
    assert mission.status == "failed" and mission.speaker.log[-1].text == LINES["no_way"]
    assert sum(e.event == "stalled" for e in mission.trace) == 2
    assert any(e.event == "sidestep" for e in mission.trace)
    assert "stalled 2 times" in mission.reason


def test_nothing_in_view_where_a_landmark_was_reached_walks_back_and_looks_again(run_landmark_mission):
    """The shipped room with the landmarks moved (the benchmark's ``moved`` scene) and a tall
    cabinet between the place where the robot reaches F1 and F2: from there a full turn
    recognizes nothing, while F2 is in view from the way the robot came. The paper's mission
    gives up there; the walk it came by was free, so it walks back half of it, looks again, and
    goes on."""
    import yaml

    from seeknav.sim.scenario import scenario_path

    moved = yaml.safe_load(scenario_path("nao-three-landmarks").read_text())
    moved["landmarks"] = [
        {"name": "F1", "role": "forward", "texture": "boat.png", "center": [2.2, 2.9], "facing_deg": 200,
         "width": 0.6, "bottom": 0.25},
        {"name": "F2", "role": "forward", "texture": "box.png", "center": [4.9, 1.2], "facing_deg": 150,
         "width": 0.6, "bottom": 0.25},
        {"name": "B", "role": "back", "texture": "graf.png", "center": [0.25, 2.8], "facing_deg": -10,
         "width": 0.6, "bottom": 0.25},
    ]
    moved["robot"]["start"] = {"x": 1.0, "y": 1.4, "theta_deg": 180}
    # hides F2 from about (1.9, 2.8), where F1 is reached, not from the start (the line to F2 runs
    # 0.45 m below it) nor from halfway back
    moved["world"]["boxes"].append({"center": [3.4, 2.05], "size": [0.6, 0.6], "height": 1.5})
    scenario = parse_scenario(yaml.safe_dump(moved))
    gave_up, speaker, _, _ = run_landmark_mission(
        scenario, 3, max_time=200.0, config=LandmarkMissionConfig(walk_drift_deg_per_m=3.0, max_relocations=0))
    assert gave_up.status == "failed" and gave_up.visited == ["F1"] and speaker.log[-1].text == LINES["none_found"]
    mission, speaker, sim, _ = run_landmark_mission(scenario, 3, max_time=200.0)
    again = [e.detail for e in mission.trace if e.event == "look-again"]
    assert len(again) == 1 and again[0].startswith("nothing in view after F1")
    assert LINES["look_again"] in [u.text for u in speaker.log]
    assert mission.status == "succeeded" and mission.visited == ["F1", "F2", "B"]
    truth = sim.truth.trajectory()
    stamps = np.array([t.stamp for t in truth])
    for arrival in mission.arrivals:
        pose = truth[int(np.argmin(np.abs(stamps - arrival["t"])))].map_T_base
        centre = sim.world.poster(arrival["landmark"]).center
        assert abs(math.hypot(centre[0] - pose.x, centre[1] - pose.y) - 0.30) <= mission.config.arrival_tolerance
    assert sim.truth.contact_summary()["seen"] == 0
