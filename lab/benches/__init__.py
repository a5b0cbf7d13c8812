"""`anchoring bench TARGET`: speed and accuracy benchmarks, each measured against a baseline in
the same run (cli.py lists them)."""
