# The L-shaped held-out room with no forward landmark visible; other textures than the shipped scene,
# free-standing boards at 10-30 degrees to the line of sight, furniture and a decor poster.
name: l-room-blind
description: >-
  l-room with the forward landmarks' boards turned to face the walls: nothing to find, the
  robot must give up after a full turn.
seed: 5

world:
  wall_height: 2.2
  walls:
    - {polyline: [[0, 0], [7, 0], [7, 3], [3.5, 3], [3.5, 6], [0, 6]], closed: true}
  boxes:
    - {center: [5.3, 0.3], size: [1.0, 0.5], height: 0.75}    # table along the south wall
    - {center: [5.6, 2.7], size: [0.5, 0.5], height: 0.6}     # crate by the inner wall
    - {center: [1.0, 5.6], size: [1.2, 0.6], height: 0.9}     # cabinet in the arm

landmarks:
  - {name: F1, role: forward, texture: textures/leuven.png, center: [4.2, 0.45], facing_deg: 330, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: textures/blobs.png, center: [6.7, 2.0], facing_deg: 25, width: 0.6, bottom: 0.25}
  - {name: B, role: back, texture: textures/clutter.png, center: [2.5, 1.8], facing_deg: 0, width: 0.6, bottom: 0.25}
  - {name: decor, role: decor, texture: graf.png, center: [0.05, 4.5], facing_deg: 0, width: 0.7, bottom: 0.6}

robot:
  kind: humanoid
  start: {x: 1.2, y: 1.2, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
