"""Lab code: what the experimenter runs, never what a deployed agent imports.

Detector training and its rendering (``lab.gesturer_training``), the observer's calibration
(``lab.observer_calibration``), the speed and accuracy benchmarks (``lab.benches``) and the
paper's figures (``lab.figures``). Lab code may import every layer below it (agents,
world_sim, recordings, anchoring's process helpers); nothing below imports lab
(anchoring/architecture.py, tests/test_import_rules.py).
"""
