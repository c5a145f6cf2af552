"""The one way the analysis opens a file it did not write: a run log or sweep results.

A log may come from elsewhere (issue #30): damaged, hand-edited or hostile. Everything
here treats it as untrusted input and raises LogError, a one-line message that names the
file (and the table, column and row of a bad value), before anything reads a figure's
data from it. What is checked, in order (docs/RELIABILITY.md, "Reading logs you did not
write"):

1. the path: a regular file (a FIFO, directory, device or socket is refused from its
   os.stat, before it is opened: opening a FIFO would block), readable, not empty;
2. its header: SQLite's magic, the application_id of a dmpcsim log;
3. the tables and columns the analysis reads, with their declared types, against
   eventlog/schema.sql (plain tables: no virtual table, no generated column);
4. the run row: present, schema version, status, level and origin known;
5. every value the analysis reads: its type and its range (robot ids below the robot
   count, codes in the fates and message_kinds tables, finite numbers, valid JSON).

The connection is read-only (URI mode=ro; immutable=1 when the file is in rollback mode
with no -wal beside it, so that nothing is written or locked), with trusted_schema off,
size limits, and a progress handler that bounds the work of each query and lets SIGINT
and SIGTERM end the process (Interrupted, exit status 130). The log's own views are never
read: the views of eventlog/schema.sql are created as TEMP views on the connection, and
SQLite resolves an unqualified name in the temp schema first, so `messages`,
`trajectories`, ... are always our SQL over the log's base tables.
"""
import errno
import json
import os
import pathlib
import re
import signal
import sqlite3
import stat

APPLICATION_ID = 0x444D5043  # "DMPC", eventlog::kApplicationId
SCHEMA_VERSION = 5           # eventlog::kSchemaVersion: the column names read here
STATUSES = ("running", "finished", "interrupted", "failed")
LEVELS = ("full", "states", "summary")
ORIGINS = ("run", "network-from-log", "live")
MAX_ROBOTS = 100_000         # more than any scenario the simulator runs (the swarm has 1000)
MAX_T_NS = 10 ** 6 * 10 ** 9  # 10^6 simulated seconds: fates_data allocates a bin per second
MAX_CYCLE = 10 ** 8
MAX_ITERATION = 10_000       # admm.n_max; replay.py allocates cycles x robots x iterations
MAX_CELLS = 50_000_000       # of any dense array the report builds from a log's counts
MAX_ABS = 1e300              # |any REAL value|: finite (SQLite keeps an infinity, and a NaN as NULL)
MAX_GRID = 1000              # field_grid is 81 x 81
MAX_VALUE_BYTES = 64 << 20   # SQLITE_LIMIT_LENGTH: the longest string or blob read
PROGRESS_STEP = 10_000       # VM instructions between progress-handler calls
SWEEP_TABLES = ("sweep", "axes", "axis_values", "metrics", "runs", "combinations", "pooled")

HERE = pathlib.Path(__file__).resolve().parent


class LogError(ValueError):
    """Bad input: one line, naming the file. report.py prints it and exits with 2."""


class MissingFileError(LogError, FileNotFoundError):
    """The path does not exist (or a directory on it does not): a LogError for the report,
    and a FileNotFoundError (errno ENOENT, filename) for Python code that expects one."""

    def __init__(self, path, message):
        super().__init__(message)
        self.errno, self.strerror, self.filename = errno.ENOENT, os.strerror(errno.ENOENT), str(path)

    def __str__(self):
        return self.args[0]


class SchemaVersionError(LogError):
    """A dmpcsim log of another schema version; names both versions (.log_version, the
    log's; .expected_version, the one this analysis reads)."""

    def __init__(self, path, log_version):
        self.log_version, self.expected_version = log_version, SCHEMA_VERSION
        super().__init__(f"{path}: event-log schema version {clip(repr(log_version), 20)}, this analysis reads version "
                         f"{SCHEMA_VERSION} (docs/EVENTLOG.md); re-run the scenario to get a current log")


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived: the process ends with 130 (not an error of the log)."""


# ---- signals and bounded work --------------------------------------------------------

_signalled = []


def _on_signal(signum, frame):
    _signalled.append(signum)
    raise Interrupted()


def install_signal_handlers():
    """SIGINT and SIGTERM raise Interrupted, in Python code and (through the progress
    handler, which SQLite calls every PROGRESS_STEP instructions) inside a query."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _on_signal)


class _Budget:
    """Aborts a statement that runs more than `limit` VM instructions (a recursive view, a
    join that explodes), and any statement once a signal has arrived."""

    def __init__(self, limit):
        self.limit = limit
        self.used = 0

    def __call__(self):
        if _signalled:
            return 1
        self.used += PROGRESS_STEP
        return 1 if self.used > self.limit else 0


class Connection:
    """A read-only sqlite3 connection whose statements each get a bounded budget of work.
    execute() and the cursors it returns turn SQLite's errors into LogError."""

    def __init__(self, raw, path, budget):
        self._raw = raw
        self.path = path
        self.run = None  # the validated run row (open_log)
        self._budget = budget

    def execute(self, sql, params=()):
        self._budget.used = 0
        try:
            return _Cursor(self._raw.execute(sql, params), self)
        except sqlite3.Error as e:
            raise self.error(e, sql)

    def error(self, e, sql=""):
        if _signalled:
            return Interrupted()
        if self._budget.used > self._budget.limit:
            return LogError(f"{self.path}: a query ran longer than its bounded work "
                            f"({self._budget.limit:.3g} SQLite instructions); the log is damaged or hostile")
        return LogError(f"{self.path}: cannot read it ({one_line(e, 200)}); truncated or corrupt?")

    def close(self):
        self._raw.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Cursor:
    def __init__(self, cur, conn):
        self._cur = cur
        self._conn = conn

    def _call(self, f, *a):
        try:
            return f(*a)
        except sqlite3.Error as e:
            raise self._conn.error(e)

    def fetchone(self):
        return self._call(self._cur.fetchone)

    def fetchall(self):
        return self._call(self._cur.fetchall)

    def __iter__(self):
        return self

    def __next__(self):
        return self._call(self._cur.__next__)

    @property
    def description(self):
        return self._cur.description


# ---- the path and the header ---------------------------------------------------------

def _kind_of_mode(mode):
    for test, what in [(stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")]:
        if test(mode):
            return what
    return "not a regular file"


def check_path(path, what="an event log"):
    """The file's first 100 bytes (SQLite's header), after refusing anything that is not a
    readable, non-empty regular file. Nothing but a regular file is opened."""
    try:
        st = os.stat(path)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise LogError(f"{path}: a loop of symbolic links, not {what}")
        if e.errno == errno.EACCES:
            raise LogError(f"{path}: permission denied")
        if e.errno in (errno.ENOENT, errno.ENOTDIR):
            raise MissingFileError(path, f"{path}: no such file")
        raise LogError(f"{path}: cannot read it ({e.strerror})")
    if not stat.S_ISREG(st.st_mode):
        raise LogError(f"{path}: {_kind_of_mode(st.st_mode)}, not {what}")
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except PermissionError:
        raise LogError(f"{path}: permission denied")
    except OSError as e:
        raise LogError(f"{path}: cannot read it ({e.strerror})")
    if not head:
        raise LogError(f"{path}: is empty, not {what}")
    if len(head) < 100 or not head.startswith(b"SQLite format 3\0"):
        raise LogError(f"{path}: not an SQLite file, not {what}")
    return head, st.st_size


def application_id(head):
    return int.from_bytes(head[68:72], "big")


def readonly_uri(path, immutable=False):
    """The read-only URI of a file: its path percent-encoded (a '#' or '%' in a file name
    is part of the name, not of the URI's syntax)."""
    return pathlib.Path(path).resolve().as_uri() + "?mode=ro" + ("&immutable=1" if immutable else "")


def connect(path, head, size):
    """A hardened read-only connection (module docstring)."""
    # immutable=1 (no locks, no -shm) only when no other writer can matter: rollback mode
    # (header bytes 18, 19 = 1) and no WAL file. A WAL-mode log (a run still writing, or one
    # that crashed) is read through its WAL, as SQLite does, with its committed batches.
    immutable = head[18] == 1 and head[19] == 1 and not os.path.exists(f"{path}-wal")
    try:
        raw = sqlite3.connect(readonly_uri(path, immutable), uri=True, check_same_thread=False)
    except sqlite3.Error as e:
        raise LogError(f"{path}: cannot open it ({e})")
    if hasattr(raw, "setlimit"):  # Python 3.11
        for limit, value in [("SQLITE_LIMIT_LENGTH", MAX_VALUE_BYTES), ("SQLITE_LIMIT_SQL_LENGTH", 1 << 20),
                             ("SQLITE_LIMIT_COLUMN", 500), ("SQLITE_LIMIT_EXPR_DEPTH", 200),
                             ("SQLITE_LIMIT_COMPOUND_SELECT", 20), ("SQLITE_LIMIT_ATTACHED", 0),
                             ("SQLITE_LIMIT_FUNCTION_ARG", 16), ("SQLITE_LIMIT_LIKE_PATTERN_LENGTH", 1000),
                             ("SQLITE_LIMIT_TRIGGER_DEPTH", 1), ("SQLITE_LIMIT_VARIABLE_NUMBER", 100)]:
            if hasattr(sqlite3, limit):
                raw.setlimit(getattr(sqlite3, limit), value)
    # A statement's work: far more than any query of the report needs on a log of this size
    # (they scan each table a few times), far less than an endless view.
    budget = _Budget(limit=2 * 10 ** 8 + 2000 * size)
    raw.set_progress_handler(budget, PROGRESS_STEP)
    conn = Connection(raw, path, budget)
    # (query_only goes on once our TEMP views exist: mode=ro already keeps the file as it is)
    for pragma in ("trusted_schema = OFF", "cell_size_check = ON", "mmap_size = 0"):
        conn.execute(f"PRAGMA {pragma}").fetchall()
    return conn


# ---- the schema ----------------------------------------------------------------------

def _schema_file():
    """eventlog/schema.sql: of $DMPC_SOURCE_DIR, else the copy that `pip install ./analysis`
    put into the package (analysis/setup.py), else of the source tree around analysis/."""
    candidates = [pathlib.Path(r) / "eventlog" / "schema.sql" for r in (os.environ.get("DMPC_SOURCE_DIR"),) if r]
    candidates += [HERE / "schema.sql", HERE.parents[1] / "eventlog" / "schema.sql"]
    for f in candidates:
        if f.is_file():
            return f
    raise LogError("eventlog/schema.sql: not found beside the analysis (it reads the schema from the source tree, "
                   "or from the copy that pip install ./analysis puts into the package)")


_SCHEMA = None


def schema():
    """(statements of eventlog/schema.sql before its indexes, {table: [(column, type, notnull)]},
    [(view name, its CREATE VIEW statement)]), from an in-memory database that ran them."""
    global _SCHEMA
    if _SCHEMA is None:
        text = re.split(r"^-- @indexes\s*$", _schema_file().read_text(encoding="utf-8"), flags=re.M)[0]
        stmts, cur = [], ""
        for line in text.splitlines(keepends=True):
            cur += line
            if sqlite3.complete_statement(cur):
                stmts.append(cur.strip())
                cur = ""
        mem = sqlite3.connect(":memory:")
        for s in stmts:
            mem.execute(s)
        tables = {t: [(c[1], c[2].upper(), bool(c[3])) for c in mem.execute(f"PRAGMA table_info('{t}')")]
                  for (t,) in mem.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        views = mem.execute("SELECT name, sql FROM sqlite_master WHERE type = 'view' ORDER BY rowid").fetchall()
        mem.close()
        _SCHEMA = (stmts, tables, views)
    return _SCHEMA


# Columns a log of version 5 may lack: added without a version change (docs/EVENTLOG.md).
OPTIONAL_COLUMNS = {("run", "origin"), ("run", "db_level")}


def check_tables(conn, expected):
    """Each table of `expected` ({table: [(column, type, notnull)]}) is a plain table of the
    file with those columns and declared types."""
    path = conn.path
    master = {name: (typ, sql or "") for typ, name, sql in conn.execute("SELECT type, name, sql FROM sqlite_master")}
    for table, cols in expected.items():
        if table not in master:
            raise LogError(f"{path}: has no table {table}; not a complete dmpcsim event log (docs/EVENTLOG.md)")
        typ, sql = master[table]
        if typ != "table" or not re.match(r"\s*CREATE\s+TABLE\b", sql, re.I):
            raise LogError(f"{path}: {table} is not a plain table (a {typ}: {sql[:60]!r}...); not a dmpcsim event log")
        have = {}
        for c in conn.execute(f"SELECT name, type, hidden FROM pragma_table_xinfo('{table}')"):
            if c[2]:
                raise LogError(f"{path}: table {table}, column {c[0]}: a generated or hidden column; "
                               "not a dmpcsim event log")
            have[c[0]] = (c[1] or "").upper()
        for name, decl, _ in cols:
            if name not in have:
                if (table, name) in OPTIONAL_COLUMNS:
                    continue
                raise LogError(f"{path}: table {table} has no column {name}; not a dmpcsim event log of "
                               f"schema version {SCHEMA_VERSION}")
            if have[name] != decl:
                raise LogError(f"{path}: table {table}, column {name} is declared {have[name] or 'without a type'}, "
                               f"not {decl}")


def create_views(conn):
    """The views of eventlog/schema.sql as TEMP views, which shadow the log's own."""
    for name, sql in schema()[2]:
        conn.execute(re.sub(r"^\s*CREATE\s+VIEW\b", "CREATE TEMP VIEW", sql, flags=re.I))


# ---- values --------------------------------------------------------------------------

def _type_ok(col, sqltype, notnull):
    t = {"INTEGER": "'integer'", "REAL": "'real', 'integer'", "TEXT": "'text'", "BLOB": "'blob'"}[sqltype]
    ok = f"typeof({col}) IN ({t}{'' if notnull else ', ' + repr('null')})"
    if sqltype == "REAL":
        ok += f" AND ({col} IS NULL OR abs({col}) <= {MAX_ABS})"
    return ok


def _first_bad(conn, table, key, checks):
    """The first row of `table` that fails one of `checks` [(column, SQL condition that
    holds for a good value)], as LogError naming the table, column and row."""
    if not checks:
        return
    case = " ".join(f"WHEN NOT coalesce({cond}, 0) THEN {i}" for i, (_, cond) in enumerate(checks))
    row = conn.execute(f"SELECT k, bad FROM (SELECT {key} AS k, CASE {case} END AS bad FROM {table}) "
                       "WHERE bad IS NOT NULL LIMIT 1").fetchone()
    if row is not None:
        col = checks[row[1]][0]
        value = conn.execute(f"SELECT quote({col}) FROM {table} WHERE {key} IS ? LIMIT 1", (row[0],)).fetchone()
        shown = clip(str(value[0]) if value else "?", 40)
        raise LogError(f"{conn.path}: table {table}, column {col}, row {key} = {row[0]}: bad value {shown} "
                       f"({_WHY.get(col, 'wrong type or out of range')})")


_WHY = {"robot": "not a robot of the robots table", "src": "not a robot of the robots table",
        "dst": "not a robot of the robots table", "peer": "not a robot of the robots table",
        "fate": "not a fate of the fates table", "kind": "not a kind of the message_kinds table",
        "decisions": "not a JSON array of [robot, fate] pairs"}

# Range conditions beyond the declared type; {n} is the robot count.
_RANGE = {
    "robot": "BETWEEN 0 AND {n} - 1", "src": "BETWEEN 0 AND {n} - 1", "dst": "BETWEEN 0 AND {n} - 1",
    "t_ns": f"BETWEEN 0 AND {MAX_T_NS}", "cycle": f"BETWEEN 0 AND {MAX_CYCLE}",
    "iteration": f"BETWEEN 0 AND {MAX_ITERATION}", "delay_ns": f"BETWEEN 0 AND {MAX_T_NS}",
    "size_bytes": "BETWEEN 0 AND 1000000000", "tx_seq": ">= 0", "event_seq": ">= 0",
    "ix": f"BETWEEN 0 AND {MAX_GRID}", "iy": f"BETWEEN 0 AND {MAX_GRID}",
    "radius_m": f"> 0 AND radius_m <= {MAX_ABS}",
}
# Codes that must be listed in the log's own tables.
_CODES = {("broadcasts", "kind"): "message_kinds", ("arrivals", "fate"): "fates", ("edge_counts", "fate"): "fates"}
_KEYS = {"run": "id", "robots": "robot", "field_grid": "ix || ',' || iy", "message_kinds": "kind", "fates": "fate",
         "records": "seq", "broadcasts": "event_seq", "arrivals": "event_seq", "states": "event_seq",
         "admm": "event_seq", "edge_counts": "rowid", "topology": "rowid"}
# The record kinds the analysis reads from `records`, and their integer fields' ranges.
_RECORD_FIELDS = {"a": ("cycle.begin", "cycle.end", "theta.apply", "msg.stale"),
                  "b": ("cycle.begin", "theta.apply", "msg.stale")}
# (column, kind, condition) of the channel's records: channel.sample (robot, a = cycle, b =
# busy_ns, c = frames_sent, d = frames_collided, v0 = busy_fraction, v1 = rx_lost_to_traffic)
# and air.frame (robot = sender, a = message id, b = label, c = start, t_ns = end, d =
# bytes_on_air, v0 backoff_slots, v1 reached, v2 lost_to_traffic).
_COUNT = "BETWEEN 0 AND 1000000000"
_CHANNEL_FIELDS = [
    ("robot", "channel.sample", "robot IS NOT NULL"),
    ("a", "channel.sample", f"typeof(a) = 'integer' AND a BETWEEN 0 AND {MAX_CYCLE}"),
    ("b", "channel.sample", f"typeof(b) = 'integer' AND b BETWEEN 0 AND {MAX_T_NS}"),
    ("c", "channel.sample", f"typeof(c) = 'integer' AND c {_COUNT}"),
    ("d", "channel.sample", f"typeof(d) = 'integer' AND d {_COUNT}"),
    ("v0", "channel.sample", "v0 >= 0"),
    ("v1", "channel.sample", f"v1 {_COUNT}"),
    ("robot", "air.frame", "robot IS NOT NULL"),
    ("a", "air.frame", "typeof(a) = 'integer' AND a >= 0"),
    ("b", "air.frame", f"typeof(b) = 'integer' AND b >= 0 AND (b >> 16) & 4294967295 <= {MAX_CYCLE} "
                       f"AND b & 65535 <= {MAX_ITERATION} AND (b >> 56) & 255 IN (SELECT kind FROM message_kinds)"),
    ("c", "air.frame", "typeof(c) = 'integer' AND c BETWEEN 0 AND t_ns"),
    ("d", "air.frame", f"typeof(d) = 'integer' AND d {_COUNT}"),
    ("v0", "air.frame", f"v0 {_COUNT}"),
    ("v1", "air.frame", f"v1 {_COUNT}"),
    ("v2", "air.frame", f"v2 {_COUNT}"),
]


def check_values(conn, tables, n):
    for table, cols in tables.items():
        if table == "run":
            continue
        have = {c[0] for c in conn.execute(f"SELECT name FROM pragma_table_info('{table}')")}
        checks = []
        for name, decl, notnull in cols:
            if name not in have:
                continue
            cond = _type_ok(name, decl, notnull)
            rng = _RANGE.get(name)
            # (robots.robot defines the range; records' robot may be NULL and is checked below)
            if rng and not (table == "robots" and name == "robot") and not (table == "records" and name == "robot"):
                cond += f" AND ({name} IS NULL OR {name} {rng.format(n=n)})"
            ref = _CODES.get((table, name))
            if ref:
                key = "kind" if ref == "message_kinds" else "fate"
                cond += f" AND ({name} IS NULL OR {name} IN (SELECT {key} FROM {ref}))"
            if table in ("message_kinds", "fates") and name == "name":
                cond += " AND length(name) BETWEEN 1 AND 64"
            checks.append((name, cond))
        if table == "records":
            robot = f"BETWEEN 0 AND {n} - 1"
            checks += [("robot", f"robot IS NULL OR robot {robot}"), ("peer", f"peer IS NULL OR peer {robot}"),
                       ("t_ns", f"t_ns BETWEEN 0 AND {MAX_T_NS}")]
            for field, kinds in _RECORD_FIELDS.items():
                lim = MAX_CYCLE if field == "a" else 65535
                ks = ", ".join(f"'{k}'" for k in kinds)
                checks.append((field, f"kind NOT IN ({ks}) OR (typeof({field}) = 'integer' AND {field} BETWEEN 0 AND {lim}"
                                      f" AND robot IS NOT NULL)"))
            # The shared radio channel's records (channel.py, docs/EVENTLOG.md): a robot, integer
            # slots in range, a frame that starts before it ends, counts that are not negative.
            for field, kind, cond in _CHANNEL_FIELDS:
                checks.append((field, f"kind <> '{kind}' OR coalesce({cond}, 0)"))
        if table == "broadcasts":
            # CASE: SQLite's AND does not promise to skip json_type on text that is not JSON
            checks.append(("decisions", "CASE WHEN decisions IS NULL THEN 1 WHEN json_valid(decisions) "
                                        "THEN json_type(decisions) = 'array' ELSE 0 END"))
        if table in ("fates", "message_kinds"):  # the viewer stores codes as bytes
            key = "fate" if table == "fates" else "kind"
            checks.append((key, f"{key} BETWEEN 0 AND 255"))
        if table == "topology":
            checks.append(("a", f"a IS NULL OR a BETWEEN 0 AND {n} - 1"))
            checks.append(("b", f"b IS NULL OR b BETWEEN 0 AND {n} - 1"))
        _first_bad(conn, table, _KEYS.get(table, "rowid"), checks)
    # The decisions inside broadcasts.decisions: [dst, fate] pairs. Proven in Python where it
    # can be (a tenth of the SQL's time); where it cannot, the SQL decides and names the row.
    row = None if _decisions_proven(conn, n) else conn.execute(
        "SELECT b.event_seq FROM broadcasts b, json_each(b.decisions) j WHERE b.decisions IS NOT NULL AND NOT coalesce("
        "json_type(j.value) = 'array' AND json_array_length(j.value) = 2 AND json_type(j.value, '$[0]') = 'integer' "
        f"AND json_extract(j.value, '$[0]') BETWEEN 0 AND {n} - 1 AND json_type(j.value, '$[1]') = 'integer' "
        "AND json_extract(j.value, '$[1]') IN (SELECT fate FROM fates), 0) LIMIT 1").fetchone()
    if row is not None:
        raise LogError(f"{conn.path}: table broadcasts, column decisions, row event_seq = {row[0]}: "
                       f"a decision that is not [robot, fate] with a robot of the robots table and a fate of the fates table")
    if conn.execute("SELECT 1 FROM fates WHERE fate = 0 AND name = 'delivered'").fetchone() is None or \
            conn.execute("SELECT 1 FROM fates WHERE fate = 1 AND name = 'out_of_range'").fetchone() is None:
        raise LogError(f"{conn.path}: table fates: codes 0 and 1 must be delivered and out_of_range (docs/EVENTLOG.md)")
    for table, col in (("fates", "name"), ("message_kinds", "name")):
        dup = conn.execute(f"SELECT {col} FROM {table} GROUP BY {col} HAVING count(*) > 1 LIMIT 1").fetchone()
        if dup:
            raise LogError(f"{conn.path}: table {table}, column {col}: the name {clip(dup[0], 40)!r} is used twice")
    grid = conn.execute("SELECT count(*), max(ix), max(iy) FROM field_grid").fetchone()
    if grid[0] and grid[0] != (grid[1] + 1) * (grid[2] + 1):
        raise LogError(f"{conn.path}: table field_grid: {grid[0]} points, not a full {grid[1] + 1} x {grid[2] + 1} grid")
    cells = conn.execute("SELECT (SELECT count(DISTINCT a) FROM records WHERE kind = 'cycle.begin'), "
                         "(SELECT coalesce(max(iteration), 0) + 1 FROM admm)").fetchone()
    if cells[0] * max(1, n) * cells[1] > MAX_CELLS:
        raise LogError(f"{conn.path}: {cells[0]} cycles x {n} robots x {cells[1]} ADMM iterations: more than "
                       f"{MAX_CELLS} values, beyond what the report reads (table admm, column iteration)")


# One broadcasts.decisions text that is a JSON array of [integer, integer] pairs (JSON's
# whitespace; at most 18 digits, so that no value overflows int64).
_PAIR = r"[ \t\n\r]*\[[ \t\n\r]*-?\d{1,18}[ \t\n\r]*,[ \t\n\r]*-?\d{1,18}[ \t\n\r]*\][ \t\n\r]*"
_DECISIONS = re.compile(rf"[ \t\n\r]*\[(?:{_PAIR}(?:,{_PAIR})*|[ \t\n\r]*)\][ \t\n\r]*", re.ASCII)
_BRACKETS = str.maketrans("", "", "[]")


def decision_numbers(texts):
    """broadcasts.decisions texts (None: no decisions) that are JSON arrays of integer pairs
    (as _decisions_proven, or open_log, has checked) read fast: (pairs per text, the pairs
    as an int64 array of shape (pairs, 2)): the pairs of a text are its '[' less one, and its
    numbers those between the brackets. None if numpy cannot read them so."""
    import warnings
    import numpy as np
    counts = np.array([t.count("[") if t else 1 for t in texts], dtype=np.int64) - 1
    numbers = ",".join(t for t, c in zip(texts, counts) if c > 0).translate(_BRACKETS)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # numpy's word for "text it could not read"
        try:
            flat = np.fromstring(numbers, dtype=np.int64, sep=",") if numbers else np.zeros(0, dtype=np.int64)
        except (DeprecationWarning, ValueError):
            return None
    if (counts < 0).any() or len(flat) != 2 * counts.sum():
        return None
    return counts, flat.reshape(-1, 2)


def _decisions_proven(conn, n):
    """True if every broadcasts.decisions is proven [[robot, fate], ...] with robots below
    n and fates of the fates table: each text matches _DECISIONS, and its numbers, read
    with numpy, are in range. False if that is not proven (not that it is false: the SQL
    check of check_values then decides, as it did before)."""
    import numpy as np
    texts = [r[0] for r in conn.execute("SELECT decisions FROM broadcasts WHERE decisions IS NOT NULL").fetchall()]
    if not all(isinstance(t, str) and _DECISIONS.fullmatch(t) for t in texts):
        return False
    read = decision_numbers(texts)
    if read is None:
        return False
    flat = read[1]
    fates = np.array([r[0] for r in conn.execute("SELECT fate FROM fates")], dtype=np.int64)
    robots, codes = flat[:, 0], flat[:, 1]
    return bool(((robots >= 0) & (robots < n)).all() and np.isin(codes, fates).all())


# ---- the run row and the summary -----------------------------------------------------

def check_run(conn):
    """The run row, validated: {column: value}; and the robot count."""
    path = conn.path
    if conn.execute("SELECT count(*) FROM run").fetchone()[0] != 1 or \
            conn.execute("SELECT 1 FROM run WHERE id = 1").fetchone() is None:
        raise LogError(f"{path}: table run: no run row (id 1); not a complete dmpcsim event log")
    cols = [c[0] for c in conn.execute("SELECT name FROM pragma_table_info('run')")]
    row = dict(zip(cols, conn.execute(f"SELECT {', '.join(cols)} FROM run WHERE id = 1").fetchone()))
    v = row["schema_version"]
    if not isinstance(v, int):
        raise LogError(f"{path}: table run, column schema_version, row id = 1: {clip(repr(v), 40)} is not a version")
    if v != SCHEMA_VERSION:
        raise SchemaVersionError(path, v)
    row.setdefault("db_level", "full")
    row.setdefault("origin", "run")
    for col, allowed in (("status", STATUSES), ("db_level", LEVELS), ("origin", ORIGINS)):
        if row[col] not in allowed:
            raise LogError(f"{path}: table run, column {col}, row id = 1: {clip(repr(row[col]), 40)} is not one of "
                           f"{', '.join(allowed)}")
    for col, types in (("scenario_name", (str, type(None))), ("scenario_text", (str,)), ("seed", (int,)),
                       ("fingerprint", (str, type(None))), ("events", (int, type(None))),
                       ("summary_json", (str, type(None))), ("error", (str, type(None)))):
        if not isinstance(row.get(col), types) or isinstance(row.get(col), bool):
            raise LogError(f"{path}: table run, column {col}, row id = 1: {clip(repr(row.get(col)), 40)} is not "
                           + ("text" if str in types else "an integer"))
    n = conn.execute("SELECT count(*) FROM robots").fetchone()[0]
    if n == 0:
        raise LogError(f"{path}: table robots is empty; a run has at least one robot")
    if n > MAX_ROBOTS:
        raise LogError(f"{path}: table robots: {n} robots, more than the {MAX_ROBOTS} this analysis reads")
    lo, hi = conn.execute("SELECT min(robot), max(robot) FROM robots").fetchone()
    if lo != 0 or hi != n - 1:
        raise LogError(f"{path}: table robots, column robot: ids {lo}..{hi}, not 0..{n - 1}")
    if row["summary_json"] is not None:
        row["summary"] = parse_summary(path, row["summary_json"], n)

    else:
        row["summary"] = None
    return row, n


def _count(text):
    # protobuf's JSON mapping writes 64-bit integers as strings ("sent": "52800")
    return int(text) if re.fullmatch(r"-?\d{1,19}", text) else text


_SUMMARY_STRINGS = {"scenario", "fingerprint", "warnings"}


def parse_summary(path, text, n=None):
    """run.summary_json as a dict, its counts as ints; LogError if it is not a JSON object,
    or a field the report reads has the wrong type."""
    def fix(obj):
        return {k: (_count(v) if k not in _SUMMARY_STRINGS and isinstance(v, str) else v) for k, v in obj.items()}
    try:
        s = json.loads(text, object_hook=fix, parse_constant=lambda c: float(c))
    except (ValueError, RecursionError) as e:
        raise LogError(f"{path}: table run, column summary_json, row id = 1: not JSON ({clip(str(e), 60)})")
    if not isinstance(s, dict):
        raise LogError(f"{path}: table run, column summary_json, row id = 1: not a JSON object")

    def bad(field, what):
        return LogError(f"{path}: table run, column summary_json, row id = 1: field {field} is not {what}")

    team = s.get("robots")
    if n is not None and team is not None and team != n:  # the run's team against the robots table
        raise LogError(f"{path}: table run, column summary_json, row id = 1: field robots is {clip(repr(team), 20)}, "
                       f"but the robots table has {n} robots")

    def number(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    for k in ("sim_time_s", "min_distance_m", "collisions", "first_collision_t_s", "final_max_abs_phi",
              "convergence_time_s"):
        if k in s and s[k] is not None and not number(s[k]):
            raise bad(k, "a number")
    for group in ("messages", "admm", "cycle_ends"):
        g = s.get(group)
        if g is None:
            continue
        if not isinstance(g, dict):
            raise bad(group, "an object")
        for k, v in g.items():
            if isinstance(v, dict):
                for k2, v2 in v.items():
                    if not number(v2):
                        raise bad(f"{group}.{k}.{k2}", "a number")
            elif v is not None and not number(v):
                raise bad(f"{group}.{k}", "a number")
    ch = s.get("channel")  # a run on a shared radio channel (docs/SUMMARY.md): mac and phy are names
    if ch is not None:
        if not isinstance(ch, dict):
            raise bad("channel", "an object")
        for k, v in ch.items():
            if k in ("mac", "phy"):  # names (an all-digit one reads as a count: shown as it is)
                if not isinstance(v, (str, int)) or isinstance(v, bool):
                    raise bad(f"channel.{k}", "text")
            elif v is not None and not number(v):
                raise bad(f"channel.{k}", "a number")
    per = s.get("per_robot")
    if per is not None:
        top = MAX_ROBOTS if n is None else n
        if not isinstance(per, list) or len(per) > top or not all(isinstance(r, dict) for r in per):
            raise bad("per_robot", f"a list of at most {top} objects")
        for r in per:  # shown as they are in index.html (a summary log's table); the robot id must be one
            if "robot" in r and not (isinstance(r["robot"], int) and not isinstance(r["robot"], bool)
                                     and 0 <= r["robot"] < top):
                raise bad("per_robot.robot", f"a robot id below {top}")
    return s


def one_line(text, limit=2000):
    """A message on one line (SQLite's errors can quote a damaged schema's SQL, newlines
    and all), at most `limit` characters."""
    return clip(" ".join(str(text).split()), limit)


def clip(text, limit=80):
    """A name or label, at most `limit` characters (a 200 KB scenario name must not make a
    figure's title, or an error message, that long)."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 1] + "…"


# ---- the entry points ----------------------------------------------------------------

def open_log(path):
    """A validated, hardened, read-only connection to a run log (module docstring): a
    Connection with .run (the run row, with 'summary') and .robots (the count)."""
    path = str(path)
    head, size = check_path(path, "a dmpcsim event log")
    app = application_id(head)
    conn = connect(path, head, size)
    try:
        if app != APPLICATION_ID:
            # a log written before the application_id was set: known by its run table
            names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if app != 0:
                raise LogError(f"{path}: an SQLite database of another application (application_id {app}, "
                               f"not dmpcsim's {APPLICATION_ID}), not a dmpcsim event log")
            if "run" not in names:
                raise LogError(f"{path}: neither a dmpcsim event log nor sweep results")
        stmts, tables, views = schema()
        check_tables(conn, {"run": [c for c in tables["run"] if c[0] in ("schema_version",)]})
        conn.execute("SELECT 1 FROM run").fetchall()
        v = conn.execute("SELECT schema_version FROM run LIMIT 1").fetchone()
        if v is not None and v[0] != SCHEMA_VERSION:
            raise SchemaVersionError(path, v[0])
        check_tables(conn, tables)
        conn.run, conn.robots = check_run(conn)
        check_values(conn, tables, conn.robots)
        create_views(conn)
        conn.execute("PRAGMA query_only = ON").fetchall()
    except BaseException:
        conn.close()
        raise
    return conn


def open_results(path):
    """A hardened, read-only connection to a sweep's results.sqlite, with its tables
    checked (docs/SWEEPS.md); values are checked by sweep_plots where it reads them."""
    path = str(path)
    head, size = check_path(path, "sweep results")
    conn = connect(path, head, size)
    try:
        names = {r[0]: r[1] for r in conn.execute("SELECT name, type FROM sqlite_master")}
        missing = [t for t in SWEEP_TABLES if names.get(t) != "table"]
        if missing:
            raise LogError(f"{path}: no table {missing[0]}; not dmpcsim sweep results (docs/SWEEPS.md)")
        for t in SWEEP_TABLES:
            for c in conn.execute(f"SELECT name, hidden FROM pragma_table_xinfo('{t}')"):
                if c[1]:
                    raise LogError(f"{path}: table {t}, column {c[0]}: a generated or hidden column; not sweep results")
        if conn.execute("SELECT count(*) FROM sweep").fetchone()[0] != 1:
            raise LogError(f"{path}: table sweep: not exactly one row; not complete sweep results")
        conn.execute("PRAGMA query_only = ON").fetchall()
    except BaseException:
        conn.close()
        raise
    return conn


def kind_of(path):
    """'run' or 'sweep', from the file's tables (after check_path); LogError otherwise."""
    path = str(path)
    head, size = check_path(path, "a dmpcsim event log or sweep results")
    if application_id(head) == APPLICATION_ID:
        return "run"
    conn = connect(path, head, size)
    try:
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master")}
    finally:
        conn.close()
    if application_id(head) != 0:
        raise LogError(f"{path}: an SQLite database of another application (application_id {application_id(head)}), "
                       "neither a dmpcsim event log nor sweep results")
    if {"run", "records"} <= names:
        return "run"
    if {"sweep", "runs", "combinations"} <= names:
        return "sweep"
    raise LogError(f"{path}: neither a dmpcsim event log nor sweep results")


MAX_TEXT_BYTES = 1 << 30  # results.csv of the largest sweep is a few MB


def _text_file(path, what):
    """The text of a file of a sweep directory: a regular, readable UTF-8 file."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise LogError(f"{path}: {'permission denied' if e.errno == errno.EACCES else e.strerror}")
    if not stat.S_ISREG(st.st_mode):
        raise LogError(f"{path}: {_kind_of_mode(st.st_mode)}, not {what}")
    if st.st_size > MAX_TEXT_BYTES:
        raise LogError(f"{path}: {st.st_size} bytes, larger than any {what}")
    try:
        with open(path, "rb") as f:
            data = f.read()
    except PermissionError:
        raise LogError(f"{path}: permission denied")
    except OSError as e:
        raise LogError(f"{path}: cannot read it ({e.strerror})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not UTF-8 text at byte {e.start}: not {what} (damaged?)")
    if "\0" in text:
        raise LogError(f"{path}: has a NUL byte at {text.index(chr(0))}: not {what} (damaged?)")
    return text


def check_sweep_dir(d):
    """A sweep directory: results.sqlite (open_results), and, when present, results.csv
    (a header and rows of its width, one `run` row per row of the runs table) and
    sweep.textproto (UTF-8 text). Returns the results.sqlite path."""
    import csv
    import io
    d = pathlib.Path(d)
    results = d / "results.sqlite"
    conn = open_results(results)
    try:
        runs = conn.execute("SELECT count(*) FROM runs").fetchone()[0]
    finally:
        conn.close()
    _text_file(d / "sweep.textproto", "a sweep file")
    text = _text_file(d / "results.csv", "a sweep's results.csv")
    if text is not None:
        csv_path = d / "results.csv"
        try:
            rows = csv.reader(io.StringIO(text, newline=""), strict=True)
            header = next(rows, None)
            if not header or header[:4] != ["row", "run", "combination", "seed"]:
                raise LogError(f"{csv_path}: line 1: not the header of a sweep's results.csv (row,run,combination,seed,...)")
            n = 0
            for line, r in enumerate(rows, start=2):
                if len(r) != len(header):
                    raise LogError(f"{csv_path}: line {line}: {len(r)} fields, the header has {len(header)} (truncated?)")
                n += r[0] == "run"
        except csv.Error as e:
            raise LogError(f"{csv_path}: not CSV ({e})")
        if n != runs:
            raise LogError(f"{csv_path}: {n} run rows, but {results.name} has {runs} runs (truncated, or of another sweep?)")
    return results


def run_row(db):
    """The validated run row of a connection: open_log's, or (a plain sqlite3 connection
    that a caller opened itself) checked now."""
    if getattr(db, "run", None) is None:
        conn = db if isinstance(db, Connection) else Connection(db, "the log", _Budget(float("inf")))
        db_run, _ = check_run(conn)
        try:
            db.run = db_run
        except AttributeError:  # sqlite3.Connection takes no attributes: checked at each call
            return db_run
    return db.run
