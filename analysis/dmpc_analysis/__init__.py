"""dmpcsim analysis: plots and reports from dmpcsim's SQLite files only.

Run logs (``dmpcsim run --db run.sqlite``, schema in docs/EVENTLOG.md) and sweep results
(``DIR/results.sqlite`` from ``dmpcsim sweep``, docs/SWEEPS.md). Nothing here reads the
scenario files or calls the simulator.
"""
