# The wheeled-robot study's lab: a cluttered 8 x 6 m room with tables, shelves and a glass
# partition, five goal points, and a target object (the OpenCV "box") to find.
name: lab-five-goals
description: >-
  Cluttered lab for the navigation trial (five goals) and the find-object mission
  (target: box).
seed: 11

world:
  wall_height: 2.5
  walls:
    - {polyline: [[0, 0], [8, 0], [8, 6], [0, 6]], closed: true}
    - {start: [3.0, 6.0], end: [3.0, 4.2]}             # a partition wall
    - {start: [5.5, 0.0], end: [5.5, 1.6]}             # a partition wall
    - {start: [5.5, 3.0], end: [5.5, 4.4], glass: true}  # glass: the camera sees it, the laser does not
  boxes:
    - {center: [1.5, 1.0], size: [1.4, 0.7], height: 0.75}            # table
    - {center: [4.0, 2.6], size: [1.2, 0.8], yaw_deg: 15, height: 0.75}  # table
    - {center: [7.5, 3.0], size: [0.5, 1.6], height: 1.8}             # shelf
    - {center: [1.2, 4.6], size: [0.6, 0.6], height: 0.5}             # crate
    - {center: [6.6, 5.5], size: [1.0, 0.5], height: 0.9}             # cabinet
    - {center: [4.3, 5.0], size: [0.4, 0.4], height: 1.0}             # pillar

landmarks:
  - {name: box, role: target, texture: box.png, center: [7.0, 1.2], facing_deg: 150, width: 0.5, bottom: 0.15}
  - {name: poster-bikes, role: decor, texture: bikes.png, center: [0.05, 3.0], facing_deg: 0, width: 0.8, bottom: 0.9}
  - {name: poster-graf, role: decor, texture: graf.png, center: [4.6, 5.95], facing_deg: -90, width: 0.7, bottom: 0.8}

goals:
  - [2.2, 2.4]
  - [6.5, 2.2]
  - [6.8, 4.6]
  - [2.0, 5.3]
  - [4.2, 0.9]

robot:
  kind: differential
  start: {x: 0.8, y: 2.6, theta_deg: 0}
  radius: 0.22
  laser: {model: urg-04lx, height: 0.3, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: wheeled, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {max_speed: 0.4, max_turn_rate: 1.2}

# What `seeknav sim` drives when no mission runs: a loop through the room.
script:
  - {forward: 1.2}
  - {turn_deg: -30}
  - {forward: 1.8}
  - {turn_deg: 30}
  - {forward: 1.6}
  - {turn_deg: 90}
  - {forward: 1.9}
  - {turn_deg: 90}
  - {forward: 2.5}
  - {turn_deg: 360}
