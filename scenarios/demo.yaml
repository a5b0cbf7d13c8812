# The demo: a NAO-like gesturer (GA), a YouBot-like observer (OA), six objects on the floor.
# From the GA's start the red toy car and the yellow duck lie almost on one pointing ray, so
# the GA has to move before it points. The OA's tasks: fetch the car, let the experimenter
# shuffle the objects, fetch the car again (by its stored model, without a gesture).
# Format: docs/scenarios.md.
name: demo
description: NAO-like GA and YouBot-like OA anchor "car" among six objects; then a shuffle and a second pick-up.
seed: 7
rate: max
tick_hz: 20.0
workspace: {x_min_m: -2.0, x_max_m: 2.0, y_min_m: -2.0, y_max_m: 2.0}
objects:
  - symbol: car
    shape: toy_car
    size_m: [0.18, 0.10, 0.09]
    color_rgba: [0.85, 0.07, 0.07, 1.0]
    pose: {x_m: 0.0, y_m: 0.0, yaw_rad: 0.4}
  - symbol: duck
    shape: mesh
    mesh: duck.obj
    mesh_rpy_rad: [1.5708, 0.0, 0.0]
    size_m: [0.15, 0.12, 0.13]
    color_rgba: [0.95, 0.82, 0.10, 1.0]
    pose: {x_m: 0.10, y_m: 0.24, yaw_rad: -0.5}
  - symbol: mug
    shape: mesh
    mesh: objects/mug.obj
    size_m: [0.12, 0.14, 0.12]
    color_rgba: [0.10, 0.30, 0.85, 1.0]
    pose: {x_m: 0.6, y_m: -0.5, yaw_rad: 0.0}
  - symbol: teddy
    shape: mesh
    mesh: teddy2_VHACD_CHs.obj
    mesh_rpy_rad: [1.5708, 0.0, 0.0]
    size_m: [0.18, 0.16, 0.22]
    color_rgba: [0.55, 0.33, 0.15, 1.0]
    pose: {x_m: 0.8, y_m: 0.6, yaw_rad: -1.57}
  - symbol: ball
    shape: sphere
    size_m: [0.12, 0.12, 0.12]
    color_rgba: [0.10, 0.70, 0.20, 1.0]
    pose: {x_m: -0.4, y_m: -0.7, yaw_rad: 0.0}
  - symbol: block
    shape: box
    size_m: [0.12, 0.12, 0.15]
    color_rgba: [0.55, 0.20, 0.70, 1.0]
    pose: {x_m: 1.2, y_m: -0.1, yaw_rad: 0.3}
gesturer:
  agent_id: gesturer
  start: {x_m: -1.6, y_m: -0.2, yaw_rad: 0.0}
  known_symbols: [car, duck, mug, teddy, ball, block]
observer:
  agent_id: observer
  start: {x_m: 1.5, y_m: -1.5, yaw_rad: 2.36}
positioning: {rate_hz: 10.0, sigma_xy_m: 0.02, sigma_yaw_rad: 0.035}
tasks:
  - {action: pick_up, symbol: car}
  - {action: shuffle, seed_offset: 1}
  - {action: pick_up, symbol: car}
