# Paper set-up of Sec. VII-A (Figs. 12-15): the gesturer's 4 x 4 m workspace at 0.1 m with
# five objects (crosses in the paper's figures). The paper does not give the object
# coordinates; this layout keeps its character: a row of objects the gesturer can point
# over, mirror-symmetric about y = 2 m except for one object, so some targets have two
# equally good optima (north and south of the row). The observer stands in a corner and
# is only a no-go zone for the gesturer's planner.
name: paper_ga_5objects
description: "Gesture planning simulation of Sec. VII-A: 4 x 4 m, 0.1 m grid, five objects"
seed: 3
workspace: {x_min_m: 0.0, x_max_m: 4.0, y_min_m: 0.0, y_max_m: 4.0}
objects:
  - {symbol: cup,  shape: cylinder, size_m: [0.08, 0.08, 0.10], color_rgba: [0.1, 0.3, 0.9, 1.0], pose: {x_m: 1.2, y_m: 2.0}}
  - {symbol: ball, shape: sphere,   size_m: [0.10, 0.10, 0.10], color_rgba: [1.0, 0.8, 0.1, 1.0], pose: {x_m: 1.7, y_m: 2.0}}
  - {symbol: car,  shape: box,      size_m: [0.14, 0.07, 0.06], color_rgba: [0.9, 0.1, 0.1, 1.0], pose: {x_m: 2.2, y_m: 2.0}}
  - {symbol: duck, shape: mesh, mesh: duck.obj, size_m: [0.10, 0.08, 0.09], color_rgba: [1.0, 0.9, 0.0, 1.0], pose: {x_m: 2.7, y_m: 2.0}}
  - {symbol: box,  shape: box,      size_m: [0.10, 0.10, 0.10], color_rgba: [0.2, 0.7, 0.2, 1.0], pose: {x_m: 2.2, y_m: 2.6}}
gesturer:
  start: {x_m: 0.4, y_m: 0.4, yaw_rad: 0.0}
  known_symbols: [cup, ball, car, duck, box]
  planning_resolution_m: 0.1
observer:
  start: {x_m: 3.5, y_m: 3.5, yaw_rad: -2.356}
tasks: []
