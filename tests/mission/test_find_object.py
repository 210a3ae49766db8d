import ast
import math
from pathlib import Path

import numpy as np
import pytest

import seeknav.mission.find_object as find_object_module
from seeknav.errors import BadInput
from seeknav.geometry import Pose2
from seeknav.mission.find_object import (
    LINES,
    FindObjectConfig,
    FindObjectMission,
    board_normal,
    confirm_sightings,
    standoff_candidates,
    standoff_pose,
)
from seeknav.mission.speech import TextSpeaker
from seeknav.robot import TappedRobot
from seeknav.sim import Simulation, load_scenario, parse_scenario
from seeknav.vision.recognition import FeatureRecognizer, train_object_model


def run(scenario, seed, *, max_time=300.0):
    sim = Simulation(scenario, seed=seed)
    rng = np.random.default_rng(seed)
    target = next(p for p in scenario.world.posters if p.role == "target")
    recognizer = FeatureRecognizer(train_object_model([target.texture], method="surf", rng=rng))
    seen = {"scans": 0, "frames": 0}
    robot = TappedRobot(sim.robot, on_scan=lambda s: seen.__setitem__("scans", seen["scans"] + 1),
                        on_image=lambda f: seen.__setitem__("frames", seen["frames"] + 1))
    speaker = TextSpeaker()
    mission = FindObjectMission(robot, recognizer, speaker=speaker, rng=rng, initial_pose=scenario.robot.start,
                                config=FindObjectConfig(robot_radius=scenario.robot.radius), object_width=target.width)
    dt = scenario.robot.laser.spec.scan_time
    while mission.tick() == "running" and sim.time < max_time:
        robot.step(dt)
    return mission, speaker, sim, seen, target


@pytest.fixture(scope="module")
def lab_run():
    return run(load_scenario("lab-five-goals"), 1)


def test_the_mission_finds_the_object_and_stops_in_front_of_it(lab_run):
    mission, speaker, sim, seen, target = lab_run
    assert mission.status == "succeeded"
    said = [u.text for u in speaker.log]
    assert said == [LINES["exploring"], LINES["found"], LINES["going"], LINES["arrived"]]
    assert [u.stamp for u in speaker.log] == sorted(u.stamp for u in speaker.log)
    truth = sim.truth.pose()
    centre = target.center[:2]
    assert math.dist((truth.x, truth.y), centre) < 0.5
    # in front of the board (on its textured side) and facing it
    assert (np.array([truth.x, truth.y]) - centre) @ target.normal > 0.25
    to_object = math.atan2(centre[1] - truth.y, centre[0] - truth.x)
    assert abs(math.remainder(to_object - truth.theta, math.tau)) < math.radians(20)
    # the trace follows the stages in order
    states = []
    for e in mission.trace:
        if e.event == "enter" and (not states or states[-1] != e.state):
            states.append(e.state)
    assert states[0] == "exploring" and states[-4:] == ["approaching", "arriving", "verifying", "done"]
    # it arrived only once it recognized the object again, its board at the stand-off distance by the laser
    assert abs(mission.arrival["laser_distance_m"] - mission.config.standoff) <= mission.config.arrival_tolerance
    assert mission.reason.startswith("arrived: the object recognized again")
    assert [e.event for e in mission.trace].count("arrival-verified") == 1
    # localized by graph SLAM: no contact with anything
    assert sim.truth.bumps() == 0
    assert [e.stamp for e in mission.trace] == sorted(e.stamp for e in mission.trace)
    assert seen["scans"] > 300 and seen["frames"] > 50


def test_a_time_limit_ends_the_mission_with_a_spoken_line():
    scenario = load_scenario("lab-five-goals")
    mission, speaker, _, _, _ = run(scenario, 0, max_time=1.0)
    mission.abort("time limit 1 s")
    assert mission.status == "failed" and mission.reason == "time limit 1 s"
    assert speaker.log[-1].text == LINES["timeout"]
    assert mission.summary()["reason"] == "time limit 1 s"


def test_laser_and_triangulation_agree_on_where_the_object_is(lab_run):
    mission, _, sim, _, target = lab_run
    s = mission.summary()
    centre = target.center[:2]
    # odometry drift is in both (the map frame is the robot's own), a few centimetres
    assert np.linalg.norm(np.array(s["laser_estimate"]) - centre) < 0.25
    tri = np.array(s["triangulated_estimate"])
    assert tri.shape == (3,)
    assert np.linalg.norm(tri[:2] - centre) < 0.3
    assert abs(tri[2] - target.center[2]) < 0.1          # the DLT also finds the poster's height
    assert s["laser_vs_triangulation_m"] < 0.15
    assert s["triangulation"]["parallax_deg"] >= 2.0
    assert s["confirmed_by"] >= 3
    # the board's normal from the laser points is the poster's
    assert float(np.dot(s["normal"], target.normal)) > math.cos(math.radians(15))
    assert s["coverage_at_detection"]["free_m2"] > 5.0


def test_the_robot_gives_up_when_the_object_is_nowhere_to_be_seen():
    text = """
name: empty-room
world:
  walls:
    - {polyline: [[0, 0], [3, 0], [3, 2.5], [0, 2.5]], closed: true}
    - {polyline: [[4, 0], [6, 0], [6, 2], [4, 2]], closed: true}
landmarks:   # the object is in another room
  - {name: box, role: target, texture: box.png, center: [5, 1], facing_deg: 90, width: 0.5, bottom: 0.15}
robot:
  kind: differential
  start: {x: 1.5, y: 1.2, theta_deg: 0}
  radius: 0.22
  laser: {model: urg-04lx, height: 0.3}
  camera: {model: wheeled, rate_hz: 5}
"""
    mission, speaker, sim, _, _ = run(parse_scenario(text), 3, max_time=120.0)
    assert mission.status == "failed"
    assert [u.text for u in speaker.log] == [LINES["exploring"], LINES["not_found"]]
    assert mission.estimate is None and mission.sightings == []
    assert mission.explorer.done
    assert sim.time < 120.0
    assert mission.summary()["laser_estimate"] is None


def test_the_mission_module_never_touches_the_simulator():
    tree = ast.parse(Path(find_object_module.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m and (m.startswith("seeknav.sim") or m.startswith("seeknav.cli")) for m in imported)


def test_confirmation_needs_enough_recent_agreeing_fixes():
    stamps = [0.0, 1.0, 2.0, 3.0]
    agree = [[2.0, 1.0], [2.05, 1.0], [2.0, 1.05], [2.02, 0.98]]
    assert confirm_sightings(stamps, agree, now=3.0, count=3, window=4.0).tolist() == [0, 1, 2, 3]
    # an outlier is left out, and the rest still confirm
    mixed = [[2.0, 1.0], [3.5, 1.0], [2.0, 1.05], [2.02, 0.98]]
    assert confirm_sightings(stamps, mixed, now=3.0, count=3).tolist() == [0, 2, 3]
    # two agree, two do not: not confirmed
    assert confirm_sightings(stamps, [[2, 1], [3.5, 1], [2, 1.05], [0, 0]], now=3.0, count=3) is None
    # old fixes do not count
    assert confirm_sightings(stamps, agree, now=10.0, count=3, window=4.0) is None
    assert confirm_sightings(stamps, agree, now=5.5, count=3, window=4.0) is None   # only 2.0 and 3.0 are recent
    assert confirm_sightings([], np.zeros((0, 2)), now=0.0) is None
    with pytest.raises(BadInput):
        confirm_sightings([0.0, 1.0], [[0, 0]], now=1.0)


def test_board_normal_points_to_the_viewer():
    rng = np.random.default_rng(0)
    along = np.array([math.cos(0.4), math.sin(0.4)])
    pts = np.array([3.0, 2.0]) + np.outer(np.linspace(-0.25, 0.25, 25), along) + rng.normal(0, 0.005, (25, 2))
    expected = np.array([-along[1], along[0]])
    n, rms = board_normal(pts, viewpoint=[3.0, 2.0] + 2 * expected)
    assert float(n @ expected) > math.cos(math.radians(3))
    assert rms < 0.01
    n2, _ = board_normal(pts, viewpoint=[3.0, 2.0] - 2 * expected)
    assert np.allclose(n2, -n)
    with pytest.raises(BadInput):
        board_normal(pts[:2], viewpoint=[0, 0])


def test_standoff_pose_stands_in_front_and_faces_the_object():
    target = np.array([7.0, 1.2])
    normal = np.array([-math.sqrt(3) / 2, 0.5])
    pose = standoff_pose(target, normal * 3.0, distance=0.4)   # the direction need not be unit length
    assert math.dist((pose.x, pose.y), target) == pytest.approx(0.4)
    assert np.allclose(np.array([pose.x, pose.y]), target + 0.4 * normal)
    heading = np.array([math.cos(pose.theta), math.sin(pose.theta)])
    assert np.allclose(heading, -normal)
    with pytest.raises(BadInput):
        standoff_pose(target, [0.0, 0.0], distance=0.4)
    cands = standoff_candidates(target, normal, viewpoint=[5.0, 1.2], distance=0.4, step=0.1, tries=5)
    assert len(cands) == 5
    assert cands[0].is_close(pose, atol=1e-9)
    assert cands[1].y == pytest.approx(1.2) and cands[1].x == pytest.approx(6.6)   # on the line of sight
    assert math.dist((cands[2].x, cands[2].y), target) == pytest.approx(0.5)


def test_config_is_validated():
    with pytest.raises(ValueError):
        FindObjectConfig(confirm_count=0)
    with pytest.raises(ValueError):
        FindObjectConfig(standoff=0.2, robot_radius=0.22)
    with pytest.raises(ValueError):
        FindObjectConfig(recognition_period=float("nan"))


def test_a_robot_without_camera_is_refused():
    from seeknav.errors import SeeknavError

    sim = Simulation(load_scenario("lab-five-goals"))

    class Blind(TappedRobot):
        camera = None

    rng = np.random.default_rng(0)
    target = sim.world.poster("box")
    rec = FeatureRecognizer(train_object_model([target.texture], method="surf", rng=rng))
    with pytest.raises(SeeknavError):
        FindObjectMission(Blind(sim.robot), rec, rng=rng, initial_pose=Pose2())


def test_contacts_mark_every_costmap_the_robot_plans_on_now_and_later():
    from seeknav.planning import LETHAL

    scenario = load_scenario("lab-five-goals")
    sim = Simulation(scenario, seed=0)
    rng = np.random.default_rng(0)
    target = sim.world.poster("box")
    rec = FeatureRecognizer(train_object_model([target.texture], method="surf", rng=rng))
    mission = FindObjectMission(sim.robot, rec, rng=rng, initial_pose=scenario.robot.start,
                                config=FindObjectConfig(robot_radius=scenario.robot.radius))
    for _ in range(3):
        mission.tick()
        sim.robot.step(0.1)
    start = mission.pose
    mission._contact(forward=True)  # the bumper, driving ahead
    mission._contact(forward=True)  # still pressed against it: the same contact
    assert len(mission.contacts) == 1
    marks = mission.explorer.navigator.costmap.marks
    ahead = start.transform_points(np.array([[scenario.robot.radius + 0.025, 0.0]]))[0]
    # a piece across the way through the touched point, and the tangents to the body's outline
    # 30 and 60 degrees either side (a pane hit at an angle is touched off the heading), each
    # 0.6 m either way; none of it where the body stands
    across = (marks - ahead) @ np.array([math.cos(start.theta), math.sin(start.theta)])
    on_piece = np.abs(across) < 1e-6
    assert np.linalg.norm(marks[on_piece] - ahead, axis=1).max() == pytest.approx(0.6)
    offsets = start.theta + np.radians([-60.0, -30.0, 30.0, 60.0])
    along_normals = (marks - start.translation) @ np.column_stack([np.cos(offsets), np.sin(offsets)]).T
    on_tangent = np.abs(along_normals - (scenario.robot.radius + 0.025)) < 1e-6
    assert on_tangent.any(axis=0).all() and (on_piece | on_tangent.any(axis=1)).all()
    assert np.linalg.norm(marks - start.translation, axis=1).min() >= scenario.robot.radius
    later = mission._new_navigator(0.1)  # a navigator made afterwards (going closer, approaching)
    assert len(later.costmap.marks) == len(marks)
    assert int(later.costmap.cost_at(ahead)[0]) == LETHAL
