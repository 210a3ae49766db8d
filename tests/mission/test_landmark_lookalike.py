"""A look-alike poster beside a landmark is not taken for it at arrival."""

from __future__ import annotations

import cv2
import numpy as np

from seeknav.assets import texture_path
from seeknav.sim import load_scenario

# an office where a look-alike of F1 (graf.png with its right half from bikes.png) hangs 1.3 m
# from F1 and comes into view first as the robot turns right from its start
SCENE = """
name: look-alike
seed: 31
world:
  wall_height: 2.4
  walls:
    - {polyline: [[0, 0], [7, 0], [7, 4.5], [0, 4.5]], closed: true}
  boxes:
    - {center: [5.0, 4.15], size: [1.4, 0.6], height: 0.75}
    - {center: [6.7, 3.0], size: [0.5, 1.0], height: 1.6}
landmarks:
  - {name: F1, role: forward, texture: graf.png, center: [3.6, 2.5], facing_deg: 200, width: 0.5, bottom: 0.3}
  - {name: lookalike, role: decor, texture: graf-b.png, center: [3.0, 3.7], facing_deg: 223, width: 0.5, bottom: 0.3}
  - {name: F2, role: forward, texture: boat.png, center: [5.6, 1.0], facing_deg: 180, width: 0.6, bottom: 0.25}
  - {name: B, role: back, texture: bikes.png, center: [2.0, 0.4], facing_deg: 30, width: 0.5, bottom: 0.3}
robot:
  kind: humanoid
  start: {x: 1.2, y: 2.0, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
"""


def test_the_arrival_at_a_look_alike_is_not_taken_for_the_landmark(run_landmark_mission, tmp_path):
    graf = cv2.imread(str(texture_path("graf.png")), cv2.IMREAD_GRAYSCALE)
    bikes = cv2.resize(cv2.imread(str(texture_path("bikes.png")), cv2.IMREAD_GRAYSCALE), graf.shape[::-1])
    fake = graf.copy()
    fake[:, graf.shape[1] // 2:] = bikes[:, graf.shape[1] // 2:]
    cv2.imwrite(str(tmp_path / "graf-b.png"), fake)
    (tmp_path / "scene.yaml").write_text(SCENE)
    mission, _, sim, _ = run_landmark_mission(load_scenario(tmp_path / "scene.yaml"), 1, max_time=90.0)
    refused = [e for e in mission.trace if e.event == "look-alike-refused" and e.detail.startswith("F1")]
    assert refused  # the robot walked up to the look-alike (seen first), looked at it closely, refused it
    # and then found F1 itself: reached where it truly is, its estimate there, not at the look-alike
    assert "F1" in mission.visited
    estimate = mission.latest_estimates()["F1"].position
    assert np.linalg.norm(estimate - sim.world.poster("F1").center[:2]) < 0.15
    truth = sim.truth.trajectory()
    stamps = np.array([t.stamp for t in truth])
    arrival = next(a for a in mission.arrivals if a["landmark"] == "F1")
    pose = truth[int(np.argmin(np.abs(stamps - arrival["t"])))].map_T_base
    assert abs(np.linalg.norm(sim.world.poster("F1").center[:2] - pose.translation) - 0.30) <= 0.10
