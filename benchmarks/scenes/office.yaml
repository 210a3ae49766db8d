# A held-out scene for find-object: two rooms joined by a 1 m door, desks, a cabinet, a glass
# pane in the second room, and the target on a new texture in the far corner of the second.
name: office
description: >-
  Two 4 x 4 m offices joined by a door; the target (a new texture) is in the second one,
  behind a glass pane the laser does not see.
seed: 13

world:
  wall_height: 2.5
  walls:
    - {polyline: [[0, 0], [8.5, 0], [8.5, 4], [0, 4]], closed: true}
    - {start: [4.2, 0.0], end: [4.2, 1.5]}
    - {start: [4.2, 2.5], end: [4.2, 4.0]}
    - {start: [5.6, 2.9], end: [5.6, 4.0], glass: true}
  boxes:
    - {center: [1.5, 3.4], size: [1.2, 0.6], height: 0.75}    # desk
    - {center: [6.5, 0.4], size: [1.2, 0.6], height: 0.75}    # desk
    - {center: [8.2, 3.2], size: [0.5, 1.0], height: 1.8}     # cabinet
    - {center: [2.8, 1.0], size: [0.5, 0.5], height: 0.5}     # crate

landmarks:
  - {name: target, role: target, texture: textures/leuven.png, center: [8.45, 1.8], facing_deg: 180, width: 0.5, bottom: 0.15}
  - {name: poster, role: decor, texture: graf.png, center: [0.05, 2.0], facing_deg: 0, width: 0.7, bottom: 0.8}

robot:
  kind: differential
  start: {x: 1.0, y: 1.0, theta_deg: 0}
  radius: 0.22
  laser: {model: urg-04lx, height: 0.3, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: wheeled, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {max_speed: 0.4, max_turn_rate: 1.2}
