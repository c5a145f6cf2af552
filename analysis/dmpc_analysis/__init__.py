"""dmpcsim analysis: plots and reports from dmpcsim's SQLite files only.

Run logs (``dmpcsim run --db run.sqlite``, schema in docs/EVENTLOG.md) and sweep results
(``DIR/results.sqlite`` from ``dmpcsim sweep``, docs/SWEEPS.md). Nothing here reads the
scenario files or calls the simulator.
"""

# The pandas loaders (issue #28), imported on first use: `from dmpc_analysis import load_run`.
_LOADERS = ("load_run", "load_sweep", "load_channel", "Run", "Sweep")


def __getattr__(name):
    if name in _LOADERS:
        from . import loaders
        return getattr(loaders, name)
    raise AttributeError(name)
