"""Campaigns: many whole sessions, one row per task, reports with intervals (``anchoring campaign``).

- ``spec``: what a campaign runs (families, seeds, planners), checked before anything starts
- ``session_job``: one session on a worker (generate the scenario, SessionRunner, rows)
- ``extract``: what the summary lacks, read from the session's MCAP recording
- ``rows``: the row schema and the Parquet files (one per session, atomically written)
- ``runner``: the Dask client (embedded LocalCluster or ``--scheduler``), progress, resume, stop
- ``stats``: Wilson intervals, paired differences with bootstrap intervals
- ``report``: report.json, report.md and plots from the rows
- ``compare``: paired planner comparison, reliability diagram, predicted against simulated time
- ``bench``: ``anchoring bench campaign``
- ``cli``: the ``anchoring campaign`` commands
"""
