# A held-out scene for the landmark mission: a second notice printed on the same template as F1
# (the same frame, title and pictogram, other words: a decoy) hangs 1.3 m from it and comes
# into view first; F2 stands at about 50 degrees to the line of sight from F1; B is a small
# (0.4 m) square board on the way back; an office's furniture.
name: decoy
description: >-
  7 x 4.5 m office; F1 a 0.5 m notice with a look-alike notice (decor) 1.3 m away, F2 (leuven)
  at about 50 degrees to the line of sight from F1, B a 0.4 m board of shapes.
seed: 31

world:
  wall_height: 2.4
  walls:
    - {polyline: [[0, 0], [7, 0], [7, 4.5], [0, 4.5]], closed: true}
  boxes:
    - {center: [5.0, 4.15], size: [1.4, 0.6], height: 0.75}                # desk
    - {center: [6.7, 3.0], size: [0.5, 1.0], height: 1.6}                  # cabinet
    - {center: [4.5, 2.35], size: [0.45, 0.45], yaw_deg: 15, height: 0.45}  # chair
    - {center: [0.9, 4.1], size: [1.2, 0.5], height: 0.9}                  # sideboard
    - {center: [6.6, 0.35], size: [0.6, 0.5], height: 0.6}                 # bin

landmarks:
  - {name: F1, role: forward, texture: textures/notice.png, center: [3.6, 2.5], facing_deg: 200, width: 0.5, bottom: 0.3}
  - {name: lookalike, role: decor, texture: textures/notice-b.png, center: [3.0, 3.7], facing_deg: 223, width: 0.5, bottom: 0.3}
  - {name: F2, role: forward, texture: textures/leuven.png, center: [5.6, 1.0], facing_deg: 200, width: 0.6, bottom: 0.25}
  - {name: B, role: back, texture: textures/shapes.png, center: [2.0, 0.4], facing_deg: 30, width: 0.4, bottom: 0.3}

robot:
  kind: humanoid
  start: {x: 1.2, y: 2.0, theta_deg: 90}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}
