"""Lab code: instruments that run, measure and compare the system, never part of a robot.

- ``lab.families``: scenario families, generated from a seed (``anchoring scenarios``)
- ``lab.campaign``: Monte-Carlo campaigns of whole sessions, their rows, reports, planner
  comparisons and the campaign benchmark (``anchoring campaign``, ``anchoring bench campaign``)

Nothing is imported here (so ``anchoring --help`` stays fast).
"""
