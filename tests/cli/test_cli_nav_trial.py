"""``seeknav nav-trial``: a short run on a small room with a prepared map (outputs, per-goal
fields, the localizers) and the one-line exit-2 errors for bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from seeknav.cli.main import main
from seeknav.io.foxglove import foxglove_available, mcap_topics
from seeknav.io.map_server import read_map, write_map
from seeknav.io.ros2bag import read_ros2_bag
from seeknav.slam.grid import OccupancyGrid

ROOM = """\
name: small-room
seed: 3
world:
  walls:
    - {{polyline: [[0, 0], [4, 0], [4, 3], [0, 3]], closed: true}}
  boxes:
    - {{center: [2.0, 2.3], size: [0.6, 0.6], height: 0.8}}
goals:
  - [2.0, 1.0]
  - {goal2}
robot:
  kind: differential
  start: {{x: 0.7, y: 1.2, theta_deg: 0}}
  radius: 0.22
  laser: {{model: urg-04lx, height: 0.3, range_noise: 0.01}}
  motion: {{max_speed: 0.4, max_turn_rate: 1.2}}
"""


def write_room(tmp_path, goal2="[3.3, 2.0]"):
    path = tmp_path / "room.yaml"
    path.write_text(ROOM.format(goal2=goal2))
    return path


def write_room_map(tmp_path, *, empty=False):
    """The true map of ROOM (free inside, walls and the box occupied, unknown outside)."""
    res = 0.05
    grid = OccupancyGrid.covering((-0.25, -0.25, 4.25, 3.25), resolution=res)
    rows, cols = grid.shape
    cells = np.indices((rows, cols)).reshape(2, -1).T
    x, y = grid.cell_to_world(cells).T
    occ = np.full(rows * cols, -1, dtype=np.int16)
    inside = (x > 0) & (x < 4) & (y > 0) & (y < 3)
    occ[inside] = 0
    wall = (np.abs(x) < res) | (np.abs(x - 4) < res) | (np.abs(y) < res) | (np.abs(y - 3) < res)
    box = (np.abs(x - 2.0) <= 0.3 + res / 2) & (np.abs(y - 2.3) <= 0.3 + res / 2)
    occ[(wall | box) & (x > -res) & (x < 4 + res) & (y > -res) & (y < 3 + res)] = 100
    if empty:
        occ[:] = -1
    grid = OccupancyGrid.from_occupancy(occ.reshape(rows, cols), resolution=res, origin=grid.origin)
    path = tmp_path / ("empty.yaml" if empty else "room_map.yaml")
    write_map(grid, path)
    return path


def run(args, capsys):
    code = main(["nav-trial", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("localization", "slam_method"),
                         [("odometry", None), ("laser-odometry", None), ("slam", None), ("slam", "gmapping")])
def test_short_run_writes_the_report_table_and_picture(tmp_path, capsys, localization, slam_method):
    out = tmp_path / "out"
    map_yaml = write_room_map(tmp_path)
    method = [] if slam_method is None else ["--slam-method", slam_method]
    code, stdout, _ = run(["--scenario", write_room(tmp_path), "--map", map_yaml, "--trials", 1,
                           "--goal-timeout", 40, "--localization", localization, *method, "--out", out, "--json"],
                          capsys)
    assert code == 0
    report = json.loads(stdout)
    assert report == json.loads((out / "nav_trial.json").read_text())
    assert report["localization"] == localization and report["scenario"] == "small-room"
    (trial,) = report["trials"]
    assert [g["goal"] for g in trial["goals"]] == [1, 2]
    for g, xy in zip(trial["goals"], ([2.0, 1.0], [3.3, 2.0])):
        assert g["xy"] == xy
        assert g["reached"] is True and "reason" not in g, g
        assert 0 < g["time_s"] < 40
        assert g["true_error_m"] <= 0.3
    assert report["summary"]["goals_reached"] == 2 and report["summary"]["goals_total"] == 2
    assert report["summary"]["median_time_s"] == pytest.approx(np.median([g["time_s"] for g in trial["goals"]]))
    assert trial["localization"]["method"] == localization
    if localization == "slam":
        assert trial["localization"]["scans"] > 10 and trial["localization"]["final_error_m"] < 0.1
        assert report["slam_method"] == trial["localization"]["slam_method"] == (slam_method or "graph")
    if slam_method == "gmapping":  # the particle filter ran: a step per 0.5 m or 0.25 rad
        assert trial["localization"]["particles"] == 30 and trial["localization"]["filter_steps"] >= 4
        assert "(slam (gmapping))" in (out / "nav_trial.md").read_text().splitlines()[0]
    table = (out / "nav_trial.md").read_text()
    row = [line for line in table.splitlines() if line.startswith("| 1 |")]
    assert row and row[0].count(" s |") == 2
    assert (out / "nav_trial.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "map.yaml").exists()  # the given map is used, not explored
    # the map and the trial's trajectory (the localization's pose at every tick) for ROS 2
    assert report["outputs"]["map_bag"] == "map_bag"
    grid_msg, path_msg = read_ros2_bag(out / "map_bag", maps=True, paths=True)
    assert np.array_equal(grid_msg.values, read_map(map_yaml).to_occupancy())
    ticks = len(path_msg.poses)
    assert ticks >= 5 * sum(g["time_s"] for g in trial["goals"])  # the laser runs at 10 Hz
    assert math.dist(path_msg.poses[-1].translation, (3.3, 2.0)) < 0.3
    # ... and the run for Foxglove: the map, the goals, the plans, the poses as TF and the paths
    if not foxglove_available():
        assert "mcap" not in report["outputs"] and not (out / "run.mcap").exists()
        return
    assert report["outputs"]["mcap"] == "run.mcap"
    topics = {t.name: (t.schema, t.count) for t in mcap_topics(out / "run.mcap").values()}
    plan_schema, plans = topics.pop("/trial_1/plan")
    assert plan_schema == "foxglove.PosesInFrame" and plans >= 2  # a plan (or more) per goal
    assert topics == {"/map": ("foxglove.Grid", 1), "/goals": ("foxglove.PosesInFrame", 1),
                      "/tf": ("foxglove.FrameTransform", ticks),
                      "/trial_1/estimate": ("foxglove.PosesInFrame", 1),
                      "/trial_1/ground_truth": ("foxglove.PosesInFrame", 1)}


def test_a_goal_not_reached_in_time_is_off_track_with_the_reason(tmp_path, capsys):
    code, stdout, _ = run(["--scenario", write_room(tmp_path), "--map", write_room_map(tmp_path), "--trials", 1,
                           "--goal-timeout", 2, "--out", tmp_path / "out", "--json"], capsys)
    assert code == 0
    report = json.loads(stdout)
    for g in report["trials"][0]["goals"]:
        assert g["reached"] is False and g["reason"] == "timeout" and g["time_s"] == pytest.approx(2.0, abs=0.15)
    assert report["summary"]["goals_reached"] == 0 and report["summary"]["median_time_s"] is None
    assert "off track (timeout)" in (tmp_path / "out" / "nav_trial.md").read_text()


@pytest.mark.parametrize(
    ("goal2", "needle"),
    [("[6.0, 1.0]", "goal 2 (6.00, 1.00) is outside the world"),
     ("[2.0, 2.3]", "goal 2 (2.00, 2.30) is inside an obstacle"),
     ("[3.9, 1.5]", "closer than the robot radius")],
)
def test_a_bad_goal_in_the_scenario_file_exits_2_with_one_line(tmp_path, capsys, goal2, needle):
    out = tmp_path / "out"
    code, _, err = run(["--scenario", write_room(tmp_path, goal2=goal2), "--trials", 1, "--out", out], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "room.yaml:10" in lines[0] and "goals[1]" in lines[0] and needle in lines[0]
    assert not out.exists()  # nothing written


def test_a_slam_method_without_slam_localization_exits_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = run(["--scenario", write_room(tmp_path), "--localization", "odometry", "--slam-method", "gmapping",
                        "--out", out], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--slam-method" in lines[0] and "needs --localization slam" in lines[0], err
    assert not out.exists()


def test_an_empty_map_exits_2_with_one_line(tmp_path, capsys):
    code, _, err = run(["--scenario", write_room(tmp_path), "--map", write_room_map(tmp_path, empty=True),
                        "--trials", 1, "--out", tmp_path / "out"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "empty.yaml" in lines[0] and "map is empty" in lines[0], err


def test_the_particle_filter_localizer_takes_a_wheel_slip_out_of_the_odometry_it_filters(tmp_path):
    """Against glass the wheels turn while the body stands: the particle filter's estimate follows
    the wheels between its filter steps, so the navigator's scan check (not the wheel-slip check)
    watches it, and on a stuck event the slip is taken out of the odometry the filter is given."""
    from seeknav.cli.nav_trial import _make_localizer
    from seeknav.geometry import Pose2
    from seeknav.localization import watch_slip
    from seeknav.planning import Costmap, Navigator
    from seeknav.planning.navigator import ScanMotionCheck
    from seeknav.sim.scenario import load_scenario
    from seeknav.sim.simulator import Simulation

    scenario = load_scenario(write_room(tmp_path))
    sim = Simulation(scenario, seed=0)
    start = scenario.robot.start

    def scan_at(pose, stamp):
        return sim.robot.laser_spec.scan(sim.laser_ranges(pose), stamp=stamp)

    loc = _make_localizer("slam", scenario, slam_method="gmapping", seed=0)
    nav = Navigator(Costmap(read_map(write_room_map(tmp_path))))
    watch_slip(nav, loc)
    assert isinstance(nav.motion_check, ScanMotionCheck)
    loc.update(scan_at(start, 0.0), Pose2())
    slipped = Pose2(0.3, 0.0, 0.0)  # the wheels say 30 cm; the body did not move
    assert math.dist(loc.pose(slipped).translation, (start @ slipped).translation) < 1e-9
    loc.stuck(start, slipped)
    assert math.dist(loc.pose(slipped).translation, start.translation) < 1e-9
    # then the robot really drives 60 cm (past the filter's 0.5 m step also as its laser odometry
    # measures it): the filter step starts from where the robot stood
    moved = start @ Pose2(0.6, 0.0, 0.0)
    loc.update(scan_at(moved, 2.0), slipped @ Pose2(0.6, 0.0, 0.0))
    assert loc.slam.steps[-1].scan_index == 1  # a filter step, not an odometry carry-over
    assert math.dist(loc.pose(slipped @ Pose2(0.6, 0.0, 0.0)).translation, moved.translation) < 0.05


@pytest.mark.slow
def test_a_ros2_robot_drives_to_the_goals_in_real_time_without_ground_truth(tmp_path, capsys):
    """``--robot ros2`` against ``seeknav node robot --realtime`` (a robot without a camera) in
    its own process: one trial, judged by the robot's own estimate; its truth.json agrees."""
    import signal
    import subprocess
    import sys

    pytest.importorskip("zenoh")
    from seeknav.nodes.launch import free_port

    scenario, room_map = write_room(tmp_path), write_room_map(tmp_path)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    node = subprocess.Popen([sys.executable, "-m", "seeknav", "node", "robot", "--scenario", str(scenario),
                             "--seed", "1", "--realtime", "--duration", "300", "--peer", "--listen", endpoint,
                             "--out", str(tmp_path / "robot")], stderr=subprocess.PIPE, text=True)
    try:
        for line in node.stderr:
            if "running in real time" in line:
                break
        code, _, err = run(["--scenario", scenario, "--map", room_map, "--robot", "ros2", "--connect", endpoint,
                            "--goal-timeout", "90", "--out", tmp_path / "out"], capsys)
    finally:
        node.send_signal(signal.SIGTERM)
        node.wait(timeout=60)
    assert code == 0, err
    report = json.loads((tmp_path / "out" / "nav_trial.json").read_text())
    assert report["robot"] == "ros2" and report["ground_truth"] is None and len(report["trials"]) == 1
    goals = report["trials"][0]["goals"]
    assert [g["reached"] for g in goals] == [True, True]
    assert all("true_error_m" not in g for g in goals) and report["trials"][0]["bumps"] is None
    truth = json.loads((tmp_path / "robot" / "truth.json").read_text())
    _, x, y, _ = truth["truth_path"][-1]
    assert math.dist((x, y), (3.3, 2.0)) < 0.3  # the robot really is at the last goal


@pytest.mark.parametrize(("extra", "option"), [(["--robot", "ros2", "--trials", "3"], "--trials"),
                                               (["--robot", "ros2", "--surprise-obstacle"], "--surprise-obstacle"),
                                               (["--connect", "tcp/127.0.0.1:7447"], "--connect")])
def test_what_a_real_robot_cannot_do_exits_2_with_one_line(tmp_path, capsys, extra, option):
    code, _, err = run(["--scenario", write_room(tmp_path), "--out", tmp_path / "out", *extra], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and option in err
    assert not (tmp_path / "out").exists()
