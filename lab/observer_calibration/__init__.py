"""Calibration experiments for the observer's perception (paper Sec. V-B, Figs. 4-6).

Not pure: these drive the world simulator (world_sim.World, pybullet) directly, in-process,
as an experimenter would drive a lab. Ground truth is used here to score trials, never by
the perception code being scored.
"""
