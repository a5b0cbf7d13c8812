"""Scenario families generated from a seed (``anchoring scenarios generate|families``).

- ``catalog``: the six known objects (the demo's) and the unknown ones (walls, boxes, look-alikes)
- ``placement``: seeded rejection placement of bounding circles
- ``families``: the families, one draw function each
- ``plausible``: checks beyond the loader's (every object has a reachable pick pose)
- ``generate``: (family, seed) -> the scenario file's text, the same bytes every time
- ``cli``: the ``anchoring scenarios`` commands

docs/scenarios.md describes every family with a snapshot of one instance.
"""
