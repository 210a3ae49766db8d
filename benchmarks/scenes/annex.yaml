# A held-out scene for find-object: the target hangs in an annex reached only through a narrow
# (0.8 m) door, first seen through it from 4-5 m away; three glass panes (a glass office front
# in line with the partition, a free-standing screen, a panel in the annex); slipping wheels.
name: annex
description: >-
  6 x 5 m room and a 3.5 x 5 m annex behind a partition at x = 6 with a 0.8 m door (y 2.1-2.9)
  and a glass front (y 3.6-5.0); a glass screen in the room and a glass panel in the annex;
  the target (blobs, 0.45 m) on the annex's far wall; wheel slip.
seed: 35

world:
  wall_height: 2.6
  walls:
    - {polyline: [[0, 0], [9.5, 0], [9.5, 5], [0, 5]], closed: true}
    - {start: [6.0, 0.0], end: [6.0, 2.1]}
    - {start: [6.0, 2.9], end: [6.0, 3.6]}
    - {start: [6.0, 3.6], end: [6.0, 5.0], glass: true}
    - {start: [2.5, 3.2], end: [3.7, 3.8], glass: true}
    - {start: [7.4, 3.3], end: [7.4, 4.5], glass: true}
  boxes:
    - {center: [1.0, 4.5], size: [1.4, 0.7], height: 0.75}    # table
    - {center: [4.6, 0.35], size: [1.2, 0.5], height: 0.9}    # sideboard
    - {center: [3.8, 2.0], size: [0.5, 0.5], height: 0.5}     # crate
    - {center: [8.9, 4.5], size: [0.8, 0.6], height: 1.2}     # cabinet in the annex
    - {center: [7.6, 0.5], size: [1.0, 0.6], height: 0.75}    # desk in the annex

landmarks:
  - {name: target, role: target, texture: textures/blobs.png, center: [9.45, 2.3], facing_deg: 180, width: 0.45, bottom: 0.15}
  - {name: poster, role: decor, texture: textures/shapes.png, center: [0.05, 2.0], facing_deg: 0, width: 0.6, bottom: 0.7}

robot:
  kind: differential
  start: {x: 1.0, y: 1.6, theta_deg: 90}
  radius: 0.22
  laser: {model: urg-04lx, height: 0.3, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: wheeled, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {max_speed: 0.4, max_turn_rate: 1.2}

faults:
  motion: {wheel_slip_prob: 0.05, slip_scale: 0.3}
