# The humanoid paper's scene: a NAO with a URG-04LX on its head in a 6 x 4 m room, two
# forward landmarks that are not in line, and one back landmark near the start. The robot
# starts turned away from the first landmark, so it must turn right to find it; turning
# right from the start it meets F1 before F2, and F2 faces the place where it stops at F1.
name: nao-three-landmarks
description: >-
  NAO landmark mission: forward landmarks F1 and F2 (not in line), back landmark B;
  the robot starts facing away from F1.
seed: 7

world:
  wall_height: 2.2
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 4], [0, 4]], closed: true}
  boxes:                       # furniture along the walls: corners and lines for the laser map
    - {center: [3.0, 0.35], size: [1.2, 0.5], height: 0.75}
    - {center: [5.55, 0.6], size: [0.7, 0.9], yaw_deg: 0, height: 0.9}
    - {center: [1.6, 3.65], size: [1.0, 0.5], height: 0.75}

landmarks:
  - {name: F1, role: forward, texture: graf.png, center: [2.6, 2.7], facing_deg: 200, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: boat.png, center: [4.7, 1.1], facing_deg: 145, width: 0.6, bottom: 0.25}
  - {name: B,  role: back,    texture: bikes.png, center: [0.25, 1.4], facing_deg: 0, width: 0.6, bottom: 0.25}

robot:
  kind: humanoid
  start: {x: 0.9, y: 2.0, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}

# What `seeknav sim` drives when no mission runs: look around, walk past F1 towards F2.
script:
  - {turn_deg: -120}
  - {forward: 1.2}
  - {turn_deg: 45}
  - {forward: 1.0}
  - {wait: 1.0}
