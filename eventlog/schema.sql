-- The dmpcsim event log: one SQLite file per run. Schema version 2 (2: message records only in messages; events is a view).
-- Documented for readers in docs/EVENTLOG.md. Times are integer nanoseconds of virtual
-- time (run.time_unit = 'ns'); the views convert to seconds and name units in columns.
-- The writer executes the part before "-- @indexes" when it creates the file and the
-- rest after the run (bulk inserts are faster without indexes).

CREATE TABLE run (
  id              INTEGER PRIMARY KEY CHECK (id = 1),
  schema_version  INTEGER NOT NULL,
  scenario_name   TEXT,
  scenario_text   TEXT NOT NULL,      -- the effective scenario (overrides applied), text format
  seed            INTEGER NOT NULL,
  dmpcsim_version TEXT,
  git_revision    TEXT,
  build_type      TEXT,
  compiler        TEXT,
  started_at      TEXT,               -- UTC, ISO 8601 (wall clock; metadata only)
  ended_at        TEXT,
  status          TEXT NOT NULL CHECK (status IN ('running', 'finished', 'interrupted', 'failed')),
  error           TEXT,
  time_unit       TEXT NOT NULL DEFAULT 'ns',
  fingerprint     TEXT,
  events          INTEGER,
  summary_json    TEXT               -- the run summary (docs/SUMMARY.md) once the run ended
);

CREATE TABLE robots (
  robot    INTEGER PRIMARY KEY,
  x0_m     REAL NOT NULL,
  y0_m     REAL NOT NULL,
  radius_m REAL NOT NULL       -- r: a collision is a distance below 2r
);

-- phi on a regular grid covering the run's trajectories, written after the run, so that
-- readers can draw the curve phi = 0 without knowing its formula (a contour at level 0).
CREATE TABLE field_grid (
  ix  INTEGER NOT NULL,
  iy  INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  phi REAL NOT NULL,
  PRIMARY KEY (ix, iy)
);

CREATE TABLE message_kinds (
  kind INTEGER PRIMARY KEY,
  name TEXT NOT NULL
);

-- Every trace record that is not a message record, in order. Message records (msg.tx,
-- msg.rx) are the bulk of a run and live only in `messages`; the `events` view below
-- merges both back into the one record stream, in seq order. The other typed tables
-- repeat records of their kind in convenient columns, with event_seq pointing here.
CREATE TABLE records (
  seq    INTEGER PRIMARY KEY,   -- 0, 1, 2, ... in simulation order (shared with messages)
  t_ns   INTEGER NOT NULL,
  kind   TEXT NOT NULL,         -- plant.step, admm.iter, theta.apply, topology, ...
  robot  INTEGER,               -- the acting robot
  peer   INTEGER,               -- the other party
  a INTEGER, b INTEGER, c INTEGER, d INTEGER,
  detail TEXT,                  -- the cause (topology event), if any
  v0 REAL, v1 REAL, v2 REAL, v3 REAL, v4 REAL, v5 REAL
);

-- One row per broadcast (dst NULL, fate 'sent', with the encoded payload) and one per
-- receiver decision (fate: delivered, out_of_range, random_loss, burst_loss, link_down,
-- node_down, queue_full, decode_error).
CREATE TABLE messages (
  event_seq  INTEGER PRIMARY KEY,  -- this record's place in the record stream (events.seq)
  t_ns       INTEGER NOT NULL,  -- when it happened: the broadcast, or the receiver decision
  id         INTEGER NOT NULL,  -- message id (one per broadcast)
  kind       INTEGER NOT NULL,  -- see message_kinds
  src        INTEGER NOT NULL,
  dst        INTEGER,           -- NULL for the broadcast row
  cycle      INTEGER NOT NULL,
  iteration  INTEGER NOT NULL,
  t_sent_ns  INTEGER NOT NULL,
  t_recv_ns  INTEGER,           -- delivered rows only
  size_bytes INTEGER NOT NULL,
  fate       TEXT NOT NULL,
  delay_s    REAL,              -- delivered rows only: the delay the network imposed [s]
  payload    BLOB               -- broadcast row only: the serialized dmpc.wire.Envelope
);

-- The plant, sampled at every step (each MPC period, and when theta changes mid-period).
CREATE TABLE states (
  t_ns      INTEGER NOT NULL,
  robot     INTEGER NOT NULL,
  x_m       REAL NOT NULL,
  y_m       REAL NOT NULL,
  theta1    REAL NOT NULL,      -- applied until the next row of this robot
  theta2    REAL NOT NULL,
  phi       REAL NOT NULL,
  event_seq INTEGER NOT NULL
);

-- One row per robot per completed ADMM iteration.
CREATE TABLE admm (
  cycle             INTEGER NOT NULL,
  iteration         INTEGER NOT NULL,
  robot             INTEGER NOT NULL,
  t_ns              INTEGER NOT NULL,
  primal_residual   REAL NOT NULL,
  dual_residual     REAL NOT NULL,
  cost              REAL NOT NULL,
  status            INTEGER NOT NULL,  -- 0 optimal, 1 max_iterations, 2 numerical_error, 3 invalid_problem
  solver_iterations INTEGER NOT NULL,
  solve_time_s      REAL,              -- measured wall time (not reproducible)
  event_seq         INTEGER NOT NULL
);

-- Scripted topology changes.
CREATE TABLE topology (
  t_ns      INTEGER NOT NULL,
  kind      TEXT NOT NULL,   -- link_down, link_up, node_crash, node_restart, partition, heal
  a         INTEGER,
  b         INTEGER,
  event_seq INTEGER NOT NULL
);

-- The whole record stream, as the engine emitted it (the fingerprint's input). A message
-- record's integer fields are rebuilt from its columns: a = message id, b = label (kind <<
-- 56 | cycle << 16 | iteration), c = size in bytes, d = send time (msg.rx), v0 = delay.
CREATE VIEW events AS
  SELECT seq, t_ns, kind, robot, peer, a, b, c, d, detail, v0, v1, v2, v3, v4, v5 FROM records
  UNION ALL
  SELECT event_seq, t_ns, CASE WHEN dst IS NULL THEN 'msg.tx' ELSE 'msg.rx' END, src, dst, id,
         (kind << 56) | (cycle << 16) | iteration, size_bytes, CASE WHEN dst IS NULL THEN 0 ELSE t_sent_ns END,
         CASE WHEN dst IS NULL THEN NULL ELSE fate END, delay_s, NULL, NULL, NULL, NULL, NULL
  FROM messages
  ORDER BY 1;

CREATE VIEW trajectories AS
  SELECT t_ns * 1e-9 AS t_s, robot, x_m, y_m, theta1, theta2, phi FROM states;

CREATE VIEW message_fates AS
  SELECT m.id AS message_id, k.name AS kind, m.src, m.dst, m.cycle, m.iteration,
         m.t_sent_ns * 1e-9 AS t_sent_s, m.t_recv_ns * 1e-9 AS t_recv_s,
         (m.t_recv_ns - m.t_sent_ns) * 1e-9 AS delay_s, m.size_bytes, m.fate
  FROM messages m LEFT JOIN message_kinds k ON k.kind = m.kind
  WHERE m.dst IS NOT NULL;

CREATE VIEW residuals AS
  SELECT cycle, iteration, robot, t_ns * 1e-9 AS t_s, primal_residual, dual_residual,
         cost, status, solver_iterations, solve_time_s
  FROM admm;

-- @indexes
-- Only the small tables are indexed. events is in time order by seq, and messages by
-- event_seq (both primary keys); indexes over all records and messages cost a third of
-- the logging time (docs/PERFORMANCE.md). For keyed lookups, add one yourself, e.g.
--   CREATE INDEX messages_key ON messages(src, dst, cycle, iteration, kind);
CREATE INDEX states_robot ON states(robot, t_ns);
CREATE INDEX admm_key ON admm(cycle, iteration, robot);
