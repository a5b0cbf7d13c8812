"""Lab code: what the experimenter runs to train, calibrate, measure and compare the system,
never what a deployed agent imports.

- ``lab.families``: scenario families, generated from a seed (``anchoring scenarios``)
- ``lab.campaign``: Monte-Carlo campaigns of whole sessions, their rows, reports, planner
  comparisons and the campaign benchmark (``anchoring campaign``, ``anchoring bench campaign``)
- ``lab.gesturer_training``: the gesturer's detector training and its rendering
- ``lab.observer_calibration``: the observer's calibration (gesture trials, GP, object models)
- ``lab.benches``: the speed and accuracy benchmarks (``anchoring bench ...``)
- ``lab.figures``: the paper's planning figures

Lab code may import every layer below it (agents, world_sim, recordings, anchoring's process
helpers); nothing below imports lab (anchoring/architecture.py, tests/test_import_rules.py).
Nothing is imported here (so ``anchoring --help`` stays fast).
"""
