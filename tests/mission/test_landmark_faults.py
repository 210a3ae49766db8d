"""The landmark mission under injected faults: broken frames and lost scans are waited out,
a dead sensor ends the run with a clear reason."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.mission.landmark import LINES, LandmarkMissionConfig, frame_is_informative
from seeknav.sim import parse_scenario
from seeknav.sim.scenario import scenario_path


def nao_with(faults: str):
    text = scenario_path("nao-three-landmarks").read_text()
    return parse_scenario(text + "faults:\n" + "".join(f"  {line}\n" for line in faults.splitlines()))


def test_black_and_overexposed_frames_are_not_informative():
    rng = np.random.default_rng(0)
    black = np.clip(rng.normal(0, 2, (480, 640)), 0, 255).astype(np.uint8)
    white = np.clip(255 - np.abs(rng.normal(0, 2, (480, 640))), 0, 255).astype(np.uint8)
    wall = np.clip(rng.normal(158, 2, (480, 640)), 0, 255).astype(np.uint8)
    dim = np.clip(rng.normal(25, 2, (480, 640)), 0, 255).astype(np.uint8)
    assert not frame_is_informative(black) and not frame_is_informative(white)
    assert frame_is_informative(wall) and frame_is_informative(dim)
    half = black.copy()
    half[:, 320:] = wall[:, 320:]  # half the view still shows something
    assert frame_is_informative(half)


def test_bad_frames_and_lost_scans_are_waited_out(run_landmark_mission):
    run = run_landmark_mission
    scenario = nao_with("laser: {drop_prob: 0.2}\ncamera: {black_prob: 0.15, overexposed_prob: 0.1}")
    mission, speaker, sim, _ = run(scenario, 7)
    faults = sim.truth.faults()
    assert faults["black_frames"] > 5 and faults["overexposed_frames"] > 5 and faults["dropped_scans"] > 50
    assert mission.status == "succeeded" and mission.visited == ["F1", "F2", "B"]
    # every black or overexposed frame the mission was given was skipped, none read as "no object"
    skipped = [e for e in mission.trace if e.event == "frame-skipped"]
    assert len(skipped) == mission.skipped_frames > 0
    said = [u.text for u in speaker.log]
    clean, clean_speaker, _, _ = run(nao_with("laser: {drop_prob: 0.0}"), 7)
    assert said.count(LINES["no_object"]) <= [u.text for u in clean_speaker.log].count(LINES["no_object"]) + 1


def test_a_dead_camera_ends_the_mission_with_the_reason(run_landmark_mission):
    run = run_landmark_mission
    config = LandmarkMissionConfig(walk_drift_deg_per_m=3.0, sensor_timeout=3.0)
    mission, speaker, sim, _ = run(nao_with("camera: {black_prob: 1.0}"), 1, max_time=60.0, config=config)
    assert mission.status == "failed"
    assert speaker.log[-1].text == LINES["sensor_failed"]
    reason = [e for e in mission.trace if e.event == "sensor-failed"]
    assert len(reason) == 1 and "camera" in reason[0].detail
    assert 3.0 < sim.time < 4.0
    assert LINES["no_object"] not in [u.text for u in speaker.log]  # it never claimed to see nothing


def test_a_dead_laser_ends_the_mission_with_the_reason(run_landmark_mission):
    run = run_landmark_mission
    config = LandmarkMissionConfig(walk_drift_deg_per_m=3.0, sensor_timeout=2.0)
    mission, speaker, sim, _ = run(nao_with("laser: {drop_prob: 1.0}"), 1, max_time=60.0, config=config)
    assert mission.status == "failed" and speaker.log[-1].text == LINES["sensor_failed"]
    assert "laser" in [e for e in mission.trace if e.event == "sensor-failed"][0].detail


def test_timeouts_are_validated():
    with pytest.raises(ValueError):
        LandmarkMissionConfig(sensor_timeout=0)


def test_isolated_returns_are_not_confirmed():
    from seeknav.mission.landmark import confirmed_returns
    from seeknav.sensors.laser import LaserScan

    ranges = np.full(40, 2.0)
    ranges[5] = 0.6  # a short echo in the middle of the wall
    ranges[20:23] = 0.9  # a real object: three beams that agree
    ranges[30] = 1.2  # an echo next to a dropout
    ranges[31] = np.inf
    ranges[35], ranges[36] = 0.0, np.nan  # invalid readings
    scan = LaserScan(ranges, angle_min=-0.1, angle_increment=0.00614, range_min=0.02, range_max=4.0)
    ok = confirmed_returns(scan)
    assert ok.dtype == bool and ok.shape == ranges.shape
    assert not ok[[5, 30, 31, 35, 36]].any()
    assert ok[20:23].all() and ok[4] and ok[6] and ok[29] and ok[32]
    assert ok.sum() == 35
    # the geometry decides, not the beam index: the same wall seen from farther still holds
    assert confirmed_returns(scan.with_ranges(np.where(np.isfinite(ranges) & (ranges > 0), 3.9, ranges)))[[5, 20]].all()


@pytest.mark.parametrize("seed", [0, 1])
def test_spurious_echoes_neither_block_the_way_nor_fake_an_arrival(run_landmark_mission, seed):
    """2 % of beams short spurious echoes (a dozen in every scan). Taken at face value they made
    nearly every corridor ahead look blocked, so the robot found no way around F1's poster and
    pushed against its edge while odometry "walked" on to F2 (seed 0: 916 blocked steps, F2
    "reached" 2.55 m away). Filtered for the corridor check alone, they were still the only
    returns along the bearing of B beyond the laser's reach and put B within the safe distance
    (seed 1: "arrived" 4.2 m away). Returns that no neighbouring beam confirms are dropped from
    the scan the mission reads. The arrivals are judged by the laser's distance to the board,
    and that distance is the honest one: at all six arrivals of both seeds it is the robot's
    true distance to the poster's centre within 3 mm (seed 0 stopped 0.37 m from B with the
    laser saying 0.369, not 0.30: the estimate, not the laser, was off, and the arrival now
    walks the difference when the laser says more than half the tolerance)."""
    mission, _, sim, _ = run_landmark_mission(nao_with("laser: {spurious_prob: 0.02}"), seed, max_time=150.0)
    assert sim.truth.faults()["spurious_beams"] > 5000
    assert mission.status == "succeeded" and mission.visited == ["F1", "F2", "B"]
    assert sim.truth.bumps() == 0
    truth = sim.truth.trajectory()
    stamps = np.array([t.stamp for t in truth])
    assert [a["landmark"] for a in mission.arrivals] == ["F1", "F2", "B"]
    for arrival in mission.arrivals:
        pose = truth[int(np.argmin(np.abs(stamps - arrival["t"])))].map_T_base
        centre = sim.world.poster(arrival["landmark"]).center
        true_distance = math.hypot(centre[0] - pose.x, centre[1] - pose.y)
        # the laser's board distance, which the arrival is judged by, is the true one: the
        # echoes neither shorten it nor fake it (the fault this guards against put B 4.2 m away)
        assert abs(arrival["laser_distance_m"] - true_distance) <= 0.02
        # and it stopped at the safe distance for real: within half the tolerance by the laser
        # (an arrival settles there when it can walk the difference), within the tolerance by
        # the truth
        assert abs(arrival["laser_distance_m"] - 0.30) <= 0.5 * mission.config.arrival_tolerance + 1e-9
        assert abs(true_distance - 0.30) <= mission.config.arrival_tolerance
