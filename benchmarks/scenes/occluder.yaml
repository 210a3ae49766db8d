# The shipped landmark room with a pillar standing 0.5 m in front of F2, a little to one side:
# the camera sees the poster around it, the laser hits the pillar for part of the outline.
# A decor poster hangs by the door.
name: occluder
description: >-
  nao-three-landmarks with a pillar in front of F2 (an occluder the laser sees within the
  poster's outline) and a decor poster.
seed: 3

world:
  wall_height: 2.2
  walls:
    - {polyline: [[0, 0], [6, 0], [6, 4], [0, 4]], closed: true}
  boxes:
    - {center: [3.0, 0.35], size: [1.2, 0.5], height: 0.75}
    - {center: [5.55, 0.6], size: [0.7, 0.9], yaw_deg: 0, height: 0.9}
    - {center: [1.6, 3.65], size: [1.0, 0.5], height: 0.75}
    - {center: [4.33, 1.43], size: [0.12, 0.12], height: 1.2}   # the pillar before F2

landmarks:
  - {name: F1, role: forward, texture: graf.png, center: [2.6, 2.7], facing_deg: 200, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: boat.png, center: [4.7, 1.1], facing_deg: 145, width: 0.6, bottom: 0.25}
  - {name: B,  role: back,    texture: bikes.png, center: [0.25, 1.4], facing_deg: 0, width: 0.6, bottom: 0.25}
  - {name: decor, role: decor, texture: textures/leuven.png, center: [5.95, 2.6], facing_deg: 180, width: 0.7, bottom: 0.6}

robot:
  kind: humanoid
  start: {x: 0.9, y: 2.0, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
