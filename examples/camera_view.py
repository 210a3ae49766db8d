"""Render what the wheeled robot's camera sees from a few poses in the lab, and where the
target poster should appear by projection.

    python examples/camera_view.py   # writes camera_view.png
"""

import cv2
import numpy as np

from seeknav.geometry import Pose2
from seeknav.sim import Simulation, load_scenario

scenario = load_scenario("lab-five-goals")
sim = Simulation(scenario, seed=1)
camera = scenario.robot.camera.camera
target = scenario.world.posters_with_role("target")[0]
views = []
for pose in (Pose2(5.0, 2.0, -0.3), Pose2(4.5, 1.2, 0.0), Pose2(6.0, 2.2, -0.6)):
    image = cv2.cvtColor(sim.render(pose), cv2.COLOR_GRAY2BGR)
    corners, in_front = camera.project_world(target.corners(), pose)
    if in_front.all():
        cv2.polylines(image, [corners.round().astype(np.int32)], True, (0, 0, 255), 2)
    views.append(cv2.resize(image, (512, 384)))
cv2.imwrite("camera_view.png", np.hstack(views))
print("wrote camera_view.png: the red outline is the target's projection (drawn even where a wall hides it)")
