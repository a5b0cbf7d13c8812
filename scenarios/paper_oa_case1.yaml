# Paper set-up of Sec. VII-B (Figs. 16-19), case 1: the observer starts top-left.
# 6 x 6 m at 0.15 m, the gesturer at the centre facing +x with a no-go buffer, three
# objects inside its 61 deg / 1.5 m field of view (the paper gives no coordinates; these
# are ours). The observer starts facing the gesturer (the paper does not say).
name: paper_oa_case1
description: "Gesture observation simulation of Sec. VII-B, case 1 (observer starts top-left)"
seed: 1
workspace: {x_min_m: -3.0, x_max_m: 3.0, y_min_m: -3.0, y_max_m: 3.0}
objects:
  - {symbol: car,  shape: box,      size_m: [0.14, 0.07, 0.06], color_rgba: [0.9, 0.1, 0.1, 1.0], pose: {x_m: 0.8, y_m: 0.0}}
  - {symbol: cup,  shape: cylinder, size_m: [0.08, 0.08, 0.10], color_rgba: [0.1, 0.3, 0.9, 1.0], pose: {x_m: 1.1, y_m: 0.35}}
  - {symbol: ball, shape: sphere,   size_m: [0.10, 0.10, 0.10], color_rgba: [1.0, 0.8, 0.1, 1.0], pose: {x_m: 1.2, y_m: -0.4}}
gesturer:
  start: {x_m: 0.0, y_m: 0.0, yaw_rad: 0.0}
  known_symbols: [car, cup, ball]
  planning_resolution_m: 0.1
observer:
  start: {x_m: -2.55, y_m: 2.55, yaw_rad: -0.785}
  planning_resolution_m: 0.15
tasks: []
