"""What both the figures (run_plots.py) and the viewer (replay.py) read of a run log:
the validated open (logfile.py), the run's metadata, its level, its curve, and the names
and colours of its message fates and kinds, from the log's own `fates` and
`message_kinds` tables (docs/EVENTLOG.md), so that a fate added to the simulator shows
in the report and the viewer without a list to update here.
"""
import numpy as np

from . import logfile

SCHEMA_VERSION = logfile.SCHEMA_VERSION  # eventlog::kSchemaVersion: the column names read here (theta1_m_s, ...)


def open_log(path):
    """The log, validated and read-only (logfile.open_log: every check of issue #30)."""
    return logfile.open_log(path)


def load_summary(text):
    """run.summary_json as a dict, counts as ints (protobuf's JSON writes 64-bit integers
    as strings)."""
    return logfile.parse_summary("summary_json", text)


def log_level(db):
    """What the log keeps (run.db_level; docs/EVENTLOG.md, "Log levels"): full, states or
    summary. A log written before levels existed is full."""
    return logfile.run_row(db)["db_level"]  # checked by logfile.check_run


LEVELS = ["summary", "states", "full"]  # each keeps what the ones before it keep


class LevelError(ValueError):
    """An analysis that the log's level cannot serve; names the level it needs."""


def require_level(db, needed, what):
    level = log_level(db)
    if LEVELS.index(level) < LEVELS.index(needed):
        levels = " or ".join(f"'{x}'" for x in LEVELS[LEVELS.index(needed):])
        raise LevelError(f"{what} needs a log of level {levels}, but this log is of level '{level}' "
                         f"(dmpcsim run --db-level; docs/EVENTLOG.md, \"Log levels\")")
    return level


NAME_CHARS = 80  # a scenario name in titles and tables: a 200 KB one must not make a 2-million-pixel figure


def run_info(db):
    run = logfile.run_row(db)  # validated by logfile.check_run
    name, seed, status, fp, events = (run[k] for k in ("scenario_name", "seed", "status", "fingerprint", "events"))
    robots = db.execute("SELECT robot, x0_m, y0_m, radius_m FROM robots ORDER BY robot").fetchall()
    return {
        "scenario": logfile.clip(name or "", NAME_CHARS), "seed": seed, "status": status, "fingerprint": fp, "events": events,
        "summary": run["summary"],
        "robots": len(robots), "radius_m": robots[0][3] if robots else float("nan"),
        "start": [(r[1], r[2]) for r in robots],
        "level": log_level(db),
    }


def field_grid(db):
    rows = db.execute("SELECT ix, iy, x_m, y_m, phi FROM field_grid ORDER BY iy, ix").fetchall()
    if not rows:
        return None
    nx = max(r[0] for r in rows) + 1
    ny = max(r[1] for r in rows) + 1
    a = np.array(rows, dtype=float)
    return a[:, 2].reshape(ny, nx), a[:, 3].reshape(ny, nx), a[:, 4].reshape(ny, nx)




# Colours of the fates the simulator has today; any other name the log's fates table
# lists gets one of OTHER_COLORS, by its code, so that it shows (docs/VIEWER.md).
FATE_COLORS = {"delivered": "#2e9e3e", "out_of_range": "#a0a0a0", "random_loss": "#e0201b", "burst_loss": "#b0179c",
               "link_down": "#7a4a12", "node_down": "#ff6f00", "queue_full": "#d4a000", "decode_error": "#00838f"}
OTHER_COLORS = ["#5e35b1", "#c2185b", "#00897b", "#6d4c41", "#3949ab", "#f4511e", "#7cb342", "#546e7a"]


def fate_names(db):
    """{code: name} of the log's fates table, by code (delivered 0, out_of_range 1, ...)."""
    return dict(db.execute("SELECT fate, name FROM fates ORDER BY fate").fetchall())


def kind_names(db):
    """{code: name} of the log's message_kinds table, by code."""
    return dict(db.execute("SELECT kind, name FROM message_kinds ORDER BY kind").fetchall())


def fate_color(name, db=None, code=None):
    """The colour of a fate: its own if the simulator had it when this was written, else
    one of OTHER_COLORS by its code in the log's fates table."""
    if name in FATE_COLORS:
        return FATE_COLORS[name]
    if code is None and db is not None:
        code = next((c for c, n in fate_names(db).items() if n == name), None)
    return OTHER_COLORS[(code or 0) % len(OTHER_COLORS)]
