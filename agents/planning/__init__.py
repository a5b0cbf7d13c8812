"""Pure planning library shared by both agents: grids, motion costs, success models, planners.

Nothing is imported here (so ``anchoring --help`` stays fast); import the modules:

- ``grid``: GridSpec, Disc, OccupancyGrid, build_occupancy (maps are (ny, nx) arrays)
- ``lattice``: MotionParams, motion_field (single-source time-optimal search, eq 5)
- ``pointing``: the vMF pointing success model (eq 3)
- ``objective``: the expected-time objective (eqs 4, 6-8), local-minimum counting
- ``gesture_plan``: PointingParams, plan_pointing -> PointingPlan (the gesturer)
- ``detection_gp``: trials files, synthetic trials, fit/save/load of P(D | d, alpha)
- ``fov``: FOV overlap (eq 12), build_fov_table -> FovTable
- ``observation_plan``: ObservationParams, try_plan_observation -> ObservationPlan | NoPlan
  (eq 13); plan_observation raises instead of returning NoPlan

The scenario adapters, figures, benchmark and their commands are lab code (lab/figures,
lab/benches). See docs/planning.md.
"""
