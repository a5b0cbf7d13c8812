"""The gesturing agent (GA): detects known objects in RGB, plans where to point from, points."""
