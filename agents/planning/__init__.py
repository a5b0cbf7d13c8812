"""Pure planning library shared by both agents: grids, motion costs, success models, planners."""
