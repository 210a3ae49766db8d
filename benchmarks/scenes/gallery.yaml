# A held-out scene for the landmark mission: a long narrow gallery (10 x 2.6 m) with four
# doorways (two into a side hall, two into alcoves), two pillars and a bench below the laser's
# beam that leave 0.7 m gaps, boards at 50-55 degrees to the line of sight (F2 a small 0.4 m
# one), and faults the other scenes do not have: slipping feet, a laser sector blocked by the
# mount, motion blur while turning and overexposed frames.
name: gallery
description: >-
  10 x 2.6 m gallery with four doorways, two pillars and a low bench; F1 (notice) at about
  55 degrees, F2 a 0.4 m board (blobs) at about 50 degrees, B (clutter) on the way back;
  foot slip, a blind laser sector, motion blur and overexposed frames.
seed: 33

world:
  wall_height: 2.6
  walls:
    # the gallery, its doorways as gaps (north: 2.0-2.9 and 5.4-6.3; south: 2.4-3.3 and 8.4-9.3)
    - {polyline: [[2.4, 0], [0, 0], [0, 2.6], [2.0, 2.6]]}
    - {polyline: [[2.9, 2.6], [5.4, 2.6]]}
    - {polyline: [[6.3, 2.6], [10, 2.6], [10, 0], [9.3, 0]]}
    - {polyline: [[8.4, 0], [3.3, 0]]}
    # the side hall behind the north doorways, the alcoves behind the south ones
    - {polyline: [[0, 2.6], [0, 5.2], [10, 5.2], [10, 2.6]]}
    - {polyline: [[2.0, 0], [2.0, -1.5], [3.7, -1.5], [3.7, 0]]}
    - {polyline: [[8.0, 0], [8.0, -1.8], [9.8, -1.8], [9.8, 0]]}
  boxes:
    - {center: [3.2, 1.0], size: [0.3, 0.3], height: 2.6}     # pillar
    - {center: [6.0, 1.75], size: [0.3, 0.3], height: 2.6}    # pillar
    - {center: [6.4, 0.22], size: [1.8, 0.45], height: 0.45}  # bench (below the beam)
    - {center: [4.0, 4.6], size: [1.6, 0.8], height: 0.75}    # table in the side hall

landmarks:
  - {name: F1, role: forward, texture: textures/notice.png, center: [4.2, 2.2], facing_deg: 250, width: 0.6, bottom: 0.25}
  - {name: F2, role: forward, texture: textures/blobs.png, center: [7.6, 0.55], facing_deg: 110, width: 0.4, bottom: 0.3}
  - {name: B, role: back, texture: textures/clutter.png, center: [4.6, 0.45], facing_deg: 20, width: 0.6, bottom: 0.25}
  - {name: decor, role: decor, texture: bikes.png, center: [9.95, 1.3], facing_deg: 180, width: 0.7, bottom: 0.7}

robot:
  kind: humanoid
  start: {x: 1.0, y: 1.3, theta_deg: 180}
  radius: 0.18
  laser: {model: urg-04lx, height: 0.56, range_noise: 0.01, dropout_prob: 0.002}
  camera: {model: nao, rate_hz: 5, noise_sigma: 2.0, lighting_sigma: 0.05}
  motion: {step_period: 0.4, max_step_x: 0.06, drift_deg_per_m: 3.0}

faults:
  laser: {blind_sector_deg: [-75, -60]}
  camera: {overexposed_prob: 0.05, motion_blur_px: 6}
  motion: {wheel_slip_prob: 0.05, slip_scale: 0.3}
