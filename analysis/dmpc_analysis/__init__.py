"""dmpcsim analysis: plots and reports from dmpcsim's SQLite files only.

Run logs (``dmpcsim run --db run.sqlite``, schema in docs/EVENTLOG.md) and sweep results
(``DIR/results.sqlite`` from ``dmpcsim sweep``, docs/SWEEPS.md). Nothing here reads the
scenario files or calls the simulator.

    from dmpc_analysis import load_run, load_sweep, plot_trajectories, plot_sweep
    run = load_run("run.sqlite")          # pandas DataFrames, read on first use
    plot_trajectories(run, ax=ax)         # draws into your Axes, returns it

(analysis/README.md, "Loading results as DataFrames".)
"""

__version__ = "0.5.0"  # the event-log schema version it reads is logfile.SCHEMA_VERSION

# Imported on first use, so that `import dmpc_analysis` (and the report) need not import
# pandas or matplotlib: `from dmpc_analysis import load_run`.
_LOADERS = ("load_run", "load_sweep", "load_channel", "Run", "Sweep")
_RUN_PLOTS = ("plot_trajectories", "plot_theta", "plot_min_distance", "plot_max_phi", "plot_residuals", "plot_fates",
              "plot_comm_graph", "plot_channel")
_SWEEP_PLOTS = ("plot_sweep",)
_ERRORS = ("LogError", "MissingFileError", "SchemaVersionError")
__all__ = list(_LOADERS + _RUN_PLOTS + _SWEEP_PLOTS + _ERRORS)


def __getattr__(name):
    import importlib
    for names, module in ((_LOADERS, "loaders"), (_RUN_PLOTS, "run_plots"), (_SWEEP_PLOTS, "sweep_plots"),
                          (_ERRORS, "logfile")):
        if name in names:
            return getattr(importlib.import_module(f".{module}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
