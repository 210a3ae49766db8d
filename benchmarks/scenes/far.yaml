# A held-out room for the landmark mission where every landmark is first seen 3.6-4.0 m away
# (F2 at the laser's reach: the robot walks closer before it can locate it).
name: far
description: >-
  8 x 5 m room; F1, F2 and B each first seen 3.6-4.0 m away.
seed: 9

world:
  wall_height: 2.4
  walls:
    - {polyline: [[0, 0], [8, 0], [8, 5], [0, 5]], closed: true}
  boxes:
    - {center: [2.0, 4.4], size: [1.5, 0.6], height: 0.8}     # sofa
    - {center: [7.7, 1.0], size: [0.5, 1.2], height: 1.6}     # shelf

landmarks:
  - {name: F1, role: forward, texture: boat.png, center: [4.7, 1.5], facing_deg: 165, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: textures/leuven.png, center: [7.6, 4.0], facing_deg: 217, width: 0.6, bottom: 0.25}
  - {name: B, role: back, texture: textures/blobs.png, center: [3.8, 2.9], facing_deg: 15, width: 0.6, bottom: 0.25}
  - {name: decor, role: decor, texture: textures/clutter.png, center: [0.05, 1.0], facing_deg: 0, width: 0.7, bottom: 0.6}

robot:
  kind: humanoid
  start: {x: 1.0, y: 2.5, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
