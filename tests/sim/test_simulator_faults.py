"""Fault injection in the simulator: each fault of a scenario's ``faults`` section has the
observable effect it promises, at the rate it promises, and a seed repeats it exactly."""

from __future__ import annotations

import math
import textwrap

import cv2
import numpy as np
import pytest

from seeknav.errors import ConfigError
from seeknav.geometry import Pose2
from seeknav.sim import Simulation, load_scenario, parse_scenario
from seeknav.sim.scenario import Faults

CORRIDOR = """\
name: corridor
seed: 1
world:
  walls:
    - {start: [-1, -1], end: [20, -1]}
    - {start: [-1, 1], end: [20, 1]}
    - {start: [3, -1], end: [3, 1]}
robot:
  kind: differential
  start: {x: 0, y: 0, theta_deg: 0}
  laser: {range_noise: 0.0, dropout_prob: 0.0}
  camera: null
"""


def with_faults(text: str, faults: str) -> str:
    return text + "faults:\n" + textwrap.indent(textwrap.dedent(faults), "  ")


def nao_with(faults: str, *, clean_camera: bool = False) -> Simulation:
    from seeknav.sim.scenario import scenario_path

    text = scenario_path("nao-three-landmarks").read_text()
    if clean_camera:
        text = text.replace("noise_sigma: 2.0, lighting_sigma: 0.05", "noise_sigma: 0.0, lighting_sigma: 0.0")
    return Simulation(parse_scenario(with_faults(text, faults)), seed=3)


def scans(sim: Simulation, n: int) -> list:
    out = []
    for _ in range(n):
        sim.robot.step(0.1)
        out.append(sim.robot.latest_scan())
    return out


def test_no_faults_section_means_no_faults():
    assert load_scenario("nao-three-landmarks").faults == Faults()
    assert not Faults().any


def test_dropped_scans_come_back_as_none_at_the_rate():
    sim = Simulation(parse_scenario(with_faults(CORRIDOR, "laser: {drop_prob: 0.1}")), seed=4)
    got = [sim.robot.latest_scan(), *scans(sim, 1000)]  # the scan at t = 0, then one per 0.1 s
    lost = sum(s is None for s in got)
    assert 70 <= lost <= 130  # 1001 scans, p = 0.1: 100 +- 3 sigma
    assert sim.truth.faults()["dropped_scans"] == lost
    assert all(s.stamp == pytest.approx(0.1 * i) for i, s in enumerate(got) if s is not None)


def test_blind_sector_reads_zero_and_nothing_else_does():
    sim = Simulation(parse_scenario(with_faults(CORRIDOR, "laser: {blind_sector_deg: [30, 60]}")))
    scan = sim.robot.latest_scan()
    a = np.degrees(scan.angles)
    inside = (a >= 30) & (a <= 60)
    assert inside.sum() > 40
    assert np.all(scan.ranges[inside] == 0.0)
    assert np.all(scan.ranges[~inside] != 0.0)
    assert not scan.valid_mask()[inside].any()  # 0 is the URG's error code: no point there


def test_blind_sector_may_wrap_behind_the_scanner():
    sim = Simulation(parse_scenario(with_faults(CORRIDOR, "laser: {blind_sector_deg: [100, 260]}")))
    scan = sim.robot.latest_scan()
    a = np.degrees(scan.angles)
    behind = np.abs(a) >= 100
    assert behind.any() and np.all(scan.ranges[behind] == 0.0)
    assert np.all(scan.ranges[~behind] != 0.0)


def test_spurious_reflections_are_short_of_the_truth():
    text = with_faults(CORRIDOR, "laser: {spurious_prob: 0.05}")
    sim = Simulation(parse_scenario(text), seed=2)
    clean = Simulation(parse_scenario(CORRIDOR)).robot.latest_scan().ranges
    ranges = sim.robot.latest_scan().ranges
    changed = ranges != clean
    assert 0.02 < changed.mean() < 0.09
    spec = sim.robot.laser_spec
    true = np.where(np.isfinite(clean), clean, spec.range_max)
    assert np.all(ranges[changed] >= spec.range_min) and np.all(ranges[changed] <= true[changed])
    assert sim.truth.faults()["spurious_beams"] == changed.sum()


def test_black_and_overexposed_frames():
    sim = nao_with("camera: {black_prob: 0.3, overexposed_prob: 0.3}")
    means = []
    for _ in range(100):
        sim.robot.step(0.2)
        frame = sim.robot.latest_image()
        means.append(float(frame.image.mean()))
    means = np.array(means)
    black, white = means < 5, means > 240
    counts = sim.truth.faults()
    assert black.sum() == counts["black_frames"] and white.sum() == counts["overexposed_frames"]
    assert 15 <= black.sum() <= 45 and 15 <= white.sum() <= 45
    assert np.all((means[~black & ~white] > 40) & (means[~black & ~white] < 200))  # the others are normal


def test_a_black_frame_is_all_near_zero():
    sim = nao_with("camera: {black_prob: 1.0}")
    sim.robot.step(0.2)
    image = sim.robot.latest_image().image
    assert image.shape == (480, 640) and image.dtype == np.uint8
    assert image.max() <= 12 and image.mean() < 2


def test_motion_blur_smears_along_x_only_while_turning():
    def frame(turning: bool, blur: float):
        sim = nao_with(f"camera: {{motion_blur_px: {blur}}}", clean_camera=True)
        sim.robot.command_step(Pose2(0.0, 0.0, math.radians(-60 if turning else 0)))
        sim.robot.step(0.5)
        return sim.robot.latest_image().image.astype(float), sim

    still, sim = frame(False, 40)
    assert "blurred_frames" not in sim.truth.faults()
    assert np.array_equal(still, frame(False, 0)[0])  # standing still: no blur
    turning, sim = frame(True, 40)
    assert sim.truth.faults()["blurred_frames"] == 1
    sharp, _ = frame(True, 0)  # the same view (same seed, same pose), without the fault
    assert np.abs(turning - sharp).mean() > 1
    # a horizontal streak of about 40 px/(rad/s) * 0.87 rad/s (20 deg per 0.4 s step)
    along_x = {k: np.abs(turning - cv2.blur(sharp, (k, 1), borderType=cv2.BORDER_REPLICATE)).mean()
               for k in range(25, 46)}
    k = min(along_x, key=along_x.get)
    assert along_x[k] < 1.0
    along_y = np.abs(turning - cv2.blur(sharp, (1, k), borderType=cv2.BORDER_REPLICATE)).mean()
    assert along_y > 3 * along_x[k]


def test_wheel_slip_moves_odometry_but_not_the_body():
    text = with_faults(CORRIDOR, "motion: {wheel_slip_prob: 1.0}")
    sim = Simulation(parse_scenario(text), seed=1)
    sim.robot.command_velocity(0.3, 0.0)
    for _ in range(20):
        sim.robot.step(0.1)
    assert sim.robot.odometry().odom_T_base.x > 0.3
    assert sim.truth.pose().x == pytest.approx(0.0, abs=1e-9)
    half = Simulation(parse_scenario(with_faults(CORRIDOR, "motion: {wheel_slip_prob: 1.0, slip_scale: 0.5}")),
                      seed=1)
    half.robot.command_velocity(0.3, 0.0)
    for _ in range(20):
        half.robot.step(0.1)
    assert half.truth.pose().x == pytest.approx(0.5 * half.robot.odometry().odom_T_base.x, rel=0.1)


def test_kidnap_moves_the_truth_but_not_odometry():
    text = with_faults(CORRIDOR, "motion: {kidnap_at_s: 1.0, kidnap_to: {x: 2.0, y: 0.5, theta_deg: 90}}")
    sim = Simulation(parse_scenario(text))
    sim.robot.step(0.9)
    assert sim.truth.pose() == Pose2(0.0, 0.0, 0.0)
    sim.robot.step(0.2)
    assert sim.truth.pose() == Pose2(2.0, 0.5, math.pi / 2)
    assert sim.robot.odometry().odom_T_base.distance_to(Pose2.identity()) < 1e-9  # it stood still
    assert sim.truth.faults() == {"kidnaps": 1}
    # the laser sees the new place: the wall at y = 1 is 0.5 m ahead
    scan = sim.robot.latest_scan()
    ahead = np.argmin(np.abs(scan.angles))
    assert scan.ranges[ahead] == pytest.approx(0.5, abs=1e-6)


def test_moved_landmark_appears_at_its_new_place():
    from seeknav.sim.scenario import scenario_path

    text = scenario_path("nao-three-landmarks").read_text()
    faulty = parse_scenario(with_faults(text, "world: {move_landmark: {name: F1, at_s: 1.0, to: [2.0, 1.2]}}"))
    sim = Simulation(faulty)
    old = sim.world.poster("F1")
    look = Pose2(1.0, 1.2, 0.0)  # looking along y = 1.2 towards the new place
    front = np.argmin(np.abs(sim.robot.laser_spec.angles()))
    before = sim.laser_ranges(look)[front]
    image_before = sim.render(look, rng=np.random.default_rng(0))
    sim.robot.step(1.1)
    moved = sim.world.poster("F1")
    assert sim.truth.faults() == {"landmarks_moved": 1}
    assert np.allclose(moved.center[:2], (2.0, 1.2)) and moved.facing_angle == pytest.approx(old.facing_angle)
    assert moved.width == pytest.approx(old.width) and moved.top == pytest.approx(old.top)
    assert sim.truth.landmarks("forward")[0] is moved
    assert sim.scenario.world.poster("F1") is old  # the scenario keeps the original
    # the laser hits its board 1 m ahead (it faces 200 deg: the board is oblique to the beam)
    after = sim.laser_ranges(look)[front]
    assert before > 1.5 and after == pytest.approx(1.0, abs=0.05)
    # the camera sees the texture there: the image changed in the middle
    image_after = sim.render(look, rng=np.random.default_rng(0))
    middle = np.s_[200:280, 280:360]
    assert np.abs(image_after[middle].astype(int) - image_before[middle]).mean() > 10
    # nothing at the old place any more
    at_old = Pose2(old.center[0] - 1.0, old.center[1], 0.0)
    assert sim.laser_ranges(at_old)[front] > 1.2


def test_faults_repeat_with_the_seed():
    faults = """\
    laser: {drop_prob: 0.2, spurious_prob: 0.02}
    camera: {black_prob: 0.2, overexposed_prob: 0.1}
    motion: {wheel_slip_prob: 0.2, slip_scale: 0.3}
    """

    def run(seed):
        sim = nao_with(faults)
        sim = Simulation(sim.scenario, seed=seed)
        sim.robot.command_velocity(0.1, 0.3)
        got = []
        for _ in range(30):
            sim.robot.step(0.1)
            s, f = sim.robot.latest_scan(), sim.robot.latest_image()
            got.append((None if s is None else s.ranges.sum(), None if f is None else int(f.image.sum())))
        return got, sim.truth.pose(), sim.truth.faults()

    assert run(5) == run(5)
    assert run(5) != run(6)


BAD = [
    ("laser: {drop_prob: 1.5}", "faults.laser.drop_prob", "must be <= 1"),
    ("laser: {blind_sector_deg: [60, 30]}", "faults.laser.blind_sector_deg", "start < end"),
    ("laser: {blind_sector_deg: [1, x]}", "faults.laser.blind_sector_deg", "2 numbers"),
    ("laser: {drop: 0.1}", "faults.laser.drop", "unknown field"),
    ("camera: {black_prob: 0.6, overexposed_prob: 0.6}", "faults.camera.overexposed_prob", "<= 1"),
    ("camera: {motion_blur_px: -1}", "faults.camera.motion_blur_px", ">= 0"),
    ("motion: {kidnap_at_s: 3}", "faults.motion.kidnap_to", "missing"),
    ("motion: {kidnap_to: {x: 1, y: 0}}", "faults.motion.kidnap_at_s", "missing"),
    ("motion: {kidnap_at_s: 3, kidnap_to: {x: 3, y: 0}}", "faults.motion.kidnap_to", "overlaps"),
    ("motion: {kidnap_at_s: 3, kidnap_to: {x: 20000.0, y: 0}}", "faults.motion.kidnap_to.x", "beyond"),
    ("world: {move_landmark: {name: F1, at_s: 3, to: [1, 0]}}", "faults.world.move_landmark", "no landmark"),
    ("gremlins: 3", "faults.gremlins", "unknown field"),
    ("laser: 0.1", "faults.laser", "expected a mapping"),
]


@pytest.mark.parametrize("faults, field, words", BAD)
def test_malformed_faults_name_the_field(tmp_path, faults, field, words):
    path = tmp_path / "bad.yaml"
    path.write_text(with_faults(CORRIDOR, faults))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}:")
    assert f": {field}: " in message and words in message


def test_moving_an_unknown_landmark_is_an_error():
    from seeknav.sim.scenario import scenario_path

    text = with_faults(scenario_path("nao-three-landmarks").read_text(),
                       "world: {move_landmark: {name: F9, at_s: 3, to: [1, 1]}}")
    with pytest.raises(ConfigError, match=r"faults\.world\.move_landmark\.name: must be one of F1, F2, B"):
        parse_scenario(text, source="nao.yaml")
